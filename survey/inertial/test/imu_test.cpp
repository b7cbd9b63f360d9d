// IMU CSV and pedestrian dead reckoning against synthetic walks whose ground truth is analytic
// (imu_synth.h).
#include "bimloc/survey/inertial/imu.h"

#include <Eigen/Geometry>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <sstream>

#include "bimloc/core/angles.h"
#include "bimloc/core/camera.h"
#include "bimloc/survey/inertial/imu_synth.h"

#include "walk_fixtures.h"

namespace bimloc::survey {
namespace {

using Eigen::Vector2d;
using Eigen::Vector3d;

std::string parse_error(const std::string& text) {
  std::istringstream in(text);
  try {
    parse_imu_csv(in, "imu.csv");
  } catch (const std::runtime_error& e) {
    return e.what();
  }
  return "(no error)";
}

TEST(ImuCsv, ReadsSamplesAndNamesTheBadLine) {
  std::istringstream in(
      "t,ax,ay,az,gx,gy,gz\n# comment\n0.00,0.1,-0.2,9.81,0.001,0,-0.002\n\n0.01, 0.2,-0.1,9.80,0,0.003,0\n");
  const std::vector<ImuSample> s = parse_imu_csv(in, "imu.csv");
  ASSERT_EQ(s.size(), 2u);
  EXPECT_DOUBLE_EQ(s[0].time_s, 0.0);
  EXPECT_DOUBLE_EQ(s[0].accel_in_camera.z(), 9.81);
  EXPECT_DOUBLE_EQ(s[0].gyro_in_camera.z(), -0.002);
  EXPECT_DOUBLE_EQ(s[1].accel_in_camera.x(), 0.2);
  EXPECT_DOUBLE_EQ(s[1].gyro_in_camera.y(), 0.003);

  const std::string head = "t,ax,ay,az,gx,gy,gz\n0,0,0,9.8,0,0,0\n";
  EXPECT_NE(parse_error(head + "0.01,0,0,9.8,0,0\n").find("imu.csv:3: expected 7 columns"), std::string::npos);
  EXPECT_NE(parse_error(head + "0.01,0,0,9.8,0,0,0,1\n").find("imu.csv:3: expected 7 columns"), std::string::npos);
  EXPECT_NE(parse_error(head + "0.01,0,nan,9.8,0,0,0\n").find("imu.csv:3: column ay: 'nan' is not finite"),
            std::string::npos);
  EXPECT_NE(parse_error(head + "0.01,0,0,9.8,x,0,0\n").find("imu.csv:3: column gx: 'x' is not a number"),
            std::string::npos);
  EXPECT_NE(parse_error(head + "0.01,0,0,9.8,0,0,0\n0.01,0,0,9.8,0,0,0\n").find("imu.csv:4: time 0.01 s is not after"),
            std::string::npos);
  EXPECT_NE(parse_error(head + "-1,0,0,9.8,0,0,0\n").find("imu.csv:3: time -1 s"), std::string::npos);
  EXPECT_NE(parse_error("t,ax,ay,az,gx,gy,gz\n").find("imu.csv: fewer than 2"), std::string::npos);
  try {
    read_imu_csv("/nonexistent/imu.csv");
    FAIL();
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/imu.csv"), std::string::npos);
  }
}

// Noise-free, level phone: at rest the accelerometer reads +g along z (up), the gyro nothing; turning
// in place at 90°/s the gyro reads 90°/s about z (by hand from the route: a left turn is +z).
TEST(ImuSynth, StillAndTurningReadWhatAPhoneReads) {
  SynthWalkOptions o;
  o.hold_tilt_deg = o.sway_deg = 0;
  o.gyro_bias_dps.setZero();
  o.accel_bias_mps2.setZero();
  o.gyro_noise_dps = o.accel_noise_mps2 = 0;
  const SynthWalk w = synthesize_walk({{0, 0}, {3.5, 0}, {3.5, 3.5}}, o);  // east, then a left turn to north
  const ImuSample& rest = w.samples[50];                                   // 0.5 s: still
  EXPECT_NEAR((rest.accel_in_camera - Vector3d(0, 0, 9.80665)).norm(), 0, 1e-9);
  EXPECT_NEAR(rest.gyro_in_camera.norm(), 0, 1e-9);
  // Five steps of 0.7 m at 1.8 Hz after 1 s still: the turn spans 1 + 5/1.8 … + 1 s.
  const double turn_start = 1.0 + 5 / 1.8;
  const ImuSample& turning = w.samples[static_cast<std::size_t>(std::ceil((turn_start + 0.5) * 100))];
  EXPECT_NEAR(turning.gyro_in_camera.z(), M_PI / 2, 1e-6);
  EXPECT_NEAR(turning.gyro_in_camera.head<2>().norm(), 0, 1e-6);
  EXPECT_EQ(w.step_times_s.size(), 10u);
  EXPECT_NEAR(w.distance_m, 7.0, 1e-12);
  // Forward = the phone's top edge (camera −y): walking east, the camera x axis points north.
  EXPECT_NEAR(w.initial_heading_deg, 90, 1e-9);
}

TEST(Pdr, CountsEveryStepAndMeasuresTheDistance) {
  SynthWalkOptions so;
  so.seed = 5;
  const SynthWalk w = synthesize_walk({{0, 0}, {21, 0}}, so);  // 30 steps of 0.7 m
  ASSERT_EQ(w.step_times_s.size(), 30u);
  PdrOptions po;
  po.initial_heading_deg = w.initial_heading_deg;
  po.weinberg_k = so.weinberg_k;
  const std::vector<double> times = frame_times(w, 0.5);
  const PdrResult r = dead_reckon(w.samples, times, po);
  ASSERT_EQ(r.status, core::Status::ok) << r.reason;
  ASSERT_EQ(r.steps.size(), 30u);
  for (std::size_t j = 0; j < r.steps.size(); ++j) EXPECT_NEAR(r.steps[j].time_s, w.step_times_s[j], 0.05) << j;
  // Weinberg with the walker's own k: 0.7 m per step up to the smoothing and noise.
  EXPECT_NEAR(r.distance_m, 21.0, 0.02 * 21.0);
  int counted = 0;
  for (const PdrFrame& f : r.frames) counted += f.steps;
  EXPECT_EQ(counted, 30);
  // The heading drifts by the vertical gyro bias × time (phone within 3° of level).
  const double expected_drift = so.gyro_bias_dps.z() * times.back();
  const double truth = w.pose_at(times.back()).heading_deg;
  EXPECT_NEAR(std::remainder(r.frames.back().heading_deg - truth - expected_drift, 360.0), 0, 0.5);
  // Gravity to better than 0.5° (accelerometer bias 0.036 m/s² across = 0.2°) at every frame.
  for (const PdrFrame& f : r.frames) {
    const Vector3d g = w.pose_at(f.time_s).building_from_camera.linear().transpose() * Vector3d(0, 0, -1);
    EXPECT_LT(core::deg_from_rad(std::acos(std::clamp(g.dot(f.gravity_in_camera), -1.0, 1.0))), 0.5) << f.time_s;
  }
  // End point: 21 m east.
  Vector2d end = Vector2d::Zero();
  for (const PdrFrame& f : r.frames) end += f.displacement_in_building;
  EXPECT_NEAR((end - Vector2d(21, 0)).norm(), 0, 0.05 * 21);
  // Fixed step length: exactly 30 × 0.7.
  po.step_model = StepModel::Fixed;
  po.fixed_step_m = 0.7;
  EXPECT_NEAR(dead_reckon(w.samples, times, po).distance_m, 21.0, 1e-9);
  // A frame outside the samples is a failed result, not a guess.
  EXPECT_EQ(dead_reckon(w.samples, {w.duration_s + 1}, po).status, core::Status::failed);
}

TEST(Pdr, OfficeRouteStepsAndDrift) {
  SynthWalkOptions so;
  so.seed = 9;
  const SynthWalk w = synthesize_walk(kOfficeRoute, so);
  PdrOptions po;
  po.initial_heading_deg = w.initial_heading_deg;
  po.weinberg_k = 1.03 * so.weinberg_k;  // calibrated 3 % long
  const PdrResult r = dead_reckon(w.samples, frame_times(w, 0.5), po);
  ASSERT_EQ(r.status, core::Status::ok) << r.reason;
  EXPECT_EQ(r.steps.size(), w.step_times_s.size());
  EXPECT_NEAR(r.distance_m / w.distance_m, 1.03, 0.015);
  const Dr d = dead_reckoned(w, r);
  std::printf("office route %.1f m, %zu steps (PDR %zu), PDR distance %.2f m, max drift %.1f %%\n", w.distance_m,
              w.step_times_s.size(), r.steps.size(), r.distance_m, 100 * d.max_drift);
  EXPECT_GT(d.max_drift, 0.02);
  EXPECT_LT(d.max_drift, 0.05);
}

}  // namespace
}  // namespace bimloc::survey
