// The locate benchmark (bimloc bench locate, bench_locate): our global localisation (no initial guess) against
// PCL 1.13 NDT (from a perturbed guess: 0.2 m and 5° off the truth) on the same simulated frames in
// the sample floor, then a tracking walk. Fixed seeds. --set random (default): poses that see two
// non-parallel walls and the floor; --set corner: aimed at rooms' concave corners; --set nofloor: two
// walls and nothing horizontal, ours run twice (with a device's gravity, and from the walls alone).
// Frames: survey simulator (SR4000 176 x 144 unless --sensor names another preset) with its full default noise
// (multipath, phase wrapping, cyclic error, shot and fixed-pattern noise); --noise random: shot + fixed-pattern only;
// --noise gaussian: exact ranges + 5 mm Gaussian range noise.
// --basin: instead, the tracking basin: one tracking step from starts 0.3-1 m and 10-30° off the truth.
#include "bimloc/registration/evaluation/locate_benchmark.h"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <iostream>
#include <map>
#include <random>
#include <string>
#include <vector>

#include "bimloc/core/angles.h"
#include "bimloc/core/progress.h"
#include "bimloc/core/text.h"
#include "bimloc/core/timing.h"
#include "bimloc/model/sample.h"
#include "bimloc/registration/evaluation/synthetic_frames.h"
#include "bimloc/registration/locate.h"
#include "bimloc/registration/pcl_ndt.h"
#include "bimloc/registration/thesis.h"
#include "bimloc/survey/tof/poses.h"

using namespace bimloc;
using namespace bimloc::registration;
using core::Clock;
using core::ms_since;

namespace {

double percentile(std::vector<double> v, double p) {
  if (v.empty()) return std::nan("");
  std::sort(v.begin(), v.end());
  const double idx = p * (static_cast<double>(v.size()) - 1);
  const auto lo = static_cast<std::size_t>(std::floor(idx));
  const auto hi = std::min(v.size() - 1, lo + 1);
  return v[lo] + (v[hi] - v[lo]) * (idx - static_cast<double>(lo));
}

bool close_to(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b) {
  return translation_error_m(a, b) < 0.05 && rotation_error_deg(a, b) < 1.0;
}

// The same, not counting the translation along u (unit, building frame; zero: every direction): an
// answer that names a direction unobservable is judged on the other five degrees of freedom.
bool close_to_except(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b, const Eigen::Vector3d& u) {
  const Eigen::Vector3d d = a.translation() - b.translation();
  return (d - u * u.dot(d)).norm() < 0.05 && rotation_error_deg(a, b) < 1.0;
}

struct Stats {
  int frames = 0, success = 0, confident_wrong = 0, ok = 0, ambiguous = 0, failed = 0;
  int unobservable = 0;  // ambiguous answers that name a direction the frame does not fix
  std::vector<double> t_err, r_err, time;
  // One answer: success = ok within 5 cm / 1°, or ambiguous with such an alternative; errors of the
  // returned pose whatever its status.
  void add(Status status, const Eigen::Isometry3d& pose, const Eigen::Isometry3d& truth, double ms,
           const std::vector<Alternative>& alternatives = {},
           const Eigen::Vector3d& unobservable_direction = Eigen::Vector3d::Zero()) {
    frames += 1;
    time.push_back(ms);
    t_err.push_back(translation_error_m(pose, truth));
    r_err.push_back(rotation_error_deg(pose, truth));
    const bool right = close_to(pose, truth);
    bool among = false;
    for (const auto& a : alternatives)
      among = among || close_to_except(a.building_from_sensor, truth, unobservable_direction);
    unobservable += status == Status::ambiguous && !unobservable_direction.isZero();
    ok += status == Status::ok;
    ambiguous += status == Status::ambiguous;
    failed += status == Status::failed;
    success += (status == Status::ok && right) || (status == Status::ambiguous && among);
    confident_wrong += status == Status::ok && !right;
  }
  nlohmann::json json() const {
    return {{"frames", frames},
            {"success_rate", frames ? double(success) / frames : 0.0},
            {"confident_wrong_rate", frames ? double(confident_wrong) / frames : 0.0},
            {"ok", ok},
            {"ambiguous", ambiguous},
            {"failed", failed},
            {"unobservable_direction", unobservable},
            {"median_t_m", percentile(t_err, 0.5)},
            {"median_r_deg", percentile(r_err, 0.5)},
            {"p95_t_m", percentile(t_err, 0.95)},
            {"p95_r_deg", percentile(r_err, 0.95)},
            {"time_ms_median", percentile(time, 0.5)},
            {"time_ms_p95", percentile(time, 0.95)}};
  }
  void print(const char* name) const {
    std::fprintf(stderr,
                 "%-8s success %5.1f%% (%d/%d; ok %d, ambiguous %d%s, failed %d)  confident-wrong %4.1f%%  "
                 "t median %.4f m p95 %.4f m  r median %.3f deg p95 %.3f deg  time median %.1f ms p95 %.1f ms\n",
                 name, frames ? 100.0 * success / frames : 0.0, success, frames, ok, ambiguous,
                 unobservable ? (" [" + std::to_string(unobservable) + " with a direction unobservable]").c_str() : "",
                 failed, frames ? 100.0 * confident_wrong / frames : 0.0, percentile(t_err, 0.5),
                 percentile(t_err, 0.95), percentile(r_err, 0.5), percentile(r_err, 0.95), percentile(time, 0.5),
                 percentile(time, 0.95));
  }
};

}  // namespace

