// Sensor poses for a simulated survey: TUM lists, random poses inside rooms, a walk through doors.
// A pose is building_from_sensor (sensor = optical frame: x right, y down, z forward).
#pragma once

#include <Eigen/Geometry>

#include <cstdint>
#include <istream>
#include <optional>
#include <string>
#include <vector>

#include "bimloc/model/building.h"

namespace bimloc::survey {

struct StampedPose {
  double timestamp = 0;  // s
  Eigen::Isometry3d building_from_sensor = Eigen::Isometry3d::Identity();
};

// TUM RGB-D format, one line `timestamp tx ty tz qx qy qz qw`; '#' comments and blank lines skipped.
// Throws std::runtime_error("FILE:LINE: ...") on a malformed line.
std::vector<StampedPose> read_tum(const std::string& path);
std::vector<StampedPose> parse_tum(std::istream& in, const std::string& name);
std::string format_tum(const StampedPose& pose);  // one line, no newline

// building_from_sensor from a body attitude: yaw about building z (0 = looking along +x, CCW from
// above), then pitch (positive looks up), then roll about the viewing direction (rad).
Eigen::Isometry3d pose_from_yaw_pitch_roll(const Eigen::Vector3d& position_in_building, double yaw, double pitch,
                                           double roll);

// The room whose floor polygon contains the point (x, y) and whose floor..ceiling span contains z.
std::optional<model::RoomId> room_containing(const model::Building& building, const Eigen::Vector3d& point_in_building);

struct RandomPoseOptions {
  int count = 10;
  std::uint64_t seed = 1;
  std::string room;                           // gml:id; empty = all rooms, weighted by floor area
  double wall_clearance = 0.3;                // m, horizontal distance to every wall polygon of the room
  double min_height = 0.5, max_height = 2.0;  // m above the room's floor
  double min_pitch_deg = -45, max_pitch_deg = 30;
  double max_roll_deg = 5;
  double frame_rate = 0;  // Hz, for the timestamps (0: one per second)
  void check() const;     // throws std::invalid_argument
};
// Position uniform over the room's FloorSurface polygons (area-weighted triangles), rejected when
// closer than wall_clearance to a wall; yaw uniform, pitch and roll uniform in their ranges.
// Throws std::runtime_error when the room is unknown or has no usable floor.
std::vector<StampedPose> random_poses(const model::Building& building, const RandomPoseOptions& options);

struct WalkOptions {
  double speed = 1.0;          // m/s
  double eye_height = 1.3;     // m above the floor
  double pitch_deg = -10;      // looking slightly down, as a hand-held camera
  double frame_rate = 30;      // Hz: one pose per frame
  double door_approach = 0.6;  // m: the path crosses each door perpendicularly over this distance
  // > 0: at each waypoint the walker stands and turns towards the next one at this rate (a camera
  // carried by a person); 0: the yaw jumps to the next segment's at once.
  double turn_rate_deg_s = 0;
  void check() const;
};
// Depth-first tour of the room graph from the largest connected room (the corridor on the sample
// floor): room centre → door → next room centre → … → back, one pose per frame, yaw along the path.
std::vector<StampedPose> walk_poses(const model::Building& building, const WalkOptions& options);

}  // namespace bimloc::survey
