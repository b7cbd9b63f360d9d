// The Redwood living-room RGB-D frames of tests/data/open3d-redwood-livingroom1-rgbd, as the tests
// read them: the dataset's .log poses and its depth frames back-projected to points.
#pragma once

#include <Eigen/Geometry>

#include <cstdio>
#include <fstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "bimloc/survey/common/image_io.h"

namespace bimloc::test {

inline std::string redwood_dir() { return std::string(BIMLOC_PUBLIC_DATA_DIR) + "/open3d-redwood-livingroom1-rgbd"; }

// Redwood .log: per frame a line "i j n" and the 4x4 camera-to-world matrix.
inline std::vector<Eigen::Isometry3d> read_redwood_log(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error(path + ": cannot open");
  std::vector<Eigen::Isometry3d> out;
  int a, b, c;
  while (in >> a >> b >> c) {
    Eigen::Matrix4d M;
    for (int r = 0; r < 4; ++r)
      for (int k = 0; k < 4; ++k) in >> M(r, k);
    Eigen::Isometry3d T;
    T.matrix() = M;
    out.push_back(T);
  }
  return out;
}

// Kinect-style depth (z, mm) of frame k back-projected with the PrimeSense intrinsics of
// camera_primesense.json (fx = fy = 525, cx = 319.5, cy = 239.5).
inline std::vector<Eigen::Vector3f> redwood_points(int k) {
  int w = 0, h = 0;
  char name[32];
  std::snprintf(name, sizeof name, "/depth/%05d.png", k);
  const std::vector<std::uint16_t> d = survey::read_png16(redwood_dir() + name, w, h);
  const double fx = 525.0, fy = 525.0, cx = 319.5, cy = 239.5;
  std::vector<Eigen::Vector3f> pts;
  pts.reserve(d.size());
  for (int v = 0; v < h; ++v)
    for (int u = 0; u < w; ++u) {
      const double z = d[static_cast<std::size_t>(v) * w + u] * 1e-3;
      if (z <= 0) continue;
      pts.emplace_back(static_cast<float>((u - cx) * z / fx), static_cast<float>((v - cy) * z / fy),
                       static_cast<float>(z));
    }
  return pts;
}

}  // namespace bimloc::test
