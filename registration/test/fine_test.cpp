#include "bimloc/registration/fine.h"

#include <gtest/gtest.h>

#include <random>

#include "bimloc/core/angles.h"
#include "bimloc/registration/evaluation/synthetic_frames.h"
#include "bimloc/registration/locate.h"

using namespace bimloc;
using namespace bimloc::registration;

namespace {
const std::string kData = BIMLOC_DATA_DIR;

const LocationMap& office_map() {
  static const LocationMap m = build_location_map(synthetic::office(kData));
  return m;
}
const synthetic::Simulator& sim() {
  static const synthetic::Simulator s(synthetic::office(kData), kData);
  return s;
}
}  // namespace

// GTSAM style (testPose3.cpp): the analytic Jacobian of the point-to-plane residual against central
// differences of the same residual under the same retraction (left_update).
TEST(Fine, JacobianMatchesNumericalDerivative) {
  std::mt19937_64 rng(42);
  std::normal_distribution<double> g(0, 1);
  for (int trial = 0; trial < 20; ++trial) {
    Vector6d x;
    for (int i = 0; i < 6; ++i) x(i) = g(rng);
    const Eigen::Isometry3d T = left_update(x, Eigen::Isometry3d::Identity());
    const Eigen::Vector3d p(g(rng), g(rng), 2 + g(rng)), q(g(rng), g(rng), g(rng));
    const Eigen::Vector3d n = Eigen::Vector3d(g(rng), g(rng), g(rng)).normalized();
    Eigen::Matrix<double, 1, 6> J;
    point_to_plane_residual(T, p, q, n, &J);
    Eigen::Matrix<double, 1, 6> Jn;
    constexpr double h = 1e-6;
    for (int i = 0; i < 6; ++i) {
      Vector6d d = Vector6d::Zero();
      d(i) = h;
      const double rp = point_to_plane_residual(left_update(d, T), p, q, n);
      const double rm = point_to_plane_residual(left_update(-d, T), p, q, n);
      Jn(i) = (rp - rm) / (2 * h);
    }
    EXPECT_LT((J - Jn).norm(), 1e-6 * (1 + J.norm())) << "analytic " << J << "\nnumeric  " << Jn;
  }
}

TEST(Fine, LeftUpdateIsARotationAndInvertible) {
  Vector6d d;
  d << 0.1, -0.2, 0.3, 1, 2, 3;
  const Eigen::Isometry3d T = left_update(d, Eigen::Isometry3d::Identity());
  EXPECT_NEAR(T.linear().determinant(), 1.0, 1e-12);
  EXPECT_NEAR(rotation_error_deg(T, Eigen::Isometry3d::Identity()), core::deg_from_rad(d.head<3>().norm()), 1e-9);
  EXPECT_NEAR(translation_error_m(T, Eigen::Isometry3d::Identity()), d.tail<3>().norm(), 1e-12);
}

TEST(Fine, OptionsCheckThemselves) {
  FineOptions o;
  o.max_iterations = 0;
  EXPECT_THROW(o.check(), std::invalid_argument);
  SurfelMapOptions s;
  s.voxel_sizes = {0.1, 0.2};
  EXPECT_THROW(s.check(), std::invalid_argument);
}

TEST(Fine, SurfelMapKeepsTheTwoSidesOfAWallApart) {
  const SurfelMap& m = office_map().map;
  ASSERT_FALSE(m.empty());
  // The wall between Office A and Office B at x = 4: surfels facing -x (Office A) and +x (Office B).
  int minus = 0, plus = 0;
  m.for_each_near(m.levels() - 1, Eigen::Vector3f(4.0f, 2.0f, 2.5f), [&](const Surfel& s) {
    if (s.normal.x() < -0.99f && std::abs(s.mean.x() - 4.0f) < 1e-3f) ++minus;
    if (s.normal.x() > 0.99f && std::abs(s.mean.x() - 4.0f) < 1e-3f) ++plus;
  });
  EXPECT_GT(minus, 0);
  EXPECT_GT(plus, 0);
}

