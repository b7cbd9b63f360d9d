#include "locate_sequence.h"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <filesystem>
#include <iomanip>
#include <iostream>
#include <sstream>

#include "bimloc/core/atomic_file.h"
#include "bimloc/registration/frame.h"
#include "bimloc/registration/multipath.h"
#include "bimloc/survey/inertial/imu.h"
#include "bimloc/survey/tof/frame_io.h"
#include "bimloc/survey/tof/poses.h"
#include "bimloc/viewer/floor_plan.h"

#include "cli_util.h"

namespace bimloc::apps {

namespace fs = std::filesystem;

FrameSequence list_frame_sequence(const std::string& dir) {
  FrameSequence seq;
  std::error_code ec;
  for (const fs::directory_entry& e : fs::directory_iterator(dir, ec)) {
    if (e.is_regular_file() && e.path().extension() == ".pcd") seq.frames.push_back(e.path().string());
  }
  if (ec) throw std::runtime_error(dir + ": cannot list the directory (" + ec.message() + ")");
  if (seq.frames.empty()) throw std::runtime_error(dir + ": no .pcd frames in the directory");
  std::sort(seq.frames.begin(), seq.frames.end());
  // Timestamps: the simulator's clock (the first column of DIR/groundtruth.txt, poses unused) when it
  // lists one line per frame; otherwise the frame's position in the sequence (s).
  seq.stamps.resize(seq.frames.size());
  for (std::size_t i = 0; i < seq.frames.size(); ++i) seq.stamps[i] = static_cast<double>(i);
  const fs::path gt = fs::path(dir) / "groundtruth.txt";
  if (fs::exists(gt)) {
    const std::vector<survey::StampedPose> clock = survey::read_tum(gt.string());
    if (clock.size() == seq.frames.size()) {
      for (std::size_t i = 0; i < seq.frames.size(); ++i) seq.stamps[i] = clock[i].timestamp;
    } else {
      warning(gt.string() + ": " + std::to_string(clock.size()) + " lines for " + std::to_string(seq.frames.size()) +
              " frames; timestamps are the frame numbers");
    }
  }
  return seq;
}

int run_locate_sequence(const model::Building& b, const registration::LocationMap& map,
                        const registration::LocateOptions& options, const SequenceRequest& req) {
  const FrameSequence seq = list_frame_sequence(req.dir);
  std::vector<fs::path> frames(seq.frames.begin(), seq.frames.end());
  const std::vector<double>& stamps = seq.stamps;

  // --prior and --room narrow the first frame's global step only; later fallbacks search everywhere
  // (a walk leaves the room it started in).
  registration::TrackerOptions to;
  to.locate = options;
  to.locate.prior.reset();
  to.locate.room.clear();
  registration::Tracker tracker(map, to);
  // The IMU's gravity at each frame's time (the attitude filter of survey::dead_reckon).
  std::vector<Eigen::Vector3d> gravity;
  if (!req.imu.empty()) {
    const survey::PdrResult pdr = survey::dead_reckon(survey::read_imu_csv(req.imu), stamps);
    if (pdr.status != core::Status::ok)
      throw std::runtime_error(req.imu + ": " + pdr.reason + " (the IMU must cover the frames' timestamps, s)");
    for (const survey::PdrFrame& pf : pdr.frames) gravity.push_back(pf.gravity_in_camera);
  }
  std::ostringstream tum;
  nlohmann::json per_frame = nlohmann::json::array();
  std::vector<Eigen::Vector3d> track;
  std::vector<viewer::PlanPose> poses;
  int ok = 0, ambiguous = 0, failed = 0, tracked = 0;
  std::vector<double> times;
  core::Progress progress("locate: frames", frames.size(), progress_options(req.quiet));
  for (std::size_t i = 0; i < frames.size(); ++i) {
    progress.update(i);
    const registration::RawFrame f = registration::read_frame_pcd(frames[i].string());
    if (options.multipath)
      if (const std::string why = options.multipath->frame_mismatch(f.width, f.height); !why.empty())
        throw std::runtime_error(frames[i].string() + ": " + why + " (--sensor)");
    registration::LocateResult r;
    if (i == 0 && (options.prior || !options.room.empty())) {
      registration::LocateOptions first = options;
      if (!gravity.empty()) first.gravity_in_sensor = gravity[0];
      r = registration::locate(map, f.points, first);
      if (r.status == registration::Status::ok) tracker.start(r.building_from_sensor);
    } else {
      if (!gravity.empty()) tracker.set_gravity(gravity[i]);
      r = tracker.step(f.points);
    }
    times.push_back(r.time_ms);
    nlohmann::json j = {{"frame", frames[i].filename().string()},
                        {"timestamp", stamps[i]},
                        {"status", std::string(registration::to_string(r.status))},
                        {"tracked", r.tracked},
                        {"time_ms", r.time_ms}};
    if (!r.reason.empty()) j["reason"] = r.reason;
    if (r.status == registration::Status::ok) {
      ++ok;
      tracked += r.tracked ? 1 : 0;
      tum << survey::format_tum({stamps[i], r.building_from_sensor}) << "\n";
      const Eigen::Vector3d p = r.building_from_sensor.translation();
      j["room"] = r.room_id;
      j["position_local"] = {p.x(), p.y(), p.z()};
      track.push_back(p);
      if (i == 0 || i + 1 == frames.size())
        poses.push_back({p, r.building_from_sensor.linear().col(2), i == 0 ? "first" : "last"});
    } else {
      (r.status == registration::Status::ambiguous ? ambiguous : failed) += 1;
      warning(frames[i].string() + ": " + std::string(registration::to_string(r.status)) + ": " + r.reason);
    }
    per_frame.push_back(j);
  }
  progress.update(frames.size());
  progress.finish();
  // The trajectory and the plan are written together, and only when a frame was located: a run that
  // locates nothing leaves an earlier trajectory and plan byte-identical.
  if (ok > 0) {
    core::OutputSet outputs;
    outputs.add_content(req.trajectory, tum.str());
    if (!req.plan.empty())
      outputs.add_content(req.plan, viewer::encode_png(viewer::render_floor_plan(b, {}, poses, track).image, req.plan));
    outputs.commit();
  }

  std::vector<double> sorted = times;
  std::sort(sorted.begin(), sorted.end());
  const double median = sorted[sorted.size() / 2];
  const double p95 =
      sorted[std::min(sorted.size() - 1, static_cast<std::size_t>(0.95 * static_cast<double>(sorted.size())))];
  if (req.as_json) {
    nlohmann::json out = {{"frames", frames.size()}, {"ok", ok},
                          {"ambiguous", ambiguous},  {"failed", failed},
                          {"tracked", tracked},      {"time_ms_median", median},
                          {"time_ms_p95", p95},      {"trajectory", req.trajectory},
                          {"per_frame", per_frame}};
    std::cout << out.dump(2, ' ', false, kJsonReplaceInvalidUtf8) << "\n";
  } else {
    std::cout << frames.size() << " frames: " << ok << " ok (" << tracked << " by tracking), " << ambiguous
              << " ambiguous, " << failed << " failed; time median " << std::fixed << std::setprecision(1) << median
              << " ms, p95 " << p95 << " ms -> " << req.trajectory << "\n";
  }
  if (ok == 0) {
    error(req.dir + ": no frame could be located; " + req.trajectory + " not written");
    return kExitData;
  }
  return kExitOk;
}

}  // namespace bimloc::apps
