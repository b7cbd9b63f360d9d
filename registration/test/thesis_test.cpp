// The thesis baseline (thesis.h) on PCL's own tutorial data and on a simulated frame of the sample
// floor. Every figure asserted is computed here independently of the code under test: overlaps by a
// hash grid of this file, the truth of simulated frames, PCL NDT run to convergence as the reference.
#include "bimloc/registration/thesis.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <random>
#include <unordered_map>

#include "bimloc/core/angles.h"
#include "bimloc/core/timing.h"
#include "bimloc/registration/evaluation/synthetic_frames.h"
#include "bimloc/registration/pcl_ndt.h"
#include "bimloc/survey/common/image_io.h"
#include "bimloc/survey/tof/filters.h"
#include "bimloc/survey/tof/frame_io.h"

using namespace bimloc;
using namespace bimloc::registration;

namespace {

const std::string kShared = BIMLOC_PUBLIC_DATA_DIR;
const std::string kData = BIMLOC_DATA_DIR;

// Missing data must fail, not skip.
std::vector<Eigen::Vector3f> load(const std::string& path) {
  EXPECT_TRUE(std::ifstream(path).good()) << "missing test data " << path;
  return read_frame_pcd(path).points;
}

// The tutorials' files are DATA binary_compressed (LZF, column-wise). The room scans' counts are the
// ones PCL's NDT tutorial prints ("Loaded 112586 data points from room_scan1.pcd", "... 112624 ...
// room_scan2.pcd"); the correspondence-grouping files' are their headers' (12575, and 640 x 480 for
// the organized Kinect scene). The tutorial results these files reproduce are tested below.
TEST(Pcd, TutorialCompressedFilesDecodeToThePublishedCounts) {
  const std::string ndt = kShared + "/pcl-room-scans-ndt/", cg = kShared + "/pcl-correspondence-grouping/";
  const struct {
    std::string path;
    std::size_t points;
  } files[] = {{ndt + "room_scan1.pcd", 112586},
               {ndt + "room_scan2.pcd", 112624},
               {cg + "milk.pcd", 12575},
               {cg + "milk_cartoon_all_small_clorox.pcd", 307200}};
  for (const auto& f : files) {
    const std::vector<Eigen::Vector3f> p = load(f.path);
    EXPECT_EQ(p.size(), f.points) << f.path;
    // A decoding error scatters bytes: coordinates stay within a room (or NaN for the Kinect's holes).
    std::size_t finite = 0;
    for (const Eigen::Vector3f& q : p)
      if (q.allFinite()) {
        ++finite;
        EXPECT_LT(q.cwiseAbs().maxCoeff(), 20.0f) << f.path;
        if (q.cwiseAbs().maxCoeff() >= 20.0f) break;
      }
    EXPECT_GT(finite, f.points / 2) << f.path;
  }
}

// Fraction of `points` with a neighbour of `cloud` within `radius`: a hash grid of cell = radius, the
// 27 cells around each query searched exhaustively (independent of PCL's k-d trees).
class NearTest {
 public:
  NearTest(const std::vector<Eigen::Vector3f>& cloud, double radius) : r_(static_cast<float>(radius)) {
    for (const auto& p : cloud)
      if (p.allFinite()) cells_[key(cell(p))].push_back(p);
  }
  double fraction_within(const std::vector<Eigen::Vector3f>& points) const {
    std::size_t n = 0, near = 0;
    for (const auto& p : points) {
      if (!p.allFinite()) continue;
      ++n;
      near += has_neighbour(p);
    }
    return n ? static_cast<double>(near) / static_cast<double>(n) : 0.0;
  }

