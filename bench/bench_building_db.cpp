// The building database against the CityGML file, in one run: what a positioning call pays before it
// can locate a frame.
//
//   model     read_citygml(FILE) + build_location_map (what `bimloc locate FILE` did before)
//   database  BuildingDb(DB) (manifest and local frame) + location_map() (the stored map)
//   open      BuildingDb(DB) alone (SQLite open, manifest, PROJ set-up of the frame)
// and, for reference, one locate() of a simulated frame of the sample floor. The database is
// prepared once in a temp dir. Each repetition runs in this process; median and p95 are printed.
//
// Maps from scans, on PCL's two laser scans of one room (tests/data/pcl-room-scans-ndt): room_scan2
// located in a map of room_scan1 with no guess, ours (locate_in_scan_map) against the peer pipeline
// (PCL FPFH + SampleConsensusPrerejective + ICP, registration/pcl_ndt.h), both timed per call and
// compared with PCL's NDT from the PCL tutorial's initial guess (the reference pose).
//
// Usage: bench_building_db [--reps N] [--scan-reps N] [--json]
#include <unistd.h>

#include <nlohmann/json.hpp>

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <functional>
#include <iomanip>
#include <iostream>
#include <string>
#include <vector>

#include "bimloc/core/atomic_file.h"
#include "bimloc/mapping/building_db.h"
#include "bimloc/mapping/scan_map.h"
#include "bimloc/model/citygml_reader.h"
#include "bimloc/registration/evaluation/synthetic_frames.h"
#include "bimloc/registration/frame.h"
#include "bimloc/registration/pcl_ndt.h"
#include "bimloc/survey/lights/lights.h"

using namespace bimloc;

namespace {
struct Stats {
  double median = 0, p95 = 0;
};
Stats measure(int reps, const std::function<void()>& f) {
  std::vector<double> ms;
  for (int i = 0; i < reps; ++i) {
    const auto t0 = std::chrono::steady_clock::now();
    f();
    ms.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
  }
  std::sort(ms.begin(), ms.end());
  return {ms[ms.size() / 2], ms[std::min(ms.size() - 1, static_cast<std::size_t>(0.95 * (ms.size() - 1) + 0.5))]};
}
}  // namespace

