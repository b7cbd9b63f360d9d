// Mapping along a walk: obstacles and the virtual scan on a frame of known geometry, the scans' CSV,
// the voxel map and its occupancy grid, odometry and the anchored walk on simulated frames.
#include "bimloc/mapping/walk.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <random>

#include "bimloc/core/angles.h"
#include "bimloc/core/pcd.h"
#include "bimloc/mapping/compare.h"
#include "bimloc/registration/evaluation/synthetic_frames.h"

#include "redwood.h"

using namespace bimloc;
using namespace bimloc::mapping;

namespace {

const std::string kData = BIMLOC_DATA_DIR;

// An organized frame of a floor (z = 0) and a box in front of a level camera, ray cast here by
// hand: camera at (0, 0, 0.5) looking along +x, pinhole 176 × 144 with the SR4000's 43.6° × 34.6°.
// The box spans x 2.0..2.4, y -0.5..0.5, z 0..0.4. 5 mm Gaussian range noise.
struct BoxFrame {
  std::vector<Eigen::Vector3f> points;
  int width = 176, height = 144;
  Eigen::Isometry3d building_from_sensor = Eigen::Isometry3d::Identity();
};

BoxFrame box_frame() {
  BoxFrame f;
  // Optical frame (x right, y down, z forward) to the building: forward +x, right -y, down -z.
  Eigen::Matrix3d R;
  R.col(0) = -Eigen::Vector3d::UnitY();
  R.col(1) = -Eigen::Vector3d::UnitZ();
  R.col(2) = Eigen::Vector3d::UnitX();
  f.building_from_sensor.linear() = R;
  f.building_from_sensor.translation() = Eigen::Vector3d(0, 0, 0.5);
  const double fx = 0.5 * f.width / std::tan(core::rad_from_deg(43.6) / 2);
  const double fy = 0.5 * f.height / std::tan(core::rad_from_deg(34.6) / 2);
  std::mt19937 rng(5);
  std::normal_distribution<double> noise(0, 0.005);
  for (int v = 0; v < f.height; ++v)
    for (int u = 0; u < f.width; ++u) {
      const Eigen::Vector3d ray_s =
          Eigen::Vector3d((u + 0.5 - 0.5 * f.width) / fx, (v + 0.5 - 0.5 * f.height) / fy, 1).normalized();
      const Eigen::Vector3d d = R * ray_s, o = f.building_from_sensor.translation();
      double t = std::numeric_limits<double>::infinity();
      if (d.x() > 0) {  // the box's front face x = 2
        const double s = (2.0 - o.x()) / d.x();
        const Eigen::Vector3d p = o + s * d;
        if (std::abs(p.y()) <= 0.5 && p.z() >= 0 && p.z() <= 0.4) t = s;
      }
      if (d.z() < 0) {  // its top z = 0.4, then the floor z = 0
        const double s = (0.4 - o.z()) / d.z();
        const Eigen::Vector3d p = o + s * d;
        if (p.x() >= 2.0 && p.x() <= 2.4 && std::abs(p.y()) <= 0.5) t = std::min(t, s);
        const double g = -o.z() / d.z();
        const Eigen::Vector3d q = o + g * d;
        if (!(q.x() >= 2.0 && q.x() <= 2.4 && std::abs(q.y()) <= 0.5)) t = std::min(t, g);
      }
      if (!(t < 8)) {
        f.points.push_back(Eigen::Vector3f::Constant(std::numeric_limits<float>::quiet_NaN()));
        continue;
      }
      f.points.push_back(((t + noise(rng)) * ray_s).cast<float>());
    }
  return f;
}

}  // namespace

