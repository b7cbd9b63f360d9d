#include "bimloc/mapping/walk.h"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <optional>
#include <stdexcept>

#include "bimloc/core/angles.h"

namespace bimloc::mapping {

namespace {

using Clock = std::chrono::steady_clock;
using registration::Matrix6d;
using registration::Vector6d;

Eigen::Matrix3d skew(const Eigen::Vector3d& a) {
  Eigen::Matrix3d m;
  m << 0, -a.z(), a.y(), a.z(), 0, -a.x(), -a.y(), a.x(), 0;
  return m;
}

Matrix6d diagonal(double rotation_sigma_rad, double translation_sigma_m) {
  Vector6d d;
  d << Eigen::Vector3d::Constant(rotation_sigma_rad * rotation_sigma_rad),
      Eigen::Vector3d::Constant(translation_sigma_m * translation_sigma_m);
  return d.asDiagonal();
}

double ms_since(Clock::time_point t) { return std::chrono::duration<double, std::milli>(Clock::now() - t).count(); }

}  // namespace

void AnchorOptions::check() const {
  for (double v : {odometry_translation_per_m, odometry_rotation_deg_per_m, odometry_rotation_per_rad})
    if (!(v >= 0 && v < 100))
      throw std::invalid_argument("AnchorOptions: the odometry's error per motion must be in [0, 100)");
  for (double v : {odometry_translation_sigma_m, odometry_rotation_sigma_deg, coast_translation_sigma_m,
                   coast_rotation_sigma_deg, fix_translation_sigma_m, fix_rotation_sigma_deg})
    if (!(v > 0 && v < 100)) throw std::invalid_argument("AnchorOptions: every sigma must be in (0, 100)");
  if (!(gate_chi2 > 0)) throw std::invalid_argument("AnchorOptions::gate_chi2: positive");
  if (max_rejected_fixes < 1) throw std::invalid_argument("AnchorOptions::max_rejected_fixes: at least 1");
  if (!(rejection_inflation >= 1 && rejection_inflation <= 100))
    throw std::invalid_argument("AnchorOptions::rejection_inflation: in [1, 100]");
  if (!(max_ok_sigma_m > 0)) throw std::invalid_argument("AnchorOptions::max_ok_sigma_m: positive");
  if (!(min_step_overlap >= 0 && min_step_overlap < 1))
    throw std::invalid_argument("AnchorOptions::min_step_overlap: in [0, 1)");
}

void MapWalkOptions::check() const {
  tracking.check();
  if (max_pending_frames < 1) throw std::invalid_argument("MapWalkOptions::max_pending_frames: at least 1");
  odometry.check();
  anchor.check();
  map.check();
  obstacles.check();
  scan.check();
}

MapWalk::MapWalk(const registration::LocationMap& map, MapWalkOptions options)
    : map_(&map),
      options_((options.check(), std::move(options))),
      tracker_(map, options_.tracking),
      odometry_(options_.odometry),
      voxels_(options_.map) {}

double MapWalk::floor_under(const Eigen::Isometry3d& building_from_sensor) const {
  const Eigen::Vector3d p = building_from_sensor.translation();
  for (const registration::RoomPlanes& r : map_->rooms)
    if (p.x() >= r.min_corner.x() && p.x() <= r.max_corner.x() && p.y() >= r.min_corner.y() &&
        p.y() <= r.max_corner.y() && p.z() >= r.floor_z && p.z() <= r.ceiling_z)
      return r.floor_z;
  double best = -1e300;
  if (map_->building)
    for (const model::Storey& s : map_->building->storeys)
      if (s.elevation <= p.z() && s.elevation > best) best = s.elevation;
  return best > -1e300 ? best : p.z() - 1.3;  // no room, no storey: a hand-held camera's height
}

void MapWalk::place(std::size_t i, const std::vector<Eigen::Vector3f>& raw, int width, int height,
                    const std::vector<Eigen::Vector3f>& voxels, const std::vector<Eigen::Vector3f>& normals) {
  WalkFrame& f = frames_[i];
  // Only frames placed within max_ok_sigma_m go into the map: a bridged stretch would smear it.
  if (f.status == core::Status::ok) voxels_.insert(voxels, normals, f.building_from_sensor);
  std::vector<Eigen::Vector3f> obstacles;
  if (height > 1) {
    const HeightImage h = height_image(raw, width, height, f.building_from_sensor, floor_under(f.building_from_sensor));
    const std::vector<std::uint8_t> mask = obstacle_pixels(h, options_.obstacles);
    for (std::size_t k = 0; k < mask.size(); ++k)
      if (mask[k]) obstacles.push_back(h.point_in_building[k]);
  }
  f.scan = virtual_scan(obstacles, f.building_from_sensor, options_.scan);
  f.scan.timestamp = f.timestamp;
}

bool MapWalk::confirmed_globally(const std::vector<Eigen::Vector3f>& raw, const registration::LocateResult& fix) const {
  const registration::LocateResult g = registration::locate(*map_, raw, options_.tracking.locate);
  return g.status == core::Status::ok &&
         registration::translation_error_m(g.building_from_sensor, fix.building_from_sensor) <
             options_.anchor.hypothesis_translation_m &&
         registration::rotation_error_deg(g.building_from_sensor, fix.building_from_sensor) <
             options_.anchor.hypothesis_rotation_deg;
}

void MapWalk::start(const Eigen::Isometry3d& building_from_sensor, double translation_sigma_m,
                    double rotation_sigma_deg) {
  if (!(translation_sigma_m > 0) || !(rotation_sigma_deg > 0))
    throw std::invalid_argument("MapWalk::start: the start pose's uncertainty must be positive");
  pose_ = building_from_sensor;
  covariance_ = diagonal(core::rad_from_deg(rotation_sigma_deg), translation_sigma_m);
  anchored_ = true;
  tracker_.start(building_from_sensor);
}

const WalkFrame& MapWalk::add(const std::vector<Eigen::Vector3f>& raw, int width, int height, double timestamp) {
  if (width < 1 || height < 1 || static_cast<std::size_t>(width) * static_cast<std::size_t>(height) != raw.size())
    throw std::invalid_argument("MapWalk::add: width x height must be the number of points");
  WalkFrame f;
  f.timestamp = timestamp;
  const auto t0 = Clock::now();
  const OdometryStep os = odometry_.step(raw);
  f.odometry = os.status;
  f.degenerate = os.degenerate;
  f.odometry_map_ms = ms_since(t0);

  // Prediction: the last pose moved by the odometry's motion (rotation about the camera centre,
  // camera position: F maps the error of the last pose into the error of the prediction).
  const AnchorOptions& a = options_.anchor;
  const Eigen::Isometry3d predicted = pose_ * os.previous_from_current;
  if (anchored_) {
    const Eigen::Matrix3d R = pose_.linear();
    Matrix6d F = Matrix6d::Identity();
    F.block<3, 3>(3, 0) = -skew(R * os.previous_from_current.translation());
    // A step that explains little of its keyframe (under strong range noise, a view that changed)
    // is no better than constant velocity.
    const bool coast = os.status == core::Status::failed || os.inlier_fraction < a.min_step_overlap;
    const double moved_m = os.previous_from_current.translation().norm();
    const double turned_rad = Eigen::AngleAxisd(os.previous_from_current.linear()).angle();
    Matrix6d Q = coast ? diagonal(core::rad_from_deg(a.coast_rotation_sigma_deg), a.coast_translation_sigma_m)
                       : diagonal(core::rad_from_deg(a.odometry_rotation_sigma_deg) +
                                      core::rad_from_deg(a.odometry_rotation_deg_per_m) * moved_m +
                                      a.odometry_rotation_per_rad * turned_rad,
                                  a.odometry_translation_sigma_m + a.odometry_translation_per_m * moved_m);
    if (os.degenerate) {
      // The direction the frame did not fix moved by constant velocity: as far off as the motion prior allows.
      // weakest_direction is in the odometry frame: turned into the building frame by building_from_odom.
      const Eigen::Matrix3d building_from_odom = predicted.linear() * os.odom_from_sensor.linear().transpose();
      const Eigen::Vector3d u = building_from_odom * os.weakest_direction;
      const double s = options_.odometry.prior_translation_sigma_m;
      Q.block<3, 3>(3, 3) += s * s * u * u.transpose();
    }
    covariance_ = F * covariance_ * F.transpose() + Q;
  }

  const auto t1 = Clock::now();
  // A tracker that lost its track starts again from the prediction (its region searched, not the building).
  if (anchored_ && !tracker_.has_pose()) tracker_.start(predicted);
  // The tracker follows its own track (its constant-velocity prediction), so that its fixes are
  // evidence independent of the odometry's; the odometry's prediction only restarts it.
  registration::LocateResult fix = tracker_.step(raw);
  f.fix_ms = ms_since(t1);
  f.fix = fix.status;
  if (!anchored_ && fix.status != core::Status::ok) {
    if (const Hypothesis* h = follow_hypotheses(fix, os.previous_from_current)) {
      fix.status = core::Status::ok;
      fix.building_from_sensor = h->building_from_sensor;
      fix.unobservable_direction.setZero();
      tracker_.start(fix.building_from_sensor);
    }
  }
  const bool usable = fix.status == core::Status::ok;
  Matrix6d Rf = diagonal(core::rad_from_deg(a.fix_rotation_sigma_deg), a.fix_translation_sigma_m);
  // Along a direction the fix does not observe (held by the tracker's prior, which is this
  // prediction) it tells nothing: infinite variance there, and in the rotation too when held.
  const Eigen::Vector3d& u = fix.unobservable_direction;
  if (!u.isZero()) Rf.block<3, 3>(3, 3) += 1e4 * u * u.transpose();
  if (fix.held_by_prior) {
    if (u.isZero()) Rf.block<3, 3>(3, 3) += 1e4 * Eigen::Matrix3d::Identity();
    Rf.block<3, 3>(0, 0) *= 100;
  }
  // Innovation of a candidate pose against the prediction, and its squared Mahalanobis distance.
  auto innovation = [&](const Eigen::Isometry3d& T, const Matrix6d& R, Vector6d& y) {
    const Eigen::AngleAxisd dr(T.linear() * predicted.linear().transpose());
    y.head<3>() = dr.angle() * dr.axis();
    y.tail<3>() = T.translation() - predicted.translation();
    return y.dot((covariance_ + R).ldlt().solve(y));
  };
  auto correct = [&](const Vector6d& y, const Matrix6d& R) {
    const Matrix6d K = covariance_ * (covariance_ + R).ldlt().solve(Matrix6d::Identity());
    const Vector6d delta = K * y;
    pose_ = predicted;
    const double angle = delta.head<3>().norm();
    if (angle > 0)
      pose_.linear() = Eigen::AngleAxisd(angle, delta.head<3>() / angle).toRotationMatrix() * predicted.linear();
    pose_.translation() = predicted.translation() + delta.tail<3>();
    covariance_ = (Matrix6d::Identity() - K) * covariance_;
    covariance_ = 0.5 * (covariance_ + covariance_.transpose()).eval();
    f.fix_taken = true;
  };
  bool disagree = false;
  if (usable && !anchored_) {
    pose_ = fix.building_from_sensor;
    covariance_ = Rf;
    anchored_ = true;
    f.fix_taken = true;
  } else if (anchored_) {
    pose_ = predicted;
    Vector6d y;
    if (usable) {
      const bool inside = innovation(fix.building_from_sensor, Rf, y) < a.gate_chi2;
      // A fix that moves the pose far (after a bridged stretch the gate is wide) must be right
      // without the odometry: the global step, which knows neither, has to agree with it.
      const bool far = y.tail<3>().norm() > a.hypothesis_translation_m ||
                       core::deg_from_rad(y.head<3>().norm()) > a.hypothesis_rotation_deg;
      std::optional<bool> confirmed;  // the global step is costly: asked at most once per frame
      auto confirmed_here = [&] {
        if (!confirmed) confirmed = confirmed_globally(raw, fix);
        return *confirmed;
      };
      if (inside && (!far || confirmed_here())) {
        correct(y, Rf);
        rejected_ = 0;
      } else if (++rejected_ >= a.max_rejected_fixes && rejected_ % a.max_rejected_fixes == 0 && !fix.held_by_prior &&
                 confirmed_here()) {
        // The tracker keeps finding the model elsewhere than the odometry says, frame after frame,
        // and the global step, which knows neither, agrees with it: the odometry went wrong (a slip
        // the frames could not see), and the filter starts again from the fix.
        pose_ = fix.building_from_sensor;
        covariance_ = Rf;
        f.fix_taken = true;
        f.reason =
            "the odometry disagreed with " + std::to_string(rejected_) + " fixes in a row: restarted from the fix";
        rejected_ = 0;
      } else {
        // One of the two is wrong and this frame cannot tell which: the pose is not ok, and the
        // filter trusts itself less, so that the next fix decides.
        covariance_ *= a.rejection_inflation;
        disagree = true;
        f.reason = "the model's fix lies outside the gate of the odometry's prediction (rejected)";
      }
    } else {
      f.reason = "no fix from the model (" + fix.reason + "): bridged by odometry";
    }
  }

  const auto t2 = Clock::now();
  frames_.push_back(f);
  WalkFrame& out = frames_.back();
  if (anchored_) {
    out.building_from_sensor = pose_;
    out.position_sigma_m = std::sqrt(
        Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(covariance_.block<3, 3>(3, 3)).eigenvalues().maxCoeff());
    out.status = out.position_sigma_m <= a.max_ok_sigma_m && !disagree ? core::Status::ok : core::Status::ambiguous;
    if (out.status == core::Status::ambiguous && out.reason.empty())
      out.reason = "bridged by odometry; position σ " + std::to_string(out.position_sigma_m) + " m";
    place(frames_.size() - 1, raw, width, height, os.frame.points, os.frame.normals);
  } else {
    out.reason = "no fix from the model yet";
    pending_.push_back({raw, os.frame.points, os.frame.normals, width, height, os.odom_from_sensor});
    if (pending_.size() > options_.max_pending_frames) {
      // Memory stays bounded on a walk the model never places: the oldest frame waits no longer.
      pending_.erase(pending_.begin());
      ++pending_first_;
    }
  }
  out.odometry_map_ms += ms_since(t2);
  if (f.fix_taken && !pending_.empty()) {
    // The first fix: the frames before it placed by odometry back from it.
    const Eigen::Isometry3d building_from_odom = pose_ * os.odom_from_sensor.inverse();
    for (std::size_t k = 0; k < pending_first_; ++k)
      frames_[k].reason = "no fix from the model within " + std::to_string(options_.max_pending_frames) +
                          " frames after it: not placed";
    for (std::size_t i = 0; i < pending_.size(); ++i) {
      WalkFrame& p = frames_[pending_first_ + i];
      p.building_from_sensor = building_from_odom * pending_[i].odom_from_sensor;
      // Odometry's error grows with every frame back from the fix.
      const double k = static_cast<double>(pending_.size() - i);
      p.position_sigma_m = a.fix_translation_sigma_m + k * a.odometry_translation_sigma_m;
      p.status = p.position_sigma_m <= a.max_ok_sigma_m ? core::Status::ok : core::Status::ambiguous;
      p.reason = "before the first fix: placed by odometry back from it";
      place(pending_first_ + i, pending_[i].raw, pending_[i].width, pending_[i].height, pending_[i].voxels,
            pending_[i].normals);
    }
    pending_.clear();
  }
  return frames_.back();
}

const MapWalk::Hypothesis* MapWalk::follow_hypotheses(const registration::LocateResult& answer,
                                                      const Eigen::Isometry3d& previous_from_current) {
  const AnchorOptions& a = options_.anchor;
  for (Hypothesis& h : hypotheses_) h.building_from_sensor = h.building_from_sensor * previous_from_current;
  // A direction the answer does not fix (a corridor's axis) is not compared; the hypothesis keeps its
  // own position along it.
  const Eigen::Vector3d u = answer.unobservable_direction;
  auto without_u = [&](const Eigen::Vector3d& d) { return Eigen::Vector3d(d - u * u.dot(d)); };
  std::vector<bool> matched(answer.alternatives.size(), false);
  for (Hypothesis& h : hypotheses_) {
    const registration::Alternative* best = nullptr;
    double best_t = a.hypothesis_translation_m;
    for (std::size_t k = 0; k < answer.alternatives.size(); ++k) {
      const registration::Alternative& alt = answer.alternatives[k];
      const double dt = without_u(alt.building_from_sensor.translation() - h.building_from_sensor.translation()).norm();
      if (dt < best_t && registration::rotation_error_deg(alt.building_from_sensor, h.building_from_sensor) <
                             a.hypothesis_rotation_deg) {
        best_t = dt;
        best = &alt;
        matched[k] = true;
      }
    }
    if (best) {
      const Eigen::Vector3d along =
          u * u.dot(h.building_from_sensor.translation() - best->building_from_sensor.translation());
      h.building_from_sensor = best->building_from_sensor;
      h.building_from_sensor.translation() += along;
      h.support += 1;
      h.misses = 0;
    } else {
      h.misses += 1;
    }
  }
  // A hypothesis no answer supported for three frames in a row is dropped; new answers start new ones.
  hypotheses_.erase(
      std::remove_if(hypotheses_.begin(), hypotheses_.end(), [](const Hypothesis& h) { return h.misses >= 3; }),
      hypotheses_.end());
  for (std::size_t k = 0; k < answer.alternatives.size(); ++k)
    if (!matched[k]) hypotheses_.push_back({answer.alternatives[k].building_from_sensor, 1, 0});
  const Hypothesis* leader = nullptr;
  int rivals = 0;
  for (const Hypothesis& h : hypotheses_) {
    if (h.support >= a.min_support && (!leader || h.support > leader->support)) leader = &h;
  }
  for (const Hypothesis& h : hypotheses_) rivals += &h != leader && h.support >= 2;
  return leader && rivals == 0 ? leader : nullptr;
}

void MapWalk::finish() {
  if (!anchored_)
    for (WalkFrame& f : frames_) f.reason = "no fix from the model in the whole walk";
  pending_.clear();
}

}  // namespace bimloc::mapping
