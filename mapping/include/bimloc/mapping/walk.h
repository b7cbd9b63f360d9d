// Mapping along a walk: ToF odometry anchored to the building model, the accumulated voxel map and
// the per-frame obstacle scans.
//
// Per frame: the odometry's motion (odometry.h) moves the last pose, and the model's tracker
// (registration's, on its own track, so that its fixes are evidence the odometry did not make)
// answers. An ok fix corrects the pose in a Kalman filter on the pose (rotation about the camera
// centre, camera position; building frame) unless it lies outside the gate of the prediction; a fix
// that would move the pose far (after a bridged stretch the gate is wide) is taken only when the
// global step, from no prior, agrees with it. Frames without a fix are bridged by odometry with the
// uncertainty growing, and are ok only while it stays small. Before the first fix the global step's
// answers, ambiguous ones included, are followed by odometry as hypotheses; the walk is anchored once
// the frames agree on one of them, and the frames before are placed by odometry back from it. Every
// ok frame goes into the voxel map, and the obstacle pixels of every placed frame into a virtual scan.
#pragma once

#include <Eigen/Geometry>

#include <string>
#include <vector>

#include "bimloc/core/status.h"
#include "bimloc/mapping/obstacles.h"
#include "bimloc/mapping/odometry.h"
#include "bimloc/mapping/voxel_map.h"
#include "bimloc/registration/locate.h"

namespace bimloc::mapping {

struct AnchorOptions {
  // Odometry's error per frame (its own covariance counts only the noise of the fit): a floor, and
  // a fraction of the motion. Under the simulator's full noise odometry alone drifts 5-15 % of the
  // distance and 0.5-1° per metre on the sample floor's walk (bench_mapping), so that is what the
  // filter assumes until a fix says otherwise.
  double odometry_translation_sigma_m = 0.002;
  double odometry_rotation_sigma_deg = 0.05;
  double odometry_translation_per_m = 0.1;   // m of error per m moved
  double odometry_rotation_deg_per_m = 1.0;  // deg of error per m moved
  double odometry_rotation_per_rad = 0.03;   // rad of error per rad turned
  // A frame the odometry could not align, or aligned with fewer inliers than min_step_overlap of its
  // points (on the sample floor's walk under full noise such steps are 2-9 cm off for 3 cm moved),
  // moves as by constant velocity, this far off.
  double min_step_overlap = 0.4;
  double coast_translation_sigma_m = 0.05;
  double coast_rotation_sigma_deg = 2.0;
  // An ok fix of the tracker: its covariance is the fit's noise only, and multipath biases it by
  // millimetres to a centimetre.
  double fix_translation_sigma_m = 0.01;
  double fix_rotation_sigma_deg = 0.3;
  double gate_chi2 = 22.46;  // 6 degrees of freedom, 0.999: farther fixes are rejected
  // This many ok fixes in a row rejected by the gate, the last confirmed by the global step (ok,
  // within the hypothesis gate; asked every max_rejected_fixes frames), mean the odometry slipped:
  // the filter restarts from that fix.
  int max_rejected_fixes = 3;
  // A rejected ok fix multiplies the filter's covariance by this (the next fix weighs more), and the
  // frame is ambiguous: the odometry and the model disagree.
  double rejection_inflation = 4.0;
  // Before the first fix the global step is often ambiguous (twin rooms, a corridor): each of its
  // answers is followed by odometry as a hypothesis, and a later answer within this gate of a
  // hypothesis supports it. The walk is anchored when one hypothesis has min_support frames and no
  // other has two.
  double hypothesis_translation_m = 0.3;
  double hypothesis_rotation_deg = 10.0;
  int min_support = 3;
  double max_ok_sigma_m = 0.05;  // a pose whose position σ (largest axis) is above this is ambiguous
  void check() const;            // throws std::invalid_argument naming the field
};

struct MapWalkOptions {
  registration::TrackerOptions tracking;
  OdometryOptions odometry;
  AnchorOptions anchor;
  VoxelMapOptions map;
  ObstacleOptions obstacles;
  VirtualScanOptions scan;
  // Frames kept in memory while no fix has anchored the walk (placed back from the first fix); older
  // ones are not placed. 300 = 10 s at 30 Hz, about 90 MB of SR4000 frames.
  std::size_t max_pending_frames = 300;
  void check() const;
};

struct WalkFrame {
  double timestamp = 0;
  // ok: placed, position σ within AnchorOptions::max_ok_sigma_m; ambiguous: placed by odometry
  // bridging a gap without fixes (σ above it), or the model's fix and the odometry disagree; failed:
  // not placed (no fix in the whole walk).
  core::Status status = core::Status::failed;
  std::string reason;
  Eigen::Isometry3d building_from_sensor = Eigen::Isometry3d::Identity();
  double position_sigma_m = 0;                   // largest axis of the filter's position covariance
  core::Status fix = core::Status::failed;       // the tracker's answer at this frame
  bool fix_taken = false;                        // it corrected the pose
  core::Status odometry = core::Status::failed;  // the odometry step's
  bool degenerate = false;                       // odometry held a direction by the motion prediction
  double odometry_map_ms = 0;                    // odometry + map update
  double fix_ms = 0;                             // the tracker
  LaserScan scan;                                // obstacles of this frame (after placing)
};

class MapWalk {
 public:
  // Throws std::invalid_argument on bad options. The map must outlive the walk.
  MapWalk(const registration::LocationMap& map, MapWalkOptions options = {});
  // A known start pose (where the survey began, e.g. given by the user), off by about the sigmas
  // given: the walk is anchored from the first frame. Call before the first add().
  void start(const Eigen::Isometry3d& building_from_sensor, double translation_sigma_m = 0.3,
             double rotation_sigma_deg = 5.0);
  // One frame: its points in the sensor frame (organized width × height; NaN = invalid).
  const WalkFrame& add(const std::vector<Eigen::Vector3f>& points_in_sensor, int width, int height, double timestamp);
  // After the last frame: frames that no fix ever placed say so, and the memory held for them is freed.
  void finish();
  const std::vector<WalkFrame>& frames() const { return frames_; }
  const VoxelMap& map() const { return voxels_; }
  const Odometry& odometry() const { return odometry_; }

