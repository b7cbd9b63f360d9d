#include <gtest/gtest.h>

#include <cmath>

#include "bimloc/survey/tof/simulate.h"

#include "test_scenes.h"

using namespace bimloc;
using namespace bimloc::survey;

TEST(Raycast, HitsAKnownPlaneAtTheAnalyticDistance) {
  model::Building b;
  // Oblique plane through (4, 0, 0) with normal n = (1, 1, 0)/√2: x + y = 4.
  test::add_quad(b, model::ObjectClass::InteriorWallSurface, {4 + 10, -10, -5}, {4 - 10, 10, -5}, {4 - 10, 10, 5},
                 {4 + 10, -10, 5});
  const Scene scene = Scene::build(b);
  EXPECT_EQ(scene.triangle_count(), 2u);
  std::vector<Eigen::Vector3d> o, d;
  for (int k = 0; k < 20; ++k) {
    const double a = -0.6 + 0.06 * k, e = 0.3 * std::sin(k);
    o.push_back({0.1 * k, -0.2, 0.05 * k});
    d.push_back(Eigen::Vector3d(std::cos(a) * std::cos(e), std::sin(a) * std::cos(e), std::sin(e)).normalized());
  }
  const std::vector<RayHit> hits = scene.cast(o, d);
  for (std::size_t i = 0; i < hits.size(); ++i) {
    // Ray o + t d meets x + y = 4 at t = (4 − o_x − o_y) / (d_x + d_y).
    const double t = (4 - o[i].x() - o[i].y()) / (d[i].x() + d[i].y());
    ASSERT_TRUE(hits[i].hit()) << i;
    EXPECT_NEAR(hits[i].distance, t, 1e-4 * t) << i;
    EXPECT_NEAR(std::abs(hits[i].normal_in_building.dot(Eigen::Vector3f(1, 1, 0).normalized())), 1.0, 1e-5);
    EXPECT_EQ(hits[i].cls, model::ObjectClass::InteriorWallSurface);
  }
  EXPECT_FALSE(scene.cast({Eigen::Vector3d::Zero()}, {Eigen::Vector3d(-1, -1, 0).normalized()})[0].hit());
}

TEST(Raycast, ExactFrameOfAFrontoParallelWall) {
  model::Building b;
  test::add_wall_x(b, 2.5, -10, 10);
  const SensorModel s = read_sensor(test::preset("sr4000"));
  const SimulatedFrame f = simulate_frame(Scene::build(b), s, test::looking_along_x(), NoiseOptions::none(), 1);
  ASSERT_EQ(f.image.valid_count(), f.image.size());
  double worst = 0;
  for (int v = 0; v < s.camera.height; ++v) {
    for (int u = 0; u < s.camera.width; ++u) {
      const std::size_t i = f.image.index(u, v);
      // Range along the pixel ray to the plane z_sensor = 2.5: 2.5 / ray.z.
      worst = std::max(worst, std::abs(f.image.range[i] - 2.5 / s.ray(u, v).z()));
      EXPECT_NEAR(f.image.point_in_sensor[i].z(), 2.5, 1e-4);
    }
  }
  EXPECT_LT(worst, 1e-4);
}

TEST(Raycast, EmptyModelIsAnError) {
  model::Building b;
  EXPECT_THROW(Scene::build(b), std::runtime_error);
  test::add_wall_x(b, 3, -1, 1, -1, 1, model::ObjectClass::ClosureSurface);  // virtual only
  EXPECT_THROW(Scene::build(b), std::runtime_error);
}

TEST(Raycast, NothingInViewGivesAnAllInvalidFrame) {
  model::Building b;
  test::add_wall_x(b, -3, -1, 1, -1, 1);  // behind the camera
  const SensorModel s = read_sensor(test::preset("sr4000"));
  const SimulatedFrame f = simulate_frame(Scene::build(b), s, test::looking_along_x(), NoiseOptions{}, 1);
  EXPECT_TRUE(f.all_invalid());
}