// A surfel of one model point: its rectangle lies in its plane (the major axis orthogonal to the
// normal) and covers the point, not the plane 0.3 m away. A zero covariance must not make the normal
// itself the major axis: the minor axis would vanish and covers() would take the whole plane.
TEST(Fine, SurfelOfOnePointCoversOnlyItself) {
  model::LabelledCloud cloud;
  model::LabelledPoint lp;
  lp.position = Eigen::Vector3f(1.03f, 2.07f, 0.55f);
  lp.normal = Eigen::Vector3f(0, 0, 1);  // a chair seat's stray sample
  lp.object = 7;
  lp.label = static_cast<std::int32_t>(model::ObjectClass::BuildingFurniture);
  cloud.points.push_back(lp);
  SurfelMapOptions so;
  so.structure_only_above = 1000;  // furniture on every level
  const SurfelMap m = SurfelMap::build(cloud, so);
  for (int level = 0; level < m.levels(); ++level) {
    int seen = 0;
    m.for_each_near(level, lp.position, [&](const Surfel& s) {
      ++seen;
      EXPECT_EQ(s.count, 1u);
      EXPECT_LT(std::abs(s.major.dot(s.normal)), 1e-5f) << "level " << level;
      EXPECT_TRUE(s.covers(lp.position, 0.005f));
      EXPECT_FALSE(s.covers(lp.position + Eigen::Vector3f(0.3f, 0, 0), 0.005f)) << "level " << level;
      EXPECT_FALSE(s.covers(lp.position + Eigen::Vector3f(0, 0.3f, 0), 0.005f)) << "level " << level;
    });
    EXPECT_EQ(seen, 1) << "level " << level;
  }
}

// A query sees exactly the surfels whose voxel lies in the 2x2x2 block nearest to it (a surfel's mean,
// the centroid of its voxel's points, lies in its voxel), counted here by scanning every surfel:
// points on and near walls, in free space, and far outside the building, where the block index
// answers without the hash lookups.
TEST(Fine, NearQueriesSeeTheSurfelsOfTheirBlock) {
  const SurfelMap& m = office_map().map;
  std::mt19937 rng(3);
  std::uniform_real_distribution<float> ux(-2.0f, 26.0f), uy(-2.0f, 14.0f), uz(-1.0f, 4.0f);
  for (int level = 0; level < m.levels(); ++level) {
    const float inv = static_cast<float>(1.0 / m.voxel_size(level));
    int with_surfels = 0, empty = 0;
    for (int k = 0; k < 400; ++k) {
      const Eigen::Vector3f p =
          k < 5 ? Eigen::Vector3f(1e4f * k, -3e3f, 50.0f) : Eigen::Vector3f(ux(rng), uy(rng), uz(rng));
      const Eigen::Vector3i block((p * inv - Eigen::Vector3f::Constant(0.5f)).array().floor().cast<int>());
      // A surfel whose mean lies on a voxel face (a wall at x = 4 m) may belong to either voxel.
      std::size_t surely = 0, maybe = 0, seen = 0;
      m.for_each(level, [&](const Surfel& s) {
        auto in_block = [&](const Eigen::Vector3f& x) {
          const Eigen::Vector3i v((x * inv).array().floor().cast<int>());
          return ((v - block).array() >= 0).all() && ((v - block).array() <= 1).all();
        };
        bool all = true, any = false;
        for (int corner = 0; corner < 8; ++corner) {
          const Eigen::Vector3f d(corner & 1 ? 1e-3f : -1e-3f, corner & 2 ? 1e-3f : -1e-3f,
                                  corner & 4 ? 1e-3f : -1e-3f);
          const bool in = in_block(s.mean + d);
          all = all && in;
          any = any || in;
        }
        surely += all;
        maybe += any;
      });
      m.for_each_near(level, p, [&](const Surfel&) { ++seen; });
      ASSERT_GE(seen, surely) << "level " << level << " at " << p.transpose();
      ASSERT_LE(seen, maybe) << "level " << level << " at " << p.transpose();
      const std::size_t expected = seen;
      (expected > 0 ? with_surfels : empty) += 1;
    }
    EXPECT_GT(with_surfels, 10) << "level " << level;
    EXPECT_GT(empty, 10) << "level " << level;
  }
}

