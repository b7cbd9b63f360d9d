#include "bimloc/mapping/occupancy.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <stdexcept>

#include "bimloc/model/building_derive.h"
#include "bimloc/model/sample.h"

namespace bimloc::mapping {

using model::ObjectClass;

void GridOptions::check() const {
  if (storey < 0) throw std::invalid_argument("GridOptions: storey must be >= 0");
  if (!(resolution_m >= 0.005 && resolution_m <= 10))
    throw std::invalid_argument("GridOptions: resolution_m must be in [0.005, 10]");
  if (!(padding_m >= 0 && padding_m <= 100)) throw std::invalid_argument("GridOptions: padding_m must be in [0, 100]");
  if (!(min_height_m >= 0 && max_height_m > min_height_m && max_height_m <= 100))
    throw std::invalid_argument("GridOptions: 0 <= min_height_m < max_height_m <= 100");
}

std::size_t OccupancyGrid::count(std::int8_t value) const {
  return static_cast<std::size_t>(std::count(cells.begin(), cells.end(), value));
}

namespace {

// Even-odd test of a point against a ring in plan.
bool inside_ring(const model::Ring& ring, double x, double y) {
  bool in = false;
  for (std::size_t i = 0, j = ring.size() - 1; i < ring.size(); j = i++) {
    const Eigen::Vector3d& a = ring[i];
    const Eigen::Vector3d& b = ring[j];
    if ((a.y() > y) != (b.y() > y) && x < (b.x() - a.x()) * (y - a.y()) / (b.y() - a.y()) + a.x()) in = !in;
  }
  return in;
}

// Obstacles: points sampled on the surfaces that stand in the robot's way, dropped into cells.
class ObstacleSink : public model::PointSink {
 public:
  ObstacleSink(OccupancyGrid& g, double z_lo, double z_hi) : g_(g), z_lo_(z_lo), z_hi_(z_hi) {}
  void begin(std::size_t) override {}
  void write(const model::LabelledPoint* p, std::size_t n) override {
    for (std::size_t i = 0; i < n; ++i) {
      const Eigen::Vector3d q = p[i].position.cast<double>();
      if (q.z() < z_lo_ || q.z() > z_hi_) continue;
      const double cx = (q.x() - g_.origin_in_building.x()) / g_.resolution_m;
      const double cy = (q.y() - g_.origin_in_building.y()) / g_.resolution_m;
      if (cx < 0 || cy < 0 || cx >= g_.width || cy >= g_.height) continue;
      g_.cells[static_cast<std::size_t>(cy) * g_.width + static_cast<std::size_t>(cx)] = OccupancyGrid::kOccupied;
    }
  }

