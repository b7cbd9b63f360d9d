// The one camera model of bimloc: pinhole with Brown-Conrady distortion (OpenCV's k1 k2 p1 p2 k3),
// optical frame (x right, y down, z forward), pixel centres at integer coordinates. ToF sensors,
// up-view phones, reference images and depth images all use it.
#pragma once

#include <Eigen/Core>

#include <string>

namespace bimloc::core {

struct PinholeCamera {
  int width = 0, height = 0;  // px
  double fx = 0, fy = 0;      // px
  double cx = 0, cy = 0;      // px
  double k1 = 0, k2 = 0, p1 = 0, p2 = 0, k3 = 0;
  void check() const;  // throws std::invalid_argument

  bool has_distortion() const { return k1 != 0 || k2 != 0 || p1 != 0 || p2 != 0 || k3 != 0; }
  // Pixel of a point in the camera frame (z > 0).
  Eigen::Vector2d project(const Eigen::Vector3d& point_in_camera) const;
  // Undistorted normalised ray (x, y, 1) through a pixel (iterative inverse of the distortion).
  Eigen::Vector3d ray(const Eigen::Vector2d& pixel) const;
  // The same camera for an image scaled by s (working resolution).
  PinholeCamera scaled(double s) const;
};

// CAM.json: width, height, fx, fy, cx, cy, optional k1 k2 p1 p2 k3. Throws std::runtime_error naming
// `name` and the field.
PinholeCamera parse_camera_json(const std::string& json_text, const std::string& name);
PinholeCamera read_camera_json(const std::string& path);

}  // namespace bimloc::core
