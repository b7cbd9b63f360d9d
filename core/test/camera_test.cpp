#include "bimloc/core/camera.h"

#include <gtest/gtest.h>

#include <stdexcept>
#include <string>

#include "bimloc/core/angles.h"
#include "bimloc/core/gravity.h"
#include "bimloc/core/limits.h"

namespace bimloc::core {
namespace {

PinholeCamera camera() {
  PinholeCamera c;
  c.width = 640, c.height = 480, c.fx = 500, c.fy = 510, c.cx = 319.5, c.cy = 239.5;
  return c;
}

TEST(Camera, ProjectsByHand) {
  const PinholeCamera c = camera();
  // (0.2, -0.1, 2): x/z = 0.1, y/z = -0.05 → u = 500·0.1 + 319.5, v = 510·(−0.05) + 239.5.
  const Eigen::Vector2d px = c.project({0.2, -0.1, 2.0});
  EXPECT_DOUBLE_EQ(px.x(), 369.5);
  EXPECT_DOUBLE_EQ(px.y(), 214.0);
}

TEST(Camera, RayInvertsTheDistortion) {
  PinholeCamera c = camera();
  c.k1 = -0.2, c.k2 = 0.05, c.p1 = 0.001, c.p2 = -0.0005;
  for (const Eigen::Vector3d& p : {Eigen::Vector3d(0.3, 0.2, 1.0), Eigen::Vector3d(-0.4, 0.1, 1.0)}) {
    const Eigen::Vector3d r = c.ray(c.project(p));
    EXPECT_NEAR(r.x(), p.x(), 1e-9);
    EXPECT_NEAR(r.y(), p.y(), 1e-9);
  }
}

TEST(Camera, ScaledKeepsPixelCentres) {
  // Halving a 640-wide image: pixel centre 319.5 (between 319 and 320) becomes 159.5.
  const PinholeCamera h = camera().scaled(0.5);
  EXPECT_EQ(h.width, 320);
  EXPECT_DOUBLE_EQ(h.cx, 159.5);
  EXPECT_DOUBLE_EQ(h.fx, 250);
}

TEST(Camera, JsonNamesTheFileAndField) {
  const PinholeCamera c = parse_camera_json(
      R"({"width": 640, "height": 480, "fx": 500, "fy": 500, "cx": 320, "cy": 240, "k1": 0.1})", "cam.json");
  EXPECT_DOUBLE_EQ(c.k1, 0.1);
  try {
    parse_camera_json(R"({"width": 640, "height": 480, "fx": 500, "cx": 320, "cy": 240})", "cam.json");
    FAIL();
  } catch (const std::runtime_error& e) {
    EXPECT_EQ(std::string(e.what()), "cam.json: missing field 'fy'");
  }
  EXPECT_THROW(parse_camera_json(R"({"width": 0, "height": 480, "fx": 1, "fy": 1, "cx": 0, "cy": 0})", "c"),
               std::runtime_error);
}

TEST(Camera, AbsurdSizesAreRefusedBeforeAnyImageIsMade) {
  // 10^9 × 10^9 px would be an exabyte of pixels; 640.5 px is no size; a 100 MP photo is fine.
  for (const char* size : {R"("width": 1e9, "height": 1e9)", R"("width": 640.5, "height": 480)",
                           R"("width": 1e300, "height": 1)", R"("width": 20000, "height": 20000)"}) {
    const std::string text = std::string("{") + size + R"(, "fx": 500, "fy": 500, "cx": 320, "cy": 240})";
    EXPECT_THROW(parse_camera_json(text, "cam.json"), std::runtime_error) << size;
  }
  EXPECT_NO_THROW(parse_camera_json(
      R"({"width": 12000, "height": 8000, "fx": 9000, "fy": 9000, "cx": 6000, "cy": 4000})", "cam.json"));
  EXPECT_TRUE(image_size_allowed(10000, 10000, 100'000'000));
  EXPECT_FALSE(image_size_allowed(10001, 10000, 100'000'000));
  EXPECT_FALSE(image_size_allowed(70000, 10, 100'000'000)) << "a side beyond 65535";
  EXPECT_FALSE(image_size_allowed(-1, 10, 100'000'000));
}

TEST(Angles, Units) {
  EXPECT_DOUBLE_EQ(rad_from_deg(180), kPi);
  EXPECT_DOUBLE_EQ(deg_from_rad(kPi / 2), 90);
}

TEST(Gravity, LevelFrameTakesGravityDown) {
  const Eigen::Vector3d g(0.1, 0.2, -0.97);
  const Eigen::Vector3d down = level_from_camera(g) * g.normalized();
  EXPECT_NEAR(down.z(), -1, 1e-12);
  EXPECT_NEAR(down.head<2>().norm(), 0, 1e-12);
}

}  // namespace
}  // namespace bimloc::core
