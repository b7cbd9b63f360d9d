// Synthetic pedestrian walk with IMU samples (see imu_synth.h): the exact pose is analytic in time;
// the gyro is its angular rate (central difference of the attitude), the accelerometer its specific
// force R^T·(a − g), then bias and Gaussian noise are added.
#include "bimloc/survey/inertial/imu_synth.h"

#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <random>
#include <stdexcept>

#include "bimloc/core/angles.h"
#include "bimloc/core/gravity.h"

namespace bimloc::survey {

using Eigen::Matrix3d;
using Eigen::Vector2d;
using Eigen::Vector3d;

void SynthWalkOptions::check() const {
  if (!(rate_hz > 0 && step_frequency_hz > 0 && step_length_m > 0 && weinberg_k > 0))
    throw std::invalid_argument("SynthWalkOptions: rate_hz, step_frequency_hz, step_length_m, weinberg_k must be > 0");
  if (!(turn_rate_deg_s > 0)) throw std::invalid_argument("SynthWalkOptions: turn_rate_deg_s must be > 0");
  if (!(still_s >= 0 && gyro_noise_dps >= 0 && accel_noise_mps2 >= 0 && surge_mps2 >= 0))
    throw std::invalid_argument("SynthWalkOptions: still_s, noise and surge must be >= 0");
  if (!(forward_in_camera.head<2>().norm() > 1e-6))
    throw std::invalid_argument("SynthWalkOptions: forward_in_camera needs an x or y component");
}

namespace {

struct State {
  Vector3d position = Vector3d::Zero();
  Vector3d accel = Vector3d::Zero();  // building frame, m/s²
  Matrix3d building_from_camera = Matrix3d::Identity();
};

State state_at(const SynthWalk& w, double t) {
  const SynthWalkOptions& o = w.options;
  const SynthWalk::Segment* seg = &w.segments.back();
  for (const SynthWalk::Segment& s : w.segments)
    if (t < s.t1) {
      seg = &s;
      break;
    }
  State st;
  double walk_deg = seg->walk0_deg;
  Vector2d xy = seg->from;
  double z = o.floor_z + o.phone_height_m;
  const double tau = std::clamp(t - seg->t0, 0.0, seg->t1 - seg->t0);
  if (seg->kind == SynthWalk::Segment::Turn) {
    walk_deg = seg->walk0_deg + (seg->walk1_deg - seg->walk0_deg) * tau / (seg->t1 - seg->t0);
  } else if (seg->kind == SynthWalk::Segment::Walk) {
    const double period = (seg->t1 - seg->t0) / seg->steps;
    const double omega = 2 * M_PI / period;
    const double len = (seg->to - seg->from).norm();
    const Vector2d dir = (seg->to - seg->from) / len;
    const double v = len / (seg->t1 - seg->t0);
    const double s = v * tau + (o.surge_mps2 / (omega * omega)) * std::sin(omega * tau);
    xy = seg->from + s * dir;
    z += (seg->accel_amplitude / (omega * omega)) * (std::cos(omega * tau) - 1);
    st.accel.head<2>() = -o.surge_mps2 * std::sin(omega * tau) * dir;
    st.accel.z() = -seg->accel_amplitude * std::cos(omega * tau);
  }
  st.position = Vector3d(xy.x(), xy.y(), z);
  const double fwd_deg = core::deg_from_rad(std::atan2(o.forward_in_camera.y(), o.forward_in_camera.x()));
  const double heading = core::rad_from_deg((walk_deg - fwd_deg));
  const double sway = core::rad_from_deg(o.sway_deg) * std::sin(M_PI * o.step_frequency_hz * t);
  st.building_from_camera = (Eigen::AngleAxisd(heading, Vector3d::UnitZ()) *
                             Eigen::AngleAxisd(core::rad_from_deg(o.hold_tilt_deg), Vector3d::UnitX()) *
                             Eigen::AngleAxisd(sway, Vector3d::UnitY()))
                                .toRotationMatrix();
  return st;
}

}  // namespace

SynthWalkPose SynthWalk::pose_at(double t) const {
  const State s = state_at(*this, t);
  SynthWalkPose p;
  p.building_from_camera.linear() = s.building_from_camera;
  p.building_from_camera.translation() = s.position;
  const Vector3d g = s.building_from_camera.transpose() * Vector3d(0, 0, -1);
  const Matrix3d rz = s.building_from_camera * core::level_from_camera(g).transpose();  // Rz(heading)
  p.heading_deg = core::deg_from_rad(std::atan2(rz(1, 0), rz(0, 0)));
  return p;
}

SynthWalk synthesize_walk(const std::vector<Vector2d>& route, const SynthWalkOptions& o) {
  o.check();
  if (route.size() < 2) throw std::invalid_argument("synthesize_walk: the route needs at least two points");
  SynthWalk w;
  w.options = o;
  const double period = 1.0 / o.step_frequency_hz;
  double t = 0;
  auto direction = [&](std::size_t k) {
    const Vector2d d = route[k + 1] - route[k];
    if (d.norm() < 1e-6)
      throw std::invalid_argument("synthesize_walk: route points " + std::to_string(k) + " and " +
                                  std::to_string(k + 1) + " coincide");
    return core::deg_from_rad(std::atan2(d.y(), d.x()));
  };
  double walk_deg = direction(0);
  SynthWalk::Segment still;
  still.kind = SynthWalk::Segment::Still;
  still.t0 = t;
  still.t1 = t += o.still_s;
  still.from = still.to = route[0];
  still.walk0_deg = still.walk1_deg = walk_deg;
  w.segments.push_back(still);
  for (std::size_t k = 0; k + 1 < route.size(); ++k) {
    const double target = direction(k);
    const double turn = std::remainder(target - walk_deg, 360.0);
    if (std::abs(turn) > 1e-9) {
      SynthWalk::Segment s;
      s.kind = SynthWalk::Segment::Turn;
      s.t0 = t;
      s.t1 = t += std::abs(turn) / o.turn_rate_deg_s;
      s.from = s.to = route[k];
      s.walk0_deg = walk_deg;
      s.walk1_deg = walk_deg + turn;
      w.segments.push_back(s);
    }
    walk_deg = target;
    SynthWalk::Segment s;
    s.kind = SynthWalk::Segment::Walk;
    const double len = (route[k + 1] - route[k]).norm();
    s.steps = std::max(1, static_cast<int>(std::lround(len / o.step_length_m)));
    const double step = len / s.steps;
    s.accel_amplitude = 0.5 * std::pow(step / o.weinberg_k, 4);  // Weinberg 2002 inverted: 2A = (L/k)^4
    s.t0 = t;
    s.t1 = t += s.steps * period;
    s.from = route[k];
    s.to = route[k + 1];
    s.walk0_deg = s.walk1_deg = walk_deg;
    for (int i = 0; i < s.steps; ++i) {
      w.step_times_s.push_back(s.t0 + (i + 0.5) * period);
      w.step_lengths_m.push_back(step);
    }
    w.distance_m += len;
    w.segments.push_back(s);
  }
  still.t0 = t;
  still.t1 = t += o.still_s;
  still.from = still.to = route.back();
  still.walk0_deg = still.walk1_deg = walk_deg;
  w.segments.push_back(still);
  w.duration_s = t;
  w.initial_heading_deg = w.pose_at(0).heading_deg;

  std::mt19937 rng(o.seed);
  std::normal_distribution<double> n01(0, 1);
  const Vector3d gyro_bias = o.gyro_bias_dps * core::rad_from_deg(1.0);
  const double gyro_sigma = core::rad_from_deg(o.gyro_noise_dps);
  const std::size_t count = static_cast<std::size_t>(std::floor(w.duration_s * o.rate_hz)) + 1;
  constexpr double h = 1e-4;  // s: central difference of the attitude
  for (std::size_t i = 0; i < count; ++i) {
    const double ti = static_cast<double>(i) / o.rate_hz;
    const State s = state_at(w, ti);
    const Matrix3d before = state_at(w, ti - h).building_from_camera, after = state_at(w, ti + h).building_from_camera;
    const Eigen::AngleAxisd rel(before.transpose() * after);  // camera(t−h) from camera(t+h): body-frame rate
    ImuSample m;
    m.time_s = ti;
    m.gyro_in_camera =
        rel.axis() * rel.angle() / (2 * h) + gyro_bias + gyro_sigma * Vector3d(n01(rng), n01(rng), n01(rng));
    m.accel_in_camera = s.building_from_camera.transpose() * (s.accel + Vector3d(0, 0, o.gravity_mps2)) +
                        o.accel_bias_mps2 + o.accel_noise_mps2 * Vector3d(n01(rng), n01(rng), n01(rng));
    w.samples.push_back(m);
  }
  return w;
}

}  // namespace bimloc::survey