 private:
  // Floor height under a pose: its room's floor in the location map, else the storey's below it.
  double floor_under(const Eigen::Isometry3d& building_from_sensor) const;
  // Whether the global step, from no prior, answers ok at the fix (within the hypothesis gate).
  bool confirmed_globally(const std::vector<Eigen::Vector3f>& raw, const registration::LocateResult& fix) const;
  struct Hypothesis;
  // Moves the hypotheses by the motion, matches them with the answer's alternatives, and returns
  // the one the frames agree on (null: none yet).
  const Hypothesis* follow_hypotheses(const registration::LocateResult& answer,
                                      const Eigen::Isometry3d& previous_from_current);
  void place(std::size_t frame, const std::vector<Eigen::Vector3f>& raw, int width, int height,
             const std::vector<Eigen::Vector3f>& voxels, const std::vector<Eigen::Vector3f>& normals);

  struct Pending {  // a frame waiting for the first fix
    std::vector<Eigen::Vector3f> raw, voxels, normals;
    int width = 0, height = 0;
    Eigen::Isometry3d odom_from_sensor;
  };

  const registration::LocationMap* map_;
  MapWalkOptions options_;
  registration::Tracker tracker_;
  Odometry odometry_;
  VoxelMap voxels_;
  std::vector<WalkFrame> frames_;
  std::vector<Pending> pending_;
  std::size_t pending_first_ = 0;  // frame index of pending_.front()
  struct Hypothesis {
    Eigen::Isometry3d building_from_sensor;
    int support = 1, misses = 0;
  };
  std::vector<Hypothesis> hypotheses_;
  bool anchored_ = false;
  int rejected_ = 0;                                        // ok fixes rejected by the gate in a row
  Eigen::Isometry3d pose_ = Eigen::Isometry3d::Identity();  // building_from_sensor
  registration::Matrix6d covariance_ = registration::Matrix6d::Identity();
};

}  // namespace bimloc::mapping