 private:
  Eigen::Vector3i cell(const Eigen::Vector3f& p) const {
    return Eigen::Vector3i(static_cast<int>(std::floor(p.x() / r_)), static_cast<int>(std::floor(p.y() / r_)),
                           static_cast<int>(std::floor(p.z() / r_)));
  }
  static std::int64_t key(const Eigen::Vector3i& c) {
    return (static_cast<std::int64_t>(c.x() + (1 << 20)) << 42) | (static_cast<std::int64_t>(c.y() + (1 << 20)) << 21) |
           static_cast<std::int64_t>(c.z() + (1 << 20));
  }
  bool has_neighbour(const Eigen::Vector3f& p) const {
    const Eigen::Vector3i c = cell(p);
    for (int dz = -1; dz <= 1; ++dz)
      for (int dy = -1; dy <= 1; ++dy)
        for (int dx = -1; dx <= 1; ++dx) {
          const auto it = cells_.find(key(c + Eigen::Vector3i(dx, dy, dz)));
          if (it == cells_.end()) continue;
          for (const auto& q : it->second)
            if ((q - p).squaredNorm() <= r_ * r_) return true;
        }
    return false;
  }
  float r_;
  std::unordered_map<std::int64_t, std::vector<Eigen::Vector3f>> cells_;
};

std::vector<Eigen::Vector3f> transformed(const std::vector<Eigen::Vector3f>& pts, const Eigen::Isometry3d& T) {
  std::vector<Eigen::Vector3f> out;
  out.reserve(pts.size());
  const Eigen::Isometry3f Tf = T.cast<float>();
  for (const auto& p : pts)
    if (p.allFinite()) out.push_back(Tf * p);
  return out;
}

std::vector<Eigen::Vector3f> every_nth(const std::vector<Eigen::Vector3f>& pts, std::size_t n) {
  std::vector<Eigen::Vector3f> out;
  for (std::size_t i = 0; i < pts.size(); i += n)
    if (pts[i].allFinite()) out.push_back(pts[i]);
  return out;
}

using core::ms_since;

}  // namespace

// The thesis' alpha threshold on synthetic data with known membership: a 3000-point floor and a
// 2000-point wall are removed, a 1200-point plane (below 1600) and a 400-point box stay.
TEST(ThesisPlanes, RemovesOnlyPlanesAboveTheAlphaThreshold) {
  std::mt19937 rng(5);
  std::uniform_real_distribution<float> u(0.0f, 1.0f);
  std::normal_distribution<float> noise(0.0f, 0.003f);
  std::vector<Eigen::Vector3f> pts;
  for (int i = 0; i < 3000; ++i) pts.emplace_back(4 * u(rng), 4 * u(rng), noise(rng));                // floor z = 0
  for (int i = 0; i < 2000; ++i) pts.emplace_back(4 + noise(rng), 4 * u(rng), 0.1f + 2.5f * u(rng));  // wall x = 4
  for (int i = 0; i < 1200; ++i) pts.emplace_back(0.5f + u(rng), 0.5f + u(rng), 0.75f + noise(rng));  // desk z = 0.75
  for (int i = 0; i < 400; ++i) {  // a 0.3 m box on the floor, 2 m from the wall, its faces sampled
    const int face = i % 3;
    Eigen::Vector3f p(2 + 0.3f * u(rng), 2 + 0.3f * u(rng), 0.1f + 0.3f * u(rng));
    p[face] = (face == 2 ? 0.1f : 2.0f) + 0.3f * (i % 2);
    pts.push_back(p);
  }
  PlaneRemovalOptions o;
  ASSERT_EQ(o.min_plane_points, 1600);
  const PlaneRemovalResult r = remove_large_planes(pts, o);
  ASSERT_EQ(r.planes.size(), 2u);
  EXPECT_GT(std::abs(r.planes[0].z()), 0.99f);  // the floor first (largest), then the wall
  EXPECT_GT(std::abs(r.planes[1].x()), 0.99f);
  EXPECT_NEAR(r.plane_points[0], 3000, 30);
  EXPECT_NEAR(r.plane_points[1], 2000, 30);
  EXPECT_NEAR(static_cast<double>(r.kept.size()), 1600.0, 60.0);  // desk + box (a few box points touch the floor)
  std::vector<Eigen::Vector3f> with_nan = pts;
  with_nan.push_back(Eigen::Vector3f::Constant(std::nanf("")));
  EXPECT_EQ(remove_large_planes(with_nan, o).kept.size(), r.kept.size());
}

