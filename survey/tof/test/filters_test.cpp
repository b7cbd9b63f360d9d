#include "bimloc/survey/tof/filters.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>

#include "bimloc/survey/common/image_io.h"
#include "bimloc/survey/tof/frame_io.h"
#include "bimloc/survey/tof/simulate.h"

#include "test_scenes.h"

using namespace bimloc;
using namespace bimloc::survey;

namespace {
std::string shared(const std::string& rel) { return std::string(BIMLOC_PUBLIC_DATA_DIR) + "/" + rel; }
}  // namespace

TEST(DepthImages, RedwoodFrameZeroConvertsAtMillimetreScale) {
  const std::string png = shared("open3d-redwood-livingroom1-rgbd/depth/00000.png");
  ASSERT_TRUE(std::filesystem::exists(png)) << "public data missing: " << png;
  const core::PinholeCamera K =
      read_open3d_intrinsics(shared("open3d-redwood-livingroom1-rgbd/camera_primesense.json"));
  EXPECT_DOUBLE_EQ(K.fx, 525.0);
  EXPECT_DOUBLE_EQ(K.cx, 319.5);
  int w = 0, h = 0;
  const auto depth = read_png16(png, w, h);
  ASSERT_EQ(w, K.width);
  const RangeImage img = range_image_from_depth(depth, K, 1000.0);
  float zmin = 1e9f, zmax = 0;
  for (std::size_t i = 0; i < img.size(); ++i) {
    if (!img.valid(i)) continue;
    zmin = std::min(zmin, img.point_in_sensor[i].z());
    zmax = std::max(zmax, img.point_in_sensor[i].z());
  }
  EXPECT_NEAR(zmin, 0.96, 0.01);
  EXPECT_NEAR(zmax, 2.70, 0.01);
  EXPECT_NEAR(static_cast<double>(img.valid_count()) / img.size(), 0.87, 0.02);
}

TEST(DepthImages, TumScale5000) {
  const std::string png = shared("open3d-rgbd-other-formats/TUM_depth.png");
  ASSERT_TRUE(std::filesystem::exists(png)) << "public data missing: " << png;
  int w = 0, h = 0;
  const auto depth = read_png16(png, w, h);
  core::PinholeCamera K;
  K.width = w, K.height = h, K.fx = K.fy = 525.0, K.cx = 319.5, K.cy = 239.5;
  const RangeImage img = range_image_from_depth(depth, K, 5000.0);
  std::vector<float> z;
  for (std::size_t i = 0; i < img.size(); ++i)
    if (img.valid(i)) z.push_back(img.point_in_sensor[i].z());
  ASSERT_FALSE(z.empty());
  std::nth_element(z.begin(), z.begin() + z.size() / 2, z.end());
  EXPECT_NEAR(z[z.size() / 2], 2.4, 0.4);  // SOURCE.md: median about 2.4 m
}

TEST(Filters, MedianRemovesASpikeAndKeepsAPlane) {
  model::Building b;
  test::add_wall_x(b, 2.0, -20, 20);
  const SensorModel s = read_sensor(test::preset("sr4000"));
  SimulatedFrame f = simulate_frame(Scene::build(b), s, test::looking_along_x(), NoiseOptions::none(), 1);
  const std::size_t spike = f.image.index(80, 70);
  f.image.set_range(spike, 3.5f);
  const RangeImage m = median_filter(f.image, 3);
  EXPECT_NEAR(m.range[spike], 2.0 / s.ray(80, 70).z(), 1e-3);
  EXPECT_NEAR(m.range[f.image.index(10, 10)], f.image.range[f.image.index(10, 10)], 2e-3);
}

TEST(Filters, TemporalAverageShrinksNoiseBySqrtN) {
  model::Building b;
  test::add_wall_x(b, 2.0, -20, 20);
  const Scene scene = Scene::build(b);
  const SensorModel s = test::centre_crop(read_sensor(test::preset("sr4000")), 64, 64);
  NoiseOptions noise;
  noise.multipath = false;
  noise.supersampling = 1;
  const SimulatedFrame exact = simulate_frame(scene, s, test::looking_along_x(), NoiseOptions::none(), 0);
  std::vector<RangeImage> frames;
  for (int k = 0; k < 16; ++k) frames.push_back(simulate_frame(scene, s, test::looking_along_x(), noise, 9, k).image);
  const RangeImage avg = temporal_average(frames);
  // Spatial spread of (frame − exact) after removing the per-pixel constants (fixed pattern, wiggling):
  // compare single frame and average against the same long-run mean from another 16 frames.
  std::vector<RangeImage> more;
  for (int k = 16; k < 48; ++k) more.push_back(simulate_frame(scene, s, test::looking_along_x(), noise, 9, k).image);
  const RangeImage ref = temporal_average(more);
  double s1 = 0, s16 = 0;
  int n = 0;
  for (std::size_t i = 0; i < avg.size(); ++i) {
    if (!avg.valid(i) || !ref.valid(i) || !frames[0].valid(i)) continue;
    s1 += std::pow(frames[0].range[i] - ref.range[i], 2);
    s16 += std::pow(avg.range[i] - ref.range[i], 2);
    ++n;
  }
  // Var(single − ref) = σ²(1 + 1/32); Var(avg16 − ref) = σ²(1/16 + 1/32): ratio 11.0.
  const double ratio = s1 / s16;
  EXPECT_NEAR(ratio, 11.0, 2.0) << ratio;
  (void)exact;
}

TEST(Filters, AmplitudeThreshold) {
  RangeImage img(3, 1);
  img.camera.fx = img.camera.fy = 100;
  img.camera.cx = 1;
  img.camera.cy = 0;
  for (std::size_t i = 0; i < 3; ++i) {
    img.set_range(i, 1.0f);
    img.amplitude[i] = 10.0f * static_cast<float>(i + 1);
    img.confidence[i] = 1.0f;
  }
  const RangeImage out = amplitude_filter(img, 15.0);
  EXPECT_FALSE(out.valid(0));
  EXPECT_TRUE(out.flags[0] & kRemovedAmplitude);
  EXPECT_TRUE(out.valid(1));
  EXPECT_TRUE(out.valid(2));
}