 private:
  OccupancyGrid& g_;
  double z_lo_, z_hi_;
};

}  // namespace

OccupancyGrid unknown_grid(const Eigen::Vector2d& lo, const Eigen::Vector2d& hi, double floor_z, const GridOptions& o) {
  OccupancyGrid g;
  g.storey = o.storey;
  g.resolution_m = o.resolution_m;
  g.floor_z = floor_z;
  const double half = 0.5 * o.resolution_m;
  g.origin_in_building = {std::floor((lo.x() - o.padding_m) / o.resolution_m) * o.resolution_m - half,
                          std::floor((lo.y() - o.padding_m) / o.resolution_m) * o.resolution_m - half};
  const double w = std::ceil((hi.x() + o.padding_m - g.origin_in_building.x()) / o.resolution_m);
  const double h = std::ceil((hi.y() + o.padding_m - g.origin_in_building.y()) / o.resolution_m);
  if (!(w >= 1 && h >= 1 && w <= 20000 && h <= 20000))
    throw std::invalid_argument("a grid of " + std::to_string(w) + " x " + std::to_string(h) +
                                " cells: more than 20,000 a side (a coarser resolution_m)");
  g.width = static_cast<int>(w), g.height = static_cast<int>(h);
  g.cells.assign(static_cast<std::size_t>(g.width) * g.height, OccupancyGrid::kUnknown);
  return g;
}

OccupancyGrid occupancy_from_model(const model::Building& b, const GridOptions& o) {
  o.check();
  if (static_cast<std::size_t>(o.storey) >= b.storeys.size())
    throw std::invalid_argument("storey " + std::to_string(o.storey) + ": the building has " +
                                std::to_string(b.storeys.size()) + " storey(s), numbered from 0");
  OccupancyGrid g;
  g.storey = o.storey;
  g.resolution_m = o.resolution_m;
  g.floor_z = b.storeys[static_cast<std::size_t>(o.storey)].elevation;

  // The storey's floors and their extent.
  std::vector<const model::Polygon*> floors;
  std::vector<model::RoomId> rooms = b.storeys[static_cast<std::size_t>(o.storey)].rooms;
  for (const model::CityObject& obj : b.objects)
    if (obj.cls == ObjectClass::FloorSurface && obj.room.valid() &&
        std::find(rooms.begin(), rooms.end(), obj.room) != rooms.end())
      for (const model::PolygonUse& u : model::own_polygons(obj))
        if (u.polygon < b.polygons.size()) floors.push_back(&b.polygons[u.polygon]);
  Eigen::Vector2d lo = Eigen::Vector2d::Constant(std::numeric_limits<double>::infinity()), hi = -lo;
  for (const model::Polygon* p : floors)
    for (const Eigen::Vector3d& v : p->exterior) lo = lo.cwiseMin(v.head<2>()), hi = hi.cwiseMax(v.head<2>());
  if (floors.empty())
    throw std::invalid_argument("storey " + std::to_string(o.storey) + " has no room with a floor surface");
  g = unknown_grid(lo, hi, g.floor_z, o);

  // Free: cell centres on a floor (holes excluded).
  for (const model::Polygon* p : floors) {
    Eigen::Vector2d plo = Eigen::Vector2d::Constant(std::numeric_limits<double>::infinity()), phi = -plo;
    for (const Eigen::Vector3d& v : p->exterior) plo = plo.cwiseMin(v.head<2>()), phi = phi.cwiseMax(v.head<2>());
    const int c0 = std::max(0, static_cast<int>((plo.x() - g.origin_in_building.x()) / o.resolution_m));
    const int c1 = std::min(g.width - 1, static_cast<int>((phi.x() - g.origin_in_building.x()) / o.resolution_m));
    const int r0 = std::max(0, static_cast<int>((plo.y() - g.origin_in_building.y()) / o.resolution_m));
    const int r1 = std::min(g.height - 1, static_cast<int>((phi.y() - g.origin_in_building.y()) / o.resolution_m));
    for (int r = r0; r <= r1; ++r)
      for (int c = c0; c <= c1; ++c) {
        const double x = g.origin_in_building.x() + (c + 0.5) * o.resolution_m;
        const double y = g.origin_in_building.y() + (r + 0.5) * o.resolution_m;
        if (!inside_ring(p->exterior, x, y)) continue;
        bool in_hole = false;
        for (const model::Ring& hole : p->interiors) in_hole = in_hole || inside_ring(hole, x, y);
        if (!in_hole) g.cells[static_cast<std::size_t>(r) * g.width + c] = OccupancyGrid::kFree;
      }
  }

  // Occupied: the surfaces in the height band, sampled at three points per cell side and dropped
  // into their cells. Doors are open; the floor and ceiling lie outside the band.
  model::SampleOptions so;
  so.density = 9.0 / (o.resolution_m * o.resolution_m);
  so.classes = {ObjectClass::InteriorWallSurface, ObjectClass::WallSurface, ObjectClass::Window, ObjectClass::Building,
                ObjectClass::BuildingPart};
  if (o.furniture)
    for (ObjectClass c :
         {ObjectClass::IntBuildingInstallation, ObjectClass::BuildingInstallation, ObjectClass::BuildingFurniture})
      so.classes.push_back(c);
  so.max_points = 200'000'000;
  ObstacleSink sink(g, g.floor_z + o.min_height_m, g.floor_z + o.max_height_m);
  model::sample_into(b, so, sink);
  return g;
}

std::string map_server_pgm(const OccupancyGrid& g) {
  std::string out = "P5\n# bimloc occupancy grid, storey " + std::to_string(g.storey) + "\n" + std::to_string(g.width) +
                    " " + std::to_string(g.height) + "\n255\n";
  out.reserve(out.size() + g.cells.size());
  for (int r = g.height - 1; r >= 0; --r)  // the image's top row is the grid's highest y
    for (int c = 0; c < g.width; ++c) {
      const std::int8_t v = g.at(c, r);
      out.push_back(static_cast<char>(v == OccupancyGrid::kOccupied ? 0 : v == OccupancyGrid::kFree ? 254 : 205));
    }
  return out;
}

std::string map_server_yaml(const OccupancyGrid& g, const std::string& image_file_name) {
  char buf[512];
  std::snprintf(buf, sizeof buf,
                "image: %s\nresolution: %.6f\norigin: [%.6f, %.6f, 0.0]\nnegate: 0\noccupied_thresh: 0.65\n"
                "free_thresh: 0.196\nmode: trinary\n",
                image_file_name.c_str(), g.resolution_m, g.origin_in_building.x(), g.origin_in_building.y());
  return std::string("# bimloc occupancy grid of storey ") + std::to_string(g.storey) + " (floor z " +
         std::to_string(g.floor_z) + " m, building frame)\n" + buf;
}

}  // namespace bimloc::mapping
