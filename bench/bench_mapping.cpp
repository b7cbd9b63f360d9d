// bench_mapping: ToF mapping along a simulated walk through the sample floor (survey::walk_poses:
// room to room through doors and the corridor, 1 m/s, turning at 90°/s at the waypoints, 30 Hz;
// SR4000). Prints, for odometry alone (from the true first pose) and anchored to the model
// (mapping::MapWalk): the drift as a fraction of the distance walked, the per-frame error (median,
// p95, max; also over the frames the walk calls ok), the map's RMS deviation from the model
// surfaces, and the time per frame of odometry + map update (median, p95) beside the tracker's in the
// same run.
//
// bench_mapping [--frames N] [--step K] [--noise gaussian|full] [--odometry-only] [--start]
//               [--without TERM]... [--unfiltered] [--keyframe M DEG] [--min-overlap F] [--json]
//   --frames N: the first N frames of the walk (default: all); --step K: every K-th pose;
//   --noise: full (default: the simulator's default noise, the frames then through `bimloc filter
//   --unwrap` as a user would; --unfiltered: raw) or gaussian (exact ranges + 5 mm);
//   --without TERM: full noise without shot, multipath, wrapping, wiggling or fixed-pattern;
//   --start: the walk starts from a pose 10 cm and 2° off the truth (without: from the model alone);
//   --keyframe M DEG, --min-overlap F: the odometry's keyframe rules (OdometryOptions).
#include <nlohmann/json.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <iostream>
#include <string>
#include <vector>

#include "bimloc/mapping/compare.h"
#include "bimloc/mapping/walk.h"
#include "bimloc/registration/evaluation/synthetic_frames.h"

using namespace bimloc;

namespace {

double percentile(std::vector<double> v, double q) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, static_cast<std::size_t>(q * static_cast<double>(v.size())))];
}

}  // namespace

