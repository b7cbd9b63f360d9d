#include "bimloc/mapping/voxel_map.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <stdexcept>

#include "bimloc/core/pcd.h"
#include "bimloc/registration/surfel_map.h"

namespace bimloc::mapping {

void VoxelMapOptions::check() const {
  if (!(voxel_m >= 0.005 && voxel_m <= 1)) throw std::invalid_argument("VoxelMapOptions::voxel_m: in [0.005, 1] m");
  if (max_voxels < 1 || max_voxels > 200'000'000)
    throw std::invalid_argument("VoxelMapOptions::max_voxels: in [1, 200,000,000]");
  if (!(max_range_m > 0 && max_range_m <= 100))
    throw std::invalid_argument("VoxelMapOptions::max_range_m: in (0, 100] m");
}

VoxelMap::VoxelMap(VoxelMapOptions options) : options_(options) { options_.check(); }

void VoxelMap::insert(const std::vector<Eigen::Vector3f>& points, const std::vector<Eigen::Vector3f>& normals,
                      const Eigen::Isometry3d& building_from_sensor) {
  const double inv = 1.0 / options_.voxel_m;
  const double max_r2 = options_.max_range_m * options_.max_range_m;
  const Eigen::Matrix3f R = building_from_sensor.linear().cast<float>();
  // ±2^20 voxels a side around the origin: 52 km at 5 cm; points beyond are not mapped.
  constexpr double kHalfSpan = static_cast<double>(1 << 20) - 1;
  for (std::size_t i = 0; i < points.size(); ++i) {
    const Eigen::Vector3f& p = points[i];
    if (!p.allFinite() || static_cast<double>(p.squaredNorm()) > max_r2) continue;
    const Eigen::Vector3d q = building_from_sensor * p.cast<double>();
    const Eigen::Vector3d c = (q * inv).array().floor();
    if (c.cwiseAbs().maxCoeff() > kHalfSpan) continue;
    const std::uint64_t k =
        registration::SurfelMap::key(static_cast<int>(c.x()), static_cast<int>(c.y()), static_cast<int>(c.z()));
    auto it = cells_.find(k);
    if (it == cells_.end()) {
      if (cells_.size() >= options_.max_voxels) {
        ++dropped_;
        continue;
      }
      it = cells_.emplace(k, Cell{}).first;
    }
    it->second.sum += q;
    if (i < normals.size()) it->second.normal_sum += R * normals[i];
    it->second.count += 1;
  }
}

std::vector<MapVoxel> VoxelMap::voxels(std::uint32_t min_count) const {
  std::vector<std::pair<std::uint64_t, const Cell*>> sorted;
  sorted.reserve(cells_.size());
  for (const auto& [k, c] : cells_)
    if (c.count >= min_count) sorted.emplace_back(k, &c);
  std::sort(sorted.begin(), sorted.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
  std::vector<MapVoxel> out;
  out.reserve(sorted.size());
  for (const auto& [k, c] : sorted) {
    MapVoxel v;
    v.mean = c->sum / static_cast<double>(c->count);
    const float n = c->normal_sum.norm();
    // Normals that cancel (a thin object seen from both sides, noise on an edge) give none.
    if (n > 0.5f * static_cast<float>(c->count)) v.normal = c->normal_sum / n;
    v.count = c->count;
    out.push_back(v);
  }
  return out;
}

std::string voxel_map_pcd(const std::vector<MapVoxel>& voxels) {
  std::vector<core::PcdField> fields;
  for (const char* name : {"x", "y", "z", "normal_x", "normal_y", "normal_z"}) fields.push_back({name, 4, 'F', 1});
  fields.push_back({"count", 4, 'U', 1});
  const core::PcdHeader h = core::make_pcd_header(fields, voxels.size());
  std::string out = core::pcd_header_text(h);
  const std::size_t start = out.size();
  out.resize(start + voxels.size() * h.record_bytes);
  char* dst = out.data() + start;
  for (const MapVoxel& v : voxels) {
    const float xyz[6] = {static_cast<float>(v.mean.x()),
                          static_cast<float>(v.mean.y()),
                          static_cast<float>(v.mean.z()),
                          v.normal.x(),
                          v.normal.y(),
                          v.normal.z()};
    std::memcpy(dst, xyz, sizeof xyz);
    std::memcpy(dst + sizeof xyz, &v.count, sizeof v.count);
    dst += h.record_bytes;
  }
  return out;
}

OccupancyGrid occupancy_from_map(const std::vector<MapVoxel>& voxels, double floor_z, const GridOptions& o,
                                 double floor_tolerance_m) {
  o.check();
  if (!(floor_tolerance_m > 0 && floor_tolerance_m <= 1))
    throw std::invalid_argument("occupancy_from_map: floor_tolerance_m must be in (0, 1] m");
  const double z_lo = floor_z - 0.5, z_hi = floor_z + o.max_height_m;
  Eigen::Vector2d lo = Eigen::Vector2d::Constant(std::numeric_limits<double>::infinity()), hi = -lo;
  for (const MapVoxel& v : voxels)
    if (v.mean.z() >= z_lo && v.mean.z() <= z_hi)
      lo = lo.cwiseMin(v.mean.head<2>()), hi = hi.cwiseMax(v.mean.head<2>());
  if (!(lo.x() <= hi.x())) {  // nothing seen near this floor: an empty grid
    OccupancyGrid g;
    g.storey = o.storey;
    g.resolution_m = o.resolution_m;
    g.floor_z = floor_z;
    return g;
  }
  OccupancyGrid g = unknown_grid(lo, hi, floor_z, o);
  auto cell = [&](const Eigen::Vector3d& p) -> std::int8_t* {
    const double cx = (p.x() - g.origin_in_building.x()) / o.resolution_m;
    const double cy = (p.y() - g.origin_in_building.y()) / o.resolution_m;
    if (cx < 0 || cy < 0 || cx >= g.width || cy >= g.height) return nullptr;
    return &g.cells[static_cast<std::size_t>(cy) * g.width + static_cast<std::size_t>(cx)];
  };
  for (const MapVoxel& v : voxels)  // the floor first, so that an obstacle overrides it
    if (std::abs(v.mean.z() - floor_z) < floor_tolerance_m)
      if (std::int8_t* c = cell(v.mean)) *c = OccupancyGrid::kFree;
  for (const MapVoxel& v : voxels)
    if (v.mean.z() >= floor_z + o.min_height_m && v.mean.z() <= floor_z + o.max_height_m)
      if (std::int8_t* c = cell(v.mean)) *c = OccupancyGrid::kOccupied;
  return g;
}

}  // namespace bimloc::mapping
