#include "bimloc/mapping/scan_map.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <map>
#include <numeric>
#include <stdexcept>

#include "bimloc/registration/frame.h"

namespace bimloc::mapping {
namespace {

using model::ObjectClass;

constexpr double kPi = 3.14159265358979323846;

// Andrew's monotone chain.
std::vector<Eigen::Vector2d> convex_hull(std::vector<Eigen::Vector2d> p) {
  std::sort(p.begin(), p.end(),
            [](const auto& a, const auto& b) { return a.x() < b.x() || (a.x() == b.x() && a.y() < b.y()); });
  if (p.size() < 3) return p;
  auto cross = [](const Eigen::Vector2d& o, const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
    return (a - o).x() * (b - o).y() - (a - o).y() * (b - o).x();
  };
  std::vector<Eigen::Vector2d> h(2 * p.size());
  std::size_t k = 0;
  for (std::size_t i = 0; i < p.size(); ++i) {
    while (k >= 2 && cross(h[k - 2], h[k - 1], p[i]) <= 0) --k;
    h[k++] = p[i];
  }
  for (std::size_t i = p.size() - 1, t = k + 1; i > 0; --i) {
    while (k >= t && cross(h[k - 2], h[k - 1], p[i - 1]) <= 0) --k;
    h[k++] = p[i - 1];
  }
  h.resize(k - 1);
  return h;
}

// The z of the most populated 5 cm band among points, or NaN when fewer than min_count fall in it.
double dominant_height(const std::vector<double>& z, std::size_t min_count) {
  std::map<long, std::size_t> bins;
  for (double v : z) bins[std::lround(v / 0.05)] += 1;
  long best = 0;
  std::size_t count = 0;
  for (const auto& [b, n] : bins) {
    const std::size_t band = n + (bins.count(b - 1) ? bins[b - 1] : 0) + (bins.count(b + 1) ? bins[b + 1] : 0);
    if (band > count) count = band, best = b;
  }
  if (count < min_count) return std::nan("");
  double sum = 0;
  std::size_t n = 0;
  for (double v : z)
    if (std::abs(std::lround(v / 0.05) - best) <= 1) sum += v, ++n;
  return sum / static_cast<double>(n);
}

struct UnionFind {
  std::vector<std::size_t> parent;
  explicit UnionFind(std::size_t n) : parent(n) { std::iota(parent.begin(), parent.end(), 0); }
  std::size_t find(std::size_t a) {
    while (parent[a] != a) a = parent[a] = parent[parent[a]];
    return a;
  }
  void join(std::size_t a, std::size_t b) { parent[find(a)] = find(b); }
};

}  // namespace

Eigen::Isometry3d ScanRoomFrame::map_from_scan() const {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = level.toRotationMatrix();
  T.translation() = offset;
  return T;
}

void ScanMapOptions::check() const {
  if (!(voxel_m >= 0.01 && voxel_m <= 0.5)) throw std::invalid_argument("ScanMapOptions: voxel_m in [0.01, 0.5] m");
  if (!(max_range_m > 1 && max_range_m <= 500))
    throw std::invalid_argument("ScanMapOptions: max_range_m in (1, 500] m");
  if (!(wall_min_area_m2 > 0 && wall_min_area_m2 < 1000))
    throw std::invalid_argument("ScanMapOptions: wall_min_area_m2 in (0, 1000) m²");
  if (max_points < 1000) throw std::invalid_argument("ScanMapOptions: max_points at least 1000");
  surfels.check();
}

ScanMapResult build_scan_map(const std::vector<ScanRoom>& scans, const ScanMapOptions& o) {
  o.check();
  ScanMapResult result;
  if (scans.empty()) {
    result.reason = "no scan given";
    return result;
  }
  model::Building b;  // objects and rooms only: what build_location_map_from_cloud reads
  model::LabelledCloud cloud;
  const double cell_area = o.voxel_m * o.voxel_m;
  for (std::size_t k = 0; k < scans.size(); ++k) {
    const ScanRoom& s = scans[k];
    ScanRoomFrame f;
    f.id = s.id;
    f.source = s.source;
    if (!(s.up_in_scan.allFinite() && s.up_in_scan.norm() > 0.5)) {
      result.reason = s.source + ": the up direction is not a direction";
      return result;
    }
    f.level = Eigen::Quaterniond::FromTwoVectors(s.up_in_scan.normalized(), Eigen::Vector3d::UnitZ());
    f.offset = Eigen::Vector3d(kRoomSpacing * static_cast<double>(k), 0, 0);
    const Eigen::Matrix3f R = f.level.toRotationMatrix().cast<float>();
    std::vector<Eigen::Vector3f> levelled;
    levelled.reserve(s.points_in_scan.size());
    for (const Eigen::Vector3f& p : s.points_in_scan)
      if (p.allFinite()) levelled.push_back(R * p);
    registration::PreprocessOptions po;
    po.voxel_size = o.voxel_m;
    po.min_range = 0.05;
    po.max_range = o.max_range_m;
    po.max_points = o.max_points;
    po.millimetre_median_range = o.max_range_m;
    const registration::PreprocessResult pre = registration::preprocess(levelled, po);
    if (!pre.reason.empty() || pre.frame.size() < 500) {
      result.reason = s.source + ": " + (pre.reason.empty() ? "fewer than 500 planar points" : pre.reason);
      return result;
    }
    const auto& P = pre.frame.points;
    const auto& N = pre.frame.normals;
    std::vector<double> zs(P.size());
    for (std::size_t i = 0; i < P.size(); ++i) zs[i] = P[i].z();
    std::vector<double> sorted = zs;
    std::nth_element(sorted.begin(), sorted.begin() + static_cast<std::ptrdiff_t>(sorted.size() / 2), sorted.end());
    const double median_z = sorted[sorted.size() / 2];
    std::vector<double> up_z, down_z;
    for (std::size_t i = 0; i < P.size(); ++i) {
      if (N[i].z() > 0.85f && zs[i] < median_z) up_z.push_back(zs[i]);
      if (N[i].z() < -0.85f && zs[i] > median_z) down_z.push_back(zs[i]);
    }
    const auto min_plane = static_cast<std::size_t>(std::max(30.0, 1.0 / cell_area));  // 1 m²
    const double floor_z = dominant_height(up_z, min_plane), ceiling_z = dominant_height(down_z, min_plane);
    if (std::isnan(floor_z) && std::isnan(ceiling_z)) {
      result.reason = s.source + ": no floor or ceiling plane of 1 m² (is the up direction right?)";
      return result;
    }
    const double z_lo = *std::min_element(zs.begin(), zs.end()), z_hi = *std::max_element(zs.begin(), zs.end());
    f.floor_z = std::isnan(floor_z) ? z_lo : floor_z;
    f.ceiling_z = std::isnan(ceiling_z) ? z_hi : ceiling_z;

    // Vertical points: cells of (azimuth 2°, offset 4 cm), neighbouring cells joined; a joined group
    // of at least wall_min_area_m2 is a wall.
    std::vector<std::size_t> vertical;
    std::map<std::pair<long, long>, std::size_t> cell_index;
    std::vector<std::pair<long, long>> cells;
    std::vector<std::size_t> cell_of(P.size(), SIZE_MAX);
    for (std::size_t i = 0; i < P.size(); ++i) {
      if (std::abs(N[i].z()) > 0.2f) continue;
      Eigen::Vector2d n(N[i].x(), N[i].y());
      n.normalize();
      const long az = std::lround(std::atan2(n.y(), n.x()) / (2.0 * kPi / 180.0));
      const long off = std::lround(n.dot(P[i].head<2>().cast<double>()) / 0.04);
      const auto key = std::make_pair(((az % 180) + 180) % 180, off);
      auto [it, inserted] = cell_index.emplace(key, cells.size());
      if (inserted) cells.push_back(key);
      cell_of[i] = it->second;
      vertical.push_back(i);
    }
    UnionFind uf(cells.size());
    for (std::size_t c = 0; c < cells.size(); ++c)
      for (long da = -1; da <= 1; ++da)
        for (long d0 = -1; d0 <= 1; ++d0) {
          const auto it = cell_index.find({(((cells[c].first + da) % 180) + 180) % 180, cells[c].second + d0});
          if (it != cell_index.end()) uf.join(c, it->second);
        }
    std::map<std::size_t, std::size_t> group_count;
    for (std::size_t i : vertical) group_count[uf.find(cell_of[i])] += 1;

    // Objects of this room: floor, ceiling, one per wall, furniture per 0.5 m cell.
    const auto room_object = static_cast<std::int32_t>(b.objects.size());
    const model::RoomId rid{static_cast<std::int32_t>(k)};
    auto new_object = [&](ObjectClass cls, const std::string& name) {
      model::CityObject obj;
      obj.cls = cls;
      obj.gml_id = s.id + "/" + name;
      obj.room = rid;
      b.objects.push_back(std::move(obj));
      return static_cast<std::int32_t>(b.objects.size() - 1);
    };
    {
      model::CityObject ro;
      ro.cls = ObjectClass::Room;
      ro.gml_id = s.id;
      ro.room = rid;
      b.objects.push_back(std::move(ro));
    }
    const std::int32_t floor_obj = new_object(ObjectClass::FloorSurface, "floor");
    const std::int32_t ceiling_obj = new_object(ObjectClass::CeilingSurface, "ceiling");
    std::map<std::size_t, std::int32_t> wall_obj;
    std::map<std::tuple<long, long, long>, std::int32_t> furniture_obj;
    auto furniture_of = [&](const Eigen::Vector3f& p) {
      const auto key = std::make_tuple(std::lround(std::floor(p.x() / 0.5)), std::lround(std::floor(p.y() / 0.5)),
                                       std::lround(std::floor(p.z() / 0.5)));
      auto it = furniture_obj.find(key);
      if (it == furniture_obj.end())
        it = furniture_obj
                 .emplace(key,
                          new_object(ObjectClass::BuildingFurniture, "object" + std::to_string(furniture_obj.size())))
                 .first;
      return it->second;
    };
    Eigen::Vector2d lo(1e300, 1e300), hi(-1e300, -1e300);
    std::vector<Eigen::Vector2d> plan;
    for (std::size_t i = 0; i < P.size(); ++i) {
      model::LabelledPoint lp;
      lp.position = P[i] + f.offset.cast<float>();
      lp.normal = N[i];
      const double z = zs[i];
      if (N[i].z() > 0.85f && !std::isnan(floor_z) && std::abs(z - floor_z) < 0.08) {
        lp.label = static_cast<std::int32_t>(ObjectClass::FloorSurface);
        lp.object = floor_obj;
      } else if (N[i].z() < -0.85f && !std::isnan(ceiling_z) && std::abs(z - ceiling_z) < 0.08) {
        lp.label = static_cast<std::int32_t>(ObjectClass::CeilingSurface);
        lp.object = ceiling_obj;
      } else if (cell_of[i] != SIZE_MAX &&
                 static_cast<double>(group_count[uf.find(cell_of[i])]) * cell_area >= o.wall_min_area_m2) {
        const std::size_t g = uf.find(cell_of[i]);
        auto it = wall_obj.find(g);
        if (it == wall_obj.end())
          it = wall_obj
                   .emplace(g, new_object(ObjectClass::InteriorWallSurface, "wall" + std::to_string(wall_obj.size())))
                   .first;
        lp.label = static_cast<std::int32_t>(ObjectClass::InteriorWallSurface);
        lp.object = it->second;
      } else {
        lp.label = static_cast<std::int32_t>(ObjectClass::BuildingFurniture);
        lp.object = furniture_of(P[i]);
      }
      cloud.points.push_back(lp);
      plan.emplace_back(P[i].x(), P[i].y());
      lo = lo.cwiseMin(plan.back());
      hi = hi.cwiseMax(plan.back());
    }
    f.points = P.size();
    f.walls = wall_obj.size();
    f.footprint = convex_hull(plan);
    if (f.walls == 0) {
      result.reason = s.source + ": no wall (no vertical plane of " + std::to_string(o.wall_min_area_m2) + " m²)";
      return result;
    }
    model::Room room;
    room.object = model::ObjectId{room_object};
    room.gml_id = s.id;
    room.name = s.id;
    room.storey = 0;
    room.floor_elevation = f.floor_z;
    room.height = f.ceiling_z - f.floor_z;
    b.rooms.push_back(room);
    result.rooms.push_back(std::move(f));
  }
  registration::LocationMapOptions mo;
  mo.sample_density = 1.0 / cell_area;
  mo.surfels = o.surfels;
  result.map = registration::build_location_map_from_cloud(b, cloud, mo);
  result.map_options = mo;
  // The rooms' boxes from their points (a scan may show no floor to take them from).
  for (std::size_t k = 0; k < result.rooms.size(); ++k) {
    const ScanRoomFrame& f = result.rooms[k];
    Eigen::Vector2d lo(1e300, 1e300), hi(-1e300, -1e300);
    for (const auto& v : f.footprint) lo = lo.cwiseMin(v), hi = hi.cwiseMax(v);
    registration::RoomPlanes& rp = result.map.rooms[k];
    rp.min_corner = Eigen::Vector3d(lo.x() + f.offset.x(), lo.y() + f.offset.y(), f.floor_z);
    rp.max_corner = Eigen::Vector3d(hi.x() + f.offset.x(), hi.y() + f.offset.y(), f.ceiling_z);
  }
  result.status = core::Status::ok;
  return result;
}

}  // namespace bimloc::mapping

