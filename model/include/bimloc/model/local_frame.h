// Reference systems: the model's source CRS, the local `building` frame, WGS84 and ENU.
//
// building = crs - origin, with an origin of whole metres near the model. Subtracting a whole number
// from a double of at least its magnitude is exact, and adding it back restores the same bits, so the
// reduction the thesis did by hand ("subtract the integer part of the first point") is exact and
// reversible here.
#pragma once

#include <Eigen/Core>

#include <memory>
#include <string>
#include <string_view>

namespace bimloc::model {

// What an srsName means. Forms understood: "EPSG:2056", "urn:ogc:def:crs:EPSG::2056",
// "urn:ogc:def:crs:EPSG:6.12:2056", compound "urn:ogc:def:crs,crs:EPSG::25832,crs:EPSG::5783",
// "http://www.opengis.net/def/crs/EPSG/0/2056", and legacy names (e.g. "urn:adv:crs:ETRS89_UTM32").
struct CrsInfo {
  std::string srs_name;        // as written in the file
  int horizontal_epsg = 0;     // 0 when not recognised
  int vertical_epsg = 0;       // 0 when none given
  bool legacy_mapped = false;  // a legacy name was mapped to an EPSG code (reported as a warning)
  std::string note;            // what was mapped or why it was not recognised

  bool recognised() const { return horizontal_epsg != 0; }
  // Definition handed to PROJ: "EPSG:2056" or "EPSG:25832+5783".
  std::string proj_definition() const;
};

CrsInfo parse_srs_name(std::string_view srs_name);

// Conversions between the frames. Copies share one PROJ context (immutable after create), so a
// LocalFrame is cheap to copy; it is not safe to convert from several threads at once.
class LocalFrame {
 public:
  LocalFrame();  // no CRS, origin 0: building == crs, geodetic conversions unavailable

  // Throws std::runtime_error (naming the srsName) when PROJ cannot build the transformation for a
  // recognised CRS, or cannot transform the origin with it. An unrecognised CRS gives a frame
  // without geodetic conversions (building = crs - origin still works).
  static LocalFrame create(const CrsInfo& crs, const Eigen::Vector3d& origin_in_crs);
  // Origin of whole metres: floor of the given minimum corner.
  static Eigen::Vector3d round_origin(const Eigen::Vector3d& min_corner_in_crs);

  const CrsInfo& crs() const;
  const Eigen::Vector3d& origin_in_crs() const;
  bool has_geodetic() const;  // a recognised CRS with a working PROJ transformation

  Eigen::Vector3d crs_from_building(const Eigen::Vector3d& point_in_building) const;
  Eigen::Vector3d building_from_crs(const Eigen::Vector3d& point_in_crs) const;

  // WGS84 as (latitude deg, longitude deg, ellipsoidal height m), explicit axis order.
  // Throw std::runtime_error when !has_geodetic() or PROJ fails for the point.
  // Heights: see heights_converted(). When it is false, z is handed through unchanged, i.e. the
  // height in the file is taken as the WGS84 ellipsoidal height (tens of metres off an orthometric
  // height). PROJ still uses that z in the datum shift, so lat/lon move ~1e-7 deg per 500 m of z.
  Eigen::Vector3d wgs84_from_crs(const Eigen::Vector3d& point_in_crs) const;
  Eigen::Vector3d crs_from_wgs84(const Eigen::Vector3d& lat_lon_h) const;
  Eigen::Vector3d wgs84_from_building(const Eigen::Vector3d& point_in_building) const;
  Eigen::Vector3d building_from_wgs84(const Eigen::Vector3d& lat_lon_h) const;

  // East-north-up at the origin (GeographicLib LocalCartesian), for headings.
  // Throws std::runtime_error when !has_geodetic().
  Eigen::Vector3d enu_from_building(const Eigen::Vector3d& point_in_building) const;
  // Angle (deg, clockwise from north) between the building frame's +y and true north at the origin:
  // the grid convergence. heading_true = heading_grid + this.
  // Precisely: the WGS84 geodesic azimuth at the origin of the building frame's +y axis (grid
  // north), measured clockwise from true north. Positive when grid north points east of true
  // north, which is the case east of the projection's central meridian in the northern hemisphere
  // (LV95 east of Bern, UTM east of its central meridian); the same sign as GeographicLib's
  // TransverseMercator gamma. A heading measured clockwise from the building's +y becomes a true
  // heading by adding this value. Computed numerically, from the WGS84 positions of
  // origin -/+ (0, 50, 0).
  // Throws std::runtime_error when !has_geodetic().
  double grid_convergence_deg() const;

  // True when the CRS has a vertical part and PROJ converts its heights to ellipsoidal heights
  // with a geoid model. False for a horizontal-only CRS and when the geoid grid is not installed
  // (then the vertical part is dropped rather than let PROJ fall back to a "ballpark"
  // transformation, which for some CRSs, e.g. EPSG:2056+5728, also drops the horizontal datum
  // shift, ~100 m).
  bool heights_converted() const;
  // PROJ's name for the operation used at the origin, and why a vertical CRS was dropped, if it
  // was. Empty without geodetic conversions.
  const std::string& transformation_note() const;

 private:
  struct Impl;
  std::shared_ptr<const Impl> impl_;
};

}  // namespace bimloc::model
