#include "bimloc/mapping/odometry.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "bimloc/core/angles.h"
#include "bimloc/model/building.h"
#include "bimloc/model/sample.h"

namespace bimloc::mapping {

void OdometryOptions::check() const {
  preprocess.check();
  fine.check();
  if (aligned_points < 50) throw std::invalid_argument("OdometryOptions::aligned_points: at least 50");
  if (keyframe_voxel_sizes.empty()) throw std::invalid_argument("OdometryOptions::keyframe_voxel_sizes: empty");
  for (std::size_t i = 0; i < keyframe_voxel_sizes.size(); ++i)
    if (!(keyframe_voxel_sizes[i] >= 0.01 && keyframe_voxel_sizes[i] <= 5) ||
        (i > 0 && !(keyframe_voxel_sizes[i] < keyframe_voxel_sizes[i - 1])))
      throw std::invalid_argument("OdometryOptions::keyframe_voxel_sizes: in [0.01, 5] m, coarse to fine");
  if (!(keyframe_translation_m > 0 && keyframe_translation_m <= 10))
    throw std::invalid_argument("OdometryOptions::keyframe_translation_m: in (0, 10] m");
  if (!(keyframe_rotation_deg > 0 && keyframe_rotation_deg <= 90))
    throw std::invalid_argument("OdometryOptions::keyframe_rotation_deg: in (0, 90] deg");
  if (!(min_overlap >= 0 && min_overlap < 1)) throw std::invalid_argument("OdometryOptions::min_overlap: in [0, 1)");
  if (!(prior_rotation_sigma_rad > 0 && prior_rotation_sigma_rad < 1))
    throw std::invalid_argument("OdometryOptions::prior_rotation_sigma_rad: in (0, 1) rad");
  if (!(prior_translation_sigma_m > 0 && prior_translation_sigma_m < 10))
    throw std::invalid_argument("OdometryOptions::prior_translation_sigma_m: in (0, 10) m");
}

Odometry::Odometry(OdometryOptions options) : options_(std::move(options)) {
  options_.check();
  options_.preprocess.keep_all = true;  // the fine step aligns every voxel, the keyframe takes the planar ones
}

void Odometry::make_keyframe(const registration::FramePoints& frame, const Eigen::Isometry3d& odom_from_sensor) {
  model::LabelledCloud cloud;
  cloud.points.reserve(frame.size());
  const Eigen::Isometry3f T = odom_from_sensor.cast<float>();
  for (std::size_t i = 0; i < frame.size(); ++i) {
    model::LabelledPoint p;
    p.position = T * frame.points[i];
    p.normal = T.linear() * frame.normals[i];
    // One object: the surfel map merges points of similar normal per voxel and keeps a corner's two
    // planes apart by their normals. A wall's class puts the points into every level.
    p.label = static_cast<std::int32_t>(model::ObjectClass::InteriorWallSurface);
    p.object = 0;
    cloud.points.push_back(p);
  }
  registration::SurfelMapOptions so;
  so.voxel_sizes = options_.keyframe_voxel_sizes;
  so.structure_only_above = 1e9;
  keyframe_map_ = registration::SurfelMap::build(cloud, so);
  keyframe_pose_ = odom_from_sensor;
  ++keyframes_;
}

OdometryStep Odometry::step(const std::vector<Eigen::Vector3f>& points_in_sensor) {
  OdometryStep s;
  const registration::PreprocessResult pre = registration::preprocess(points_in_sensor, options_.preprocess);
  s.frame = pre.all;
  const Eigen::Isometry3d predicted = pose_ * velocity_;
  if (!pre.reason.empty() || pre.frame.size() < static_cast<std::size_t>(options_.fine.min_correspondences)) {
    // Nothing to align: dead reckon by constant velocity; the next usable frame starts a keyframe.
    s.reason = pre.reason.empty() ? "too few planar points in the frame" : pre.reason;
    s.odom_from_sensor = predicted;
    s.previous_from_current = velocity_;
    pose_ = predicted;
    keyframe_map_ = registration::SurfelMap{};
    return s;
  }
  if (!started_ || keyframe_map_.empty()) {
    // The first frame is the origin of the odometry frame; after frames that could not be aligned
    // the track goes on from the prediction, and the motion since the last frame is not measured.
    if (started_) {
      pose_ = predicted;
      s.previous_from_current = velocity_;
      s.reason = "no keyframe to align with (the frames before could not be aligned): a new one starts here";
    } else {
      s.status = core::Status::ok;
    }
    make_keyframe(pre.frame, pose_);
    started_ = true;
    s.odom_from_sensor = pose_;
    s.keyframe = true;
    s.inlier_fraction = 1;
    return s;
  }

  // Every voxel, planar or not (under range noise the planar selection is biased, see
  // PreprocessOptions::keep_all): every k-th (preprocess shuffles them, so any subset is spread
  // over the frame).
  registration::FramePoints aligned;
  const std::size_t stride = (pre.all.size() + options_.aligned_points - 1) / options_.aligned_points;
  for (std::size_t i = 0; i < pre.all.size(); i += std::max<std::size_t>(stride, 1)) {
    aligned.points.push_back(pre.all.points[i]);
    aligned.normals.push_back(pre.all.normals[i]);
  }
  registration::FineOptions fo = options_.fine;
  fo.prior_rotation_sigma = options_.prior_rotation_sigma_rad;
  fo.prior_translation_sigma = options_.prior_translation_sigma_m;
  const registration::FineResult fr = registration::align_fine(keyframe_map_, aligned, predicted, fo);
  s.translation_constraint = fr.translation_constraint;
  s.inliers = fr.inliers;
  s.inlier_fraction = static_cast<double>(fr.inliers) / static_cast<double>(aligned.size());
  if (fr.status == core::Status::failed) {
    s.reason = "the frame does not align with its keyframe (" + fr.reason + "): a new keyframe starts here";
    s.odom_from_sensor = predicted;
    s.previous_from_current = velocity_;
    pose_ = predicted;
    make_keyframe(pre.frame, pose_);
    s.keyframe = true;
    return s;
  }
  s.status = fr.held_by_prior ? core::Status::ambiguous : core::Status::ok;
  s.degenerate = fr.held_by_prior;
  if (fr.held_by_prior) {
    s.weakest_direction = fr.weakest_direction;
    s.reason = "a direction the frame does not fix is held by the motion prediction";
  }
  s.covariance = fr.covariance;
  s.odom_from_sensor = fr.building_from_sensor;
  s.previous_from_current = pose_.inverse() * fr.building_from_sensor;
  // A degenerate step's motion along its weak direction is the prediction's own: taking it as the
  // next velocity would feed the prediction back into itself, so the velocity stays as it was.
  if (!fr.held_by_prior) velocity_ = s.previous_from_current;
  pose_ = fr.building_from_sensor;

  const Eigen::Isometry3d moved = keyframe_pose_.inverse() * pose_;
  const double moved_deg = core::deg_from_rad(Eigen::AngleAxisd(moved.linear()).angle());
  if (moved.translation().norm() > options_.keyframe_translation_m || moved_deg > options_.keyframe_rotation_deg ||
      s.inlier_fraction < options_.min_overlap) {
    make_keyframe(pre.frame, pose_);
    s.keyframe = true;
  }
  return s;
}

}  // namespace bimloc::mapping
