#include "bimloc/registration/types.h"

#include <algorithm>
#include <cmath>

#include "bimloc/core/angles.h"

namespace bimloc::registration {

Eigen::Isometry3d left_update(const Vector6d& delta, const Eigen::Isometry3d& building_from_sensor) {
  const Eigen::Vector3d w = delta.head<3>();
  const double angle = w.norm();
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
  if (angle > 1e-15) R = Eigen::AngleAxisd(angle, w / angle).toRotationMatrix();
  Eigen::Isometry3d out = Eigen::Isometry3d::Identity();
  out.linear() = R * building_from_sensor.linear();
  out.translation() = R * building_from_sensor.translation() + delta.tail<3>();
  // Keep the rotation orthonormal after many updates.
  Eigen::Quaterniond q(out.linear());
  out.linear() = q.normalized().toRotationMatrix();
  return out;
}

double rotation_error_deg(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b) {
  const Eigen::Matrix3d d = a.linear().transpose() * b.linear();
  const double c = std::clamp((d.trace() - 1.0) * 0.5, -1.0, 1.0);
  return core::deg_from_rad(std::acos(c));
}

double translation_error_m(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b) {
  return (a.translation() - b.translation()).norm();
}

}  // namespace bimloc::registration