// PCL's correspondence_grouping tutorial with its own parameters: it finds the milk carton once (the
// tutorial's "Model instances found: 1"), and the found pose lays the model onto the scene.
TEST(ThesisGrouping, TutorialHoughFindsTheMilkCartonOnce) {
  const std::string dir = kShared + "/pcl-correspondence-grouping/";
  const auto model = load(dir + "milk.pcd");
  const auto scene = load(dir + "milk_cartoon_all_small_clorox.pcd");
  ASSERT_EQ(model.size(), 12575u);  // SOURCE.md
  GroupingOptions o;  // tutorial defaults: model_ss 0.01, scene_ss 0.03, rf 0.015, descr 0.02, cg 0.01, thresh 5
  ASSERT_DOUBLE_EQ(o.cg_size, 0.01);
  ASSERT_DOUBLE_EQ(o.cg_thresh, 5.0);
  const GroupingModel gm = GroupingModel::build(model, o);
  const GroupingResult r = group_correspondences(gm, scene, o);
  std::printf("Hough: %zu model keypoints, %zu scene keypoints, %d correspondences, %zu instances, %.0f ms\n",
              gm.keypoints(), r.scene_keypoints, r.correspondences, r.instances.size(), r.time_ms);
  ASSERT_EQ(r.instances.size(), 1u);
  ASSERT_EQ(r.best, 0);
  const NearTest near_scene(scene, 0.01);
  const double on_scene = near_scene.fraction_within(transformed(model, r.instances[0].scene_from_model));
  // Untouched, the model (segmented from a different capture) is nowhere near the carton in the scene.
  const double untouched = near_scene.fraction_within(model);
  std::printf(
      "Hough instance: %d correspondences, %.1f%% of model points within 1 cm of the scene (untransformed %.1f%%)\n",
      r.instances[0].correspondences, 100 * on_scene, 100 * untouched);
  EXPECT_GE(r.instances[0].correspondences, 5);
  // The carton is seen from one side: the back half of the model has no scene points behind it.
  EXPECT_GT(on_scene, 0.4);
  EXPECT_GT(on_scene, untouched + 0.2);
}

// Geometric consistency on the same data: it can find a false second instance. The best one
// (most correspondences) is the carton; every instance is reported with its overlap.
TEST(ThesisGrouping, TutorialGeometricConsistencyBestInstanceIsTheCarton) {
  const std::string dir = kShared + "/pcl-correspondence-grouping/";
  const auto model = load(dir + "milk.pcd");
  const auto scene = load(dir + "milk_cartoon_all_small_clorox.pcd");
  GroupingOptions o;
  o.method = GroupingOptions::Method::geometric_consistency;
  const GroupingModel gm = GroupingModel::build(model, o);
  const GroupingResult r = group_correspondences(gm, scene, o);
  ASSERT_GE(r.instances.size(), 1u);
  ASSERT_GE(r.best, 0);
  const NearTest near_scene(scene, 0.01);
  int wrong = 0;
  for (std::size_t i = 0; i < r.instances.size(); ++i) {
    const double f = near_scene.fraction_within(transformed(model, r.instances[i].scene_from_model));
    std::printf("GC instance %zu: %d correspondences, %.1f%% of model points within 1 cm of the scene\n", i,
                r.instances[i].correspondences, 100 * f);
    wrong += f < 0.2;
  }
  std::printf("GC: %zu instances (%d of them off the scene), %.0f ms\n", r.instances.size(), wrong, r.time_ms);
  const auto& best = r.instances[static_cast<std::size_t>(r.best)];
  EXPECT_GT(near_scene.fraction_within(transformed(model, best.scene_from_model)), 0.4);
}

