// Occupancy grids of a storey from the building model, in the ROS map_server format (a PGM image and
// its YAML description), so that existing navigation stacks load them.
//
// A cell is free where a room's floor of the storey is and nothing stands in the robot's height band,
// occupied where a wall, window, installation or piece of furniture passes through that band (doors
// are open), and unknown elsewhere (outside the rooms).
#pragma once

#include <Eigen/Core>

#include <cstdint>
#include <string>
#include <vector>

#include "bimloc/model/building.h"

namespace bimloc::mapping {

struct GridOptions {
  int storey = 0;              // index into Building::storeys, as `bimloc info` numbers them
  double resolution_m = 0.05;  // cell side
  double padding_m = 0.5;      // unknown margin around the storey's rooms
  // The robot's height band above the storey's floor: what reaches into it is an obstacle (a table
  // top at 0.75 m is, a ceiling light at 2.6 m is not).
  double min_height_m = 0.05;
  double max_height_m = 2.0;
  bool furniture = true;  // furniture and installations are obstacles (false: the structure alone)
  void check() const;     // throws std::invalid_argument naming the field
};

struct OccupancyGrid {
  static constexpr std::int8_t kUnknown = -1, kFree = 0, kOccupied = 100;
  int width = 0, height = 0;  // cells
  double resolution_m = 0.05;
  // The building-frame position of the lower-left corner of the lower-left cell (map_server's origin).
  // Cell centres lie on whole multiples of the resolution, so that a wall on such a line (as modelled
  // walls often are) falls inside one column of cells, not on the border of two.
  Eigen::Vector2d origin_in_building = Eigen::Vector2d::Zero();
  int storey = 0;
  double floor_z = 0;              // building frame, m
  std::vector<std::int8_t> cells;  // row 0 = lowest y, row-major
  std::int8_t at(int col, int row) const { return cells[static_cast<std::size_t>(row) * width + col]; }
  std::size_t count(std::int8_t value) const;
};

// A grid of unknown cells covering lo..hi (building frame, m) with options.padding_m around it, cell
// centres on whole multiples of the resolution. Throws std::invalid_argument beyond 20,000 cells a side.
OccupancyGrid unknown_grid(const Eigen::Vector2d& lo, const Eigen::Vector2d& hi, double floor_z,
                           const GridOptions& options);

// Throws std::invalid_argument for a storey the building does not have or a grid beyond 20,000
// cells a side.
OccupancyGrid occupancy_from_model(const model::Building& building, const GridOptions& options = {});

// map_server's files: a binary PGM (P5), top row first, occupied 0, free 254, unknown 205; and the
// YAML that names it (image, resolution, origin [x, y, yaw], negate 0, occupied_thresh 0.65,
// free_thresh 0.196, mode trinary).
std::string map_server_pgm(const OccupancyGrid& grid);
std::string map_server_yaml(const OccupancyGrid& grid, const std::string& image_file_name);

}  // namespace bimloc::mapping