TEST(Obstacles, TheVirtualScanOfABoxReadsItsFrontFace) {
  const BoxFrame f = box_frame();
  const HeightImage h = height_image(f.points, f.width, f.height, f.building_from_sensor, 0.0);
  const std::vector<std::uint8_t> mask = obstacle_pixels(h);
  std::vector<Eigen::Vector3f> obstacles;
  std::size_t floor_pixels = 0, floor_flagged = 0;
  for (std::size_t i = 0; i < mask.size(); ++i) {
    if (mask[i]) obstacles.push_back(h.point_in_building[i]);
    if (h.height_m[i] == h.height_m[i] && h.point_in_building[i].x() < 1.9) {
      ++floor_pixels;
      floor_flagged += mask[i];
    }
  }
  EXPECT_GT(floor_pixels, 1000u);
  EXPECT_EQ(floor_flagged, 0u) << "floor pixels taken for obstacles";
  const LaserScan s = virtual_scan(obstacles, f.building_from_sensor);
  ASSERT_EQ(s.ranges.size(), 176u);
  EXPECT_NEAR(s.angle_max_rad() - s.angle_min_rad, core::rad_from_deg(43.6) * 175 / 176, 1e-9);
  int inside = 0, outside = 0;
  for (std::size_t i = 0; i < s.ranges.size(); ++i) {
    const double a = s.angle_min_rad + s.angle_increment_rad * static_cast<double>(i);
    // The face x = 2 spans |y| <= 0.5: bearings up to atan(0.25) = 14.04°. Bins at its edges are mixed.
    const double edge = std::atan(0.5 / 2.0);
    if (std::abs(a) < edge - s.angle_increment_rad) {
      EXPECT_NEAR(s.ranges[i], 2.0 / std::cos(a), 0.02) << "bearing " << core::deg_from_rad(a);
      ++inside;
    } else if (std::abs(a) > edge + s.angle_increment_rad) {
      EXPECT_TRUE(std::isinf(s.ranges[i])) << "bearing " << core::deg_from_rad(a) << ": " << s.ranges[i];
      ++outside;
    }
  }
  EXPECT_GT(inside, 100);
  EXPECT_GT(outside, 40);
}

TEST(Obstacles, FusionTakesTheCloserReadingOnTheRealScansBearings) {
  LaserScan real;
  real.angle_min_rad = -M_PI / 2;
  real.angle_increment_rad = M_PI / 180;
  real.range_min_m = 0.05, real.range_max_m = 20;
  real.ranges.assign(181, 3.0f);
  LaserScan virt;
  virt.angle_increment_rad = core::rad_from_deg(10);
  virt.angle_min_rad = -core::rad_from_deg(15);  // bins of ±5° around -15, -5, 5, 15
  virt.ranges = {1.0f, std::numeric_limits<float>::infinity(), 5.0f, 2.0f};
  const LaserScan fused = fuse_scans(real, virt);
  ASSERT_EQ(fused.ranges.size(), 181u);
  auto at_deg = [&](int deg) { return fused.ranges[static_cast<std::size_t>(deg + 90)]; };
  EXPECT_FLOAT_EQ(at_deg(-19), 1.0f);  // the virtual bin [-20, -10)
  EXPECT_FLOAT_EQ(at_deg(-5), 3.0f);   // [-10, 0): no return
  EXPECT_FLOAT_EQ(at_deg(5), 3.0f);    // [0, 10): the real one is closer
  EXPECT_FLOAT_EQ(at_deg(19), 2.0f);   // [10, 20)
  EXPECT_FLOAT_EQ(at_deg(45), 3.0f);   // outside the virtual field of view
  EXPECT_FLOAT_EQ(at_deg(-21), 3.0f);
}

TEST(Obstacles, ScansCsvRoundTripsAndRejectsBadLines) {
  LaserScan s;
  s.timestamp = 12.5;
  s.angle_min_rad = -0.3, s.angle_increment_rad = 0.01, s.range_min_m = 0.1, s.range_max_m = 10;
  s.ranges = {1.25f, std::numeric_limits<float>::infinity(), 0.5f};
  const std::vector<LaserScan> back = parse_scans_csv(scans_csv({s, s}), "scans.csv");
  ASSERT_EQ(back.size(), 2u);
  EXPECT_DOUBLE_EQ(back[1].timestamp, 12.5);
  EXPECT_NEAR(back[0].angle_increment_rad, 0.01, 1e-12);
  EXPECT_FLOAT_EQ(back[0].ranges[0], 1.25f);
  EXPECT_TRUE(std::isinf(back[0].ranges[1]));
  try {
    parse_scans_csv("timestamp,a\n1,0,0.01,0.1,10,3,1,2\n", "bad.csv");
    FAIL() << "a line with fewer ranges than its count was accepted";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("bad.csv:2:"), std::string::npos) << e.what();
  }
  EXPECT_THROW(parse_scans_csv("1,0,0.01,0.1,10,1,-2\n", "neg.csv"), std::runtime_error);
}

