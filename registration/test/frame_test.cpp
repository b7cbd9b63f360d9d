#include "bimloc/registration/frame.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>

using namespace bimloc::registration;

namespace {
std::string temp_path(const std::string& name) { return (std::filesystem::temp_directory_path() / name).string(); }
}  // namespace

TEST(Frame, ReadsAsciiUnorganizedWithNaN) {
  const std::string path = temp_path("bimloc_reg_ascii.pcd");
  {
    std::ofstream out(path);
    out << "# .PCD v0.7\nVERSION 0.7\nFIELDS x y z intensity\nSIZE 4 4 4 4\nTYPE F F F F\nCOUNT 1 1 1 1\n"
           "WIDTH 3\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS 3\nDATA ascii\n1 2 3 10\nnan nan nan 0\n-1.5 0.25 4 7\n";
  }
  const RawFrame f = read_frame_pcd(path);
  ASSERT_EQ(f.points.size(), 3u);
  EXPECT_EQ(f.height, 1);
  EXPECT_FLOAT_EQ(f.points[0].z(), 3.0f);
  EXPECT_TRUE(std::isnan(f.points[1].x()));
  EXPECT_FLOAT_EQ(f.points[2].x(), -1.5f);
  std::remove(path.c_str());
}

TEST(Frame, ReadsBinaryOrganizedWithOtherFieldsFirst) {
  const std::string path = temp_path("bimloc_reg_binary.pcd");
  {
    std::ofstream out(path, std::ios::binary);
    out << "VERSION 0.7\nFIELDS intensity x y z\nSIZE 4 4 4 4\nTYPE F F F F\nCOUNT 1 1 1 1\nWIDTH 2\nHEIGHT 2\n"
           "POINTS 4\nDATA binary\n";
    for (int i = 0; i < 4; ++i) {
      const float rec[4] = {100.0f, float(i), float(2 * i), 1.5f};
      out.write(reinterpret_cast<const char*>(rec), sizeof rec);
    }
  }
  const RawFrame f = read_frame_pcd(path);
  ASSERT_EQ(f.points.size(), 4u);
  EXPECT_EQ(f.width, 2);
  EXPECT_EQ(f.height, 2);
  EXPECT_FLOAT_EQ(f.points[3].x(), 3.0f);
  EXPECT_FLOAT_EQ(f.points[3].y(), 6.0f);
  EXPECT_FLOAT_EQ(f.points[3].z(), 1.5f);
  std::remove(path.c_str());
}

TEST(Frame, BadFilesThrowWithThePath) {
  const std::string path = temp_path("bimloc_reg_bad.pcd");
  {
    std::ofstream out(path);
    out << "VERSION 0.7\nFIELDS a b\nSIZE 4 4\nTYPE F F\nCOUNT 1 1\nWIDTH 1\nHEIGHT 1\nPOINTS 1\nDATA ascii\n1 2\n";
  }
  try {
    read_frame_pcd(path);
    FAIL() << "no throw";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find(path), std::string::npos);
    EXPECT_NE(std::string(e.what()).find("x y z"), std::string::npos);
  }
  EXPECT_THROW(read_frame_pcd(temp_path("bimloc_reg_missing.pcd")), std::runtime_error);
  std::remove(path.c_str());
}

// A plane 2 m in front of the sensor: normals towards the sensor, even density; millimetres detected.
TEST(Frame, PreprocessGivesOrientedNormalsAndDetectsMillimetres) {
  std::vector<Eigen::Vector3f> pts;
  for (int v = 0; v < 100; ++v)
    for (int u = 0; u < 100; ++u) pts.emplace_back(-1.0f + 0.02f * u, -1.0f + 0.02f * v, 2.0f);
  const PreprocessResult r = preprocess(pts);
  ASSERT_TRUE(r.reason.empty()) << r.reason;
  EXPECT_GT(r.frame.size(), 300u);
  for (const auto& n : r.frame.normals) EXPECT_NEAR(n.z(), -1.0f, 1e-3f);
  for (auto& p : pts) p *= 1000.0f;
  EXPECT_NE(preprocess(pts).reason.find("millimetres"), std::string::npos);
}
