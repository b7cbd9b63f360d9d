#include "bimloc/registration/map_io.h"

#include <cmath>
#include <stdexcept>

#include "bytes.h"

namespace bimloc::registration {
namespace {

constexpr std::string_view kMagic = "BIMLOC-LOCMAP";
constexpr std::size_t kWallBytes = 4 * 8;

void put3(std::string& out, const Eigen::Vector3d& v) {
  for (int i = 0; i < 3; ++i) bytes::put<double>(out, v[i]);
}
Eigen::Vector3d get3(bytes::Reader& r) {
  Eigen::Vector3d v;
  for (int i = 0; i < 3; ++i) v[i] = r.get<double>();
  return v;
}

void put_walls(std::string& out, const std::vector<RoomPlanes::Wall>& walls) {
  bytes::put<std::uint64_t>(out, walls.size());
  for (const auto& w : walls) {
    put3(out, w.normal);
    bytes::put<double>(out, w.offset);
  }
}
std::vector<RoomPlanes::Wall> get_walls(bytes::Reader& r) {
  std::vector<RoomPlanes::Wall> walls(r.count(kWallBytes, "walls"));
  for (auto& w : walls) {
    w.normal = get3(r);
    w.offset = r.get<double>();
    if (std::abs(w.normal.norm() - 1.0) > 1e-6) r.fail("a wall normal that is not a unit vector");
  }
  return walls;
}

}  // namespace

std::string location_map_to_bytes(const LocationMap& map, const LocationMapOptions& options) {
  std::string out(kMagic);
  bytes::put<std::uint32_t>(out, kLocationMapFormat);
  bytes::put<double>(out, options.sample_density);
  bytes::put<std::uint64_t>(out, options.seed);
  bytes::put<std::uint32_t>(out, static_cast<std::uint32_t>(options.surfels.voxel_sizes.size()));
  for (double v : options.surfels.voxel_sizes) bytes::put<double>(out, v);
  bytes::put<double>(out, options.surfels.merge_normal_cos);
  bytes::put<double>(out, options.surfels.structure_only_above);
  bytes::put<double>(out, map.model_yaw);
  bytes::put<std::uint64_t>(out, map.model_points);
  map.map.append_bytes(out);
  bytes::put<std::uint64_t>(out, map.rooms.size());
  for (const RoomPlanes& rp : map.rooms) {
    bytes::put<std::int32_t>(out, rp.room.value);
    bytes::put_string(out, rp.gml_id);
    bytes::put_string(out, rp.name);
    put3(out, rp.min_corner);
    put3(out, rp.max_corner);
    bytes::put<double>(out, rp.floor_z);
    bytes::put<double>(out, rp.ceiling_z);
    put_walls(out, rp.walls);
    put_walls(out, rp.near_walls);
    put_walls(out, rp.object_faces);
    bytes::put<std::uint64_t>(out, rp.object_tops.size());
    for (double t : rp.object_tops) bytes::put<double>(out, t);
  }
  return out;
}

LocationMap location_map_from_bytes(std::string_view in, const std::string& name, LocationMapOptions* options) {
  bytes::Reader r(in, name);
  r.expect(kMagic);
  const auto format = r.get<std::uint32_t>();
  if (format != kLocationMapFormat)
    throw std::runtime_error(name + ": location map format " + std::to_string(format) + "; this bimloc reads format " +
                             std::to_string(kLocationMapFormat) +
                             (format > kLocationMapFormat ? " (written by a newer bimloc: update bimloc)"
                                                          : " (prepare the database again)"));
  LocationMapOptions o;
  o.sample_density = r.get<double>();
  o.seed = r.get<std::uint64_t>();
  const auto levels = r.get<std::uint32_t>();
  if (levels > 16) r.fail("more than 16 voxel sizes");
  o.surfels.voxel_sizes.resize(levels);
  for (double& v : o.surfels.voxel_sizes) v = r.get<double>();
  o.surfels.merge_normal_cos = r.get<double>();
  o.surfels.structure_only_above = r.get<double>();
  try {
    o.check();
  } catch (const std::invalid_argument& e) {
    r.fail(std::string("its options: ") + e.what());
  }
  LocationMap lm;
  lm.model_yaw = r.get<double>();
  lm.model_points = r.get<std::uint64_t>();
  lm.map = SurfelMap::from_bytes(in, name);
  if (lm.map.levels() != static_cast<int>(levels)) r.fail("its levels do not match its voxel sizes");
  lm.rooms.resize(r.count(4 + 4 + 4 + 8 * 8 + 3 * 8 + 8, "rooms"));
  for (std::size_t i = 0; i < lm.rooms.size(); ++i) {
    RoomPlanes& rp = lm.rooms[i];
    rp.room.value = r.get<std::int32_t>();
    if (rp.room.value != static_cast<std::int32_t>(i)) r.fail("rooms out of order");
    rp.gml_id = r.get_string();
    rp.name = r.get_string();
    rp.min_corner = get3(r);
    rp.max_corner = get3(r);
    rp.floor_z = r.get<double>();
    rp.ceiling_z = r.get<double>();
    rp.walls = get_walls(r);
    rp.near_walls = get_walls(r);
    rp.object_faces = get_walls(r);
    rp.object_tops.resize(r.count(8, "object tops"));
    for (double& t : rp.object_tops) t = r.get<double>();
  }
  if (r.left() != 0) r.fail(std::to_string(r.left()) + " bytes after the end of the map");
  if (options) *options = o;
  return lm;
}

}  // namespace bimloc::registration
