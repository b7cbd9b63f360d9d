// The building database: one GeoPackage per building, prepared once from the model and read by every
// positioning stage.
//
// Layers (GeoPackage features in the model's source CRS, registered in gpkg_spatial_ref_sys; local
// x, y with no CRS when the model has none), so that QGIS and ogrinfo open it as they are:
//   rooms          MultiPolygon footprint per room (its FloorSurfaces seen from above), gml_id, name,
//                  storey, floor_z_local, ceiling_z_local, height_m, floor_area_m2, usage, function
//   openings       LineString Z along the opening's width at its sill, gml_id, class (Door / Window),
//                  width_m, height_m, sill_z_local, room_a, room_b (the rooms it connects)
//   walls          MultiPolygon Z of each wall surface (InteriorWallSurface, WallSurface), room, area_m2
//   furniture,     MultiPolygon footprint (convex hull of the object seen from above), gml_id, class,
//   installations  room, bottom_z_local, top_z_local, reaches_floor
//   walkable       MultiPolygon per storey: the rooms' floors minus the footprints that reach the floor
//   lights         the light database (survey_lights, PointZ in the source CRS)
//   transitions    the room graph in the spirit of IndoorGML (cell = room, transition = opening):
//                  from_room, to_room, opening, class, length_m (room centroid -> opening -> centroid)
// and bimloc's own tables (plain SQLite, also registered as attribute tables):
//   bimloc_manifest  key / value: format_version, bimloc_version, created_utc, source name, size and
//                    SHA-256, srs_name, EPSG, origin_in_crs, and per part the options that made it
//   bimloc_sources   the model's bytes and those of its library objects (so the database needs
//                    nothing beside it, and the model is read back bit for bit)
//   bimloc_maps      the registration map (registration/map_io.h)
// and, when an image database was given, its tables (survey_images reads the file as it is).
#pragma once

#include <Eigen/Core>

#include <cstdint>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "bimloc/core/atomic_file.h"
#include "bimloc/core/status.h"
#include "bimloc/mapping/scan_map.h"
#include "bimloc/model/building.h"
#include "bimloc/registration/locate.h"
#include "bimloc/survey/lights/lights.h"

