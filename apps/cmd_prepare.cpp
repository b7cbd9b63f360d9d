// bimloc prepare FILE -o BUILDING.gpkg [--lights LIST] [--rules RULES.json] [--images DB.sqlite] [--no-map]
//                [--json]
// bimloc path BUILDING.gpkg FROM_ROOM TO_ROOM [--json]
//
// The building database (mapping/building_db.h): prepared once from the model, then given to locate,
// upview, images and path in place of the CityGML file.
#include <nlohmann/json.hpp>

#include <filesystem>
#include <iomanip>
#include <iostream>

#include "bimloc/core/atomic_file.h"
#include "bimloc/mapping/building_db.h"
#include "bimloc/survey/images/images.h"
#include "bimloc/survey/lights/lights.h"
#include "bimloc/survey/lights/lights_io.h"

#include "cli_util.h"
#include "commands.h"
#include "model_io.h"

namespace bimloc::apps {

int run_prepare(int argc, char** argv) {
  CLI::App app{
      "Prepare the building database (GeoPackage): layers in the source CRS, room graph, light database, "
      "registration map, manifest",
      "prepare"};
  std::string file, out, lights_path, rules_path, images_path;
  bool no_map = false, as_json = false;
  mapping::PrepareOptions options;
  app.add_option("FILE", file, "CityGML file")->required();
  app.add_option("-o,--output", out, "BUILDING.gpkg")->required();
  app.add_option("--lights", lights_path,
                 "surveyed light list (CSV or GeoJSON, building frame of this model) instead of the model's lights");
  app.add_option("--rules", rules_path, "luminaire rules for the model's lights (JSON; fields of survey::LightRules)");
  app.add_option("--images", images_path, "reference-image database (`bimloc images build`) to include");
  app.add_flag("--no-map", no_map,
               "do not build the registration map (a smaller database; locate then builds the map from the stored "
               "model each time)");
  app.add_option("--density", options.map.sample_density, "model points per m² of the registration map")
      ->capture_default_str();
  app.add_flag("--json", as_json, "print a JSON summary on stdout");
  bool quiet = false;
  add_quiet_flag(app, quiet);
  if (int rc = parse(app, argc, argv); rc >= 0) return rc;
  return guarded([&] {
    options.registration_map = !no_map;
    check_options([&] { options.check(); }, {{"sample_density", "--density"}});
    if (mapping::is_building_db(file))
      throw std::invalid_argument(file + " is a building database already; give the CityGML file it came from");
    const model::Building b = load_model(file);
    mapping::PrepareInputs in;
    in.model_path = file;
    in.building = &b;
    if (lights_path.empty()) {
      const survey::LightRules rules = rules_path.empty() ? survey::LightRules{} : survey::read_light_rules(rules_path);
      const survey::LightsResult r = survey::extract_lights(b, rules);
      for (const std::string& w : r.warnings) warning(file + ": " + w);
      if (r.lights.empty())
        warning(file + ": no light found in the model; the lights layer is empty (give a surveyed list with --lights)");
      in.lights = r.lights;
    } else {
      if (!rules_path.empty()) throw std::invalid_argument("--rules is for the model's lights; not with --lights");
      in.lights = survey::read_lights(lights_path, b.frame);
      in.lights_source = std::filesystem::path(lights_path).filename().string();
      if (in.lights.empty()) warning(lights_path + ": the light list holds no light; the lights layer is empty");
    }
    // The image database is read whole first: one that `images query` could not use is refused here.
    if (!images_path.empty()) (void)survey::read_image_database(images_path);
    in.images_path = images_path;
    core::AtomicFile output(out, ".gpkg");
    if (!quiet && !no_map) std::cerr << "bimloc: building the registration map...\n";
    const mapping::PrepareResult r = mapping::write_building_db(output, in, options);
    output.commit();
    nlohmann::json j;
    j["output"] = out;
    j["source"] = r.manifest.source_name;
    j["source_sha256"] = r.manifest.source_sha256;
    j["srs_name"] = r.manifest.srs_name;
    j["epsg"] = r.manifest.epsg;
    j["features"] = r.features;
    j["map_ms"] = r.map_ms;
    j["format_version"] = r.manifest.format_version;
    if (as_json) {
      std::cout << j.dump(2, ' ', false, kJsonReplaceInvalidUtf8) << "\n";
    } else {
      std::cout << "wrote " << out << " (format " << r.manifest.format_version << ", "
                << (r.manifest.epsg ? "EPSG:" + std::to_string(r.manifest.epsg) : std::string("no CRS")) << ")\n";
      for (const auto& [layer, n] : r.features) std::cout << "  " << layer << ": " << n << "\n";
      if (!no_map)
        std::cout << "  registration map built in " << std::fixed << std::setprecision(0) << r.map_ms << " ms\n";
    }
    return kExitOk;
  });
}

int run_path(int argc, char** argv) {
  CLI::App app{"The doors from one room to another (shortest walk over the building database's room graph)", "path"};
  std::string db_path, from, to;
  bool as_json = false;
  app.add_option("BUILDING", db_path, "building database (`bimloc prepare`)")->required();
  app.add_option("FROM", from, "room gml:id")->required();
  app.add_option("TO", to, "room gml:id")->required();
  app.add_flag("--json", as_json, "print one JSON document on stdout");
  if (int rc = parse(app, argc, argv); rc >= 0) return rc;
  return guarded([&] {
    if (!mapping::is_sqlite_file(db_path))
      throw std::runtime_error(db_path + ": not a building database (make one with `bimloc prepare FILE -o " + db_path +
                               "`)");
    const mapping::BuildingDb db(db_path);
    const mapping::RoomPath p = mapping::room_path(db.transitions(), from, to);
    if (as_json) {
      nlohmann::json j = {{"status", std::string(core::to_string(p.status))},
                          {"rooms", p.rooms},
                          {"doors", p.openings},
                          {"length_m", p.length_m}};
      if (!p.reason.empty()) j["reason"] = p.reason;
      std::cout << j.dump(2, ' ', false, kJsonReplaceInvalidUtf8) << "\n";
    } else if (p.status == core::Status::ok) {
      for (std::size_t i = 0; i < p.rooms.size(); ++i) {
        std::cout << p.rooms[i] << "\n";
        if (i < p.openings.size()) std::cout << "  through " << p.openings[i] << "\n";
      }
      std::cout << std::fixed << std::setprecision(2) << "length_m: " << p.length_m << "\n";
    }
    if (p.status == core::Status::failed) {
      error(db_path + ": " + p.reason);
      return kExitData;
    }
    return kExitOk;
  });
}

}  // namespace bimloc::apps