TEST(VoxelMap, MeansCountsAndNormalsPerVoxelAndABoundOnMemory) {
  VoxelMapOptions o;
  o.voxel_m = 0.1;
  o.max_voxels = 2;
  VoxelMap m(o);
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.translation() = Eigen::Vector3d(1, 0, 0);
  // Two points in one voxel [1.0, 1.1) x [0, 0.1) x [0, 0.1), one in the next, one beyond the bound.
  m.insert({{0.02f, 0.02f, 0.02f}, {0.06f, 0.04f, 0.08f}, {0.15f, 0.05f, 0.05f}, {0.55f, 0.05f, 0.05f}},
           {{0, 0, 1}, {0, 0, 1}, {1, 0, 0}, {1, 0, 0}}, T);
  EXPECT_EQ(m.size(), 2u);
  EXPECT_EQ(m.dropped(), 1u);
  const std::vector<MapVoxel> v = m.voxels();
  ASSERT_EQ(v.size(), 2u);
  const MapVoxel& a = v[0].count == 2 ? v[0] : v[1];
  EXPECT_NEAR(a.mean.x(), 1.04, 1e-6);
  EXPECT_NEAR(a.mean.z(), 0.05, 1e-6);
  EXPECT_NEAR(a.normal.z(), 1.0, 1e-6);
  EXPECT_EQ(m.voxels(2).size(), 1u);
  // The PCD: 7 fields, 28 bytes a point, what core's reader reads back.
  const std::string bytes = voxel_map_pcd(v);
  const core::PcdCloud c = core::parse_pcd(bytes, "map.pcd");
  ASSERT_EQ(c.size(), 2u);
  EXPECT_EQ(c.header.record_bytes, 28u);
  const int count = c.header.find("count");
  ASSERT_GE(count, 0);
  EXPECT_EQ(c.value(0, c.header.fields[count]) + c.value(1, c.header.fields[count]), 3.0);
}

TEST(VoxelMap, AnOccupancyGridMarksTheFloorFreeAndWhatStandsOnItOccupied) {
  std::vector<MapVoxel> v;
  for (int i = 0; i < 40; ++i)
    for (int j = 0; j < 20; ++j) {  // a floor 2 m x 1 m at z = 3.0
      MapVoxel f;
      f.mean = Eigen::Vector3d(0.05 * i, 0.05 * j, 3.0);  // on cell centres
      f.count = 1;
      v.push_back(f);
    }
  for (int j = 0; j < 20; ++j) {  // a wall along x = 1.0, 1 m tall
    MapVoxel w;
    w.mean = Eigen::Vector3d(1.0, 0.05 * j, 3.5);
    w.count = 1;
    v.push_back(w);
  }
  GridOptions o;
  o.padding_m = 0.1;
  const OccupancyGrid g = occupancy_from_map(v, 3.0, o);
  ASSERT_GT(g.width, 0);
  auto at = [&](double x, double y) {
    return g.at(static_cast<int>((x - g.origin_in_building.x()) / g.resolution_m),
                static_cast<int>((y - g.origin_in_building.y()) / g.resolution_m));
  };
  EXPECT_EQ(at(0.5, 0.5), OccupancyGrid::kFree);
  EXPECT_EQ(at(1.0, 0.5), OccupancyGrid::kOccupied);
  EXPECT_EQ(at(1.6, 0.5), OccupancyGrid::kFree);
  EXPECT_EQ(at(0.5, 1.05), OccupancyGrid::kUnknown);
  EXPECT_EQ(g.count(OccupancyGrid::kOccupied), 20u);
}

