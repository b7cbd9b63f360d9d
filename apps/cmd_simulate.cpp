// bimloc simulate FILE --sensor sr4000|camcube|kinect2|PRESET.json (--poses P.txt | --random N [--room ID] | --walk
// [--turn-rate DEG_S])
//                      [--seed S] [--noise default|none|NOISE.json] [--preview] -o DIR
#include <nlohmann/json.hpp>

#include <cstdlib>
#include <filesystem>
#include <iostream>
#include <sstream>

#include "bimloc/core/atomic_file.h"
#include "bimloc/survey/tof/frame_io.h"
#include "bimloc/survey/tof/poses.h"
#include "bimloc/survey/tof/simulate.h"

#include "cli_util.h"
#include "commands.h"
#include "model_io.h"
#include "sensor_dir.h"

namespace bimloc::apps {

int run_simulate(int argc, char** argv) {
  CLI::App app{
      "Simulate ToF frames of the model: organized PCD, range/amplitude PNG, groundtruth.txt (TUM), sensor.json",
      "simulate"};
  std::string file, sensor_name, poses_path, room, noise_name = "default", out;
  int random_count = 0, max_frames = 0;
  bool walk = false, preview = false, as_json = false;
  std::uint64_t seed = 1;
  app.add_option("FILE", file, "CityGML file")->required();
  app.add_option("--sensor", sensor_name, "sr4000, sr4000_15mhz, camcube, kinect2 or a PRESET.json")->required();
  auto* o_poses =
      app.add_option("--poses", poses_path, "TUM pose list (timestamp tx ty tz qx qy qz qw, building_from_sensor)");
  auto* o_random = app.add_option("--random", random_count, "N random poses inside rooms (at most 1000000)")
                       ->check(CLI::Range(1, 1000000));
  auto* o_walk = app.add_flag("--walk", walk, "a walk through the building's rooms and doors at the sensor frame rate");
  double turn_rate_deg_s = 0;
  app.add_option("--turn-rate", turn_rate_deg_s,
                 "deg/s: with --walk, stand and turn at each waypoint at this rate (a person carrying the camera; "
                 "0: the yaw jumps at once)")
      ->needs(o_walk)
      ->check(CLI::Range(0.0, 3600.0))
      ->capture_default_str();
  o_poses->excludes(o_random)->excludes(o_walk);
  o_random->excludes(o_walk);
  app.add_option("--room", room, "with --random: only this room (gml:id)")->needs(o_random);
  app.add_option("--seed", seed, "random seed (poses and noise)")->capture_default_str();
  app.add_option("--noise", noise_name, "default, none (exact ranges) or a NOISE.json of NoiseOptions fields")
      ->capture_default_str();
  app.add_option("--max-frames", max_frames, "stop after N frames (a walk at 30 Hz is thousands of frames)")
      ->check(CLI::PositiveNumber);
  app.add_flag("--preview", preview, "also write a PNG per frame with range and amplitude side by side");
  app.add_option("-o,--output", out, "output directory")->required();
  app.add_flag("--json", as_json, "print a JSON summary on stdout");
  bool quiet = false;
  add_quiet_flag(app, quiet);
  if (int rc = parse(app, argc, argv); rc >= 0) return rc;
  return guarded([&] {
    if (poses_path.empty() && random_count == 0 && !walk)
      throw std::invalid_argument("give one of --poses, --random N or --walk");
    survey::NoiseOptions noise;
    if (noise_name == "none")
      noise = survey::NoiseOptions::none();
    else if (noise_name != "default")
      noise = survey::read_noise_options(noise_name);
    const survey::SensorModel sensor = survey::load_sensor(sensor_name, sensor_data_dir());
    const model::Building b = load_model(file);
    const survey::Scene scene = survey::Scene::build(b);
    if (scene.skipped_polygons() > 0) {
      warning(file + ": " + std::to_string(scene.skipped_polygons()) +
              " polygons could not be triangulated and are not rendered");
    }

    std::vector<survey::StampedPose> poses;
    if (!poses_path.empty()) {
      poses = survey::read_tum(poses_path);
      // A pose outside every room is a likely mistake in a model with rooms; a city model without
      // rooms is seen from outside.
      for (std::size_t i = 0; i < poses.size() && !b.rooms.empty(); ++i) {
        const Eigen::Vector3d t = poses[i].building_from_sensor.translation();
        if (!survey::room_containing(b, t)) {
          std::ostringstream os;
          os << poses_path << ": pose " << i << " (t = " << poses[i].timestamp << ") at (" << t.x() << ", " << t.y()
             << ", " << t.z() << ") in the building frame lies outside every room of " << file;
          throw std::runtime_error(os.str());
        }
      }
    } else if (random_count > 0) {
      survey::RandomPoseOptions ro;
      // Only the poses that will be rendered are drawn.
      ro.count = max_frames > 0 ? std::min(random_count, max_frames) : random_count;
      ro.seed = seed;
      ro.room = room;
      ro.frame_rate = sensor.frame_rate;
      poses = survey::random_poses(b, ro);
    } else {
      survey::WalkOptions wo;
      wo.frame_rate = sensor.frame_rate;
      wo.turn_rate_deg_s = turn_rate_deg_s;
      poses = survey::walk_poses(b, wo);
    }

    if (max_frames > 0 && poses.size() > static_cast<std::size_t>(max_frames)) {
      warning(std::to_string(poses.size()) + " poses, keeping the first " + std::to_string(max_frames) +
              " (--max-frames)");
      poses.resize(static_cast<std::size_t>(max_frames));
    }
    // Checked before the frames are rendered: a directory of other files is refused, not replaced.
    core::OutputDirectory run_dir(out, "bimloc simulate");
    std::ostringstream gt;
    gt << "# bimloc simulate: building_from_sensor (sensor = optical frame x right, y down, z forward), building frame "
          "of "
       << file << "\n# timestamp tx ty tz qx qy qz qw\n";
    std::vector<std::size_t> all_invalid;
    std::size_t valid = 0, pixels = 0;
    core::Progress progress("simulate: frames", poses.size(), progress_options(quiet));
    for (std::size_t i = 0; i < poses.size(); ++i) {
      progress.update(i);
      const survey::SimulatedFrame f =
          survey::simulate_frame(scene, sensor, poses[i].building_from_sensor, noise, seed, i);
      if (f.all_invalid()) {
        all_invalid.push_back(i);
        warning("frame " + survey::frame_stem(out, i) + ": every pixel is invalid (written anyway)");
      }
      valid += f.image.valid_count();
      pixels += f.image.size();
      survey::write_frame(run_dir.path(), i, f.image, preview, sensor.ambiguity_range());
      gt << survey::format_tum(poses[i]) << "\n";
    }
    progress.update(poses.size());
    progress.finish();
    core::write_file_atomic((std::filesystem::path(run_dir.path()) / "groundtruth.txt").string(), gt.str());
    nlohmann::json sj = nlohmann::json::parse(survey::sensor_to_json(sensor));
    sj["noise_options"] = nlohmann::json::parse(survey::noise_options_to_json(noise));
    sj["seed"] = seed;
    sj["model"] = file;
    const Eigen::Vector3d origin = b.frame.origin_in_crs();
    sj["building_origin_in_crs"] = {origin.x(), origin.y(), origin.z()};
    sj["frames"] = poses.size();
    core::write_file_atomic((std::filesystem::path(run_dir.path()) / "sensor.json").string(),
                            sj.dump(2, ' ', false, kJsonReplaceInvalidUtf8) + "\n");
    run_dir.commit();

    const double fraction = pixels ? static_cast<double>(valid) / pixels : 0.0;
    if (as_json) {
      std::cout << nlohmann::json{{"output", out},
                                  {"frames", poses.size()},
                                  {"valid_fraction", fraction},
                                  {"all_invalid_frames", all_invalid}}
                       .dump(2, ' ', false, kJsonReplaceInvalidUtf8)
                << "\n";
    } else {
      std::cerr << "bimloc: wrote " << poses.size() << " frames to " << out << " ("
                << static_cast<int>(100 * fraction + 0.5) << "% valid pixels, " << all_invalid.size()
                << " all-invalid frames)\n";
    }
    return kExitOk;
  });
}

}  // namespace bimloc::apps
