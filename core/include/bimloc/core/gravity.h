// Gravity and level frames, shared by dead reckoning and up-view positioning. Camera frame optical
// (x right, y down, z forward); the level frame has z up, so gravity points along −z.
#pragma once

#include <Eigen/Geometry>

namespace bimloc::core {

// The minimal rotation level_from_camera that takes gravity_in_camera (any length) to (0, 0, −1).
inline Eigen::Matrix3d level_from_camera(const Eigen::Vector3d& gravity_in_camera) {
  return Eigen::Quaterniond::FromTwoVectors(gravity_in_camera.normalized(), Eigen::Vector3d(0, 0, -1))
      .toRotationMatrix();
}

}  // namespace bimloc::core