namespace bimloc::mapping {
namespace {

constexpr double kDeg = 3.14159265358979323846 / 180.0;

// Dominant horizontal normal direction modulo 90° (rad in [0, pi/2)), from a 1° histogram smoothed
// over ±2°; NaN without vertical normals.
double dominant_quarter(const std::vector<Eigen::Vector2f>& normals) {
  std::vector<double> h(90, 0.0);
  for (const auto& n : normals) {
    double a = std::atan2(n.y(), n.x()) / kDeg;
    a = std::fmod(std::fmod(a, 90.0) + 90.0, 90.0);
    h[static_cast<std::size_t>(std::min(89.0, std::floor(a)))] += 1;
  }
  double best = -1;
  int arg = -1;
  for (int i = 0; i < 90; ++i) {
    double s = 0;
    for (int d = -2; d <= 2; ++d) s += h[static_cast<std::size_t>((i + d + 90) % 90)] * (3 - std::abs(d));
    if (s > best) best = s, arg = i;
  }
  if (best <= 0) return std::nan("");
  // Refine: circular mean of the directions within ±3° of the peak.
  double sx = 0, sy = 0;
  for (const auto& n : normals) {
    double a = std::atan2(n.y(), n.x()) / kDeg;
    a = std::fmod(std::fmod(a, 90.0) + 90.0, 90.0);
    double d = a - (arg + 0.5);
    d -= 90.0 * std::round(d / 90.0);
    if (std::abs(d) <= 3.0) sx += std::cos(4 * a * kDeg), sy += std::sin(4 * a * kDeg);
  }
  double q = std::atan2(sy, sx) / 4.0;
  if (q < 0) q += kPi / 2;
  return q;
}

// Occupied cells of points seen from above, dilated by one cell.
struct PlanGrid {
  double cell = 0.1;
  Eigen::Vector2d lo = Eigen::Vector2d::Zero();
  int w = 0, h = 0;
  std::vector<std::uint8_t> occ;
  PlanGrid(const std::vector<Eigen::Vector2d>& pts, double cell_m, const Eigen::Vector2d& lo_m,
           const Eigen::Vector2d& hi_m)
      : cell(cell_m), lo(lo_m) {
    w = std::max(1, static_cast<int>(std::ceil((hi_m.x() - lo_m.x()) / cell)) + 1);
    h = std::max(1, static_cast<int>(std::ceil((hi_m.y() - lo_m.y()) / cell)) + 1);
    occ.assign(static_cast<std::size_t>(w) * static_cast<std::size_t>(h), 0);
    std::vector<std::uint8_t> raw(occ.size(), 0);
    for (const auto& p : pts) {
      const int x = static_cast<int>(std::floor((p.x() - lo.x()) / cell)),
                y = static_cast<int>(std::floor((p.y() - lo.y()) / cell));
      if (x >= 0 && y >= 0 && x < w && y < h) raw[static_cast<std::size_t>(y) * w + x] = 1;
    }
    for (int y = 0; y < h; ++y)
      for (int x = 0; x < w; ++x) {
        if (!raw[static_cast<std::size_t>(y) * w + x]) continue;
        for (int dy = -1; dy <= 1; ++dy)
          for (int dx = -1; dx <= 1; ++dx) {
            const int X = x + dx, Y = y + dy;
            if (X >= 0 && Y >= 0 && X < w && Y < h) occ[static_cast<std::size_t>(Y) * w + X] = 1;
          }
      }
  }
  bool at(const Eigen::Vector2d& p) const {
    const int x = static_cast<int>(std::floor((p.x() - lo.x()) / cell)),
              y = static_cast<int>(std::floor((p.y() - lo.y()) / cell));
    return x >= 0 && y >= 0 && x < w && y < h && occ[static_cast<std::size_t>(y) * w + x];
  }
};

double hit_fraction(const PlanGrid& g, const std::vector<Eigen::Vector2d>& q, const Eigen::Vector2d& t) {
  if (q.empty()) return 0;
  std::size_t n = 0;
  for (const auto& p : q) n += g.at(p + t);
  return static_cast<double>(n) / static_cast<double>(q.size());
}

}  // namespace

void ScanLocateOptions::check() const {
  if (!(gravity_in_sensor.allFinite() && gravity_in_sensor.norm() > 0.5))
    throw std::invalid_argument("ScanLocateOptions: gravity_in_sensor must be a direction");
  if (!(min_quality > 0 && min_quality < 1)) throw std::invalid_argument("ScanLocateOptions: min_quality in (0, 1)");
  if (!(ambiguity_margin >= 0 && ambiguity_margin < 1))
    throw std::invalid_argument("ScanLocateOptions: ambiguity_margin in [0, 1)");
  if (!(max_range_m > 1 && max_range_m <= 500))
    throw std::invalid_argument("ScanLocateOptions: max_range_m in (1, 500]");
  if (!(inlier_distance_m > 0 && inlier_distance_m <= 0.5))
    throw std::invalid_argument("ScanLocateOptions: inlier_distance_m in (0, 0.5]");
  if (refined_per_room < 1 || refined_per_room > 50)
    throw std::invalid_argument("ScanLocateOptions: refined_per_room in 1 .. 50");
}

ScanLocateResult locate_in_scan_map(const registration::LocationMap& map, const std::vector<ScanRoomFrame>& rooms,
                                    const std::vector<Eigen::Vector3f>& points, const ScanLocateOptions& o) {
  o.check();
  const auto t0 = std::chrono::steady_clock::now();
  ScanLocateResult res;
  auto done = [&]() -> ScanLocateResult& {
    res.time_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    return res;
  };
  if (rooms.empty() || map.map.empty() || rooms.size() != map.rooms.size()) {
    res.reason = "the map holds no scanned room";
    return done();
  }
  // The query levelled: gravity to -z.
  const Eigen::Quaterniond level =
      Eigen::Quaterniond::FromTwoVectors(-o.gravity_in_sensor.normalized(), Eigen::Vector3d::UnitZ());
  registration::PreprocessOptions po;
  po.voxel_size = 0.1;
  po.min_range = 0.05;
  po.max_range = o.max_range_m;
  po.max_points = 6000;
  po.millimetre_median_range = o.max_range_m;
  const registration::PreprocessResult pre = registration::preprocess(points, po);
  if (!pre.reason.empty() || pre.frame.size() < 100) {
    res.reason = pre.reason.empty() ? "fewer than 100 planar points in the query" : pre.reason;
    return done();
  }
  const Eigen::Matrix3f L = level.toRotationMatrix().cast<float>();
  std::vector<Eigen::Vector2d> q_vertical;
  std::vector<Eigen::Vector2f> q_normals;
  std::vector<double> q_up, q_down;
  for (std::size_t i = 0; i < pre.frame.size(); ++i) {
    const Eigen::Vector3f p = L * pre.frame.points[i], n = L * pre.frame.normals[i];
    if (std::abs(n.z()) < 0.2f) {
      q_vertical.emplace_back(p.x(), p.y());
      q_normals.emplace_back(Eigen::Vector2f(n.x(), n.y()).normalized());
    } else if (n.z() > 0.85f && p.z() < 0) {
      q_up.push_back(p.z());
    } else if (n.z() < -0.85f && p.z() > 0) {
      q_down.push_back(p.z());
    }
  }
  const double q_yaw = dominant_quarter(q_normals);
  if (q_vertical.size() < 50 || std::isnan(q_yaw)) {
    res.reason = "no wall in view (fewer than 50 points with a horizontal normal): yaw unknown";
    return done();
  }
  const double q_floor = dominant_height(q_up, 30), q_ceiling = dominant_height(q_down, 30);
  std::vector<Eigen::Vector2d> q_sub;  // at most 1500 vertical points for the correlation
  const std::size_t stride = std::max<std::size_t>(1, q_vertical.size() / 1500);
  for (std::size_t i = 0; i < q_vertical.size(); i += stride) q_sub.push_back(q_vertical[i]);

  struct Candidate {
    std::size_t room;
    Eigen::Isometry3d map_from_sensor;
    double score;
  };
  std::vector<Candidate> candidates;
  const int finest = map.map.levels() - 1;
  for (std::size_t k = 0; k < rooms.size(); ++k) {
    const registration::RoomPlanes& rp = map.rooms[k];
    std::vector<Eigen::Vector2d> walls;
    std::vector<Eigen::Vector2f> wall_normals;
    map.map.for_each(finest, [&](const registration::Surfel& s) {
      if (std::abs(s.normal.z()) > 0.2f) return;
      const Eigen::Vector2d p(s.mean.x(), s.mean.y());
      if (p.x() < rp.min_corner.x() - 0.5 || p.x() > rp.max_corner.x() + 0.5) return;
      walls.push_back(p);
      if (s.label == static_cast<std::int32_t>(ObjectClass::InteriorWallSurface))
        wall_normals.push_back(Eigen::Vector2f(s.normal.x(), s.normal.y()).normalized());
    });
    const double r_yaw = dominant_quarter(wall_normals);
    if (walls.empty() || std::isnan(r_yaw)) continue;
    const Eigen::Vector2d lo = rp.min_corner.head<2>(), hi = rp.max_corner.head<2>();
    const PlanGrid coarse(walls, 0.2, lo - Eigen::Vector2d::Constant(1), hi + Eigen::Vector2d::Constant(1));
    const PlanGrid fine(walls, 0.05, lo - Eigen::Vector2d::Constant(1), hi + Eigen::Vector2d::Constant(1));
    double z = 0;  // query levelled -> map: floors (or ceilings) at the same height
    if (!std::isnan(q_floor) && rp.floor_z < rp.ceiling_z)
      z = rp.floor_z - q_floor;
    else if (!std::isnan(q_ceiling))
      z = rp.ceiling_z - q_ceiling;
    std::vector<Candidate> mine;
    for (int j = 0; j < 4; ++j) {
      const double yaw = r_yaw - q_yaw + j * kPi / 2;
      const Eigen::Rotation2Dd R(yaw);
      std::vector<Eigen::Vector2d> rq(q_sub.size());
      for (std::size_t i = 0; i < q_sub.size(); ++i) rq[i] = R * q_sub[i];
      // The sensor stands inside the room's box: coarse offsets over the box, then the best few
      // refined on the fine grid.
      std::vector<std::pair<double, Eigen::Vector2d>> top;
      for (double ty = lo.y(); ty <= hi.y(); ty += 0.2)
        for (double tx = lo.x(); tx <= hi.x(); tx += 0.2) {
          const Eigen::Vector2d t(tx, ty);
          top.emplace_back(hit_fraction(coarse, rq, t), t);
        }
      std::sort(top.begin(), top.end(), [](const auto& a, const auto& b) { return a.first > b.first; });
      top.resize(std::min<std::size_t>(top.size(), 4));
      for (const auto& [s0, t0c] : top) {
        double best = -1;
        Eigen::Vector2d bt = t0c;
        for (double dy = -0.3; dy <= 0.3 + 1e-9; dy += 0.05)
          for (double dx = -0.3; dx <= 0.3 + 1e-9; dx += 0.05) {
            const Eigen::Vector2d t = t0c + Eigen::Vector2d(dx, dy);
            const double s = hit_fraction(fine, rq, t);
            if (s > best) best = s, bt = t;
          }
        Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
        T.linear() = (Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()) * level).toRotationMatrix();
        T.translation() = Eigen::Vector3d(bt.x(), bt.y(), z);
        mine.push_back({k, T, best});
      }
    }
    std::sort(mine.begin(), mine.end(), [](const Candidate& a, const Candidate& b) { return a.score > b.score; });
    mine.resize(std::min<std::size_t>(mine.size(), static_cast<std::size_t>(o.refined_per_room)));
    candidates.insert(candidates.end(), mine.begin(), mine.end());
  }
  if (candidates.empty()) {
    res.reason = "no room of the map has walls to match";
    return done();
  }
  // The fine step from each candidate, judged by the fraction of query points on the room's surfaces.
  registration::LocateOptions lo;
  lo.preprocess.max_range = o.max_range_m;
  lo.preprocess.millimetre_median_range = o.max_range_m;
  lo.preprocess.voxel_size = 0.1;
  lo.inlier_distance = o.inlier_distance_m;
  lo.inlier_per_m2 = 0.0002;
  lo.min_inlier_fraction = 0.01;
  lo.min_ok_quality = 0.01;
  lo.max_through_fraction = 0.5;
  struct Refined {
    std::size_t room;
    Eigen::Isometry3d map_from_sensor;
    double quality;
  };
  std::vector<Refined> refined;
  for (const Candidate& c : candidates) {
    const registration::LocateResult r = registration::refine(map, points, c.map_from_sensor, lo);
    if (r.status == core::Status::failed) continue;
    // The fine step may slide into the next room of the map: the sensor must stay in its room's box.
    const Eigen::Vector3d t = r.building_from_sensor.translation();
    const registration::RoomPlanes& rp = map.rooms[c.room];
    if (t.x() < rp.min_corner.x() - 0.5 || t.x() > rp.max_corner.x() + 0.5) continue;
    // Rays of the query that pass through a surface the map's scan saw: the map's scan saw that
    // space empty up to the surface, so a right pose leaves almost none.
    if (r.alternatives.empty() || r.alternatives[0].through_fraction > o.max_through_fraction) continue;
    refined.push_back({c.room, r.building_from_sensor, r.alternatives[0].inlier_fraction});
  }
  std::sort(refined.begin(), refined.end(), [](const Refined& a, const Refined& b) { return a.quality > b.quality; });
  auto scan_pose = [&](const Refined& r) { return rooms[r.room].map_from_scan().inverse() * r.map_from_sensor; };
  std::vector<const Refined*> distinct;
  for (const Refined& r : refined) {
    bool dup = false;
    for (const Refined* d : distinct)
      dup =
          dup || (d->room == r.room && registration::translation_error_m(d->map_from_sensor, r.map_from_sensor) < 0.3 &&
                  registration::rotation_error_deg(d->map_from_sensor, r.map_from_sensor) < 5);
    if (!dup) distinct.push_back(&r);
  }
  for (const Refined* d : distinct) res.alternatives.push_back({rooms[d->room].id, scan_pose(*d), d->quality});
  if (distinct.empty()) {
    res.reason =
        "no candidate pose is consistent with a room: each one left an unconstrained direction, crossed "
        "surfaces the map's scan saw, or left its room";
    res.alternatives.clear();
    return done();
  }
  if (distinct[0]->quality < o.min_quality) {
    char buf[160];
    std::snprintf(
        buf, sizeof buf,
        "no room explains the query: the best pose puts %.0f%% of its points on a room's surfaces (need %.0f%%)",
        100 * distinct[0]->quality, 100 * o.min_quality);
    res.reason = buf;
    res.alternatives.clear();
    return done();
  }
  const Refined& best = *distinct[0];
  res.room = rooms[best.room].id;
  res.scan_from_sensor = scan_pose(best);
  res.quality = best.quality;
  const bool clear = distinct.size() < 2 || best.quality - distinct[1]->quality >= o.ambiguity_margin;
  res.status = clear ? core::Status::ok : core::Status::ambiguous;
  if (!clear) {
    char buf[200];
    std::snprintf(buf, sizeof buf, "another pose (in %s) explains the query almost as well (%.0f%% against %.0f%%)",
                  rooms[distinct[1]->room].id.c_str(), 100 * distinct[1]->quality, 100 * best.quality);
    res.reason = buf;
  }
  // Alternatives within the consistent ones only.
  std::vector<ScanAlternative> kept;
  for (const auto& a : res.alternatives)
    if (a.quality >= o.min_quality) kept.push_back(a);
  res.alternatives = kept;
  return done();
}

}  // namespace bimloc::mapping