int main(int argc, char** argv) {
  int reps = 15, scan_reps = 5;
  bool as_json = false;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--reps" && i + 1 < argc) {
      reps = std::max(1, std::atoi(argv[++i]));
    } else if (a == "--scan-reps" && i + 1 < argc) {
      scan_reps = std::max(1, std::atoi(argv[++i]));
    } else if (a == "--json") {
      as_json = true;
    } else {
      std::cerr << "usage: bench_building_db [--reps N] [--scan-reps N] [--json]\n";
      return 2;
    }
  }
  const std::string model_path = std::string(BIMLOC_DATA_DIR) + "/office_floor.gml";
  const std::filesystem::path dir =
      std::filesystem::temp_directory_path() / ("bimloc_bench_db_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  const std::string db_path = (dir / "office.gpkg").string();
  const model::Building building = model::read_citygml(model_path);
  {
    mapping::PrepareInputs in;
    in.model_path = model_path;
    in.building = &building;
    in.lights = survey::extract_lights(building).lights;
    core::AtomicFile out(db_path, ".gpkg");
    mapping::write_building_db(out, in);
    out.commit();
  }
  const Stats model = measure(reps, [&] {
    const model::Building b = model::read_citygml(model_path);
    const registration::LocationMap m = registration::build_location_map(b);
    if (m.rooms.empty()) std::abort();
  });
  const Stats database = measure(reps, [&] {
    const mapping::BuildingDb db(db_path);
    const registration::LocationMap m = db.location_map();
    if (m.rooms.empty()) std::abort();
  });
  const Stats open = measure(reps, [&] { const mapping::BuildingDb db(db_path); });
  const registration::LocationMap map = mapping::BuildingDb(db_path).location_map();
  const registration::synthetic::Simulator sim(building, BIMLOC_DATA_DIR);
  const auto pts = sim.frame(registration::synthetic::pose_in(building, 11.5, 2.5, 1.5, -M_PI / 4, -0.35), 3);
  const Stats locate = measure(reps, [&] { (void)registration::locate(map, pts); });
  const auto db_bytes = std::filesystem::file_size(db_path);

  // Scans.
  auto load = [](const std::string& name) {
    std::vector<Eigen::Vector3f> out;
    for (const auto& p :
         registration::read_frame_pcd(std::string(BIMLOC_PUBLIC_DATA_DIR) + "/pcl-room-scans-ndt/" + name).points)
      if (p.allFinite()) out.push_back(p);
    return out;
  };
  const auto scan1 = load("room_scan1.pcd"), scan2 = load("room_scan2.pcd");
  const mapping::ScanMapResult sm =
      mapping::build_scan_map({{"hall", "room_scan1.pcd", scan1, Eigen::Vector3d::UnitZ()}});
  if (sm.status != core::Status::ok) {
    std::cerr << "bench_building_db: " << sm.reason << "\n";
    return 1;
  }
  registration::PclNdtOptions no;
  no.source_voxel = 0.2;
  no.target_voxel = 0.1;
  Eigen::Isometry3d guess = Eigen::Isometry3d::Identity();
  guess.linear() = Eigen::AngleAxisd(0.6931, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  guess.translation() = Eigen::Vector3d(1.79387, 0.720047, 0);
  const Eigen::Isometry3d reference =
      registration::align_pcl_ndt(registration::PclNdtTarget::build(scan1, no), scan2, guess, no).building_from_sensor;
  mapping::ScanLocateResult ours;
  const Stats scan_ours = measure(scan_reps, [&] { ours = mapping::locate_in_scan_map(sm.map, sm.rooms, scan2); });
  registration::FpfhRansacResult peer;
  const Stats scan_peer = measure(scan_reps, [&] { peer = registration::align_fpfh_ransac(scan1, scan2); });
  const double ours_dt = registration::translation_error_m(ours.scan_from_sensor, reference),
               ours_dr = registration::rotation_error_deg(ours.scan_from_sensor, reference),
               peer_dt = registration::translation_error_m(peer.target_from_source, reference),
               peer_dr = registration::rotation_error_deg(peer.target_from_source, reference);
  std::filesystem::remove_all(dir);
  if (as_json) {
    auto j = [](const Stats& s) { return nlohmann::json{{"median_ms", s.median}, {"p95_ms", s.p95}}; };
    std::cout << nlohmann::json{{"reps", reps},
                                {"model", j(model)},
                                {"database", j(database)},
                                {"open", j(open)},
                                {"locate", j(locate)},
                                {"ratio", model.median / database.median},
                                {"db_bytes", db_bytes},
                                {"scan_ours", j(scan_ours)},
                                {"scan_fpfh_ransac_icp", j(scan_peer)},
                                {"scan_ours_status", std::string(core::to_string(ours.status))},
                                {"scan_ours_from_ndt", {ours_dt, ours_dr}},
                                {"scan_fpfh_from_ndt", {peer_dt, peer_dr}}}
                     .dump(2)
              << "\n";
    return 0;
  }
  std::cout << std::fixed << std::setprecision(1) << "office_floor.gml, " << reps << " repetitions, database "
            << db_bytes / 1e6 << " MB\n";
  auto line = [](const char* name, const Stats& s) {
    std::cout << "  " << std::left << std::setw(40) << name << std::right << " median " << std::setw(7) << s.median
              << " ms  p95 " << std::setw(7) << s.p95 << " ms\n";
  };
  line("model: read + build map", model);
  line("database: open + load map", database);
  line("database: open (manifest, frame)", open);
  line("locate one frame (for reference)", locate);
  std::cout << "  model / database: " << std::setprecision(1) << model.median / database.median << "x\n";
  std::cout << "room_scan2 in a map of room_scan1 (PCL laser scans), no guess, " << scan_reps << " repetitions\n";
  line("ours (locate_in_scan_map)", scan_ours);
  line("PCL FPFH + RANSAC + ICP", scan_peer);
  std::cout << std::setprecision(3) << "  from PCL NDT (tutorial guess): ours " << ours_dt << " m " << ours_dr
            << " deg (" << core::to_string(ours.status) << "), FPFH+RANSAC+ICP " << peer_dt << " m " << peer_dr
            << " deg\n"
            << std::setprecision(1) << "  FPFH+RANSAC+ICP / ours: " << scan_peer.median / scan_ours.median << "x\n";
  return 0;
}
