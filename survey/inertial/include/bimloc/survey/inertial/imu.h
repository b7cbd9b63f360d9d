// Inertial side of up-view tracking: raw accelerometer and gyroscope samples →
// pedestrian dead reckoning (PDR) → the TrackFrame fields that track_upview() filters
// (displacement since the previous image, heading, gravity in the camera).
//
// Axes: the camera frame of upview.h — x right, y down (image rows), z forward along the optical
// axis, which for the front camera of a phone held screen up is up, towards the ceiling. The
// accelerometer gives specific force as phones report it (gravity included): a phone lying screen
// up at rest reads about (0, 0, +9.81) m/s². The gyroscope gives rad/s, right-handed about the
// same axes. A device whose native axes differ is converted when its CSV is written.
//
// Method (dead_reckon):
//  * attitude: gravity direction from a first-order complementary filter — the gyro turns the last
//    estimate (dg/dt = −ω × g), the accelerometer's direction pulls it back with gain dt/(τ + dt),
//    skipped while |a| is more than 50 % off |g| (the passive complementary filter of Mahony, Hamel,
//    Pflimlin 2008, IEEE TAC 53(5), reduced to the gravity vector);
//  * heading: the gyro's rate about the estimated vertical, integrated (dψ/dt = ω · up); it drifts
//    with the gyro bias — track_upview() corrects it from the light fixes;
//  * steps: peaks of the vertical acceleration (specific force along up, minus g), smoothed, above
//    a threshold, with a valley between peaks and a minimum interval;
//  * step length: Weinberg (2002, Analog Devices AN-602) L = k·(a_max − a_min)^(1/4), or fixed;
//  * each step's displacement is spread linearly over the half-intervals around its peak, so the
//    position between two images is interpolated rather than quantised to whole steps.
#pragma once

#include <Eigen/Core>

#include <istream>
#include <string>
#include <vector>

#include "bimloc/core/status.h"

namespace bimloc::survey {

struct ImuSample {
  double time_s = 0;
  Eigen::Vector3d accel_in_camera = Eigen::Vector3d::Zero();  // m/s², specific force (see top)
  Eigen::Vector3d gyro_in_camera = Eigen::Vector3d::Zero();   // rad/s
};

// IMU.csv: one header line, then `t,ax,ay,az,gx,gy,gz` per row (s, m/s², rad/s); blank lines and
// lines starting with '#' are skipped. Throws std::runtime_error("NAME:LINE: what") on a wrong
// column count, a field that is not a number, NaN or infinity, a time not after the previous one,
// or a file without samples.
std::vector<ImuSample> parse_imu_csv(std::istream& in, const std::string& name);
std::vector<ImuSample> read_imu_csv(const std::string& path);
std::string format_imu_csv(const std::vector<ImuSample>& samples);  // header + rows, 9 significant digits

enum class StepModel { Weinberg, Fixed };

struct PdrOptions {
  double gravity_tau_s = 2.0;      // s: complementary-filter time constant (longer: trust the gyro more)
  double initial_still_s = 0.5;    // s: the accelerometer mean over this span starts gravity and |g|
  double initial_heading_deg = 0;  // camera heading at the first sample (upview.h convention)
  Eigen::Vector3d forward_in_camera = Eigen::Vector3d(0, -1, 0);  // walking direction: the phone's top edge
  double step_smoothing_s = 0.05;    // s: centred moving average on the vertical acceleration
  double step_peak_mps2 = 0.8;       // m/s²: a step's peak vertical acceleration (g removed) at least
  double step_valley_mps2 = -0.4;    // m/s²: the signal drops below this between two steps
  double min_step_interval_s = 0.3;  // s: peaks closer than this are one step (≈ 3.3 steps/s at most)
  double max_step_interval_s = 1.2;  // s: a longer gap starts a new bout of walking
  StepModel step_model = StepModel::Weinberg;
  double weinberg_k = 0.48;   // Weinberg: L = k·(a_max − a_min)^(1/4), a in m/s², L in m
  double fixed_step_m = 0.7;  // m, StepModel::Fixed
  void check() const;         // throws std::invalid_argument
};

struct PdrStep {
  double time_s = 0;  // the vertical-acceleration peak
  double length_m = 0;
  double walk_heading_deg = 0;  // direction walked, counter-clockwise from building +x
  double accel_range_mps2 = 0;  // a_max − a_min of the step (Weinberg's input)
};

struct PdrFrame {
  double time_s = 0;
  Eigen::Vector2d displacement_in_building = Eigen::Vector2d::Zero();  // since the previous frame (0 for the first)
  double heading_deg = 0;                                              // camera heading (upview.h), gyro-integrated
  Eigen::Vector3d gravity_in_camera = Eigen::Vector3d(0, 0, -1);       // unit, towards the floor
  int steps = 0;                                                       // step peaks since the previous frame
};

struct PdrResult {
  core::Status status = core::Status::failed;
  std::string reason;  // why it failed
  std::vector<PdrStep> steps;
  std::vector<PdrFrame> frames;  // one per requested time, in that order
  double distance_m = 0;         // sum of step lengths
  double gravity_norm_mps2 = 0;  // |accelerometer| over the initial span
};

// Frame times must be non-decreasing and inside the samples' time span (else failed, with the reason).
PdrResult dead_reckon(const std::vector<ImuSample>& samples, const std::vector<double>& frame_times_s,
                      const PdrOptions& options = {});

}  // namespace bimloc::survey