namespace bimloc::mapping {

// Format 1: the layers and tables above. A reader opens every format up to its own; a newer one is
// refused with the version it needs.
inline constexpr int kBuildingDbFormat = 1;

struct Manifest {
  int format_version = kBuildingDbFormat;
  std::string kind = "model";  // "model" (prepared from CityGML) or "scans" (`map build` from survey scans)
  std::string bimloc_version;
  std::string created_utc;    // ISO 8601
  std::string source_name;    // the model's file name (no directory)
  std::string source_sha256;  // hex, of the model's bytes
  std::uint64_t source_bytes = 0;
  std::string citygml_version;
  std::string srs_name;
  int epsg = 0;  // horizontal EPSG code, 0 when none
  Eigen::Vector3d origin_in_crs = Eigen::Vector3d::Zero();
  // Part -> the options that made it, as JSON ("layers", "lights", "map", "images").
  std::map<std::string, std::string> parts;
  bool has(const std::string& part) const { return parts.count(part) > 0; }
};

struct PrepareOptions {
  bool registration_map = true;  // build and store the map `locate` uses
  registration::LocationMapOptions map;
  // Furniture and installations whose bottom is within this of their room's floor block walking.
  double reaches_floor_m = 0.05;
  void check() const;  // throws std::invalid_argument
};

struct PrepareInputs {
  std::string model_path;  // the CityGML file the building was read from
  const model::Building* building = nullptr;
  std::vector<survey::Light> lights;    // the light database (from the model or a surveyed list)
  std::string lights_source = "model";  // "model" or the list's file name
  std::string images_path;              // an image database to include (empty: none)
};

struct PrepareResult {
  Manifest manifest;
  std::map<std::string, std::size_t> features;  // layer -> features written
  double map_ms = 0;                            // time to build the registration map
};

// Writes the database into the temporary file of `out` (GDAL creates it); `out` is committed by the
// caller. Throws std::runtime_error naming the file on I/O or GDAL errors, std::invalid_argument on bad
// options.
PrepareResult write_building_db(core::AtomicFile& out, const PrepareInputs& inputs, const PrepareOptions& options = {});

// A database made from survey scans (mapping/scan_map.h): one room per scan, in its own frame, no
// model. Layers: rooms (footprint polygon in the room's levelled scan frame, no CRS; id, source file,
// floor and ceiling z, walls found), bimloc_manifest (kind "scans", each scan's name and SHA-256,
// the options), bimloc_maps (the registration map).
struct ScanSource {
  std::string path;    // as given
  std::string sha256;  // of the file's bytes
};
void write_scan_db(core::AtomicFile& out, const ScanMapResult& map, const std::vector<ScanSource>& sources,
                   const std::string& options_json);

// Whether the file is a bimloc building database (an SQLite file with a bimloc_manifest table). False
// for anything else, including files that cannot be read.
bool is_building_db(const std::string& path);
// Whether the file starts as an SQLite database does: where a command takes a model or a building
// database, such a file is opened as a database (and refused with the reason when it is not one).
bool is_sqlite_file(const std::string& path);

// A room cell of the graph, and a transition between two cells through an opening.
struct RoomCell {
  std::string gml_id, name;
  int storey = -1;
  Eigen::Vector2d centroid_in_building = Eigen::Vector2d::Zero();  // of the floor footprint
  double floor_z = 0, ceiling_z = 0;                               // building frame (m)
};
struct Transition {
  std::string from_room, to_room;  // gml:id; to_room is empty for an opening to the outside
  std::string opening;             // gml:id of the door or window (its label when it has none)
  model::ObjectClass cls = model::ObjectClass::Door;
  double length_m = 0;  // from_room centroid -> opening centre -> to_room centroid, horizontal
  Eigen::Vector3d center_in_building = Eigen::Vector3d::Zero();  // the opening's centre
};

// A walk from one room to another through doors, shortest by length.
struct RoomPath {
  core::Status status = core::Status::failed;
  std::vector<std::string> rooms;     // from .. to
  std::vector<std::string> openings;  // the doors passed, in order (rooms.size() - 1 of them)
  double length_m = 0;
  std::string reason;  // when failed
};
// Doors only (windows are transitions too, but nobody walks through them). Unknown rooms and rooms
// with no path between them are failed with the reason.
RoomPath room_path(const std::vector<Transition>& graph, const std::string& from_room, const std::string& to_room);

// An open database, read-only. Throws std::runtime_error("PATH: ...") when the file is not a building
// database, is of a newer format, or is corrupt.
class BuildingDb {
 public:
  explicit BuildingDb(const std::string& path);
  ~BuildingDb();
  BuildingDb(BuildingDb&&) noexcept;
  BuildingDb& operator=(BuildingDb&&) noexcept;

  const std::string& path() const { return path_; }
  const Manifest& manifest() const { return manifest_; }
  // The local frame the database was made in (the model's, from the manifest).
  const model::LocalFrame& frame() const { return frame_; }

  // The model as it was read when the database was made (read again from the stored bytes, library
  // objects included). Throws for a database made from scans (it holds no model).
  model::Building building() const;
  bool has_location_map() const;
  // The stored registration map (LocationMap::building is null); throws when none was prepared.
  registration::LocationMap location_map(registration::LocationMapOptions* options = nullptr) const;
  std::vector<survey::Light> lights() const;
  bool has_images() const;  // an image database was included: survey_images can open this file
  // kind "scans": the rooms' frames in the map (in map order). Throws for a database made from a model.
  std::vector<ScanRoomFrame> scan_rooms() const;
  std::vector<RoomCell> rooms() const;
  std::vector<Transition> transitions() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  std::string path_;
  Manifest manifest_;
  model::LocalFrame frame_;
};

// The lowercase hex SHA-256 of bytes.
std::string sha256_hex(const std::string& bytes);

}  // namespace bimloc::mapping
