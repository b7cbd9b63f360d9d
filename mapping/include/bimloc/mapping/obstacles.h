// Obstacles for a mobile robot from one ToF frame, as in the thesis behind bimloc (publication 5):
// a height image (each pixel's height above the floor, in the building frame), obstacle pixels, and a
// virtual 2D laser scan with the sensor's horizontal geometry, fused with a real 2D scan by taking
// the closest obstacle per bearing.
//
// A pixel is an obstacle when its height above the floor lies in the robot's height band
// (min_height_m..max_height_m: a chair's seat is, a ceiling light is not), or when it lies more than
// min_height_m below the floor (a stair going down, a hole), or when the height difference to one of
// its 8 neighbours exceeds max_step_m while it is above the floor (the edge of a step the band misses).
// An obstacle pixel also needs min_neighbours obstacle pixels among its 8 neighbours.
// The virtual scan: the obstacle points seen from above in the sensor's level frame (origin the
// sensor, x its viewing direction projected on the floor, angles counter-clockwise as ROS's
// LaserScan), the closest horizontal distance per bearing bin.
#pragma once

#include <Eigen/Geometry>

#include <cstdint>
#include <limits>
#include <string>
#include <vector>

namespace bimloc::mapping {

struct ObstacleOptions {
  double min_height_m = 0.05;  // above the floor: lower is floor (noise, a carpet)
  double max_height_m = 2.0;   // the robot's height: higher passes over it
  double max_step_m = 0.05;    // 8-neighbourhood height difference that is an edge
  // Of its 8 neighbours at least this many must be obstacles too: a lone pixel is range noise (on a
  // floor seen at a grazing angle the noise reaches the band one pixel in a hundred).
  int min_neighbours = 3;
  void check() const;  // throws std::invalid_argument naming the field
};

struct HeightImage {
  int width = 0, height = 0;                       // the frame's organisation (height 1: unorganized)
  std::vector<float> height_m;                     // above the floor; NaN where the pixel has no point
  std::vector<Eigen::Vector3f> point_in_building;  // NaN where none
};

// An organized frame (width × height points, sensor frame, NaN = invalid) placed by building_from_sensor.
HeightImage height_image(const std::vector<Eigen::Vector3f>& points_in_sensor, int width, int height,
                         const Eigen::Isometry3d& building_from_sensor, double floor_z);

// 1 where the pixel is an obstacle, 0 elsewhere.
std::vector<std::uint8_t> obstacle_pixels(const HeightImage& image, const ObstacleOptions& options = {});

// A LaserScan-like scan: reading i at angle_min_rad + i · angle_increment_rad (counter-clockwise from
// the sensor's forward direction), range in m, +inf where nothing was seen within range_max_m.
struct LaserScan {
  double timestamp = 0;  // s
  double angle_min_rad = 0, angle_increment_rad = 0;
  double range_min_m = 0, range_max_m = 0;
  std::vector<float> ranges;
  double angle_max_rad() const {
    return angle_min_rad + angle_increment_rad * (static_cast<double>(ranges.size()) - 1);
  }
};

struct VirtualScanOptions {
  int readings = 176;               // SR4000: one per pixel column
  double field_of_view_deg = 43.6;  // SR4000's horizontal field of view
  double range_min_m = 0.1, range_max_m = 10.0;
  void check() const;
};

// The closest obstacle point per bearing bin (bins of field_of_view / readings centred on the
// readings); an empty bin between two with returns takes the closer (a pinhole's central columns are
// wider than the bins).
LaserScan virtual_scan(const std::vector<Eigen::Vector3f>& obstacle_points_in_building,
                       const Eigen::Isometry3d& building_from_sensor, const VirtualScanOptions& options = {});

// Both scans from the same origin and heading: on the real scan's bearings, the closer of the two
// readings (the virtual scan's reading of the bin that holds the bearing; outside its field of view
// the real one alone). Throws std::invalid_argument when a scan has no increment or no reading.
LaserScan fuse_scans(const LaserScan& real, const LaserScan& virtual_scan);

// CSV: a header line, then one scan a line: timestamp,angle_min_rad,angle_increment_rad,range_min_m,
// range_max_m,count,r0,...,r(count-1) with "inf" for no return.
std::string scans_csv(const std::vector<LaserScan>& scans);
// Throws std::runtime_error("NAME:LINE: what is wrong").
std::vector<LaserScan> parse_scans_csv(const std::string& text, const std::string& name);

}  // namespace bimloc::mapping
