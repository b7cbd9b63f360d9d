// Light lists in and out: GeoJSON (RFC 7946), GeoPackage (GDAL/OGR), CSV.
//
// Every writer goes to a temporary file in the target directory and renames it on success, so a
// failed run leaves an earlier output intact. Readers accept what a surveyor writes by hand and
// what the writers produce; bad rows are errors naming the file and line.
#pragma once

#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "bimloc/core/atomic_file.h"
#include "bimloc/model/local_frame.h"
#include "bimloc/survey/lights/lights.h"

namespace bimloc::survey {

// A light list that cannot be used: "survey.csv:7: duplicate id 'L12' (first on line 3)".
class LightListError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// GeoJSON FeatureCollection: Point [lon, lat] (WGS84, RFC 7946 §3.1.1 and §4) and the properties
// id, room, storey, shape, size_m, length_m, width_m, yaw_deg, center_local, center_crs,
// floor_projection_local, ceiling_height_m (plus thickness_m, face_z_local, evidence, matched).
// Without a geodetic frame the geometry is null (RFC 7946 §3.2 allows it) and center_local holds
// the position.
std::string lights_to_geojson(const std::vector<Light>& lights, const model::LocalFrame& frame);
void write_lights_geojson(const std::string& path, const std::vector<Light>& lights, const model::LocalFrame& frame);

// Where the geometry of a GeoPackage `lights` layer lies: WGS84 lon/lat (the light database on its
// own, for web maps), or the model's source CRS with heights (the building database, whose layers
// all share that CRS). Without a geodetic frame both write local x, y with no CRS.
enum class LightsGeometry { wgs84, source_crs };

// GeoPackage layer `lights` (Point, EPSG:4326 lon/lat; PointZ in the source CRS), one field per
// property (center_* split into _x _y _z). Throws std::runtime_error when GDAL cannot write.
void write_lights_gpkg(const std::string& path, const std::vector<Light>& lights, const model::LocalFrame& frame);
// The same into the temporary file of `file` (one output of a set committed together); not committed.
// GDAL creates the GeoPackage there; other layers may be added to it afterwards.
void write_lights_gpkg(core::AtomicFile& file, const std::vector<Light>& lights, const model::LocalFrame& frame,
                       LightsGeometry geometry = LightsGeometry::wgs84);

// CSV with a header: id,room,storey,shape,size_m,length_m,width_m,thickness_m,yaw_deg,x_local,
// y_local,z_local,e_crs,n_crs,h_crs,lat,lon,h_wgs84,floor_z_local,ceiling_height_m,evidence.
std::string lights_to_csv(const std::vector<Light>& lights);
void write_lights_csv(const std::string& path, const std::vector<Light>& lights);

struct LightListOptions {
  bool require_size = true;  // a row without size_m (or length_m) is an error
  // Shape when a row gives none: from size/length/width (square when only size_m is given).
};

// Reads a CSV light list. Columns (header names, any order, case-insensitive): id (required);
// position as x_local,y_local[,z_local] or x,y[,z] (building frame), or e_crs,n_crs[,h_crs] / e,n[,h]
// (source CRS, needs the frame); optional room, storey, shape, size_m, length_m, width_m,
// thickness_m, yaw_deg, floor_z_local, ceiling_height_m. Throws LightListError.
std::vector<Light> read_lights_csv(const std::string& path, const model::LocalFrame& frame,
                                   const LightListOptions& options = {});
std::vector<Light> parse_lights_csv(const std::string& text, const std::string& name, const model::LocalFrame& frame,
                                    const LightListOptions& options = {});

// Reads a GeoJSON light list (as written above, or hand-made: Point [lon, lat] converted with the
// frame when center_local is absent). Throws LightListError.
std::vector<Light> read_lights_geojson(const std::string& path, const model::LocalFrame& frame,
                                       const LightListOptions& options = {});
std::vector<Light> parse_lights_geojson(const std::string& text, const std::string& name,
                                        const model::LocalFrame& frame, const LightListOptions& options = {});

// The lights layer's fields a reader needs, as (light-list CSV column, GeoPackage field) pairs: the
// rows of a lights layer are read as a CSV list with these columns.
const std::vector<std::pair<std::string, std::string>>& lights_gpkg_columns();

// Reads the `lights` layer of a GeoPackage written above (positions from center_local_*, checked as
// a CSV list's rows are). Throws LightListError naming the file and the feature.
std::vector<Light> read_lights_gpkg(const std::string& path, const model::LocalFrame& frame,
                                    const LightListOptions& options = {});

// By extension: .csv, .gpkg, .geojson/.json.
std::vector<Light> read_lights(const std::string& path, const model::LocalFrame& frame,
                               const LightListOptions& options = {});

}  // namespace bimloc::survey
