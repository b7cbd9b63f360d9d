// bimloc filter IN -o OUT [--median K] [--min-amplitude A] [--jump-edge DEG] [--unwrap] [--average N]
//   IN: a run directory of `bimloc simulate` (frames + sensor.json), one organized .pcd, or a 16-bit depth
//   .png (with --intrinsics camera.json and --depth-scale 1000|5000).
#include <nlohmann/json.hpp>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <sstream>

#include "bimloc/core/atomic_file.h"
#include "bimloc/core/text.h"
#include "bimloc/survey/common/image_io.h"
#include "bimloc/survey/tof/filters.h"
#include "bimloc/survey/tof/frame_io.h"

#include "cli_util.h"
#include "commands.h"
#include "sensor_dir.h"

namespace bimloc::apps {
namespace {

namespace fs = std::filesystem;

bool ends_with(const std::string& s, const std::string& suffix) {
  return s.size() >= suffix.size() && s.compare(s.size() - suffix.size(), suffix.size(), suffix) == 0;
}

std::string read_text(const fs::path& p) { return core::read_file(p.string()); }

}  // namespace

int run_filter(int argc, char** argv) {
  CLI::App app{
      "Filter ToF frames, in this order: temporal average, amplitude threshold, phase unwrapping, median, jump-edge",
      "filter"};
  std::string in, out, sensor_name, intrinsics_path;
  int median = 0, average = 1;
  double min_amplitude = 0, jump_edge = 0, depth_scale = 0;
  bool unwrap = false, as_json = false;
  app.add_option("IN", in, "run directory of `bimloc simulate`, an organized .pcd, or a 16-bit depth .png")->required();
  app.add_option("-o,--output", out, "output directory")->required();
  app.add_option("--median", median, "median filter window on range (odd, >= 3)");
  app.add_option("--min-amplitude", min_amplitude, "remove pixels below this amplitude (counts)");
  app.add_option("--jump-edge", jump_edge, "jump-edge filter threshold (deg, e.g. 10)");
  app.add_flag("--unwrap", unwrap, "spatial phase unwrapping (needs the sensor's frequency and amplitude scale)");
  app.add_option("--average", average, "average groups of N consecutive frames (same pose)")
      ->check(CLI::PositiveNumber);
  app.add_option("--sensor", sensor_name, "sensor preset when IN has no sensor.json");
  app.add_option("--intrinsics", intrinsics_path, "depth PNG input: Open3D intrinsics JSON (camera_primesense.json)");
  app.add_option("--depth-scale", depth_scale, "depth PNG input: units per metre (TUM 5000, Redwood 1000)")
      ->check(CLI::Range(0.1, 1e6));
  app.add_flag("--json", as_json, "print a JSON summary on stdout");
  if (int rc = parse(app, argc, argv); rc >= 0) return rc;
  return guarded([&] {
    if (median != 0 && (median < 3 || median % 2 == 0 || median > survey::kMaxMedianWindow))
      throw std::invalid_argument("--median: the window must be odd, from 3 to " +
                                  std::to_string(survey::kMaxMedianWindow));
    if (jump_edge != 0 && !(jump_edge > 0 && jump_edge < 90))
      throw std::invalid_argument("--jump-edge: degrees in (0, 90)");

    // Inputs and the sensor model they came from.
    std::vector<survey::RangeImage> frames;
    std::optional<survey::SensorModel> sensor;
    std::vector<std::string> gt_lines;
    const fs::path inp(in);
    if (!fs::exists(inp)) throw std::runtime_error(in + ": no such file or directory");
    if (fs::is_directory(inp)) {
      std::vector<fs::path> pcds;
      for (const auto& e : fs::directory_iterator(inp)) {
        if (e.path().extension() == ".pcd") pcds.push_back(e.path());
      }
      std::sort(pcds.begin(), pcds.end());
      if (pcds.empty()) throw std::runtime_error(in + ": no .pcd frames in the directory");
      if (fs::exists(inp / "sensor.json"))
        sensor = survey::parse_sensor(read_text(inp / "sensor.json"), (inp / "sensor.json").string());
      for (const fs::path& p : pcds) frames.push_back(survey::read_organized_pcd(p.string()));
      if (fs::exists(inp / "groundtruth.txt")) {
        core::require_regular_file((inp / "groundtruth.txt").string());
        std::ifstream g(inp / "groundtruth.txt");
        int line_number = 0;
        for (std::string line; core::next_line(g, line, line_number);) {
          if (!line.empty() && line[0] != '#') gt_lines.push_back(line);
        }
      }
    } else if (ends_with(in, ".pcd")) {
      frames.push_back(survey::read_organized_pcd(in));
    } else if (ends_with(in, ".png")) {
      if (intrinsics_path.empty() || !(depth_scale > 0)) {
        throw std::invalid_argument(
            "a depth PNG needs --intrinsics camera.json and --depth-scale (TUM 5000, Redwood 1000)");
      }
      const core::PinholeCamera K = survey::read_open3d_intrinsics(intrinsics_path);
      int w = 0, h = 0;
      const auto depth = survey::read_png16(in, w, h);
      if (w != K.width || h != K.height) throw std::runtime_error(in + ": image size differs from " + intrinsics_path);
      frames.push_back(survey::range_image_from_depth(depth, K, depth_scale));
    } else {
      throw std::invalid_argument(in + ": expected a run directory, a .pcd or a depth .png");
    }
    if (!sensor && !sensor_name.empty()) sensor = survey::load_sensor(sensor_name, sensor_data_dir());
    for (survey::RangeImage& f : frames) {
      if (sensor) {
        if (f.width != sensor->camera.width || f.height != sensor->camera.height)
          throw std::runtime_error(in + ": frame size differs from the sensor model");
        f.camera = sensor->camera;
        // A PCD carries no confidence: derive it from the amplitude with the sensor's noise model.
        for (std::size_t i = 0; i < f.size(); ++i) {
          if (f.valid(i)) f.confidence[i] = static_cast<float>(sensor->confidence(f.amplitude[i]));
        }
      }
    }
    const bool needs_rays = median > 0 || unwrap;
    if (needs_rays && !(frames.front().camera.fx > 0)) {
      throw std::runtime_error(
          in + ": --median and --unwrap need the intrinsics: give a run directory with sensor.json or --sensor");
    }
    if (unwrap && !sensor) throw std::runtime_error(in + ": --unwrap needs the sensor model (sensor.json or --sensor)");

    std::vector<survey::RangeImage> results;
    std::vector<std::string> out_gt;
    for (std::size_t first = 0; first < frames.size(); first += static_cast<std::size_t>(average)) {
      const std::size_t last = std::min(frames.size(), first + static_cast<std::size_t>(average));
      survey::RangeImage f =
          average > 1 ? survey::temporal_average({frames.begin() + first, frames.begin() + last}) : frames[first];
      if (min_amplitude > 0) f = survey::amplitude_filter(f, min_amplitude);
      if (unwrap) {
        survey::UnwrapOptions uo;
        uo.ambiguity_range = sensor->ambiguity_range();
        uo.amplitude_at_1m = sensor->noise.amplitude_at_1m;
        f = survey::unwrap_phase(f, uo);
      }
      // Median before jump-edge, as in the thesis: the angle test is noise-sensitive on raw ranges.
      if (median > 0) f = survey::median_filter(f, median);
      if (jump_edge > 0) f = survey::jump_edge_filter(f, jump_edge);
      results.push_back(std::move(f));
      if (first < gt_lines.size()) out_gt.push_back(gt_lines[first]);
    }

    core::OutputDirectory run_dir(out, "bimloc filter");
    std::vector<std::size_t> all_invalid;
    for (std::size_t i = 0; i < results.size(); ++i) {
      if (results[i].valid_count() == 0) {
        all_invalid.push_back(i);
        warning("frame " + survey::frame_stem(out, i) + ": every pixel is invalid after filtering (written anyway)");
      }
      survey::write_frame(run_dir.path(), i, results[i], false, sensor ? sensor->ambiguity_range() : 10.0);
    }
    if (!out_gt.empty()) {
      std::string gt = "# timestamp tx ty tz qx qy qz qw (first frame of each averaged group)\n";
      for (const std::string& l : out_gt) gt += l + "\n";
      core::write_file_atomic((fs::path(run_dir.path()) / "groundtruth.txt").string(), gt);
    }
    if (fs::is_directory(inp) && fs::exists(inp / "sensor.json")) {
      core::write_file_atomic((fs::path(run_dir.path()) / "sensor.json").string(), read_text(inp / "sensor.json"));
    }
    run_dir.commit();
    std::size_t valid = 0, pixels = 0;
    for (const auto& r : results) valid += r.valid_count(), pixels += r.size();
    if (as_json) {
      std::cout << nlohmann::json{{"output", out},
                                  {"frames", results.size()},
                                  {"valid_fraction", pixels ? double(valid) / pixels : 0.0},
                                  {"all_invalid_frames", all_invalid}}
                       .dump(2, ' ', false, kJsonReplaceInvalidUtf8)
                << "\n";
    } else {
      std::cerr << "bimloc: wrote " << results.size() << " filtered frames to " << out << "\n";
    }
    return kExitOk;
  });
}

}  // namespace bimloc::apps
