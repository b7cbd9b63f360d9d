#include "bimloc/survey/tof/frame_io.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>

#include "bimloc/core/atomic_file.h"
#include "bimloc/survey/common/image_io.h"

using namespace bimloc::survey;
namespace core = bimloc::core;
namespace fs = std::filesystem;

TEST(FrameIo, OrganizedPcdAndPngRoundTrip) {
  const fs::path dir = fs::temp_directory_path() / "bimloc_frame_io_test";
  fs::remove_all(dir);
  fs::create_directories(dir);
  RangeImage img(8, 6);
  img.camera.fx = img.camera.fy = 10;
  img.camera.cx = 3.5;
  img.camera.cy = 2.5;
  for (std::size_t i = 0; i < img.size(); ++i) {
    if (i % 5 == 0) continue;  // invalid
    img.set_range(i, 0.5f + 0.1234f * static_cast<float>(i));
    img.amplitude[i] = 100.0f + static_cast<float>(i);
  }
  write_frame(dir.string(), 7, img, true, 6.0);
  for (const char* suffix : {".pcd", "_range.png", "_amplitude.png", "_preview.png"}) {
    EXPECT_TRUE(fs::exists(dir / (std::string("000007") + suffix))) << suffix;
  }
  for (const auto& e : fs::directory_iterator(dir)) {
    EXPECT_EQ(e.path().string().find(".tmp-"), std::string::npos) << "temporary file left: " << e.path();
  }
  const RangeImage back = read_organized_pcd((dir / "000007.pcd").string());
  ASSERT_EQ(back.width, 8);
  ASSERT_EQ(back.height, 6);
  for (std::size_t i = 0; i < img.size(); ++i) {
    EXPECT_EQ(back.valid(i), img.valid(i)) << i;
    if (!img.valid(i)) continue;
    EXPECT_NEAR(back.range[i], img.range[i], 1e-5);
    EXPECT_FLOAT_EQ(back.amplitude[i], img.amplitude[i]);
  }
  int w = 0, h = 0;
  const auto mm = read_png16((dir / "000007_range.png").string(), w, h);
  ASSERT_EQ(w, 8);
  EXPECT_EQ(mm[0], 0);  // invalid
  EXPECT_EQ(mm[1], static_cast<std::uint16_t>(std::lround(img.range[1] * 1000)));
  fs::remove_all(dir);
}

TEST(FrameIo, UnwritableDirectoryIsAnError) {
  EXPECT_THROW(core::write_file_atomic("/nonexistent_dir_bimloc/x.txt", "x"), std::runtime_error);
}
