// Maps from survey scans: where there is no model (or beside one), a room's registered scan becomes
// its registration map, so that `locate` answers the room and the pose in that room's frame.
//
// Each scan is levelled (its up direction turned to +z), thinned to one point per voxel with a normal
// from its neighbourhood (registration::preprocess), and its points labelled by the planes they lie
// on: the floor (the largest upward plane in the lowest part), the ceiling (the largest downward plane
// in the highest part), walls (vertical planes of at least wall_min_area_m2) and the rest as
// furniture. From those the registration map is built as from a model (build_location_map_from_cloud).
// Rooms keep their own frames: inside the one map each room is placed kRoomSpacing metres from the
// next, and answers are turned back into the room's frame (ScanRoomFrame).
#pragma once

#include <Eigen/Geometry>

#include <string>
#include <vector>

#include "bimloc/core/status.h"
#include "bimloc/registration/locate.h"

namespace bimloc::mapping {

inline constexpr double kRoomSpacing = 1000.0;  // m between rooms inside the map

struct ScanRoom {
  std::string id;                                         // the room's name (the database's gml_id)
  std::string source;                                     // file name, for messages and the manifest
  std::vector<Eigen::Vector3f> points_in_scan;            // the scan as registered (any frame with known up)
  Eigen::Vector3d up_in_scan = Eigen::Vector3d::UnitZ();  // against gravity
};

struct ScanMapOptions {
  double voxel_m = 0.05;            // one point per voxel (the map's density is 1 / voxel² per m²)
  double max_range_m = 60;          // points farther than this from the scan's origin are dropped
  double wall_min_area_m2 = 0.5;    // smaller vertical planes are furniture faces
  std::size_t max_points = 400000;  // per room, after thinning
  registration::SurfelMapOptions surfels;
  void check() const;  // throws std::invalid_argument
};

// How a room's frame sits in the map: map_from_room = translation(offset) * rotation(level).
struct ScanRoomFrame {
  std::string id, source;
  Eigen::Quaterniond level = Eigen::Quaterniond::Identity();  // levelled_from_scan
  Eigen::Vector3d offset = Eigen::Vector3d::Zero();           // m, in the map
  double floor_z = 0, ceiling_z = 0;                          // levelled room frame (m)
  std::size_t points = 0, walls = 0;                          // points labelled, walls found
  std::vector<Eigen::Vector2d> footprint;                     // convex hull of the points seen from above (room frame)
  Eigen::Isometry3d map_from_scan() const;
};

struct ScanMapResult {
  core::Status status = core::Status::failed;
  std::string reason;  // failed: why (a scan with no floor or ceiling, no wall, too few points)
  registration::LocationMap map;
  registration::LocationMapOptions map_options;  // what built the map (density 1 / voxel², the surfel levels)
  std::vector<ScanRoomFrame> rooms;
};

ScanMapResult build_scan_map(const std::vector<ScanRoom>& rooms, const ScanMapOptions& options = {});

// A scan (or a frame) of part of a room against the rooms of a scan map, with gravity known: the
// problem is four degrees of freedom. Yaw from the dominant wall directions (modulo 90°, four
// candidates per room), the horizontal offset from a 2D correlation of the query's vertical points
// with the room's walls and furniture faces seen from above (coarse 0.2 m, then 5 cm), height from
// the floor (or ceiling) planes; the best candidates refined by the fine step (registration::refine)
// and judged by the fraction of query points within reach of the room's surfaces. A scan of part of a
// room shows what the map's scan did not see, so the fraction needed is lower than for a model.
struct ScanLocateOptions {
  Eigen::Vector3d gravity_in_sensor = -Eigen::Vector3d::UnitZ();  // towards the floor, query frame
  double min_quality = 0.3;       // best candidate's inlier fraction needed for an answer
  double ambiguity_margin = 0.1;  // ok when the best is this much better than every other room or pose
  double max_range_m = 60;        // query points farther than this are dropped
  double inlier_distance_m = 0.05;
  // Query rays that cross a surface of the map before their point: above this fraction the pose is
  // not consistent (the map's scan saw that space empty).
  double max_through_fraction = 0.02;
  int refined_per_room = 3;  // candidates per room refined by the fine step
  void check() const;        // throws std::invalid_argument
};

struct ScanAlternative {
  std::string room;
  Eigen::Isometry3d scan_from_sensor = Eigen::Isometry3d::Identity();  // in the room's scan frame
  double quality = 0;
};

struct ScanLocateResult {
  core::Status status = core::Status::failed;
  std::string room, reason;
  Eigen::Isometry3d scan_from_sensor = Eigen::Isometry3d::Identity();  // the room's scan frame from the query
  double quality = 0;
  std::vector<ScanAlternative> alternatives;  // best first, one per room and distinct pose
  double time_ms = 0;
};

ScanLocateResult locate_in_scan_map(const registration::LocationMap& map, const std::vector<ScanRoomFrame>& rooms,
                                    const std::vector<Eigen::Vector3f>& points_in_sensor,
                                    const ScanLocateOptions& options = {});

}  // namespace bimloc::mapping
