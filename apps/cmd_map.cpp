// bimloc map grid FILE|BUILDING.gpkg [--storey N] [--resolution M] [--no-furniture] [--png] -o OUT [--json]
// bimloc map build --scan ROOM=SCAN.pcd|.ply [--scan ...] [--up ROOM=ux,uy,uz] [--voxel M] -o BUILDING.gpkg [--json]
// bimloc map walk FILE|BUILDING.gpkg DIR -o OUT [--start x,y,z,yaw_deg] [--sensor NAME] [--voxel M] [--resolution M]
// [--laser CSV] bimloc map compare MODEL|BUILDING.gpkg SCAN.pcd|.ply [--frame building|crs] [--max-distance M]
//                    [--coverage-distance M] [--scale M] [--cloud OUT.ply] [--plan OUT.png] [--csv OUT.csv] [--json]
//
// The as-built check (mapping/compare.h): a scan registered to the model against its surfaces.
#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <iomanip>
#include <iostream>
#include <optional>
#include <set>
#include <sstream>

#include "bimloc/core/angles.h"
#include "bimloc/core/atomic_file.h"
#include "bimloc/core/text.h"
#include "bimloc/mapping/building_db.h"
#include "bimloc/mapping/compare.h"
#include "bimloc/mapping/occupancy.h"
#include "bimloc/mapping/scan_map.h"
#include "bimloc/mapping/walk.h"
#include "bimloc/registration/frame.h"
#include "bimloc/registration/multipath.h"
#include "bimloc/survey/common/image_io.h"
#include "bimloc/survey/tof/poses.h"
#include "bimloc/survey/tof/sensor.h"
#include "bimloc/viewer/deviation.h"
#include "bimloc/viewer/overlay.h"

#include "cli_util.h"
#include "commands.h"
#include "locate_sequence.h"
#include "model_io.h"
#include "sensor_dir.h"