int main(int argc, char** argv) {
  std::size_t max_frames = 0, step = 1;
  std::string noise = "full";
  bool as_json = false, anchored = true, with_start = false;
  std::vector<std::string> without;  // full noise without these terms
  mapping::OdometryOptions odometry_options;
  bool filtered = true;  // full noise: the frames through `bimloc filter --unwrap` first
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--frames" && i + 1 < argc)
      max_frames = std::stoul(argv[++i]);
    else if (a == "--step" && i + 1 < argc)
      step = std::max(1ul, std::stoul(argv[++i]));
    else if (a == "--noise" && i + 1 < argc)
      noise = argv[++i];
    else if (a == "--json")
      as_json = true;
    else if (a == "--odometry-only")
      anchored = false;
    else if (a == "--start")
      with_start = true;
    else if (a == "--keyframe" && i + 2 < argc) {
      odometry_options.keyframe_translation_m = std::stod(argv[++i]);
      odometry_options.keyframe_rotation_deg = std::stod(argv[++i]);
    } else if (a == "--min-overlap" && i + 1 < argc) {
      odometry_options.min_overlap = std::stod(argv[++i]);
    } else if (a == "--unfiltered")
      filtered = false;
    else if (a == "--without" && i + 1 < argc)
      without.push_back(argv[++i]);
    else {
      std::cerr << "usage: bench_mapping [--frames N] [--step K] [--noise gaussian|full] [--odometry-only] [--start] "
                   "[--without TERM]... [--unfiltered] [--keyframe M DEG] [--min-overlap F] [--json]\n";
      return 2;
    }
  }
  const std::string data = BIMLOC_DATA_DIR;
  const model::Building& b = registration::synthetic::office(data);
  const registration::LocationMap map = registration::build_location_map(b);
  registration::synthetic::Simulator sim(
      b, data,
      noise == "gaussian" ? registration::synthetic::FrameNoise::gaussian : registration::synthetic::FrameNoise::full);
  if (noise == "gaussian") filtered = false;
  for (const std::string& t : without) {
    if (t == "shot")
      sim.noise.shot_noise = false;
    else if (t == "multipath")
      sim.noise.multipath = false;
    else if (t == "wrapping")
      sim.noise.wrapping = false;
    else if (t == "wiggling")
      sim.noise.wiggling = false;
    else if (t == "fixed-pattern")
      sim.noise.fixed_pattern = false;
    else {
      std::cerr << "--without: shot, multipath, wrapping, wiggling or fixed-pattern\n";
      return 2;
    }
  }
  std::vector<survey::StampedPose> walk;
  survey::WalkOptions wo;
  wo.turn_rate_deg_s = 90;  // a person turning, not a jump of the yaw
  const std::vector<survey::StampedPose> all = survey::walk_poses(b, wo);
  for (std::size_t i = 0; i < all.size(); i += step) walk.push_back(all[i]);
  if (max_frames > 0 && walk.size() > max_frames) walk.resize(max_frames);
  const int w = sim.sensor.camera.width, h = sim.sensor.camera.height;

  mapping::Odometry odometry(odometry_options);
  // The tracker knows the sensor, as `bimloc locate --sensor` does: its non-ambiguity range and the
  // multipath the model predicts.
  mapping::MapWalkOptions mo;
  mo.odometry = odometry_options;
  mo.tracking.locate = registration::synthetic::sensor_locate_options(b, sim);
  mapping::MapWalk mapper(map, mo);
  if (with_start) {
    // The start as a user gives it: 10 cm and 2° off the truth.
    Eigen::Isometry3d s = walk.front().building_from_sensor;
    s.translation() += Eigen::Vector3d(0.08, -0.06, 0.0);
    s.linear() = Eigen::AngleAxisd(core::rad_from_deg(2.0), Eigen::Vector3d::UnitZ()).toRotationMatrix() * s.linear();
    mapper.start(s);
  }
  double walked = 0, max_drift = 0;
  std::vector<double> odo_ms, odo_map_ms, fix_ms, anchored_err, ok_err;
  int degenerate = 0, odo_failed = 0, fixes = 0;
  Eigen::Isometry3d odom_start = walk.front().building_from_sensor;
  Eigen::Isometry3d last_odo;
  for (std::size_t i = 0; i < walk.size(); ++i) {
    const Eigen::Isometry3d& truth = walk[i].building_from_sensor;
    if (i > 0) walked += (truth.translation() - walk[i - 1].building_from_sensor.translation()).norm();
    const std::vector<Eigen::Vector3f> pts =
        filtered ? sim.unwrapped_frame(truth, 1000 + i) : sim.frame(truth, 1000 + i);
    const auto t0 = std::chrono::steady_clock::now();
    const mapping::OdometryStep s = odometry.step(pts);
    odo_ms.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
    degenerate += s.degenerate, odo_failed += s.status == core::Status::failed;
    last_odo = odom_start * s.odom_from_sensor;
    max_drift = std::max(max_drift, registration::translation_error_m(last_odo, truth));
    if (!anchored) continue;
    const mapping::WalkFrame& f = mapper.add(pts, w, h, walk[i].timestamp);
    odo_map_ms.push_back(f.odometry_map_ms);
    fix_ms.push_back(f.fix_ms);
    fixes += f.fix_taken;
  }
  mapper.finish();
  int ok = 0, placed = 0;
  double worst = 0;
  for (std::size_t i = 0; i < mapper.frames().size(); ++i) {
    const mapping::WalkFrame& f = mapper.frames()[i];
    if (f.status == core::Status::failed) continue;
    ++placed;
    ok += f.status == core::Status::ok;
    const double e = registration::translation_error_m(f.building_from_sensor, walk[i].building_from_sensor);
    anchored_err.push_back(e);
    worst = std::max(worst, e);
    if (f.status == core::Status::ok) ok_err.push_back(e);
  }
  const double end_drift = registration::translation_error_m(last_odo, walk.back().building_from_sensor);
  const double end_drift_deg = registration::rotation_error_deg(last_odo, walk.back().building_from_sensor);
  // The map against the model: voxels seen at least twice.
  std::vector<Eigen::Vector3f> cloud;
  for (const mapping::MapVoxel& v : mapper.map().voxels(2)) cloud.push_back(v.mean.cast<float>());
  const mapping::CompareResult c = mapping::compare_to_model(b, cloud);
  double ss = 0;
  std::size_t n = 0;
  for (float d : c.deviation_m)
    if (d == d) ss += static_cast<double>(d) * d, ++n;
  const double rms = n ? std::sqrt(ss / static_cast<double>(n)) : 0;

  if (as_json) {
    nlohmann::json j = {
        {"frames", walk.size()},
        {"walked_m", walked},
        {"noise", noise},
        {"odometry",
         {{"end_drift_m", end_drift},
          {"end_drift_percent", 100 * end_drift / walked},
          {"end_drift_deg", end_drift_deg},
          {"max_drift_m", max_drift},
          {"degenerate", degenerate},
          {"failed", odo_failed},
          {"keyframes", odometry.keyframes()},
          {"ms_median", percentile(odo_ms, 0.5)},
          {"ms_p95", percentile(odo_ms, 0.95)}}},
        {"anchored",
         {{"placed", placed},
          {"ok", ok},
          {"fixes", fixes},
          {"error_m_median", percentile(anchored_err, 0.5)},
          {"error_m_p95", percentile(anchored_err, 0.95)},
          {"error_m_max", worst},
          {"ok_error_m_p95", percentile(ok_err, 0.95)},
          {"ok_error_m_max", ok_err.empty() ? 0.0 : *std::max_element(ok_err.begin(), ok_err.end())},
          {"odometry_map_ms_median", percentile(odo_map_ms, 0.5)},
          {"odometry_map_ms_p95", percentile(odo_map_ms, 0.95)},
          {"tracker_ms_median", percentile(fix_ms, 0.5)},
          {"tracker_ms_p95", percentile(fix_ms, 0.95)}}},
        {"map", {{"voxels", mapper.map().size()}, {"rms_m", rms}, {"matched", n}, {"points", cloud.size()}}}};
    std::cout << j.dump(2) << "\n";
    return 0;
  }
  std::printf("walk: %zu frames, %.1f m, SR4000 %s noise\n", walk.size(), walked, noise.c_str());
  std::printf(
      "odometry alone: end drift %.3f m = %.2f %% of the distance, %.2f deg; max %.3f m; %d degenerate, %d failed, "
      "%zu keyframes; %.2f ms median, %.2f ms p95 per frame\n",
      end_drift, 100 * end_drift / walked, end_drift_deg, max_drift, degenerate, odo_failed, odometry.keyframes(),
      percentile(odo_ms, 0.5), percentile(odo_ms, 0.95));
  std::printf("anchored: %d placed, %d ok, %d fixes taken; error median %.4f m, p95 %.4f m, max %.4f m\n", placed, ok,
              fixes, percentile(anchored_err, 0.5), percentile(anchored_err, 0.95), worst);
  std::printf("anchored, ok frames only: error median %.4f m, p95 %.4f m, max %.4f m\n", percentile(ok_err, 0.5),
              percentile(ok_err, 0.95), ok_err.empty() ? 0.0 : *std::max_element(ok_err.begin(), ok_err.end()));
  std::printf(
      "time per frame: odometry + map update %.2f ms median, %.2f ms p95; tracker %.2f ms median, %.2f ms p95\n",
      percentile(odo_map_ms, 0.5), percentile(odo_map_ms, 0.95), percentile(fix_ms, 0.5), percentile(fix_ms, 0.95));
  std::printf("map: %zu voxels (5 cm), %zu seen twice or more, RMS %.4f m from the model over %zu matched\n",
              mapper.map().size(), cloud.size(), rms, n);
  return 0;
}