namespace bimloc::registration::evaluation {

int run_bench_locate(int argc, char** argv, const std::string& data_dir) {
  int frames = 40, walk_frames = 120;
  // The walker stands and turns at each waypoint at 90°/s, as a person carrying the camera does;
  // 0: the yaw jumps at once (no tracker follows an 86° turn between two frames).
  int turn_rate_deg_s = 90;
  std::vector<std::string> without;  // noise terms left out (--without)
  std::string sensor_name = "sr4000";
  bool as_json = false, no_multipath = false, compensate = true, corner_set = false, nofloor_set = false;
  synthetic::FrameNoise noise = synthetic::FrameNoise::full;
  int max_refined = LocateOptions{}.max_refined;
  bool run_thesis = true, run_fpfh = true, basin = false, verbose = false, quiet = false;
  std::uint64_t seed =
      2026;  // synthetic::random_cases: another seed, another frame set (a check against fitting to one)
  const char* usage =
      "usage: bimloc bench locate (or bench_locate) [--frames N] [--seed N] [--walk-frames N] [--turn-rate DEG_S] "
      "[--json] [--noise "
      "full|random|gaussian] "
      "[--set random|corner|nofloor] [--sensor sr4000|sr4000_15mhz|camcube|kinect2] [--no-multipath] "
      "[--without wiggling|wrapping|fixed-pattern|shot|supersampling] "
      "[--no-compensation] [--max-refined N] [--no-thesis] [--no-fpfh] [--basin] "
      "[--verbose] [--quiet]\n";
  // Counts are whole numbers in a range the benchmark can finish: a wrong one is a usage error.
  auto count = [&](int& i, const char* flag, int lo, int hi, int& out) {
    std::int64_t v = 0;
    if (i + 1 >= argc || !core::parse_number(argv[i + 1], v) || v < lo || v > hi) {
      std::fprintf(stderr, "bimloc bench locate: %s needs a whole number from %d to %d\n%s", flag, lo, hi, usage);
      return false;
    }
    out = static_cast<int>(v);
    ++i;
    return true;
  };
  for (int i = 1; i < argc; ++i) {
    bool ok = true;
    if (!std::strcmp(argv[i], "--frames")) {
      ok = count(i, "--frames", 1, 10000, frames);
    } else if (!std::strcmp(argv[i], "--walk-frames")) {
      ok = count(i, "--walk-frames", 0, 100000, walk_frames);
    } else if (!std::strcmp(argv[i], "--turn-rate")) {
      ok = count(i, "--turn-rate", 0, 3600, turn_rate_deg_s);
    } else if (!std::strcmp(argv[i], "--max-refined")) {
      ok = count(i, "--max-refined", 1, 1000, max_refined);
    } else if (!std::strcmp(argv[i], "--seed")) {
      ok = i + 1 < argc && core::parse_number(argv[i + 1], seed);
      if (!ok) std::fprintf(stderr, "bimloc bench locate: --seed needs a non-negative whole number\n%s", usage);
      ++i;
    } else if (!std::strcmp(argv[i], "--json")) {
      as_json = true;
    } else if (!std::strcmp(argv[i], "--noise")) {
      const std::string v = i + 1 < argc ? argv[i + 1] : "";
      ok = v == "full" || v == "random" || v == "gaussian";
      if (!ok)
        std::fprintf(stderr, "bimloc bench locate: --noise is full, random or gaussian\n%s", usage);
      else
        noise = v == "full"     ? synthetic::FrameNoise::full
                : v == "random" ? synthetic::FrameNoise::random_terms
                                : synthetic::FrameNoise::gaussian;
      ++i;
    } else if (!std::strcmp(argv[i], "--no-multipath")) {  // isolates multipath within the full noise
      no_multipath = true;
    } else if (!std::strcmp(argv[i], "--without")) {  // one term of the full noise left out, to find what costs
      const std::string v = i + 1 < argc ? argv[i + 1] : "";
      ok = v == "wiggling" || v == "wrapping" || v == "fixed-pattern" || v == "shot" || v == "supersampling";
      if (!ok)
        std::fprintf(stderr,
                     "bimloc bench locate: --without is wiggling, wrapping, fixed-pattern, shot or supersampling\n%s",
                     usage);
      else
        without.push_back(v);
      ++i;
    } else if (!std::strcmp(argv[i], "--sensor")) {  // a preset of data/sensors/
      sensor_name = i + 1 < argc ? argv[i + 1] : "";
      ok = sensor_name == "sr4000" || sensor_name == "sr4000_15mhz" || sensor_name == "camcube" ||
           sensor_name == "kinect2";
      if (!ok)
        std::fprintf(stderr, "bimloc bench locate: --sensor is sr4000, sr4000_15mhz, camcube or kinect2\n%s", usage);
      ++i;
    } else if (!std::strcmp(argv[i], "--no-compensation")) {  // ours without the model's multipath prediction
      compensate = false;
    } else if (!std::strcmp(argv[i], "--set")) {
      const std::string v = i + 1 < argc ? argv[i + 1] : "";
      ok = v == "random" || v == "corner" || v == "nofloor";
      if (!ok) std::fprintf(stderr, "bimloc bench locate: --set is random, corner or nofloor\n%s", usage);
      corner_set = v == "corner";
      nofloor_set = v == "nofloor";
      ++i;
    } else if (!std::strcmp(argv[i], "--realistic")) {  // the same as --noise random
      noise = synthetic::FrameNoise::random_terms;
    } else if (!std::strcmp(argv[i], "--no-thesis")) {
      run_thesis = false;
    } else if (!std::strcmp(argv[i], "--no-fpfh")) {
      run_fpfh = false;
    } else if (!std::strcmp(argv[i], "--basin")) {
      basin = true;
    } else if (!std::strcmp(argv[i], "--quiet")) {
      quiet = true;
    } else if (!std::strcmp(argv[i], "--verbose")) {
      verbose = true;
    } else if (!std::strcmp(argv[i], "--help") || !std::strcmp(argv[i], "-h")) {
      std::fputs(usage, stdout);
      return 0;
    } else {
      std::fprintf(stderr, "bimloc bench locate: unknown argument '%s'\n%s", argv[i], usage);
      ok = false;
    }
    if (!ok) return 2;
  }
  const std::string& data = data_dir;
  const model::Building& b = synthetic::office(data);
  auto t0 = Clock::now();
  const LocationMap map = build_location_map(b);
  const double map_ms = ms_since(t0);
  model::SampleOptions so;
  so.density = 100;
  std::vector<Eigen::Vector3f> target;
  for (const auto& p : model::sample(b, so).points) target.push_back(p.position);
  PclNdtOptions ndt_options;  // tutorial settings except epsilon 1e-6 (PCL 1.13 compares it with the squared step)
  t0 = Clock::now();
  const PclNdtTarget ndt_target = PclNdtTarget::build(target, ndt_options);
  const double ndt_map_ms = ms_since(t0);
  // The strongest of PCL's global registrations, with no guess: FPFH + SampleConsensusPrerejective +
  // ICP, in room mode like the thesis baseline (the frame's true room given: against the whole
  // floor's 10^5 voxels of look-alike planes it found no frame in trials). Tuned to ToF frames: 10 cm
  // voxels (an SR4000 frame at 1-4 m keeps 600-2000 points; normals over 20 cm see planes through
  // 1-3 cm of range noise), a pose needs half the frame within 15 cm (at 25 % or 25 cm most accepted
  // poses were wrong), then ICP at 15 cm on the voxels and at 5 cm on every frame point.
  FpfhRansacOptions fpfh_options;
  fpfh_options.inlier_fraction = 0.5;
  fpfh_options.max_correspondence_m = 0.15;
  fpfh_options.fine_correspondence_m = 0.05;
  std::map<std::string, FpfhTarget> fpfh_targets;
  double fpfh_map_ms = 0;
  std::size_t fpfh_points = 0;
  synthetic::Simulator sim(b, data, noise, sensor_name);
  if (no_multipath) sim.noise.multipath = false;
  for (const std::string& term : without) {
    if (term == "wiggling") sim.noise.wiggling = false;
    if (term == "wrapping") sim.noise.wrapping = false;
    if (term == "fixed-pattern") sim.noise.fixed_pattern = false;
    if (term == "shot") sim.noise.shot_noise = false;
    if (term == "supersampling") sim.noise.supersampling = 1;
  }
  // Ours knows what any user of the sensor knows: where its phase wraps and, on frames with
  // multipath, the model's prediction of it (--no-compensation: not that).
  LocateOptions ours_options = synthetic::sensor_locate_options(b, sim);
  if (!compensate) ours_options.multipath.reset();
  TrackerOptions tracker_options;
  tracker_options.locate = ours_options;
  t0 = Clock::now();
  const auto cases = corner_set    ? synthetic::corner_cases(b, map, sim, frames, seed)
                     : nofloor_set ? synthetic::no_floor_cases(b, sim, frames, seed)
                                   : synthetic::random_cases(b, sim, frames, seed);
  std::fprintf(
      stderr,
      "bench_locate: %s, %zu %s frames (%s noise%s), our map %.0f ms (%zu model points), NDT target %.0f ms (%zu "
      "points), frames %.0f ms\n",
      sensor_name.c_str(), cases.size(),
      corner_set    ? "corner-facing"
      : nofloor_set ? "no-floor (two walls only)"
                    : "random",
      synthetic::frame_noise_name(noise), no_multipath ? ", multipath off" : "", map_ms, map.model_points, ndt_map_ms,
      ndt_target.size(), ms_since(t0));

  if (basin) {
    // Tracking basin: the tracker started from the truth moved by d (random direction, a third of it
    // vertical) and turned by a (random axis); one step; ok-right = ok within 5 cm / 1°. Three starts
    // per frame; the global fallback counts when it gives the right answer.
    std::mt19937_64 rng(3);
    std::normal_distribution<double> g(0, 1);
    for (double d : {0.3, 0.5, 1.0})
      for (double a : {10.0, 20.0, 30.0}) {
        int right = 0, wrong = 0, tracked = 0, n = 0;
        std::vector<double> times;
        for (const auto& c : cases)
          for (int rep = 0; rep < 3; ++rep) {
            const Eigen::Vector3d dt(g(rng), g(rng), 0.3 * g(rng)), axis(g(rng), g(rng), g(rng));
            Eigen::Isometry3d start = c.building_from_sensor;
            start.translation() += d * dt.normalized();
            start.linear() =
                Eigen::AngleAxisd(core::rad_from_deg(a), axis.normalized()).toRotationMatrix() * start.linear();
            Tracker tracker(map, tracker_options);
            tracker.start(start);
            const LocateResult r = tracker.step(c.points);
            ++n;
            times.push_back(r.time_ms);
            const bool ok = r.status == Status::ok, good = close_to(r.building_from_sensor, c.building_from_sensor);
            right += ok && good;
            wrong += ok && !good;
            if (ok && !good)
              std::fprintf(stderr,
                           "  basin confident-wrong (frame %zu in %s): %.3f m %.2f deg off the truth, %s%s, quality "
                           "%.3f, %zu alternatives: %s\n",
                           static_cast<std::size_t>(&c - cases.data()), c.room.c_str(),
                           translation_error_m(r.building_from_sensor, c.building_from_sensor),
                           rotation_error_deg(r.building_from_sensor, c.building_from_sensor),
                           r.tracked ? "tracking step" : "global fallback",
                           r.held_by_prior ? ", held by the prior" : "", r.quality, r.alternatives.size(),
                           r.reason.c_str());
            tracked += ok && good && r.tracked;
          }
        std::fprintf(stderr,
                     "basin %.1f m %2.0f deg: ok-right %d/%d (%d by the tracking step itself), confident-wrong %d, "
                     "time median %.1f ms p95 %.1f ms\n",
                     d, a, right, n, tracked, wrong, percentile(times, 0.5), percentile(times, 0.95));
      }
    return 0;
  }

  Stats ours, ndt, ours_guess, ours_walls, fpfh;
  // The thesis baseline (thesis.h), room mode in the frame's true room (an advantage ours does not get),
  // twice: from the thesis' guess (room centre, yaw 0, 10° down) and from PCL NDT's guess above (truth +
  // 0.2 m, 5°). Model side built once per room, timed apart. Errors are those of every returned pose.
  Stats thesis_centre, thesis_prior;
  std::map<std::string, ThesisTarget> thesis_targets;
  double thesis_model_ms = 0;
  ThesisOptions thesis_options;
  auto run_thesis_case = [&](Stats& st, const ThesisTarget& target, const synthetic::Case& c,
                             const Eigen::Isometry3d* guess) {
    const ThesisResult r = locate_thesis(target, map, c.points, thesis_options, guess);
    st.add(r.status == Status::ok ? Status::ok : Status::failed, r.building_from_sensor, c.building_from_sensor,
           r.time_ms);
    const Eigen::Vector3d dt = r.building_from_sensor.translation() - c.building_from_sensor.translation();
    std::fprintf(stderr,
                 "  thesis (%s) in %s: %s, %.3f m (%.3f %.3f %.3f) %.2f deg, quality %.3f, constraint %.3f "
                 "(NDT alone %.3f m, PCL converged %d); %d instances; NDT %.0f ms, planes %.0f ms, grouping %.0f ms, "
                 "total %.0f ms\n",
                 guess ? "prior" : "room centre", c.room.c_str(), std::string(to_string(r.status)).c_str(),
                 translation_error_m(r.building_from_sensor, c.building_from_sensor), dt.x(), dt.y(), dt.z(),
                 rotation_error_deg(r.building_from_sensor, c.building_from_sensor), r.quality,
                 r.translation_constraint, translation_error_m(r.ndt.building_from_sensor, c.building_from_sensor),
                 r.ndt.converged, r.instances, r.ndt_ms, r.planes_ms, r.grouping_ms, r.time_ms);
  };
  // Ours: success = ok within 5 cm / 1°, or ambiguous with such an alternative (not counting the
  // direction the answer names unobservable); errors of that pose.
  auto add_ours = [&](Stats& st, const LocateResult& r, const synthetic::Case& c) {
    st.frames += 1;
    st.time.push_back(r.time_ms);
    const Eigen::Vector3d& u = r.unobservable_direction;
    if (verbose) {
      double best_t = 1e9, best_r = 1e9;  // the alternative nearest the truth (without u)
      for (const auto& a : r.alternatives) {
        const Eigen::Vector3d d = a.building_from_sensor.translation() - c.building_from_sensor.translation();
        if ((d - u * u.dot(d)).norm() < best_t)
          best_t = (d - u * u.dot(d)).norm(),
          best_r = rotation_error_deg(a.building_from_sensor, c.building_from_sensor);
      }
      std::fprintf(stderr, "  frame in %s: %s, %zu alternatives, nearest %.3f m %.2f deg%s%s\n", c.room.c_str(),
                   std::string(to_string(r.status)).c_str(), r.alternatives.size(), best_t, best_r,
                   r.reason.empty() ? "" : ": ", r.reason.c_str());
    }
    if (r.status == Status::ok) {
      st.ok += 1;
      st.t_err.push_back(translation_error_m(r.building_from_sensor, c.building_from_sensor));
      st.r_err.push_back(rotation_error_deg(r.building_from_sensor, c.building_from_sensor));
      if (close_to(r.building_from_sensor, c.building_from_sensor)) {
        st.success += 1;
      } else {
        st.confident_wrong += 1;
        const Eigen::Vector3d t = c.building_from_sensor.translation(), z = c.building_from_sensor.linear().col(2);
        // What the frame says at the truth: refined from it (the frame as read, uncompensated).
        const LocateResult at_truth = refine(map, c.points, c.building_from_sensor, ours_options);
        std::fprintf(stderr,
                     "  confident-wrong: truth %s (%.2f %.2f %.2f) heading %.1f deg, pitch %.1f deg -> %s, %.3f m %.2f "
                     "deg, quality %.3f, %zu alternatives; refined from the truth: %s, quality %.3f%s%s\n",
                     c.room.c_str(), t.x(), t.y(), t.z(), core::deg_from_rad(std::atan2(z.y(), z.x())),
                     core::deg_from_rad(std::asin(z.z())), r.room_id.c_str(),
                     translation_error_m(r.building_from_sensor, c.building_from_sensor),
                     rotation_error_deg(r.building_from_sensor, c.building_from_sensor), r.quality,
                     r.alternatives.size(), std::string(to_string(at_truth.status)).c_str(), at_truth.quality,
                     at_truth.reason.empty() ? "" : ": ", at_truth.reason.c_str());
      }
    } else if (r.status == Status::ambiguous) {
      st.ambiguous += 1;
      if (!u.isZero()) st.unobservable += 1;
      for (const auto& a : r.alternatives)
        if (close_to_except(a.building_from_sensor, c.building_from_sensor, u)) {
          st.success += 1;
          const Eigen::Vector3d d = a.building_from_sensor.translation() - c.building_from_sensor.translation();
          st.t_err.push_back((d - u * u.dot(d)).norm());
          st.r_err.push_back(rotation_error_deg(a.building_from_sensor, c.building_from_sensor));
          break;
        }
    } else {
      st.failed += 1;
      std::fprintf(stderr, "  failed: truth in %s: %s\n", c.room.c_str(), r.reason.c_str());
    }
  };
  std::mt19937_64 rng(7);
  std::normal_distribution<double> g(0, 1);
  core::Progress progress("bench locate: frames", cases.size(), core::ProgressOptions{quiet});
  for (const auto& c : cases) {
    progress.add();
    LocateOptions lo = ours_options;
    lo.max_refined = max_refined;
    if (nofloor_set) {
      // A device's gravity: the truth's, tilted by 0.5° about a random axis (an accelerometer at rest).
      const Eigen::Vector3d axis(g(rng), g(rng), g(rng));
      lo.gravity_in_sensor = Eigen::AngleAxisd(core::rad_from_deg(0.5), axis.normalized()).toRotationMatrix() *
                             (c.building_from_sensor.linear().transpose() * -Eigen::Vector3d::UnitZ());
      LocateOptions walls = ours_options;
      walls.max_refined = max_refined;
      add_ours(ours_walls, locate(map, c.points, walls), c);
    }
    add_ours(ours, locate(map, c.points, lo), c);
    // PCL NDT from a guess 0.2 m and 5° off (random directions, fixed seed).
    Eigen::Vector3d dt(g(rng), g(rng), g(rng)), axis(g(rng), g(rng), g(rng));
    Eigen::Isometry3d guess = c.building_from_sensor;
    guess.translation() += 0.2 * dt.normalized();
    guess.linear() = Eigen::AngleAxisd(core::rad_from_deg(5.0), axis.normalized()).toRotationMatrix() * guess.linear();
    t0 = Clock::now();
    const PclNdtResult n = align_pcl_ndt(ndt_target, c.points, guess, ndt_options);
    ndt.time.push_back(ms_since(t0));
    ndt.frames += 1;
    ndt.t_err.push_back(translation_error_m(n.building_from_sensor, c.building_from_sensor));
    ndt.r_err.push_back(rotation_error_deg(n.building_from_sensor, c.building_from_sensor));
    const bool right = close_to(n.building_from_sensor, c.building_from_sensor);
    if (n.converged)
      ndt.ok += 1;
    else
      ndt.failed += 1;
    ndt.success += right;
    ndt.confident_wrong += n.converged && !right;
    {
      // Ours from the same guess: the tracker started there (the fine step, and the global step
      // around the guess when the fine step travels farther than two answers need to be apart).
      Tracker tracker(map, tracker_options);
      tracker.start(guess);
      const LocateResult r = tracker.step(c.points);
      ours_guess.add(r.status, r.building_from_sensor, c.building_from_sensor, r.time_ms, r.alternatives,
                     r.unobservable_direction);
      if (r.status == Status::ok && !close_to(r.building_from_sensor, c.building_from_sensor))
        std::fprintf(
            stderr, "  ours+g confident-wrong in %s: %.3f m %.2f deg off, %s%s, quality %.3f, %zu alternatives%s%s\n",
            c.room.c_str(), translation_error_m(r.building_from_sensor, c.building_from_sensor),
            rotation_error_deg(r.building_from_sensor, c.building_from_sensor),
            r.tracked ? "tracking step" : "global step near the guess", r.held_by_prior ? ", held by the prior" : "",
            r.quality, r.alternatives.size(), r.reason.empty() ? "" : ": ", r.reason.c_str());
    }
    if (run_fpfh && !c.room.empty()) {
      auto it = fpfh_targets.find(c.room);
      if (it == fpfh_targets.end()) {
        model::SampleOptions ro = so;
        ro.rooms = {c.room};
        std::vector<Eigen::Vector3f> room;
        for (const auto& p : model::sample(b, ro).points) room.push_back(p.position);
        t0 = Clock::now();
        it = fpfh_targets.emplace(c.room, FpfhTarget::build(room, fpfh_options)).first;
        fpfh_map_ms += ms_since(t0);
        fpfh_points += it->second.size();
      }
      const FpfhRansacResult f = align_fpfh_ransac(it->second, c.points, fpfh_options);
      // PCL's flag is the only status it has: converged (enough inliers) is its "ok".
      fpfh.add(f.converged ? Status::ok : Status::failed, f.target_from_source, c.building_from_sensor, f.time_ms);
    }
    if (run_thesis && !c.room.empty()) {
      auto it = thesis_targets.find(c.room);
      if (it == thesis_targets.end()) {
        ThesisOptions to = thesis_options;
        to.room = c.room;
        t0 = Clock::now();
        it = thesis_targets.emplace(c.room, ThesisTarget::build(map, to)).first;
        thesis_model_ms += ms_since(t0);
      }
      run_thesis_case(thesis_centre, it->second, c, nullptr);
      run_thesis_case(thesis_prior, it->second, c, &guess);
    }
  }

  // Tracking: the survey's walk through the floor (1 m/s, 30 Hz, eye height 1.3 m, 10° down, turning
  // at the waypoints at --turn-rate), started from the first pose; the tracker falls back to the
  // global step when the consistency check fails.
  survey::WalkOptions wo;
  wo.turn_rate_deg_s = turn_rate_deg_s;
  auto walk = survey::walk_poses(b, wo);
  if (static_cast<int>(walk.size()) > walk_frames) walk.resize(static_cast<std::size_t>(walk_frames));
  Tracker tracker(map, tracker_options);
  Stats track;
  int fallbacks = 0;
  for (std::size_t k = 0; k < walk.size(); ++k) {
    const auto pts = sim.frame(walk[k].building_from_sensor, 50000 + k);
    if (k == 0) {
      tracker.start(walk[0].building_from_sensor);
      continue;
    }
    const LocateResult r = tracker.step(pts);
    track.frames += 1;
    track.time.push_back(r.time_ms);
    fallbacks += !r.tracked;
    if (verbose) {
      // The error in the sensor's frame: x right, y down, z along the optical axis.
      const Eigen::Vector3d e = walk[k].building_from_sensor.linear().transpose() *
                                (r.building_from_sensor.translation() - walk[k].building_from_sensor.translation());
      // Normalised error: the error's Mahalanobis distance under the reported translation covariance.
      const Eigen::Vector3d eb = r.building_from_sensor.translation() - walk[k].building_from_sensor.translation();
      const Eigen::Matrix3d ct = r.covariance.bottomRightCorner<3, 3>();
      const Eigen::Matrix3d cr = r.covariance.topLeftCorner<3, 3>();
      std::fprintf(stderr, "  walk %3zu: sigma %.4f %.4f %.4f m, rotation %.2f %.2f %.2f deg, normalised error %.1f\n",
                   k, std::sqrt(ct(0, 0)), std::sqrt(ct(1, 1)), std::sqrt(ct(2, 2)),
                   core::deg_from_rad(std::sqrt(cr(0, 0))), core::deg_from_rad(std::sqrt(cr(1, 1))),
                   core::deg_from_rad(std::sqrt(cr(2, 2))), std::sqrt(eb.dot(ct.ldlt().solve(eb))));
      std::fprintf(
          stderr,
          "  walk %3zu: %-9s %s%s error %.3f m (sensor x %+.3f y %+.3f z %+.3f) %.2f deg, quality %.3f, %.1f ms%s%s\n",
          k, std::string(to_string(r.status)).c_str(), r.tracked ? "tracked" : "global", r.held_by_prior ? " held" : "",
          translation_error_m(r.building_from_sensor, walk[k].building_from_sensor), e.x(), e.y(), e.z(),
          rotation_error_deg(r.building_from_sensor, walk[k].building_from_sensor), r.quality, r.time_ms,
          r.reason.empty() ? "" : ": ", r.reason.c_str());
    }
    if (r.status == Status::ok) {
      track.ok += 1;
      track.t_err.push_back(translation_error_m(r.building_from_sensor, walk[k].building_from_sensor));
      track.r_err.push_back(rotation_error_deg(r.building_from_sensor, walk[k].building_from_sensor));
      if (close_to(r.building_from_sensor, walk[k].building_from_sensor))
        track.success += 1;
      else
        track.confident_wrong += 1;
    } else {
      track.failed += r.status == Status::failed;
      track.ambiguous += r.status == Status::ambiguous;
    }
  }

  ours.print(nofloor_set ? "ours+grav" : "ours");
  if (nofloor_set) ours_walls.print("ours");
  ours_guess.print("ours+g");
  ndt.print("pcl_ndt");
  if (run_fpfh) {
    fpfh.print("fpfh");
    std::fprintf(stderr,
                 "fpfh baseline (no guess, room mode, true room given; model side %.0f ms for %zu rooms, %zu points): "
                 "speed ratio to ours %.2fx\n",
                 fpfh_map_ms, fpfh_targets.size(), fpfh_points,
                 percentile(fpfh.time, 0.5) / percentile(ours.time, 0.5));
  }
  track.print("tracking");
  const double ratio = percentile(ndt.time, 0.5) / percentile(ours.time, 0.5);
  const double thesis_ratio = percentile(thesis_centre.time, 0.5) / percentile(ours.time, 0.5);
  const double thesis_prior_ratio = percentile(thesis_prior.time, 0.5) / percentile(ours.time, 0.5);
  if (run_thesis) {
    thesis_centre.print("thesis");
    thesis_prior.print("thesis+g");
    std::fprintf(stderr,
                 "thesis baseline (room mode, true room given; model side %.0f ms for %zu rooms): speed ratio to ours "
                 "(median time / ours): %.1fx from the room centre, %.1fx from the perturbed guess; "
                 "from the perturbed guess against ours from it (ours+g): %.1fx\n",
                 thesis_model_ms, thesis_targets.size(), thesis_ratio, thesis_prior_ratio,
                 percentile(thesis_prior.time, 0.5) / percentile(ours_guess.time, 0.5));
  }
  std::fprintf(stderr,
               "speed ratio (PCL NDT median time / ours median time, ours without a guess): %.2fx; tracking fell back "
               "to global %d times\n",
               ratio, fallbacks);
  if (as_json) {
    nlohmann::json j;
    j["frames"] = cases.size();
    j["noise"] = noise == synthetic::FrameNoise::full           ? "simulator_full"
                 : noise == synthetic::FrameNoise::random_terms ? "simulator_random"
                                                                : "gaussian_5mm";
    j["set"] = corner_set ? "corner" : nofloor_set ? "nofloor" : "random";
    j["sensor"] = sensor_name;
    if (nofloor_set) {
      j["methods"]["ours_gravity"] = ours.json();
      j["methods"]["ours_gravity"]["gravity"] = "truth tilted 0.5 deg about a random axis";
      j["methods"]["ours"] = ours_walls.json();
    } else {
      j["methods"]["ours"] = ours.json();
    }
    j["methods"]["ours_guess"] = ours_guess.json();
    j["methods"]["ours_guess"]["guess"] = "truth + 0.2 m, 5 deg (tracker started there)";
    j["methods"]["pcl_ndt"] = ndt.json();
    j["methods"]["pcl_ndt"]["guess"] = "truth + 0.2 m, 5 deg";
    j["methods"]["pcl_ndt"]["transformation_epsilon"] = ndt_options.transformation_epsilon;
    j["methods"]["pcl_ndt"]["speed_ratio_to_ours"] = ratio;
    if (run_fpfh) {
      j["methods"]["pcl_fpfh"] = fpfh.json();
      j["methods"]["pcl_fpfh"]["guess"] = "none (true room given)";
      j["methods"]["pcl_fpfh"]["speed_ratio_to_ours"] = percentile(fpfh.time, 0.5) / percentile(ours.time, 0.5);
    }
    if (run_thesis) {
      j["methods"]["thesis"] = thesis_centre.json();
      j["methods"]["thesis"]["guess"] = "room centre (true room given)";
      j["methods"]["thesis"]["speed_ratio_to_ours"] = thesis_ratio;
      j["methods"]["thesis_prior"] = thesis_prior.json();
      j["methods"]["thesis_prior"]["guess"] = "truth + 0.2 m, 5 deg (true room given)";
      j["methods"]["thesis_prior"]["speed_ratio_to_ours"] = thesis_prior_ratio;
    }
    j["tracking"] = track.json();
    j["tracking"]["fallbacks"] = fallbacks;
    j["tracking"]["turn_rate_deg_s"] = turn_rate_deg_s;
    std::cout << j.dump(2) << "\n";
  }
  return 0;
}

}  // namespace bimloc::registration::evaluation
