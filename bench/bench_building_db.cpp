// The building database against the CityGML file, in one run: what a positioning call pays before it
// can locate a frame.
//
//   model     read_citygml(FILE) + build_location_map (what `bimloc locate FILE` did before)
//   database  BuildingDb(DB) (manifest and local frame) + location_map() (the stored map)
//   open      BuildingDb(DB) alone (SQLite open, manifest, PROJ set-up of the frame)
// and, for reference, one locate() of a simulated frame of the sample floor. The database is
// prepared once in a temp dir. Each repetition runs in this process; median and p95 are printed.
//
// Usage: bench_building_db [--reps N] [--json]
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
#include "bimloc/model/citygml_reader.h"
#include "bimloc/registration/evaluation/synthetic_frames.h"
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
  int reps = 15;
  bool as_json = false;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--reps" && i + 1 < argc) {
      reps = std::max(1, std::atoi(argv[++i]));
    } else if (a == "--json") {
      as_json = true;
    } else {
      std::cerr << "usage: bench_building_db [--reps N] [--json]\n";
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
  std::filesystem::remove_all(dir);
  if (as_json) {
    auto j = [](const Stats& s) { return nlohmann::json{{"median_ms", s.median}, {"p95_ms", s.p95}}; };
    std::cout << nlohmann::json{{"reps", reps},        {"model", j(model)},   {"database", j(database)},
                                {"open", j(open)},     {"locate", j(locate)}, {"ratio", model.median / database.median},
                                {"db_bytes", db_bytes}}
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
  return 0;
}
