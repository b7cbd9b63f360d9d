// Synthetic IMU streams with ground truth: a pedestrian walks a route holding the
// phone screen up (front camera at the ceiling), with a vertical bounce per step, a forward surge,
// hand sway, turns in place at the corners, and gyro / accelerometer bias and noise.
//
// The walk: still, then per leg a turn in place (turn_rate) to the leg's direction and whole steps
// of the leg's length / round(length / step_length); then still. Within a step of period T the
// body's height is z0 + (A/ω²)(cos ωτ − 1) (vertical acceleration −A·cos ωτ, peak at mid-step) and
// the along-track position v·τ + (S/ω²)·sin ωτ (surge −S·sin ωτ), ω = 2π/T. A is set from the step
// length by Weinberg's model inverted, a_max − a_min = 2A = (L/k)^4, so a PDR with the same k
// measures the true length and a k off by x % gives x % scale drift.
#pragma once

#include <Eigen/Geometry>

#include <cstdint>
#include <vector>

#include "bimloc/survey/inertial/imu.h"

namespace bimloc::survey {

struct SynthWalkOptions {
  double rate_hz = 100;  // IMU sample rate
  double step_frequency_hz = 1.8;
  double step_length_m = 0.7;    // nominal; each leg uses whole steps
  double weinberg_k = 0.48;      // the walker's true Weinberg constant (sets the bounce)
  double surge_mps2 = 0.5;       // forward acceleration amplitude per step
  double phone_height_m = 1.25;  // above floor_z
  double floor_z = 0;            // building frame
  double turn_rate_deg_s = 90;   // turning in place at corners
  double still_s = 1.0;          // standing before and after
  double hold_tilt_deg = 2.0;    // constant tilt of the phone (about its x axis)
  double sway_deg = 0.7;         // hand sway amplitude (about the forward axis, half the step frequency)
  Eigen::Vector3d forward_in_camera = Eigen::Vector3d(0, -1, 0);  // as PdrOptions::forward_in_camera
  // Sensor errors (camera frame).
  Eigen::Vector3d gyro_bias_dps =
      Eigen::Vector3d(0.05, -0.04, 0.2);  // deg/s (a consumer MEMS gyro after factory calibration)
  double gyro_noise_dps = 0.1;            // deg/s, 1σ per sample
  Eigen::Vector3d accel_bias_mps2 = Eigen::Vector3d(0.03, -0.02, 0.05);  // m/s²
  double accel_noise_mps2 = 0.05;                                        // m/s², 1σ per sample
  double gravity_mps2 = 9.80665;
  std::uint32_t seed = 1;
  void check() const;  // throws std::invalid_argument
};

struct SynthWalkPose {
  Eigen::Isometry3d building_from_camera = Eigen::Isometry3d::Identity();
  double heading_deg = 0;  // camera heading (upview.h): the level x axis, counter-clockwise from +x
};

struct SynthWalk {
  std::vector<ImuSample> samples;      // measured: bias and noise added
  std::vector<double> step_times_s;    // mid-step (the vertical-acceleration peaks)
  std::vector<double> step_lengths_m;  // true
  double distance_m = 0;               // walked, along the route
  double duration_s = 0;
  double initial_heading_deg = 0;  // true camera heading at t = 0
  // Exact pose at time t (0 … duration_s).
  SynthWalkPose pose_at(double t) const;

  struct Segment {  // internal timeline: still / turn / walk
    enum Kind { Still, Turn, Walk } kind = Still;
    double t0 = 0, t1 = 0;
    Eigen::Vector2d from = Eigen::Vector2d::Zero(), to = Eigen::Vector2d::Zero();
    double walk0_deg = 0, walk1_deg = 0;  // walking direction at the start / end
    int steps = 0;
    double accel_amplitude = 0;  // A of the bounce (m/s²)
  };
  std::vector<Segment> segments;
  SynthWalkOptions options;
};

// route_in_building: at least two distinct points (x, y), walked in order. Throws std::invalid_argument.
SynthWalk synthesize_walk(const std::vector<Eigen::Vector2d>& route_in_building, const SynthWalkOptions& options = {});

}  // namespace bimloc::survey
