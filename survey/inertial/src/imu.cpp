// IMU CSV and pedestrian dead reckoning (see imu.h for the method and the axes).
#include "bimloc/survey/inertial/imu.h"

#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <stdexcept>

#include "bimloc/core/angles.h"
#include "bimloc/core/atomic_file.h"
#include "bimloc/core/text.h"

namespace bimloc::survey {

using Eigen::Vector2d;
using Eigen::Vector3d;

namespace {

constexpr const char* kColumns[] = {"t", "ax", "ay", "az", "gx", "gy", "gz"};

std::string trim(std::string_view s) { return std::string(core::trim(s)); }

}  // namespace

std::vector<ImuSample> parse_imu_csv(std::istream& in, const std::string& name) {
  std::vector<ImuSample> out;
  std::string line;
  int line_no = 0;
  bool header = false;
  while (core::next_line(in, line, line_no)) {
    const std::string t = trim(line);
    if (t.empty() || t[0] == '#') continue;
    if (!header) {  // the first non-comment line names the columns: t,ax,ay,az,gx,gy,gz
      header = true;
      double first = 0;
      if (core::parse_number(trim(t.substr(0, t.find(','))), first, core::NonFinite::allow))
        throw std::runtime_error(name + ":" + std::to_string(line_no) +
                                 ": expected the header line 't,ax,ay,az,gx,gy,gz' before the samples");
      continue;
    }
    std::vector<std::string> fields;
    std::stringstream ss(t);
    std::string f;
    while (std::getline(ss, f, ',')) fields.push_back(trim(f));
    if (!t.empty() && t.back() == ',') fields.emplace_back();
    const std::string where = name + ":" + std::to_string(line_no) + ": ";
    if (fields.size() != 7)
      throw std::runtime_error(where + "expected 7 columns t,ax,ay,az,gx,gy,gz, found " +
                               std::to_string(fields.size()));
    double v[7];
    for (int i = 0; i < 7; ++i) {
      const std::string& s = fields[static_cast<std::size_t>(i)];
      if (!core::parse_number(s, v[i], core::NonFinite::allow))
        throw std::runtime_error(where + "column " + kColumns[i] + ": '" + s + "' is not a number");
      if (!std::isfinite(v[i]))
        throw std::runtime_error(where + "column " + kColumns[i] + ": '" + s + "' is not finite");
    }
    // Beyond what a body-worn IMU measures (±16 g, ±2000°/s are the largest consumer ranges).
    for (int i = 1; i < 7; ++i) {
      const double limit = i < 4 ? 1000.0 : 100.0;
      if (std::abs(v[i]) > limit)
        throw std::runtime_error(
            where + "column " + kColumns[i] + ": " + fields[static_cast<std::size_t>(i)] +
            (i < 4 ? " m/s² is beyond any IMU's range (1000)" : " rad/s is beyond any IMU's range (100)"));
    }
    if (!out.empty() && !(v[0] > out.back().time_s)) {
      char buf[160];
      std::snprintf(buf, sizeof buf, "time %.9g s is not after the previous sample's %.9g s (times must increase)",
                    v[0], out.back().time_s);
      throw std::runtime_error(where + buf);
    }
    ImuSample s;
    s.time_s = v[0];
    s.accel_in_camera = Vector3d(v[1], v[2], v[3]);
    s.gyro_in_camera = Vector3d(v[4], v[5], v[6]);
    out.push_back(s);
  }
  if (out.size() < 2)
    throw std::runtime_error(name + ": fewer than 2 IMU samples (expected a header t,ax,ay,az,gx,gy,gz and rows)");
  return out;
}

std::vector<ImuSample> read_imu_csv(const std::string& path) {
  core::require_regular_file(path);
  std::ifstream in(path);
  if (!in) throw std::runtime_error(path + ": cannot open the IMU file");
  return parse_imu_csv(in, path);
}

std::string format_imu_csv(const std::vector<ImuSample>& samples) {
  std::string out = "t,ax,ay,az,gx,gy,gz\n";
  char buf[256];
  for (const ImuSample& s : samples) {
    std::snprintf(buf, sizeof buf, "%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g\n", s.time_s, s.accel_in_camera.x(),
                  s.accel_in_camera.y(), s.accel_in_camera.z(), s.gyro_in_camera.x(), s.gyro_in_camera.y(),
                  s.gyro_in_camera.z());
    out += buf;
  }
  return out;
}

void PdrOptions::check() const {
  if (!(gravity_tau_s > 0)) throw std::invalid_argument("PdrOptions: gravity_tau_s must be > 0");
  if (!(initial_still_s >= 0)) throw std::invalid_argument("PdrOptions: initial_still_s must be >= 0");
  if (!std::isfinite(initial_heading_deg))
    throw std::invalid_argument("PdrOptions: initial_heading_deg must be finite");
  if (!(forward_in_camera.head<2>().norm() > 1e-6))
    throw std::invalid_argument("PdrOptions: forward_in_camera needs an x or y component");
  if (!(step_smoothing_s >= 0)) throw std::invalid_argument("PdrOptions: step_smoothing_s must be >= 0");
  if (!(step_peak_mps2 > step_valley_mps2))
    throw std::invalid_argument("PdrOptions: need step_valley_mps2 < step_peak_mps2");
  if (!(min_step_interval_s > 0 && max_step_interval_s > min_step_interval_s))
    throw std::invalid_argument("PdrOptions: need 0 < min_step_interval_s < max_step_interval_s");
  if (!(weinberg_k > 0)) throw std::invalid_argument("PdrOptions: weinberg_k must be > 0");
  if (!(fixed_step_m > 0)) throw std::invalid_argument("PdrOptions: fixed_step_m must be > 0");
}

PdrResult dead_reckon(const std::vector<ImuSample>& samples, const std::vector<double>& frame_times,
                      const PdrOptions& o) {
  o.check();
  PdrResult r;
  const std::size_t n = samples.size();
  if (n < 2) {
    r.reason = "fewer than 2 IMU samples";
    return r;
  }
  for (std::size_t i = 1; i < n; ++i)
    if (!(samples[i].time_s > samples[i - 1].time_s)) {
      r.reason = "IMU sample " + std::to_string(i) + ": time not after the previous one";
      return r;
    }
  const double t0 = samples.front().time_s, t1 = samples.back().time_s;
  for (std::size_t k = 0; k < frame_times.size(); ++k) {
    if (frame_times[k] < t0 - 1e-9 || frame_times[k] > t1 + 1e-9) {
      char buf[200];
      std::snprintf(buf, sizeof buf, "frame %zu at t %.6g s lies outside the IMU samples [%.6g, %.6g] s", k,
                    frame_times[k], t0, t1);
      r.reason = buf;
      return r;
    }
    if (k > 0 && frame_times[k] < frame_times[k - 1]) {
      r.reason = "frame " + std::to_string(k) + ": time before the previous frame's";
      return r;
    }
  }

  // Gravity and |g| from the initial span (at least one sample).
  Vector3d mean = Vector3d::Zero();
  double mean_norm = 0;
  int m = 0;
  for (const ImuSample& s : samples) {
    if (m > 0 && s.time_s > t0 + o.initial_still_s) break;
    mean += s.accel_in_camera;
    mean_norm += s.accel_in_camera.norm();
    ++m;
  }
  mean /= m;
  r.gravity_norm_mps2 = mean_norm / m;
  if (!(mean.norm() > 1.0)) {
    r.reason = "the accelerometer reads no gravity over the first samples (|a| < 1 m/s²): not specific force in m/s²?";
    return r;
  }

  // Attitude and heading per sample.
  std::vector<Vector3d> gravity(n);  // unit, towards the floor
  std::vector<double> heading(n);    // rad
  std::vector<double> vertical(n);   // m/s², along up, g removed
  Vector3d g = -mean.normalized();
  double psi = core::rad_from_deg(o.initial_heading_deg);
  for (std::size_t i = 0; i < n; ++i) {
    if (i > 0) {
      const double dt = samples[i].time_s - samples[i - 1].time_s;
      const Vector3d w = 0.5 * (samples[i].gyro_in_camera + samples[i - 1].gyro_in_camera);  // trapezoid
      const Vector3d g_prev = g;
      // A vector fixed in the world turns by −ω·dt in the body frame.
      if (w.norm() * dt > 1e-12) g = Eigen::AngleAxisd(-w.norm() * dt, w.normalized()) * g;
      const Vector3d f = samples[i].accel_in_camera;
      // The accelerometer pulls towards its direction; during strong accelerations (> 50 % off |g|) it is not trusted.
      if (std::abs(f.norm() - r.gravity_norm_mps2) < 0.5 * r.gravity_norm_mps2) {
        const double alpha = dt / (o.gravity_tau_s + dt);
        g = (g + alpha * (-f.normalized() - g)).normalized();
      }
      psi += w.dot(-(g + g_prev).normalized()) * dt;  // dψ/dt = ω · up (mid-interval up)
    }
    gravity[i] = g;
    heading[i] = psi;
    vertical[i] = samples[i].accel_in_camera.dot(-g) - r.gravity_norm_mps2;
  }

  // Centred moving average over step_smoothing_s (prefix sums; time-based half-window).
  std::vector<double> smooth(n);
  {
    std::vector<double> prefix(n + 1, 0.0);
    for (std::size_t i = 0; i < n; ++i) prefix[i + 1] = prefix[i] + vertical[i];
    std::size_t a = 0, b = 0;
    const double half = 0.5 * o.step_smoothing_s;
    for (std::size_t i = 0; i < n; ++i) {
      while (samples[a].time_s < samples[i].time_s - half) ++a;
      if (b < i) b = i;
      while (b + 1 < n && samples[b + 1].time_s <= samples[i].time_s + half) ++b;
      smooth[i] = (prefix[b + 1] - prefix[a]) / static_cast<double>(b + 1 - a);
    }
  }

  // Step peaks: above step_peak, the maximum of the excursion, a valley below step_valley between
  // two peaks, at least min_step_interval apart.
  const double fwd_deg = core::deg_from_rad(std::atan2(o.forward_in_camera.y(), o.forward_in_camera.x()));
  bool armed = true, in_peak = false;
  std::size_t peak_i = 0;
  double min_since = 0;  // lowest smoothed value since the last peak (a_min)
  double last_peak_t = -1e300;
  for (std::size_t i = 0; i < n; ++i) {
    const double a = smooth[i];
    if (in_peak) {
      if (a > smooth[peak_i]) peak_i = i;
      if (a < o.step_peak_mps2) {
        in_peak = false;
        const double tp = samples[peak_i].time_s;
        if (tp - last_peak_t >= o.min_step_interval_s) {
          // a_min: the valley before this peak (within one long step).
          double a_min = min_since;
          if (tp - last_peak_t > o.max_step_interval_s) {
            a_min = 0;
            for (std::size_t j = peak_i; j > 0 && samples[j].time_s > tp - o.max_step_interval_s; --j)
              a_min = std::min(a_min, smooth[j]);
          }
          PdrStep s;
          s.time_s = tp;
          s.accel_range_mps2 = smooth[peak_i] - a_min;
          s.length_m = o.step_model == StepModel::Weinberg
                           ? o.weinberg_k * std::pow(std::max(0.0, s.accel_range_mps2), 0.25)  // Weinberg 2002
                           : o.fixed_step_m;
          s.walk_heading_deg = core::deg_from_rad(heading[peak_i]) + fwd_deg;
          r.steps.push_back(s);
          r.distance_m += s.length_m;
          last_peak_t = tp;
          armed = false;
          min_since = 0;
        }
      }
      continue;
    }
    min_since = std::min(min_since, a);
    if (a < o.step_valley_mps2) armed = true;
    if (armed && a > o.step_peak_mps2) {
      in_peak = true;
      peak_i = i;
    }
  }

  // Each step spread over [midpoint with the previous peak, midpoint with the next]; at the ends of a
  // bout, over the neighbouring half-interval.
  const std::size_t ns = r.steps.size();
  std::vector<double> begin(ns), end(ns);
  const double typical = 0.5 * (o.min_step_interval_s + o.max_step_interval_s);
  for (std::size_t j = 0; j < ns; ++j) {
    const double t = r.steps[j].time_s;
    const bool has_prev = j > 0 && t - r.steps[j - 1].time_s <= o.max_step_interval_s;
    const bool has_next = j + 1 < ns && r.steps[j + 1].time_s - t <= o.max_step_interval_s;
    const double before = has_prev ? t - r.steps[j - 1].time_s : (has_next ? r.steps[j + 1].time_s - t : typical);
    const double after = has_next ? r.steps[j + 1].time_s - t : before;
    begin[j] = t - 0.5 * before;
    end[j] = t + 0.5 * after;
  }
  auto position = [&](double t) {
    Vector2d p = Vector2d::Zero();
    for (std::size_t j = 0; j < ns; ++j) {
      const double share = std::clamp((t - begin[j]) / (end[j] - begin[j]), 0.0, 1.0);
      if (share <= 0) continue;
      const double a = core::rad_from_deg(r.steps[j].walk_heading_deg);
      p += share * r.steps[j].length_m * Vector2d(std::cos(a), std::sin(a));
    }
    return p;
  };

  Vector2d previous = Vector2d::Zero();
  std::size_t i = 0, step_j = 0;
  for (std::size_t k = 0; k < frame_times.size(); ++k) {
    const double t = frame_times[k];
    while (i + 1 < n && samples[i + 1].time_s <= t) ++i;
    PdrFrame f;
    f.time_s = t;
    // Between samples i and i+1: linear in heading, normalised linear in gravity.
    if (i + 1 < n && t > samples[i].time_s) {
      const double u = (t - samples[i].time_s) / (samples[i + 1].time_s - samples[i].time_s);
      f.heading_deg = core::deg_from_rad(((1 - u) * heading[i] + u * heading[i + 1]));
      f.gravity_in_camera = ((1 - u) * gravity[i] + u * gravity[i + 1]).normalized();
    } else {
      f.heading_deg = core::deg_from_rad(heading[i]);
      f.gravity_in_camera = gravity[i];
    }
    const Vector2d p = position(t);
    f.displacement_in_building = k == 0 ? Vector2d::Zero() : Vector2d(p - previous);
    previous = p;
    int steps = 0;
    while (step_j < ns && r.steps[step_j].time_s <= t) ++step_j, ++steps;
    f.steps = k == 0 ? 0 : steps;
    r.frames.push_back(f);
  }
  r.status = core::Status::ok;
  return r;
}

}  // namespace bimloc::survey
