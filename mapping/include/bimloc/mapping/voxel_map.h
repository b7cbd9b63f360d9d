// The map accumulated along a trajectory: frame points in the building frame dropped into voxels of
// a stated size (voxel hashing), each voxel keeping its point count, the mean of its points and the
// sum of their normals. Memory is bounded: about 64 bytes a voxel and at most max_voxels of them
// (5 cm voxels: a building's surfaces seen once are a few hundred thousand, whatever the walk's
// length), new voxels beyond that are counted, not kept.
#pragma once

#include <Eigen/Geometry>

#include <cstdint>
#include <string>
#include <unordered_map>
#include <vector>

#include "bimloc/mapping/occupancy.h"

namespace bimloc::mapping {

struct VoxelMapOptions {
  double voxel_m = 0.05;
  std::size_t max_voxels = 8'000'000;  // about 0.5 GB
  double max_range_m = 6.0;            // frame points farther than this from the sensor are not mapped
  void check() const;                  // throws std::invalid_argument naming the field
};

struct MapVoxel {
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();    // point_in_building (m): mean of its points
  Eigen::Vector3f normal = Eigen::Vector3f::Zero();  // unit mean of the points' normals; zero when they cancel
  std::uint32_t count = 0;                           // points merged
};

class VoxelMap {
 public:
  explicit VoxelMap(VoxelMapOptions options = {});
  // Frame points (sensor frame) with their normals (unit; zero: none) placed by building_from_sensor.
  void insert(const std::vector<Eigen::Vector3f>& points_in_sensor,
              const std::vector<Eigen::Vector3f>& normals_in_sensor, const Eigen::Isometry3d& building_from_sensor);
  std::size_t size() const { return cells_.size(); }
  std::size_t dropped() const { return dropped_; }  // points whose voxel was new while the map was full
  const VoxelMapOptions& options() const { return options_; }
  // The voxels with at least min_count points, in key order (the same map gives the same list).
  std::vector<MapVoxel> voxels(std::uint32_t min_count = 1) const;

 private:
  struct Cell {
    Eigen::Vector3d sum = Eigen::Vector3d::Zero();
    Eigen::Vector3f normal_sum = Eigen::Vector3f::Zero();
    std::uint32_t count = 0;
  };
  VoxelMapOptions options_;
  std::unordered_map<std::uint64_t, Cell> cells_;
  std::size_t dropped_ = 0;
};

// A binary PCD file's bytes: x y z (F4, building frame), normal_x normal_y normal_z (F4), count (U4).
std::string voxel_map_pcd(const std::vector<MapVoxel>& voxels);

// An occupancy grid of a storey from a map: occupied where a voxel lies in the robot's height band
// above floor_z (GridOptions::min_height_m..max_height_m), free where only the floor was seen (a voxel
// within floor_tolerance_m of floor_z), unknown where nothing was. The grid covers the voxels near
// the storey (floor_z - 0.5 m to floor_z + max_height_m) with GridOptions::padding_m around them;
// cell centres on whole multiples of the resolution, as occupancy_from_model.
OccupancyGrid occupancy_from_map(const std::vector<MapVoxel>& voxels, double floor_z, const GridOptions& options,
                                 double floor_tolerance_m = 0.05);

}  // namespace bimloc::mapping