namespace {
const model::Building& office() { return registration::synthetic::office(kData); }
const registration::LocationMap& office_map() {
  static const registration::LocationMap m = registration::build_location_map(office());
  return m;
}
// The sample floor's walk (room to room, turning at 90°/s), its first n frames, 5 mm range noise.
std::vector<survey::StampedPose> walk(std::size_t n) {
  survey::WalkOptions wo;
  wo.turn_rate_deg_s = 90;
  std::vector<survey::StampedPose> w = survey::walk_poses(office(), wo);
  if (w.size() > n) w.resize(n);
  return w;
}
}  // namespace

// Odometry alone along 160 frames (4.7 m of the walk, through the corridor and a turn), from the
// true first pose: the drift against the simulator's truth.
TEST(Odometry, DriftsLittleAlongTheSampleFloorsWalk) {
  const registration::synthetic::Simulator sim(office(), kData);
  const std::vector<survey::StampedPose> w = walk(160);
  Odometry odo;
  double walked = 0, worst = 0;
  for (std::size_t i = 0; i < w.size(); ++i) {
    if (i > 0) walked += (w[i].building_from_sensor.translation() - w[i - 1].building_from_sensor.translation()).norm();
    const OdometryStep s = odo.step(sim.frame(w[i].building_from_sensor, 100 + i));
    const Eigen::Isometry3d est = w.front().building_from_sensor * s.odom_from_sensor;
    worst = std::max(worst, registration::translation_error_m(est, w[i].building_from_sensor));
    EXPECT_LT(registration::rotation_error_deg(est, w[i].building_from_sensor), 2.0) << "frame " << i;
  }
  EXPECT_GT(walked, 4.0);
  EXPECT_LT(worst, 0.05 * walked) << "worst drift " << worst << " m over " << walked << " m";
  EXPECT_GT(odo.keyframes(), 5u);
}

// Anchored to the model from a start 10 cm and 2° off: every frame placed near the truth, and the
// map's voxels on the model's surfaces.
TEST(MapWalk, AnchoredFramesStayOnTheTruthAndTheMapOnTheModel) {
  const registration::synthetic::Simulator sim(office(), kData);
  const std::vector<survey::StampedPose> w = walk(150);
  MapWalk mw(office_map());
  Eigen::Isometry3d start = w.front().building_from_sensor;
  start.translation() += Eigen::Vector3d(0.08, -0.06, 0);
  start.linear() =
      Eigen::AngleAxisd(core::rad_from_deg(2.0), Eigen::Vector3d::UnitZ()).toRotationMatrix() * start.linear();
  mw.start(start);
  const int width = sim.sensor.camera.width, height = sim.sensor.camera.height;
  for (std::size_t i = 0; i < w.size(); ++i)
    mw.add(sim.frame(w[i].building_from_sensor, 300 + i), width, height, w[i].timestamp);
  mw.finish();
  int ok = 0;
  for (std::size_t i = 10; i < w.size(); ++i) {  // the first frames pull the start onto the model
    const WalkFrame& f = mw.frames()[i];
    if (f.status != core::Status::ok) continue;
    ++ok;
    EXPECT_LT(registration::translation_error_m(f.building_from_sensor, w[i].building_from_sensor), 0.05)
        << "frame " << i;
    EXPECT_LT(registration::rotation_error_deg(f.building_from_sensor, w[i].building_from_sensor), 1.0)
        << "frame " << i;
    EXPECT_EQ(f.scan.ranges.size(), 176u);
  }
  EXPECT_GT(ok, 130);
  // The map: voxel means within 3 cm (RMS) of the nearest model surface, computed by the as-built check.
  std::vector<Eigen::Vector3f> cloud;
  for (const MapVoxel& v : mw.map().voxels(2)) cloud.push_back(v.mean.cast<float>());
  ASSERT_GT(cloud.size(), 5000u);
  const CompareResult c = compare_to_model(office(), cloud);
  double ss = 0;
  std::size_t n = 0;
  for (float d : c.deviation_m)
    if (d == d) ss += static_cast<double>(d) * d, ++n;
  EXPECT_GT(n, cloud.size() * 9 / 10);
  EXPECT_LT(std::sqrt(ss / static_cast<double>(n)), 0.03);
}