// PCL's NDT tutorial scans: room_scan2 -> room_scan1 from the tutorial's guess. The reference is PCL NDT
// run to convergence (epsilon 1e-10 on the squared step, 300 iterations); its quality is judged by the
// overlap this file computes. Our default (epsilon 1e-6) reaches the reference; the tutorial's own
// epsilon 0.01 stops after one iteration (PCL 1.13 compares it with the squared step); no guess fails.
TEST(ThesisNdt, TutorialScansFromTheTutorialGuessAndFromNone) {
  const std::string dir = kShared + "/pcl-room-scans-ndt/";
  const auto target = load(dir + "room_scan1.pcd");
  const auto source = load(dir + "room_scan2.pcd");
  ASSERT_EQ(target.size(), 112586u);
  ASSERT_EQ(source.size(), 112624u);
  PclNdtOptions o;  // tutorial: resolution 1.0, step 0.1, 35 iterations, source grid 0.2
  o.source_voxel = 0.2;
  o.target_voxel = 0.02;  // the tutorial keeps the full target; 2 cm loses nothing at 1 m cells
  const PclNdtTarget t = PclNdtTarget::build(target, o);
  Eigen::Isometry3d guess = Eigen::Isometry3d::Identity();
  guess.linear() = Eigen::AngleAxisd(0.6931, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  guess.translation() = Eigen::Vector3d(1.79387, 0.720047, 0);

  PclNdtOptions tight = o;
  tight.transformation_epsilon = 1e-10;
  tight.max_iterations = 300;
  auto t0 = std::chrono::steady_clock::now();
  const PclNdtResult ref = align_pcl_ndt(t, source, guess, tight);
  const double ref_ms = ms_since(t0);
  t0 = std::chrono::steady_clock::now();
  const PclNdtResult def = align_pcl_ndt(t, source, guess, o);
  const double def_ms = ms_since(t0);
  PclNdtOptions tutorial = o;
  tutorial.transformation_epsilon = 0.01;
  const PclNdtResult tut = align_pcl_ndt(t, source, guess, tutorial);
  t0 = std::chrono::steady_clock::now();
  const PclNdtResult none = align_pcl_ndt(t, source, Eigen::Isometry3d::Identity(), o);
  const double none_ms = ms_since(t0);

  // Overlap of wall and furniture points only: the floor and ceiling lie on each other after any turn
  // about z, so points within 30% of the scan's height span of its bottom or top are left out.
  const NearTest near_target(target, 0.05);
  float zmin = 1e9f, zmax = -1e9f;
  for (const auto& p : source)
    if (p.allFinite()) zmin = std::min(zmin, p.z()), zmax = std::max(zmax, p.z());
  std::vector<Eigen::Vector3f> sub;
  for (const auto& p : every_nth(source, 10))
    if (p.z() > zmin + 0.3f * (zmax - zmin) && p.z() < zmax - 0.3f * (zmax - zmin)) sub.push_back(p);
  std::printf("overlap test: %zu source points between z %.2f and %.2f m\n", sub.size(), zmin + 0.3 * (zmax - zmin),
              zmax - 0.3 * (zmax - zmin));
  const double f_ref = near_target.fraction_within(transformed(sub, ref.building_from_sensor));
  const double f_guess = near_target.fraction_within(transformed(sub, guess));
  const double f_none = near_target.fraction_within(transformed(sub, none.building_from_sensor));
  std::printf("NDT reference: %d iterations, converged %d, %.0f ms, %.1f%% of source within 5 cm (guess %.1f%%)\n",
              ref.iterations, ref.converged, ref_ms, 100 * f_ref, 100 * f_guess);
  std::printf("NDT epsilon 1e-6: %d iterations, %.0f ms, %.4f m %.3f deg from the reference\n", def.iterations, def_ms,
              translation_error_m(def.building_from_sensor, ref.building_from_sensor),
              rotation_error_deg(def.building_from_sensor, ref.building_from_sensor));
  std::printf("NDT tutorial epsilon 0.01: %d iterations, %.3f m %.2f deg from the reference\n", tut.iterations,
              translation_error_m(tut.building_from_sensor, ref.building_from_sensor),
              rotation_error_deg(tut.building_from_sensor, ref.building_from_sensor));
  std::printf(
      "NDT from no guess: %d iterations, converged flag %d, %.0f ms, %.3f m %.2f deg from the reference, %.1f%% within "
      "5 cm\n",
      none.iterations, none.converged, none_ms,
      translation_error_m(none.building_from_sensor, ref.building_from_sensor),
      rotation_error_deg(none.building_from_sensor, ref.building_from_sensor), 100 * f_none);
  // The converged pose lays many times more wall points onto the other scan than the guess does (the
  // scans overlap only in part, and NDT with 1 m cells is not centimetre-exact: 20% within 5 cm measured).
  EXPECT_GT(f_ref, 0.15);
  EXPECT_GT(f_ref, f_guess + 0.1);
  EXPECT_LT(translation_error_m(def.building_from_sensor, ref.building_from_sensor), 0.05);
  EXPECT_LT(rotation_error_deg(def.building_from_sensor, ref.building_from_sensor), 0.5);
  EXPECT_EQ(tut.iterations, 1);
  EXPECT_GT(translation_error_m(tut.building_from_sensor, ref.building_from_sensor), 0.2);
  // From no guess NDT does not find it (whatever its flag says).
  EXPECT_GT(translation_error_m(none.building_from_sensor, ref.building_from_sensor), 0.5);
  EXPECT_LT(f_none, 0.5 * f_ref);
}

// Redwood living-room1 (Augmented ICL-NUIM, simulated Kinect noise; Open3D's test frames): PCL NDT
// registers depth frame 4 onto frame 0 from no motion; the reference is the relative pose of the
// shipped odometry.log (cam0_from_cam4 = T0^-1 T4, camera-to-world matrices), compared also with
// trajectory.log (SOURCE.md: which of the two is ground truth is not documented).
namespace {
std::vector<Eigen::Isometry3d> read_redwood_log(const std::string& path) {
  std::ifstream in(path);
  EXPECT_TRUE(in.good()) << "missing test data " << path;
  std::vector<Eigen::Isometry3d> out;
  int a, b, c;
  while (in >> a >> b >> c) {
    Eigen::Matrix4d m;
    for (int r = 0; r < 4; ++r)
      for (int k = 0; k < 4; ++k) in >> m(r, k);
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    T.matrix() = m;
    out.push_back(T);
  }
  return out;
}
std::vector<Eigen::Vector3f> redwood_points(const std::string& dir, int frame) {
  int w = 0, h = 0;
  char name[32];
  std::snprintf(name, sizeof name, "depth/%05d.png", frame);
  const auto depth = survey::read_png16(dir + name, w, h);
  const auto intr = survey::read_open3d_intrinsics(dir + "camera_primesense.json");
  return survey::range_image_from_depth(depth, intr, 1000.0).point_in_sensor;
}
}  // namespace

TEST(ThesisNdt, RedwoodFrame4OntoFrame0) {
  const std::string dir = kShared + "/open3d-redwood-livingroom1-rgbd/";
  const auto odo = read_redwood_log(dir + "odometry.log");
  const auto traj = read_redwood_log(dir + "trajectory.log");
  ASSERT_EQ(odo.size(), 5u);
  ASSERT_EQ(traj.size(), 5u);
  const Eigen::Isometry3d odo_04 = odo[0].inverse() * odo[4], traj_04 = traj[0].inverse() * traj[4];
  const auto target = redwood_points(dir, 0), source = redwood_points(dir, 4);
  for (double res : {1.0, 0.25}) {
    PclNdtOptions o;
    o.resolution = res;
    o.source_voxel = 0.05;
    o.target_voxel = 0.02;
    const PclNdtTarget t = PclNdtTarget::build(target, o);
    const auto t0 = std::chrono::steady_clock::now();
    const PclNdtResult r = align_pcl_ndt(t, source, Eigen::Isometry3d::Identity(), o);
    std::printf(
        "Redwood NDT (resolution %.2f m): %d iterations, converged %d, %.0f ms; vs odometry.log %.4f m %.3f deg, vs "
        "trajectory.log %.4f m %.3f deg; the motion itself %.4f m %.3f deg\n",
        res, r.iterations, r.converged, ms_since(t0), translation_error_m(r.building_from_sensor, odo_04),
        rotation_error_deg(r.building_from_sensor, odo_04), translation_error_m(r.building_from_sensor, traj_04),
        rotation_error_deg(r.building_from_sensor, traj_04), translation_error_m(odo_04, Eigen::Isometry3d::Identity()),
        rotation_error_deg(odo_04, Eigen::Isometry3d::Identity()));
    // Measured: 2.0 cm / 0.32° at the tutorial's 1 m cells, 2.4 mm / 0.014° at 0.25 m (motion 9.5 cm, 3°).
    EXPECT_LT(translation_error_m(r.building_from_sensor, odo_04), res > 0.5 ? 0.04 : 0.01) << res;
    EXPECT_LT(rotation_error_deg(r.building_from_sensor, odo_04), res > 0.5 ? 0.8 : 0.1) << res;
  }
}

namespace {
const model::Building& office() { return synthetic::office(kData); }
const LocationMap& office_map() {
  static const LocationMap m = build_location_map(office());
  return m;
}
}  // namespace

TEST(ThesisPipeline, OptionsAndIdsAreChecked) {
  ThesisOptions o;
  EXPECT_THROW(o.check(), std::invalid_argument);  // room mode without a room
  o.room = "Room_NoSuch";
  EXPECT_THROW(ThesisTarget::build(office_map(), o), std::invalid_argument);
  o.mode = ThesisOptions::Mode::object;
  o.room.clear();
  o.object = "Desk_NoSuch";
  EXPECT_THROW(ThesisTarget::build(office_map(), o), std::invalid_argument);
  o.object = "Desk_Meeting_1";
  o.planes.min_plane_points = 2;
  EXPECT_THROW(ThesisTarget::build(office_map(), o), std::invalid_argument);
}

// The whole pipeline on a simulated frame in the meeting room (desk, radiators and a corner in view),
// in room mode from the room-centre guess and from a prior 0.2 m / 5° off (the bench's), and in object
// mode with the desk as the model. (Grouping the whole frame without the plane removal, which is not
// the thesis, takes about 21 s here and returns 25 instances, the best 2.6 m off; that variant is not
// tested.) Whatever the error, a status of ok must mean the pose is right (honesty); the errors and
// times are printed for the report.
TEST(ThesisPipeline, SimulatedFrameIsOkOnlyWhenRight) {
  const model::Building& b = office();
  const synthetic::Simulator sim(b, kData);
  const Eigen::Isometry3d truth = synthetic::pose_in(b, 11.5, 2.5, 1.5, -M_PI / 4, -0.35);
  const auto pts = sim.frame(truth, 3);
  ThesisOptions o;
  o.room = "Room_Meeting";
  auto t0 = std::chrono::steady_clock::now();
  const ThesisTarget target = ThesisTarget::build(office_map(), o);
  std::printf(
      "thesis target (Room_Meeting): %zu model points, %d planes removed, grouping model %zu points / %zu keypoints, "
      "%.0f ms\n",
      target.model_points(), target.model_planes_removed(), target.grouping_model_points(),
      target.grouping_model_keypoints(), ms_since(t0));
  EXPECT_GT(target.model_planes_removed(), 0);
  EXPECT_LT(target.grouping_model_points(), target.model_points());

  Eigen::Isometry3d prior = truth;
  prior.translation() += 0.2 * Eigen::Vector3d(1, -1, 0.5).normalized();
  prior.linear() =
      Eigen::AngleAxisd(core::rad_from_deg(5.0), Eigen::Vector3d(0.3, 0.2, 1).normalized()).toRotationMatrix() *
      truth.linear();

  ThesisOptions obj;
  obj.mode = ThesisOptions::Mode::object;
  obj.object = "Desk_Meeting_1";
  const ThesisTarget desk = ThesisTarget::build(office_map(), obj);
  EXPECT_EQ(desk.room_id(), "Room_Meeting");

  struct Run {
    const char* name;
    ThesisResult r;
  };
  const Run runs[] = {{"room mode, room-centre guess", locate_thesis(target, office_map(), pts, o)},
                      {"room mode, prior 0.2 m / 5 deg off", locate_thesis(target, office_map(), pts, o, &prior)},
                      {"object mode (desk), prior", locate_thesis(desk, office_map(), pts, obj, &prior)}};
  for (const Run& run : runs) {
    const ThesisResult& r = run.r;
    const double et = translation_error_m(r.building_from_sensor, truth),
                 er = rotation_error_deg(r.building_from_sensor, truth);
    std::printf(
        "%s: %s, %.3f m %.2f deg (NDT alone %.3f m %.2f deg, PCL converged %d, %d iterations); %d planes removed, "
        "%zu points left; %d correspondences, %d instances, best %d; quality %.3f; NDT %.0f ms, planes %.0f ms, "
        "grouping %.0f ms, total %.0f ms%s%s\n",
        run.name, std::string(to_string(r.status)).c_str(), et, er,
        translation_error_m(r.ndt.building_from_sensor, truth), rotation_error_deg(r.ndt.building_from_sensor, truth),
        r.ndt.converged, r.ndt.iterations, r.scene_planes_removed, r.scene_points_after_planes, r.correspondences,
        r.instances, r.grouped_correspondences, r.quality, r.ndt_ms, r.planes_ms, r.grouping_ms, r.time_ms,
        r.reason.empty() ? "" : "; ", r.reason.c_str());
    EXPECT_GT(r.ndt.iterations, 0) << run.name;
    EXPECT_GT(r.scene_planes_removed, 0) << run.name;  // the floor and walls have far more than 1600 points
    if (r.status == Status::ok) {
      EXPECT_LT(et, 0.1) << run.name;
      EXPECT_LT(er, 2.0) << run.name;
    } else {
      EXPECT_FALSE(r.reason.empty()) << run.name;
    }
  }
}

TEST(ThesisPipeline, BadFramesFailWithAReason) {
  ThesisOptions o;
  o.room = "Room_Meeting";
  o.sample_density = 100;
  const ThesisTarget target = ThesisTarget::build(office_map(), o);
  const ThesisResult empty = locate_thesis(target, office_map(), {}, o);
  EXPECT_EQ(empty.status, Status::failed);
  EXPECT_NE(empty.reason.find("finite points"), std::string::npos) << empty.reason;
  const std::vector<Eigen::Vector3f> nans(5000, Eigen::Vector3f::Constant(std::nanf("")));
  EXPECT_EQ(locate_thesis(target, office_map(), nans, o).status, Status::failed);
}