// From 0.3 m / 10° off to < 1 cm / 0.1° on a simulated frame in Office A (corner with window and desk).
TEST(Fine, ConvergesFrom30cmAnd10Degrees) {
  const model::Building& b = synthetic::office(kData);
  const Eigen::Isometry3d truth = synthetic::pose_in(b, 3.0, 3.2, 1.4, -2.3, -0.25);
  const auto pts = sim().frame(truth, 11);
  const PreprocessResult pre = preprocess(pts);
  ASSERT_TRUE(pre.reason.empty()) << pre.reason;
  const std::vector<std::pair<Eigen::Vector3d, Eigen::Vector3d>> offsets = {{{0.3, 0, 0}, {0, 0, 1}},
                                                                            {{0, -0.3, 0}, {0, 0, -1}},
                                                                            {{0.17, 0.17, 0.17}, {1, 1, 1}},
                                                                            {{-0.2, 0.2, 0.1}, {-1, 0.5, 0}}};
  for (const auto& [dt, axis] : offsets) {
    Eigen::Isometry3d start = truth;
    start.linear() = Eigen::AngleAxisd(core::rad_from_deg(10.0), axis.normalized()).toRotationMatrix() * truth.linear();
    start.translation() = truth.translation() + dt;
    const FineResult r = align_fine(office_map().map, pre.frame, start);
    EXPECT_EQ(r.status, Status::ok) << r.reason;
    EXPECT_LT(translation_error_m(r.building_from_sensor, truth), 0.01) << "offset " << dt.transpose();
    EXPECT_LT(rotation_error_deg(r.building_from_sensor, truth), 0.1) << "offset " << dt.transpose();
    EXPECT_GT(r.inliers, static_cast<int>(0.8 * pre.frame.size()));
    EXPECT_LT(r.rmse, 0.02);
    EXPECT_GT(r.iterations, 1);
    EXPECT_LT(r.covariance(3, 3), 1e-4);  // m²: centimetre-level translation sigma
  }
}

TEST(Fine, ConvergenceIsReportedHonestlyWithTooFewPoints) {
  FramePoints f;
  f.points = {{0, 0, 1}};
  f.normals = {{0, 0, -1}};
  const FineResult r = align_fine(office_map().map, f, Eigen::Isometry3d::Identity());
  EXPECT_EQ(r.status, Status::failed);
  EXPECT_FALSE(r.reason.empty());
}

// A prior does not hold back directions the data constrain: the 30 cm / 10° case with a 5 cm / 2°
// prior centred on the wrong start still ends within 1 cm / 0.1° of the truth.
TEST(Fine, PriorDoesNotBiasConstrainedDirections) {
  const model::Building& b = synthetic::office(kData);
  const Eigen::Isometry3d truth = synthetic::pose_in(b, 3.0, 3.2, 1.4, -2.3, -0.25);
  const PreprocessResult pre = preprocess(sim().frame(truth, 11));
  ASSERT_TRUE(pre.reason.empty()) << pre.reason;
  Eigen::Isometry3d start = truth;
  start.linear() =
      Eigen::AngleAxisd(core::rad_from_deg(10.0), Eigen::Vector3d::UnitZ()).toRotationMatrix() * truth.linear();
  start.translation() += Eigen::Vector3d(0.2, -0.2, 0.1);
  FineOptions o;
  o.prior_rotation_sigma = 0.035;
  o.prior_translation_sigma = 0.05;
  const FineResult r = align_fine(office_map().map, pre.frame, start, o);
  EXPECT_EQ(r.status, Status::ok) << r.reason;
  EXPECT_FALSE(r.held_by_prior);
  EXPECT_LT(translation_error_m(r.building_from_sensor, truth), 0.01);
  EXPECT_LT(rotation_error_deg(r.building_from_sensor, truth), 0.1);
  FineOptions half = o;
  half.prior_translation_sigma = 0;
  EXPECT_THROW(half.check(), std::invalid_argument);
}
