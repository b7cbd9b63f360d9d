// ToF odometry: the motion of the camera from its frames alone, frame to keyframe.
//
// Each frame is thinned and given normals (registration::preprocess), and its voxels (every one, as
// the model's fine step takes them) are aligned by the fine step (registration::align_fine, point to
// plane) against a surfel map of the current keyframe's planar voxels, starting
// from the constant-velocity prediction. A frame becomes the next keyframe when it has moved
// keyframe_translation_m or keyframe_rotation_deg away from the current one, or explains too little
// of it; between keyframes the error does not grow, so the drift is what each keyframe switch adds.
// Where the geometry does not fix a direction (a corridor seen along its axis, one wall and the
// floor) the fine step's prior holds it at the prediction: the step is flagged degenerate with the
// direction named, and that direction is dead reckoned by constant velocity.
#pragma once

#include <Eigen/Geometry>

#include <memory>
#include <string>
#include <vector>

#include "bimloc/core/status.h"
#include "bimloc/registration/fine.h"
#include "bimloc/registration/frame.h"
#include "bimloc/registration/surfel_map.h"
#include "bimloc/registration/types.h"

namespace bimloc::mapping {

struct OdometryOptions {
  registration::PreprocessOptions preprocess{};             // the frame's thinning and normals
  std::size_t aligned_points = 1500;                        // frame points the fine step takes (of the planar ones)
  std::vector<double> keyframe_voxel_sizes{0.4, 0.2, 0.1};  // m, the keyframe map's levels, coarse to fine
  double keyframe_translation_m = 0.3;
  double keyframe_rotation_deg = 10.0;
  // A frame whose inliers are fewer than this fraction of its aligned points starts a new keyframe
  // (the view has changed: a door passed, a turn).
  double min_overlap = 0.6;
  // The motion prior of the fine step around the constant-velocity prediction: what a walking
  // person's pose can change in one frame beyond it. It holds the directions a frame does not fix.
  double prior_rotation_sigma_rad = 0.035;
  double prior_translation_sigma_m = 0.05;
  registration::FineOptions fine{};  // levels, kernel, iterations (the prior is set from the above)
  void check() const;                // throws std::invalid_argument naming the field
};

struct OdometryStep {
  // ok: the motion is fixed by the frame; ambiguous: a direction was held by the motion prediction
  // (degenerate, weakest_direction names it); failed: the frame could not be aligned (too few points,
  // no overlap with the keyframe): the motion is the prediction and a new keyframe starts here.
  core::Status status = core::Status::failed;
  std::string reason;
  Eigen::Isometry3d odom_from_sensor = Eigen::Isometry3d::Identity();       // the odometry frame = the first frame's
  Eigen::Isometry3d previous_from_current = Eigen::Isometry3d::Identity();  // motion since the last frame
  // Of the frame's pose against its keyframe (rows rotation x y z [rad²], translation x y z [m²],
  // odometry frame, left perturbation as registration::left_update): the fine step's
  // rmse² (JᵀWJ)⁻¹.
  registration::Matrix6d covariance = registration::Matrix6d::Identity() * 1e6;
  bool degenerate = false;
  Eigen::Vector3d weakest_direction = Eigen::Vector3d::Zero();  // odometry frame, unit (degenerate)
  double translation_constraint = 0;                            // registration::FineResult's
  bool keyframe = false;                                        // this frame is the new keyframe
  int inliers = 0;
  double inlier_fraction = 0;  // of the aligned points
  // The frame's voxel centroids (sensor frame) for a map, normal zero where not planar.
  registration::FramePoints frame;
};

class Odometry {
 public:
  // Throws std::invalid_argument on bad options.
  explicit Odometry(OdometryOptions options = {});
  OdometryStep step(const std::vector<Eigen::Vector3f>& points_in_sensor);
  const Eigen::Isometry3d& pose() const { return pose_; }  // odom_from_sensor of the last frame
  std::size_t keyframes() const { return keyframes_; }

 private:
  void make_keyframe(const registration::FramePoints& frame, const Eigen::Isometry3d& odom_from_sensor);

  OdometryOptions options_;
  bool started_ = false;
  Eigen::Isometry3d pose_ = Eigen::Isometry3d::Identity();
  Eigen::Isometry3d velocity_ = Eigen::Isometry3d::Identity();  // current_from_previous in the sensor frame
  Eigen::Isometry3d keyframe_pose_ = Eigen::Isometry3d::Identity();
  registration::SurfelMap keyframe_map_;
  std::size_t keyframes_ = 0;
};

}  // namespace bimloc::mapping