namespace bimloc::apps {
namespace {

using nlohmann::json;

int run_map_compare(int argc, char** argv) {
  CLI::App app{"Compare a scan registered to the model with the model's surfaces: deviation and coverage per surface",
               "map compare"};
  std::string model_path, scan_path, frame = "building", cloud_path, plan_path, csv_path;
  mapping::CompareOptions o;
  double scale = 0.05;
  bool as_json = false;
  viewer::FloorPlanOptions plan_options;
  app.add_option("MODEL", model_path, "CityGML file or building database")->required();
  app.add_option("SCAN", scan_path, "scan registered to the model: PCD (x y z) or PLY (vertices)")->required();
  app.add_option("--frame", frame,
                 "building (the model's local frame, as `bimloc sample` writes) | crs (its source CRS)")
      ->check(CLI::IsMember({"building", "crs"}))
      ->capture_default_str();
  app.add_option("--max-distance", o.max_distance_m, "m: farther points are not explained by any surface")
      ->capture_default_str();
  app.add_option("--coverage-distance", o.coverage_distance_m,
                 "m: a surface point with a scan point this close is covered")
      ->capture_default_str();
  app.add_option("--scale", scale, "m: deviation of full colour in --cloud and --plan")->capture_default_str();
  app.add_option("--cloud", cloud_path, "write the scan as PLY coloured by deviation (building frame)");
  app.add_option("--plan", plan_path, "write a floor-plan PNG with the scan coloured by deviation");
  app.add_option("--plan-storey", plan_options.storey, "storey drawn on the plan (-1: all)")->capture_default_str();
  app.add_option("--csv", csv_path, "write the per-surface table as CSV");
  app.add_flag("--json", as_json, "print one JSON document on stdout");
  if (int rc = parse(app, argc, argv); rc >= 0) return rc;
  return guarded([&] {
    check_options([&] { o.check(); },
                  {{"max_distance_m", "--max-distance"}, {"coverage_distance_m", "--coverage-distance"}});
    if (!(scale > 0 && scale <= 10)) throw std::invalid_argument("--scale: a deviation in (0, 10] m");
    check_options([&] { plan_options.check(); }, {{"storey", "--plan-storey"}});
    const model::Building b = load_model(model_path);
    const std::vector<Eigen::Vector3d> raw = read_point_file(scan_path);
    std::vector<Eigen::Vector3f> scan;
    scan.reserve(raw.size());
    for (const Eigen::Vector3d& p : raw) {
      const Eigen::Vector3d q = frame == "crs" ? b.frame.building_from_crs(p) : p;
      if (!q.allFinite() || q.cwiseAbs().maxCoeff() > 1e5)
        throw std::runtime_error(scan_path + ": a point more than 100 km from the model's origin (" +
                                 (frame == "crs" ? std::string("is it in the model's CRS?")
                                                 : std::string("is it in the CRS? give --frame crs")) +
                                 ")");
      scan.push_back(q.cast<float>());
    }
    if (scan.empty()) throw std::runtime_error(scan_path + ": the scan holds no point");
    const mapping::CompareResult r = mapping::compare_to_model(b, scan, o);

    // A scan nowhere near the model is not registered to it: nothing to report, nothing written.
    if (r.matched_points == 0) {
      std::ostringstream m;
      m << scan_path << ": no point lies within " << o.max_distance_m
        << " m of the model (is the scan registered to it? --frame?)";
      throw std::runtime_error(m.str());
    }
    json surfaces = json::array();
    std::ostringstream csv;
    csv << "id,class,room,area_m2,points,mean_m,rms_m,p95_abs_m,coverage\n";
    for (const auto& s : r.surfaces) {
      surfaces.push_back({{"id", s.id},
                          {"class", std::string(model::to_string(s.cls))},
                          {"room", s.room},
                          {"area_m2", s.area_m2},
                          {"points", s.points},
                          {"mean_m", s.mean_m},
                          {"rms_m", s.rms_m},
                          {"p95_abs_m", s.p95_abs_m},
                          {"coverage", s.coverage}});
      csv << std::setprecision(6) << s.id << ',' << model::to_string(s.cls) << ',' << s.room << ',' << s.area_m2 << ','
          << s.points << ',' << s.mean_m << ',' << s.rms_m << ',' << s.p95_abs_m << ',' << s.coverage << '\n';
    }
    // Everything is drawn before anything is written: a failing --plan leaves no output behind.
    core::OutputSet outputs;
    if (!cloud_path.empty()) outputs.add_content(cloud_path, viewer::deviation_cloud_ply(scan, r.deviation_m, scale));
    if (!plan_path.empty())
      check_options(
          [&] {
            outputs.add_content(
                plan_path,
                viewer::encode_png(viewer::render_deviation_plan(b, scan, r.deviation_m, scale, plan_options).image,
                                   plan_path));
          },
          {{"storey", "--plan-storey"}});
    if (!csv_path.empty()) outputs.add_content(csv_path, csv.str());
    outputs.commit();

    const json j = {{"model", model_path},          {"scan", scan_path},
                    {"scan_points", r.scan_points}, {"matched_points", r.matched_points},
                    {"mean_abs_m", r.mean_abs_m},   {"p95_abs_m", r.p95_abs_m},
                    {"surfaces", surfaces}};
    if (as_json) {
      std::cout << j.dump(2, ' ', false, kJsonReplaceInvalidUtf8) << "\n";
    } else {
      std::cout << std::fixed << std::setprecision(3) << scan_path << ": " << r.matched_points << " of "
                << r.scan_points << " points within " << o.max_distance_m << " m of the model, |deviation| mean "
                << r.mean_abs_m << " m, p95 " << r.p95_abs_m << " m\n";
      std::cout << "surface                          points    mean_m     p95_m  coverage\n";
      for (const auto& s : r.surfaces) {
        if (s.points == 0) continue;
        std::cout << std::left << std::setw(32) << s.id << std::right << std::setw(7) << s.points << std::setw(10)
                  << s.mean_m << std::setw(10) << s.p95_abs_m << std::setw(10) << s.coverage << "\n";
      }
    }
    return kExitOk;
  });
}

int run_map_build(int argc, char** argv) {
  CLI::App app{"Build a positioning database from survey scans, one room per scan (no model needed)", "map build"};
  std::vector<std::string> scans, ups;
  std::string out;
  mapping::ScanMapOptions o;
  bool as_json = false;
  app.add_option("--scan", scans, "ROOM=SCAN.pcd|.ply: a registered scan of one room (repeat for more rooms)")
      ->required();
  app.add_option("--up", ups, "ROOM=ux,uy,uz: the up direction in that scan's frame (default 0,0,1)");
  app.add_option("--voxel", o.voxel_m, "m: one point per voxel")->capture_default_str();
  app.add_option("--max-range", o.max_range_m, "m: farther points (from the scan's origin) are dropped")
      ->capture_default_str();
  app.add_option("-o,--output", out, "BUILDING.gpkg")->required();
  app.add_flag("--json", as_json, "print a JSON summary on stdout");
  if (int rc = parse(app, argc, argv); rc >= 0) return rc;
  return guarded([&] {
    check_options([&] { o.check(); }, {{"voxel_m", "--voxel"}, {"max_range_m", "--max-range"}});
    auto split_room = [](const std::string& text, const char* option) {
      const auto eq = text.find('=');
      if (eq == std::string::npos || eq == 0 || eq + 1 == text.size())
        throw std::invalid_argument(std::string(option) + ": '" + text + "' is not ROOM=VALUE");
      return std::make_pair(text.substr(0, eq), text.substr(eq + 1));
    };
    std::vector<mapping::ScanRoom> rooms;
    std::vector<mapping::ScanSource> sources;
    for (const std::string& sc : scans) {
      const auto [room, path] = split_room(sc, "--scan");
      for (const auto& r : rooms)
        if (r.id == room) throw std::invalid_argument("--scan: room '" + room + "' given twice");
      mapping::ScanRoom r;
      r.id = room;
      r.source = path;
      for (const Eigen::Vector3d& p : read_point_file(path)) {
        if (p.cwiseAbs().maxCoeff() > 1e5)
          throw std::runtime_error(path +
                                   ": a point more than 100 km from the scan's origin (reduce it to a local frame)");
        r.points_in_scan.push_back(p.cast<float>());
      }
      rooms.push_back(std::move(r));
      sources.push_back({path, mapping::sha256_hex(core::read_file(path))});
    }
    for (const std::string& u : ups) {
      const auto [room, value] = split_room(u, "--up");
      const std::vector<double> v = numbers(value, 3, "--up (ux,uy,uz)", 1e3);
      bool found = false;
      for (auto& r : rooms)
        if (r.id == room) r.up_in_scan = Eigen::Vector3d(v[0], v[1], v[2]), found = true;
      if (!found) throw std::invalid_argument("--up: no --scan for room '" + room + "'");
      if (Eigen::Vector3d(v[0], v[1], v[2]).norm() < 1e-6)
        throw std::invalid_argument("--up: '" + u + "' is not a direction");
    }
    const mapping::ScanMapResult m = mapping::build_scan_map(rooms, o);
    if (m.status != core::Status::ok) throw std::runtime_error(m.reason);
    const json options = {
        {"voxel_m", o.voxel_m}, {"max_range_m", o.max_range_m}, {"wall_min_area_m2", o.wall_min_area_m2}};
    core::AtomicFile output(out, ".gpkg");
    mapping::write_scan_db(output, m, sources, options.dump());
    output.commit();
    json j = {{"output", out}, {"rooms", json::array()}};
    for (const auto& f : m.rooms)
      j["rooms"].push_back({{"room", f.id},
                            {"source", f.source},
                            {"points", f.points},
                            {"walls", f.walls},
                            {"floor_z", f.floor_z},
                            {"ceiling_z", f.ceiling_z}});
    if (as_json) {
      std::cout << j.dump(2, ' ', false, kJsonReplaceInvalidUtf8) << "\n";
    } else {
      std::cout << "wrote " << out << "\n";
      for (const auto& f : m.rooms)
        std::cout << std::fixed << std::setprecision(2) << "  " << f.id << ": " << f.points << " points, " << f.walls
                  << " walls, floor " << f.floor_z << " m, ceiling " << f.ceiling_z << " m (" << f.source << ")\n";
    }
    return kExitOk;
  });
}

}  // namespace

int run_map_grid(int argc, char** argv) {
  CLI::App app{"An occupancy grid of one storey from the model, in the ROS map_server format (PGM + YAML)", "map grid"};
  std::string file, out;
  mapping::GridOptions o;
  bool no_furniture = false, png = false, as_json = false;
  app.add_option("FILE", file, "CityGML file or building database")->required();
  app.add_option("--storey", o.storey, "storey index, as `bimloc info` numbers them")->capture_default_str();
  app.add_option("--resolution", o.resolution_m, "m: cell side")->capture_default_str();
  app.add_option("--min-height", o.min_height_m, "m above the floor: the robot's height band starts here")
      ->capture_default_str();
  app.add_option("--max-height", o.max_height_m, "m above the floor: and ends here")->capture_default_str();
  app.add_option("--padding", o.padding_m, "m of unknown cells around the rooms")->capture_default_str();
  app.add_flag("--no-furniture", no_furniture, "furniture and installations are not obstacles (the structure alone)");
  app.add_flag("--png", png, "also write OUT/storey_N.png (the same picture, for a person)");
  app.add_option("-o,--output", out, "output directory: OUT/storey_N.pgm and OUT/storey_N.yaml")->required();
  app.add_flag("--json", as_json, "print a JSON summary on stdout");
  if (int rc = parse(app, argc, argv); rc >= 0) return rc;
  return guarded([&] {
    o.furniture = !no_furniture;
    check_options([&] { o.check(); }, {{"storey", "--storey"},
                                       {"resolution_m", "--resolution"},
                                       {"padding_m", "--padding"},
                                       {"min_height_m", "--min-height/--max-height"}});
    const model::Building b = load_model(file);
    if (static_cast<std::size_t>(o.storey) >= b.storeys.size())
      throw std::invalid_argument("--storey " + std::to_string(o.storey) + ": " + file + " has " +
                                  std::to_string(b.storeys.size()) + " storey(s), numbered from 0");
    const mapping::OccupancyGrid g = mapping::occupancy_from_model(b, o);
    std::filesystem::create_directories(out);
    const std::string stem = "storey_" + std::to_string(o.storey);
    const std::string pgm = (std::filesystem::path(out) / (stem + ".pgm")).string();
    const std::string yaml = (std::filesystem::path(out) / (stem + ".yaml")).string();
    const std::string png_path = (std::filesystem::path(out) / (stem + ".png")).string();
    core::OutputSet outputs;
    const std::string raster = mapping::map_server_pgm(g);
    outputs.add_content(pgm, raster);
    outputs.add_content(yaml, mapping::map_server_yaml(g, stem + ".pgm"));
    if (png) {
      const std::string pixels = raster.substr(raster.size() - g.cells.size());
      outputs.add_content(png_path, survey::encode_png(reinterpret_cast<const std::uint8_t*>(pixels.data()), g.width,
                                                       g.height, 1, png_path));
    }
    outputs.commit();
    const json j = {{"pgm", pgm},
                    {"yaml", yaml},
                    {"png", png ? json(png_path) : json(nullptr)},
                    {"storey", o.storey},
                    {"floor_z_local", g.floor_z},
                    {"width", g.width},
                    {"height", g.height},
                    {"resolution_m", g.resolution_m},
                    {"origin_local", {g.origin_in_building.x(), g.origin_in_building.y()}},
                    {"cells",
                     {{"free", g.count(mapping::OccupancyGrid::kFree)},
                      {"occupied", g.count(mapping::OccupancyGrid::kOccupied)},
                      {"unknown", g.count(mapping::OccupancyGrid::kUnknown)}}}};
    if (as_json)
      std::cout << j.dump(2, ' ', false, kJsonReplaceInvalidUtf8) << "\n";
    else
      std::cout << "storey " << o.storey << ": " << g.width << " x " << g.height << " cells of " << g.resolution_m
                << " m -> " << yaml << "\n";
    return kExitOk;
  });
}

// Parses "x,y,z,yaw_deg" (building frame, m; yaw counter-clockwise from +x) into a level pose
// looking along the yaw.
Eigen::Isometry3d start_from_text(const std::string& text) {
  const std::vector<double> v = numbers(text, 4, "--start (x,y,z,yaw_deg)");
  return survey::pose_from_yaw_pitch_roll({v[0], v[1], v[2]}, core::rad_from_deg(v[3]), 0.0, 0.0);
}

int run_map_walk(int argc, char** argv) {
  CLI::App app{
      "Map a walk of ToF frames: odometry anchored to the model, the voxel map, occupancy grids and "
      "virtual laser scans",
      "map walk"};
  std::string file, dir, out, start_text, laser_path;
  mapping::MapWalkOptions o;
  double resolution = 0.05;
  bool as_json = false, quiet = false;
  app.add_option("FILE", file, "CityGML file or building database")->required();
  app.add_option("DIR", dir, "directory of organized frames DIR/*.pcd (as `bimloc simulate` writes), in name order")
      ->required();
  app.add_option("-o,--output", out,
                 "output directory: trajectory.txt, map.pcd, storey_N.pgm + .yaml, scans.csv (and fused_scans.csv)")
      ->required();
  app.add_option("--start", start_text,
                 "x,y,z,yaw_deg: where the walk starts (building frame; known to 0.3 m and 5 deg); without it the "
                 "first frames the model places without doubt anchor the walk");
  app.add_option("--voxel", o.map.voxel_m, "m: the map's voxel size")->capture_default_str();
  app.add_option("--resolution", resolution, "m: cell side of the occupancy grids")->capture_default_str();
  app.add_option("--robot-height", o.obstacles.max_height_m, "m above the floor: higher is no obstacle")
      ->capture_default_str();
  app.add_option("--laser", laser_path,
                 "a real 2D scan per frame (CSV as scans.csv, same origin and heading, one line per frame): "
                 "fused with the virtual scans into fused_scans.csv");
  std::string sensor_name;
  app.add_option("--sensor", sensor_name,
                 "sr4000|sr4000_15mhz|camcube|kinect2|PRESET.json: the camera's non-ambiguity range and the multipath "
                 "the model predicts for its pixel grid, for the model's fixes; default: DIR/sensor.json of a "
                 "`simulate` run, else none");
  app.add_flag("--json", as_json, "print a JSON summary on stdout");
  add_quiet_flag(app, quiet);
  if (int rc = parse(app, argc, argv); rc >= 0) return rc;
  return guarded([&] {
    check_options([&] { o.check(); }, {{"voxel_m", "--voxel"}, {"min_height_m", "--robot-height"}});
    const std::optional<survey::SensorModel> sensor = frames_sensor(sensor_name, dir);
    if (sensor) o.tracking.locate.fine.ambiguity_range_m = sensor->ambiguity_range();
    if (!(resolution >= 0.005 && resolution <= 10)) throw std::invalid_argument("--resolution: in [0.005, 10] m");
    const std::optional<Eigen::Isometry3d> start =
        start_text.empty() ? std::nullopt : std::optional<Eigen::Isometry3d>(start_from_text(start_text));
    const FrameSequence seq = list_frame_sequence(dir);
    std::vector<mapping::LaserScan> laser;
    if (!laser_path.empty()) {
      core::require_regular_file(laser_path);
      laser = mapping::parse_scans_csv(core::read_file(laser_path), laser_path);
      if (laser.size() != seq.frames.size())
        throw std::runtime_error(laser_path + ": " + std::to_string(laser.size()) + " scans for " +
                                 std::to_string(seq.frames.size()) + " frames (one line per frame)");
    }
    model::Building b;
    registration::LocationMap map;
    if (mapping::is_sqlite_file(file)) {
      const mapping::BuildingDb db(file);
      if (db.manifest().kind == "scans")
        throw std::invalid_argument(file + " was made from scans: map walk needs a building model");
      b = db.building();
      map = db.has_location_map() ? db.location_map() : registration::build_location_map(b);
      map.building = std::make_shared<const model::Building>(b);
    } else {
      b = load_model(file);
      map = registration::build_location_map(b);
    }
    if (sensor)
      o.tracking.locate.multipath =
          registration::MultipathModel::build(b, sensor->camera, sensor->modulation_frequency);
    core::OutputDirectory run_dir(out, "bimloc map walk");
    const std::filesystem::path od(run_dir.path());

    mapping::MapWalk walk(map, o);
    if (start) walk.start(*start);
    core::Progress progress("map walk: frames", seq.frames.size(), progress_options(quiet));
    for (std::size_t i = 0; i < seq.frames.size(); ++i) {
      progress.update(i);
      const registration::RawFrame f = registration::read_frame_pcd(seq.frames[i]);
      if (f.height < 2)
        throw std::runtime_error(seq.frames[i] + ": an organized frame is needed (HEIGHT > 1) for the obstacle image");
      if (o.tracking.locate.multipath)
        if (const std::string why = o.tracking.locate.multipath->frame_mismatch(f.width, f.height); !why.empty())
          throw std::runtime_error(seq.frames[i] + ": " + why + " (--sensor)");
      walk.add(f.points, f.width, f.height, seq.stamps[i]);
    }
    walk.finish();
    progress.update(seq.frames.size());
    progress.finish();

    std::ostringstream tum;
    std::vector<mapping::LaserScan> scans, fused;
    int ok = 0, ambiguous = 0, failed = 0, fixes = 0, degenerate = 0;
    std::vector<double> times;
    std::set<int> storeys;
    for (std::size_t i = 0; i < walk.frames().size(); ++i) {
      const mapping::WalkFrame& f = walk.frames()[i];
      times.push_back(f.odometry_map_ms);
      fixes += f.fix_taken, degenerate += f.degenerate;
      if (f.status == core::Status::failed) {
        ++failed;
        continue;
      }
      (f.status == core::Status::ok ? ok : ambiguous) += 1;
      // The trajectory holds the poses known to AnchorOptions::max_ok_sigma_m; a bridged stretch
      // is left out (its frames still give scans, placed as well as the odometry could).
      if (f.status == core::Status::ok) tum << survey::format_tum({f.timestamp, f.building_from_sensor}) << "\n";
      scans.push_back(f.scan);
      if (!laser.empty()) {
        fused.push_back(mapping::fuse_scans(laser[i], f.scan));
        fused.back().timestamp = f.timestamp;
      }
      // The storey under the camera: the highest whose floor lies below it.
      int best = -1;
      for (std::size_t s = 0; s < b.storeys.size(); ++s)
        if (b.storeys[s].elevation <= f.building_from_sensor.translation().z() &&
            (best < 0 || b.storeys[s].elevation > b.storeys[static_cast<std::size_t>(best)].elevation))
          best = static_cast<int>(s);
      if (best >= 0) storeys.insert(best);
    }
    if (ok == 0)  // nothing written: an earlier OUT stays as it was
      throw std::runtime_error(dir +
                               ": no frame was placed with confidence (no fix from the model agreed with the "
                               "odometry; is --start right?)");
    const std::vector<mapping::MapVoxel> voxels = walk.map().voxels();
    core::write_file_atomic((od / "trajectory.txt").string(), tum.str());
    core::write_file_atomic((od / "map.pcd").string(), mapping::voxel_map_pcd(voxels));
    core::write_file_atomic((od / "scans.csv").string(), mapping::scans_csv(scans));
    if (!laser.empty()) core::write_file_atomic((od / "fused_scans.csv").string(), mapping::scans_csv(fused));
    json grids = json::array();
    for (int s : storeys) {
      mapping::GridOptions go;
      go.storey = s;
      go.resolution_m = resolution;
      go.max_height_m = o.obstacles.max_height_m;
      const mapping::OccupancyGrid g =
          mapping::occupancy_from_map(voxels, b.storeys[static_cast<std::size_t>(s)].elevation, go);
      if (g.width == 0) continue;
      const std::string stem = "storey_" + std::to_string(s);
      core::write_file_atomic((od / (stem + ".pgm")).string(), mapping::map_server_pgm(g));
      core::write_file_atomic((od / (stem + ".yaml")).string(), mapping::map_server_yaml(g, stem + ".pgm"));
      grids.push_back({{"storey", s}, {"width", g.width}, {"height", g.height}});
    }
    run_dir.commit();
    std::sort(times.begin(), times.end());
    const double median = times[times.size() / 2];
    const double p95 =
        times[std::min(times.size() - 1, static_cast<std::size_t>(0.95 * static_cast<double>(times.size())))];
    if (as_json) {
      const json j = {{"frames", walk.frames().size()},
                      {"ok", ok},
                      {"ambiguous", ambiguous},
                      {"failed", failed},
                      {"fixes", fixes},
                      {"degenerate_odometry", degenerate},
                      {"keyframes", walk.odometry().keyframes()},
                      {"voxels", voxels.size()},
                      {"voxel_m", o.map.voxel_m},
                      {"grids", grids},
                      {"odometry_map_ms_median", median},
                      {"odometry_map_ms_p95", p95},
                      {"output", out}};
      std::cout << j.dump(2, ' ', false, kJsonReplaceInvalidUtf8) << "\n";
    } else {
      std::cout << walk.frames().size() << " frames: " << ok << " ok, " << ambiguous << " ambiguous (bridged), "
                << failed << " not placed; " << fixes << " model fixes; map " << voxels.size() << " voxels of "
                << o.map.voxel_m << " m; odometry + map " << std::fixed << std::setprecision(1) << median
                << " ms median -> " << out << "\n";
    }
    return kExitOk;
  });
}

int run_map(int argc, char** argv) {
  return run_subcommands(
      "map",
      "Usage: bimloc map <build|compare|grid|walk> ...  (bimloc map <sub> --help)\n"
      "  build    a positioning database from survey scans, one room per scan\n"
      "  grid     an occupancy grid of a storey from the model (ROS map_server PGM + YAML)\n"
      "  walk     map a walk of ToF frames: anchored trajectory, voxel map, grids, virtual scans\n"
      "  compare  a scan registered to the model against its surfaces: deviation and coverage per "
      "surface\n",
      {{"build", run_map_build}, {"compare", run_map_compare}, {"grid", run_map_grid}, {"walk", run_map_walk}}, argc,
      argv);
}

}  // namespace bimloc::apps
