// Types shared by the registration stages: status, 6x6 covariances, the preprocessed frame.
// Everything here is Eigen and the standard library; PCL stays inside src/pcl_ndt.cpp.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <vector>

#include "bimloc/core/status.h"

namespace bimloc::registration {

// Results carry core::Status (ok / ambiguous: every consistent answer is returned / failed) and a reason.
using core::Status;
using core::to_string;

// Rows/columns ordered (rotation x y z [rad], translation x y z [m]), in the building frame: the
// perturbation is applied on the left, building_from_sensor <- exp(delta) * building_from_sensor.
using Matrix6d = Eigen::Matrix<double, 6, 6>;
using Vector6d = Eigen::Matrix<double, 6, 1>;

// A frame after preprocessing: even-density points with unit normals, sensor frame (optical: x right,
// y down, z forward), normals oriented towards the sensor.
struct FramePoints {
  std::vector<Eigen::Vector3f> points;   // point_in_sensor (m)
  std::vector<Eigen::Vector3f> normals;  // unit, n · point < 0
  std::size_t size() const { return points.size(); }
  bool empty() const { return points.empty(); }
};

// The retraction used everywhere in this module: rotation vector omega (rad) and translation v (m),
// applied on the left in the building frame: p -> exp([omega]x) p + v. First-order equal to SE(3)'s
// exponential, which is all Gauss-Newton needs.
Eigen::Isometry3d left_update(const Vector6d& delta, const Eigen::Isometry3d& building_from_sensor);

// Rotation angle (deg) and translation distance (m) between two poses.
double rotation_error_deg(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b);
double translation_error_m(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b);

}  // namespace bimloc::registration