// Under the simulator's full noise (multipath, phase wrapping at 5 m, shot and fixed-pattern noise,
// cyclic error; the frames unwrapped as `bimloc filter --unwrap` does), from the same start: the
// odometry slips where the frames explain little of their keyframe, and the walk must say so. Every
// frame it calls ok is within 8 cm of the truth (9 in 10 within 5 cm), and a sixth of them are ok.
TEST(MapWalk, UnderFullNoiseTheFramesItCallsOkAreRight) {
  const registration::synthetic::Simulator sim(office(), kData, registration::synthetic::FrameNoise::full);
  const std::vector<survey::StampedPose> w = walk(150);
  mapping::MapWalkOptions o;
  // The tracker knows the sensor, as `bimloc map walk --sensor sr4000` sets it up.
  o.tracking.locate = registration::synthetic::sensor_locate_options(office(), sim);
  MapWalk mw(office_map(), o);
  Eigen::Isometry3d start = w.front().building_from_sensor;
  start.translation() += Eigen::Vector3d(0.08, -0.06, 0);
  mw.start(start);
  const int width = sim.sensor.camera.width, height = sim.sensor.camera.height;
  for (std::size_t i = 0; i < w.size(); ++i)
    mw.add(sim.unwrapped_frame(w[i].building_from_sensor, 500 + i), width, height, w[i].timestamp);
  mw.finish();
  std::vector<double> errors;
  for (std::size_t i = 0; i < w.size(); ++i) {
    const WalkFrame& f = mw.frames()[i];
    if (f.status != core::Status::ok) continue;
    const double e = registration::translation_error_m(f.building_from_sensor, w[i].building_from_sensor);
    errors.push_back(e);
    // A slip of the odometry, or a wrong fix taken after a bridged stretch, must not pass as ok.
    EXPECT_LT(e, 0.08) << "frame " << i << ": σ " << f.position_sigma_m << ", fix " << core::to_string(f.fix)
                       << (f.fix_taken ? " taken" : "") << ", odometry " << core::to_string(f.odometry) << ": "
                       << f.reason;
  }
  ASSERT_GT(errors.size(), 25u);
  std::sort(errors.begin(), errors.end());
  EXPECT_LT(errors[errors.size() / 2], 0.03);
  EXPECT_LT(errors[errors.size() * 9 / 10], 0.05);
  std::printf("full noise: %zu of %zu frames ok, error median %.3f m, p90 %.3f m, max %.3f m\n", errors.size(),
              w.size(), errors[errors.size() / 2], errors[errors.size() * 9 / 10], errors.back());
}

// Odometry on frames of another project: the Redwood living-room RGB-D frames (ICL-NUIM rendering
// with Kinect-style depth noise, tests/data/open3d-redwood-livingroom1-rgbd), 640 × 480 depth in
// mm. Each frame's pose from frame 0 against the dataset's trajectory (T_0^-1 T_k).
TEST(Odometry, FollowsTheRedwoodFramesAsTheirTrajectorySays) {
  const std::vector<Eigen::Isometry3d> truth = test::read_redwood_log(test::redwood_dir() + "/trajectory.log");
  ASSERT_EQ(truth.size(), 5u);
  Odometry odo;
  double travelled = 0;
  for (int k = 0; k < 5; ++k) {
    const OdometryStep s = odo.step(test::redwood_points(k));
    ASSERT_NE(s.status, core::Status::failed) << "frame " << k << ": " << s.reason;
    const Eigen::Isometry3d expected = truth[0].inverse() * truth[static_cast<std::size_t>(k)];
    travelled = expected.translation().norm();
    std::printf("redwood frame %d: %.4f m, %.3f deg off (moved %.3f m)\n", k,
                registration::translation_error_m(s.odom_from_sensor, expected),
                registration::rotation_error_deg(s.odom_from_sensor, expected), expected.translation().norm());
    EXPECT_LT(registration::translation_error_m(s.odom_from_sensor, expected), 0.01) << "frame " << k;
    EXPECT_LT(registration::rotation_error_deg(s.odom_from_sensor, expected), 0.5) << "frame " << k;
  }
  EXPECT_GT(travelled, 0.05);  // the frames move: the comparison is not trivially passed
}
