#include "bimloc/model/building_derive.h"

#include <algorithm>
#include <limits>
#include <set>
#include <stdexcept>

#include "bimloc/model/geometry.h"

namespace bimloc::model {

void DeriveOptions::check() const {
  if (!(storey_gap > 0)) throw std::invalid_argument("DeriveOptions: storey_gap must be > 0");
}

std::vector<PolygonUse> own_polygons(const CityObject& object) {
  std::vector<PolygonUse> out;
  for (const GeometryProperty& g : object.geometry) out.insert(out.end(), g.polygons.begin(), g.polygons.end());
  return out;
}

namespace {

struct RoomAccumulator {
  std::set<std::uint32_t> floor_polygons;
  double floor_min_z = std::numeric_limits<double>::infinity();
  double ceiling_max_z = -std::numeric_limits<double>::infinity();
  double min_z = std::numeric_limits<double>::infinity();
  double max_z = -std::numeric_limits<double>::infinity();
  std::set<ObjectId> openings;
};

void z_range(const Polygon& p, double& lo, double& hi) {
  for (const auto& q : p.exterior) {
    lo = std::min(lo, q.z());
    hi = std::max(hi, q.z());
  }
}

}  // namespace

void derive_building(Building& b, const DeriveOptions& options) {
  options.check();
  std::vector<RoomAccumulator> acc(b.rooms.size());
  for (const CityObject& o : b.objects) {
    if (is_opening(o.cls)) {
      for (RoomId r : o.connects)
        acc[static_cast<std::size_t>(r.value)].openings.insert(
            ObjectId{static_cast<std::int32_t>(&o - b.objects.data())});
    }
    if (!o.room.valid()) continue;
    RoomAccumulator& a = acc[static_cast<std::size_t>(o.room.value)];
    const bool room_shell = o.cls == ObjectClass::Room || is_boundary_surface(o.cls);
    if (!room_shell) continue;
    for (const PolygonUse& u : own_polygons(o)) {
      const Polygon& p = b.polygons[u.polygon];
      z_range(p, a.min_z, a.max_z);
      if (o.cls == ObjectClass::FloorSurface) {
        a.floor_polygons.insert(u.polygon);
        double hi = -std::numeric_limits<double>::infinity();
        z_range(p, a.floor_min_z, hi);
      } else if (o.cls == ObjectClass::CeilingSurface) {
        double lo = std::numeric_limits<double>::infinity();
        z_range(p, lo, a.ceiling_max_z);
      }
    }
  }

  for (std::size_t i = 0; i < b.rooms.size(); ++i) {
    Room& room = b.rooms[i];
    const RoomAccumulator& a = acc[i];
    room.floor_area = 0.0;
    for (std::uint32_t p : a.floor_polygons) room.floor_area += polygon_area(b.polygons[p]);
    room.floor_elevation = std::isfinite(a.floor_min_z) ? a.floor_min_z : (std::isfinite(a.min_z) ? a.min_z : 0.0);
    const double top = std::isfinite(a.ceiling_max_z) ? a.ceiling_max_z : a.max_z;
    room.height = std::isfinite(top) ? top - room.floor_elevation : 0.0;
    room.openings.assign(a.openings.begin(), a.openings.end());
    room.connected.clear();
  }
  // Rooms connected by an opening that more than one room references.
  for (const CityObject& o : b.objects) {
    if (!is_opening(o.cls) || o.connects.size() < 2) continue;
    for (RoomId r : o.connects)
      for (RoomId s : o.connects)
        if (r != s) b.rooms[static_cast<std::size_t>(r.value)].connected.push_back(s);
  }
  for (Room& room : b.rooms) {
    std::sort(room.connected.begin(), room.connected.end());
    room.connected.erase(std::unique(room.connected.begin(), room.connected.end()), room.connected.end());
  }

  // Storeys from floor elevations.
  b.storeys.clear();
  std::vector<RoomId> order;
  for (std::size_t i = 0; i < b.rooms.size(); ++i) order.push_back(RoomId{static_cast<std::int32_t>(i)});
  std::sort(order.begin(), order.end(),
            [&](RoomId x, RoomId y) { return b.room(x).floor_elevation < b.room(y).floor_elevation; });
  double last = -std::numeric_limits<double>::infinity();
  for (RoomId r : order) {
    Room& room = b.rooms[static_cast<std::size_t>(r.value)];
    if (b.storeys.empty() || room.floor_elevation - last > options.storey_gap) {
      Storey s;
      s.elevation = room.floor_elevation;
      b.storeys.push_back(s);
    }
    last = room.floor_elevation;
    room.storey = static_cast<int>(b.storeys.size()) - 1;
    b.storeys.back().rooms.push_back(r);
  }
}

}  // namespace bimloc::model
