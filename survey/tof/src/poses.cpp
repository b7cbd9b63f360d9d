#include "bimloc/survey/tof/poses.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <functional>
#include <random>
#include <sstream>
#include <stdexcept>

#include "bimloc/core/angles.h"
#include "bimloc/core/atomic_file.h"
#include "bimloc/core/text.h"
#include "bimloc/model/geometry.h"

namespace bimloc::survey {
namespace {

using Vec2 = Eigen::Vector2d;

bool inside_ring(const model::Ring& ring, const Vec2& p) {
  bool in = false;
  const std::size_t n = ring.size();
  for (std::size_t i = 0, j = n - 1; i < n; j = i++) {
    const Vec2 a = ring[i].head<2>(), b = ring[j].head<2>();
    if ((a.y() > p.y()) != (b.y() > p.y()) && p.x() < (b.x() - a.x()) * (p.y() - a.y()) / (b.y() - a.y()) + a.x())
      in = !in;
  }
  return in;
}

bool inside_polygon(const model::Polygon& poly, const Vec2& p) {
  if (!inside_ring(poly.exterior, p)) return false;
  for (const model::Ring& h : poly.interiors) {
    if (inside_ring(h, p)) return false;
  }
  return true;
}

double segment_distance(const Vec2& p, const Vec2& a, const Vec2& b) {
  const Vec2 ab = b - a;
  const double l2 = ab.squaredNorm();
  const double t = l2 > 0 ? std::clamp((p - a).dot(ab) / l2, 0.0, 1.0) : 0.0;
  return (a + t * ab - p).norm();
}

// Polygons of a room's surfaces of one class.
std::vector<const model::Polygon*> room_polygons(const model::Building& b, model::RoomId room, model::ObjectClass cls) {
  std::vector<const model::Polygon*> out;
  for (const model::CityObject& o : b.objects) {
    if (o.cls != cls || o.room != room) continue;
    for (const model::GeometryProperty& g : o.geometry) {
      for (const model::PolygonUse& u : g.polygons) {
        if (u.polygon < b.polygons.size()) out.push_back(&b.polygons[u.polygon]);
      }
    }
  }
  return out;
}

struct FloorSampler {
  std::vector<model::Triangle> triangles;
  std::vector<double> cumulative;  // cumulative area (m²)
  double area() const { return cumulative.empty() ? 0.0 : cumulative.back(); }
  Eigen::Vector3d centroid() const {
    Eigen::Vector3d c = Eigen::Vector3d::Zero();
    double prev = 0;
    for (std::size_t i = 0; i < triangles.size(); ++i) {
      c += (cumulative[i] - prev) * (triangles[i].a + triangles[i].b + triangles[i].c) / 3.0;
      prev = cumulative[i];
    }
    return area() > 0 ? Eigen::Vector3d(c / area()) : c;
  }
  Eigen::Vector3d sample(std::mt19937_64& rng) const {
    std::uniform_real_distribution<double> U(0.0, 1.0);
    const double x = U(rng) * area();
    const std::size_t i =
        static_cast<std::size_t>(std::lower_bound(cumulative.begin(), cumulative.end(), x) - cumulative.begin());
    const model::Triangle& t = triangles[std::min(i, triangles.size() - 1)];
    double s = U(rng), r = U(rng);
    if (s + r > 1) {
      s = 1 - s;
      r = 1 - r;
    }
    return t.a + s * (t.b - t.a) + r * (t.c - t.a);
  }
};

FloorSampler floor_sampler(const model::Building& b, model::RoomId room) {
  FloorSampler f;
  double acc = 0;
  for (const model::Polygon* p : room_polygons(b, room, model::ObjectClass::FloorSurface)) {
    const model::TriangulationResult tr = model::triangulate(*p);
    if (!tr.ok()) continue;
    for (const model::Triangle& t : tr.triangles) {
      const double a = 0.5 * (t.b - t.a).cross(t.c - t.a).norm();
      if (!(a > 0)) continue;
      acc += a;
      f.triangles.push_back(t);
      f.cumulative.push_back(acc);
    }
  }
  return f;
}

double wall_distance(const model::Building& b, model::RoomId room, const Vec2& p) {
  double best = std::numeric_limits<double>::infinity();
  for (auto cls : {model::ObjectClass::InteriorWallSurface, model::ObjectClass::WallSurface}) {
    for (const model::Polygon* w : room_polygons(b, room, cls)) {
      const model::Ring& r = w->exterior;
      for (std::size_t i = 0; i < r.size(); ++i) {
        best = std::min(best, segment_distance(p, r[i].head<2>(), r[(i + 1) % r.size()].head<2>()));
      }
    }
  }
  return best;
}

}  // namespace

std::vector<StampedPose> read_tum(const std::string& path) {
  core::require_regular_file(path);
  std::ifstream in(path);
  if (!in) throw std::runtime_error(path + ": cannot open the pose list");
  return parse_tum(in, path);
}

std::vector<StampedPose> parse_tum(std::istream& in, const std::string& path) {
  std::vector<StampedPose> out;
  std::string line;
  int n = 0;
  while (core::next_line(in, line, n)) {
    const auto first = line.find_first_not_of(" \t");
    if (first == std::string::npos || line[first] == '#') continue;
    const std::vector<std::string_view> fields = core::split_whitespace(line);
    const std::string where = path + ":" + std::to_string(n) + ": ";
    if (fields.size() != 8)
      throw std::runtime_error(where + std::to_string(fields.size()) +
                               " fields, expected 8: 'timestamp tx ty tz qx qy qz qw'");
    double v[8];
    for (std::size_t i = 0; i < 8; ++i) {
      if (!core::parse_number(fields[i], v[i]))
        throw std::runtime_error(where + "field " + std::to_string(i + 1) + ": '" + std::string(fields[i]) +
                                 "' is not a finite number");
    }
    // The building frame is local metres: a position 10,000 km away is no position in it (and would
    // overflow the ray caster's single-precision rays).
    constexpr double kMaxPositionM = 1e7;
    for (int i = 1; i <= 3; ++i)
      if (std::abs(v[i]) > kMaxPositionM)
        throw std::runtime_error(where + "field " + std::to_string(i + 1) + ": " + std::string(fields[i]) +
                                 " m is beyond any building (the building frame is local metres; at most 1e7)");
    Eigen::Quaterniond q(v[7], v[4], v[5], v[6]);
    const double norm = q.norm();
    if (!(std::abs(norm - 1.0) < 1e-3)) {
      throw std::runtime_error(path + ":" + std::to_string(n) + ": quaternion not unit (|q| = " + std::to_string(norm) +
                               ")");
    }
    StampedPose p;
    p.timestamp = v[0];
    p.building_from_sensor = Eigen::Isometry3d::Identity();
    p.building_from_sensor.linear() = q.normalized().toRotationMatrix();
    p.building_from_sensor.translation() = Eigen::Vector3d(v[1], v[2], v[3]);
    out.push_back(p);
  }
  if (out.empty()) throw std::runtime_error(path + ": no poses");
  return out;
}

std::string format_tum(const StampedPose& p) {
  const Eigen::Quaterniond q(p.building_from_sensor.rotation());
  const Eigen::Vector3d t = p.building_from_sensor.translation();
  char buf[256];
  std::snprintf(buf, sizeof buf, "%.6f %.6f %.6f %.6f %.9f %.9f %.9f %.9f", p.timestamp, t.x(), t.y(), t.z(), q.x(),
                q.y(), q.z(), q.w());
  return buf;
}

Eigen::Isometry3d pose_from_yaw_pitch_roll(const Eigen::Vector3d& position, double yaw, double pitch, double roll) {
  // Optical frame: z forward, x right, y down (x × y = z).
  const Eigen::Vector3d f(std::cos(pitch) * std::cos(yaw), std::cos(pitch) * std::sin(yaw), std::sin(pitch));
  const Eigen::Vector3d r0(std::sin(yaw), -std::cos(yaw), 0.0);
  const Eigen::Vector3d d0 = f.cross(r0);
  const Eigen::Vector3d r = std::cos(roll) * r0 + std::sin(roll) * d0;
  const Eigen::Vector3d d = f.cross(r);
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear().col(0) = r;
  T.linear().col(1) = d;
  T.linear().col(2) = f;
  T.translation() = position;
  return T;
}

std::optional<model::RoomId> room_containing(const model::Building& b, const Eigen::Vector3d& p) {
  for (std::size_t ri = 0; ri < b.rooms.size(); ++ri) {
    const model::RoomId id{static_cast<std::int32_t>(ri)};
    const model::Room& room = b.rooms[ri];
    if (p.z() < room.floor_elevation || p.z() > room.floor_elevation + room.height) continue;
    for (const model::Polygon* f : room_polygons(b, id, model::ObjectClass::FloorSurface)) {
      if (inside_polygon(*f, p.head<2>())) return id;
    }
  }
  return std::nullopt;
}

void RandomPoseOptions::check() const {
  if (count < 1) throw std::invalid_argument("random poses: count must be >= 1");
  if (!(wall_clearance >= 0)) throw std::invalid_argument("random poses: wall_clearance must be >= 0 (m)");
  if (!(min_height <= max_height)) throw std::invalid_argument("random poses: min_height must be <= max_height (m)");
  if (!(min_pitch_deg <= max_pitch_deg) || !(max_roll_deg >= 0))
    throw std::invalid_argument("random poses: bad pitch/roll range (deg)");
}

std::vector<StampedPose> random_poses(const model::Building& b, const RandomPoseOptions& opt) {
  opt.check();
  std::vector<model::RoomId> rooms;
  std::vector<FloorSampler> samplers;
  for (std::size_t ri = 0; ri < b.rooms.size(); ++ri) {
    if (!opt.room.empty() && b.rooms[ri].gml_id != opt.room) continue;
    FloorSampler f = floor_sampler(b, model::RoomId{static_cast<std::int32_t>(ri)});
    if (f.area() <= 0) continue;
    rooms.push_back(model::RoomId{static_cast<std::int32_t>(ri)});
    samplers.push_back(std::move(f));
  }
  if (rooms.empty()) {
    throw std::runtime_error(
        b.source_path +
        (opt.room.empty() ? ": no room with a FloorSurface to place poses in (for a model without rooms, give --poses)"
                          : ": no room '" + opt.room + "' with a FloorSurface"));
  }
  std::vector<double> weights;
  for (const FloorSampler& f : samplers) weights.push_back(f.area());
  std::mt19937_64 rng(opt.seed);
  std::discrete_distribution<std::size_t> pick(weights.begin(), weights.end());
  std::uniform_real_distribution<double> U(0.0, 1.0);
  std::vector<StampedPose> out;
  for (int i = 0; i < opt.count; ++i) {
    bool placed = false;
    for (int attempt = 0; attempt < 2000 && !placed; ++attempt) {
      const std::size_t r = pick(rng);
      const Eigen::Vector3d p = samplers[r].sample(rng);
      if (wall_distance(b, rooms[r], p.head<2>()) < opt.wall_clearance) continue;
      const model::Room& room = b.room(rooms[r]);
      const double h = opt.min_height + U(rng) * (opt.max_height - opt.min_height);
      const double yaw = U(rng) * 2.0 * M_PI;
      const double pitch = core::rad_from_deg(opt.min_pitch_deg + U(rng) * (opt.max_pitch_deg - opt.min_pitch_deg));
      const double roll = core::rad_from_deg((2.0 * U(rng) - 1.0) * opt.max_roll_deg);
      StampedPose sp;
      sp.timestamp = opt.frame_rate > 0 ? i / opt.frame_rate : i;
      sp.building_from_sensor =
          pose_from_yaw_pitch_roll(Eigen::Vector3d(p.x(), p.y(), room.floor_elevation + h), yaw, pitch, roll);
      out.push_back(sp);
      placed = true;
    }
    if (!placed)
      throw std::runtime_error(b.source_path + ": no floor position >= " + std::to_string(opt.wall_clearance) +
                               " m from the walls");
  }
  return out;
}

void WalkOptions::check() const {
  if (!(speed > 0) || !(frame_rate > 0) || !(eye_height > 0) || !(door_approach >= 0) || !(turn_rate_deg_s >= 0)) {
    throw std::invalid_argument(
        "walk: speed, frame_rate and eye_height must be > 0, door_approach and turn_rate_deg_s >= 0");
  }
}

std::vector<StampedPose> walk_poses(const model::Building& b, const WalkOptions& opt) {
  opt.check();
  const std::size_t nr = b.rooms.size();
  std::vector<Eigen::Vector3d> centre(nr);
  std::vector<bool> has_floor(nr, false);
  for (std::size_t r = 0; r < nr; ++r) {
    const FloorSampler f = floor_sampler(b, model::RoomId{static_cast<std::int32_t>(r)});
    has_floor[r] = f.area() > 0;
    centre[r] = f.centroid();
  }
  struct Door {
    std::size_t a, b;
    Eigen::Vector3d centre, normal;
  };
  std::vector<Door> doors;
  for (const model::CityObject& o : b.objects) {
    if (o.cls != model::ObjectClass::Door || o.connects.size() != 2 || o.geometry.empty() ||
        o.geometry[0].polygons.empty())
      continue;
    const model::Polygon& p = b.polygons[o.geometry[0].polygons[0].polygon];
    Eigen::Vector3d c = Eigen::Vector3d::Zero();
    for (const auto& v : p.exterior) c += v;
    c /= static_cast<double>(p.exterior.size());
    Eigen::Vector3d n = model::polygon_normal(p);
    n.z() = 0;
    if (n.norm() < 1e-6) continue;
    const auto ra = static_cast<std::size_t>(o.connects[0].value), rb = static_cast<std::size_t>(o.connects[1].value);
    if (ra >= nr || rb >= nr || !has_floor[ra] || !has_floor[rb]) continue;
    doors.push_back({ra, rb, c, n.normalized()});
  }
  std::size_t start = nr;
  std::vector<int> degree(nr, 0);
  for (const Door& d : doors) ++degree[d.a], ++degree[d.b];
  for (std::size_t r = 0; r < nr; ++r) {
    if (has_floor[r] && (start == nr || degree[r] > degree[start])) start = r;
  }
  if (start == nr) throw std::runtime_error(b.source_path + ": no room with a FloorSurface to walk through");

  // Waypoints (x, y) of a depth-first tour; each door crossed perpendicularly.
  std::vector<std::pair<Eigen::Vector2d, std::size_t>> way;  // point, room (for the floor height)
  std::vector<bool> visited(nr, false);
  std::function<void(std::size_t)> visit = [&](std::size_t r) {
    visited[r] = true;
    way.push_back({centre[r].head<2>(), r});
    for (const Door& d : doors) {
      if (d.a != r && d.b != r) continue;
      const std::size_t other = d.a == r ? d.b : d.a;
      if (visited[other]) continue;
      const Eigen::Vector2d c = d.centre.head<2>(), n = d.normal.head<2>();
      // The approach point on this room's side is the one nearer this room's centre.
      Eigen::Vector2d here = c + opt.door_approach * n, there = c - opt.door_approach * n;
      if ((here - centre[r].head<2>()).norm() > (there - centre[r].head<2>()).norm()) std::swap(here, there);
      way.push_back({here, r});
      way.push_back({there, other});
      visit(other);
      way.push_back({there, other});
      way.push_back({here, r});
      way.push_back({centre[r].head<2>(), r});
    }
  };
  visit(start);

  std::vector<StampedPose> out;
  const double step = opt.speed / opt.frame_rate;
  double yaw = 0;
  for (std::size_t i = 0; i + 1 < way.size(); ++i) {
    const Eigen::Vector2d a = way[i].first, bpt = way[i + 1].first;
    const double len = (bpt - a).norm();
    if (len < 1e-9) continue;
    const double next_yaw = std::atan2(bpt.y() - a.y(), bpt.x() - a.x());
    if (opt.turn_rate_deg_s > 0 && !out.empty()) {
      // Stand at the waypoint and turn towards the next one (the shorter way round) at the turn rate.
      const double turn = std::remainder(next_yaw - yaw, 2 * M_PI);
      const double per_frame = core::rad_from_deg(opt.turn_rate_deg_s) / opt.frame_rate;
      const int turns = static_cast<int>(std::ceil(std::abs(turn) / per_frame));
      for (int s = 1; s < turns; ++s) {
        StampedPose sp;
        sp.timestamp = static_cast<double>(out.size()) / opt.frame_rate;
        sp.building_from_sensor = pose_from_yaw_pitch_roll(
            Eigen::Vector3d(a.x(), a.y(), b.rooms[way[i].second].floor_elevation + opt.eye_height),
            yaw + turn * s / turns, core::rad_from_deg(opt.pitch_deg), 0.0);
        out.push_back(sp);
      }
    }
    yaw = next_yaw;
    const int steps = std::max(1, static_cast<int>(std::ceil(len / step)));
    for (int s = 0; s < steps; ++s) {
      const Eigen::Vector2d p = a + (bpt - a) * (static_cast<double>(s) / steps);
      const std::size_t room = s * step < len / 2 ? way[i].second : way[i + 1].second;
      StampedPose sp;
      sp.timestamp = static_cast<double>(out.size()) / opt.frame_rate;
      sp.building_from_sensor =
          pose_from_yaw_pitch_roll(Eigen::Vector3d(p.x(), p.y(), b.rooms[room].floor_elevation + opt.eye_height), yaw,
                                   core::rad_from_deg(opt.pitch_deg), 0.0);
      out.push_back(sp);
    }
  }
  return out;
}

}  // namespace bimloc::survey
