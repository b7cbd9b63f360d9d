#include "bimloc/mapping/obstacles.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <sstream>
#include <stdexcept>

#include "bimloc/core/angles.h"
#include "bimloc/core/text.h"

namespace bimloc::mapping {

namespace {
constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();
constexpr float kInf = std::numeric_limits<float>::infinity();
}  // namespace

void ObstacleOptions::check() const {
  if (!(min_height_m >= 0 && min_height_m < max_height_m && max_height_m <= 20))
    throw std::invalid_argument("ObstacleOptions: 0 <= min_height_m < max_height_m <= 20");
  if (!(max_step_m > 0 && max_step_m <= 2)) throw std::invalid_argument("ObstacleOptions::max_step_m: in (0, 2] m");
  if (min_neighbours < 0 || min_neighbours > 8)
    throw std::invalid_argument("ObstacleOptions::min_neighbours: in [0, 8]");
}

void VirtualScanOptions::check() const {
  if (readings < 1 || readings > 100000) throw std::invalid_argument("VirtualScanOptions::readings: in [1, 100000]");
  if (!(field_of_view_deg > 0 && field_of_view_deg <= 360))
    throw std::invalid_argument("VirtualScanOptions::field_of_view_deg: in (0, 360]");
  if (!(range_min_m >= 0 && range_min_m < range_max_m && range_max_m <= 1000))
    throw std::invalid_argument("VirtualScanOptions: 0 <= range_min_m < range_max_m <= 1000");
}

HeightImage height_image(const std::vector<Eigen::Vector3f>& points, int width, int height,
                         const Eigen::Isometry3d& building_from_sensor, double floor_z) {
  if (width < 1 || height < 1 || static_cast<std::size_t>(width) * static_cast<std::size_t>(height) != points.size())
    throw std::invalid_argument("height_image: width x height must be the number of points");
  HeightImage h;
  h.width = width, h.height = height;
  h.height_m.assign(points.size(), kNaN);
  h.point_in_building.assign(points.size(), Eigen::Vector3f::Constant(kNaN));
  for (std::size_t i = 0; i < points.size(); ++i) {
    if (!points[i].allFinite()) continue;
    const Eigen::Vector3d q = building_from_sensor * points[i].cast<double>();
    h.point_in_building[i] = q.cast<float>();
    h.height_m[i] = static_cast<float>(q.z() - floor_z);
  }
  return h;
}

std::vector<std::uint8_t> obstacle_pixels(const HeightImage& im, const ObstacleOptions& o) {
  o.check();
  std::vector<std::uint8_t> out(im.height_m.size(), 0);
  for (int v = 0; v < im.height; ++v)
    for (int u = 0; u < im.width; ++u) {
      const std::size_t i = static_cast<std::size_t>(v) * im.width + u;
      const float z = im.height_m[i];
      if (!(z == z)) continue;
      if ((z >= o.min_height_m && z <= o.max_height_m) || z < -o.min_height_m) {
        out[i] = 1;
        continue;
      }
      if (z > o.max_height_m) continue;
      // Between -min_height and min_height: floor, unless a neighbour steps away from it (an edge).
      bool edge = false;
      for (int dv = -1; dv <= 1 && !edge; ++dv)
        for (int du = -1; du <= 1 && !edge; ++du) {
          const int uu = u + du, vv = v + dv;
          if ((du == 0 && dv == 0) || uu < 0 || vv < 0 || uu >= im.width || vv >= im.height) continue;
          const float n = im.height_m[static_cast<std::size_t>(vv) * im.width + uu];
          edge = n == n && n <= o.max_height_m && std::abs(n - z) > o.max_step_m && z > n;
        }
      out[i] = edge ? 1 : 0;
    }
  if (o.min_neighbours == 0) return out;
  std::vector<std::uint8_t> kept(out.size(), 0);
  for (int v = 0; v < im.height; ++v)
    for (int u = 0; u < im.width; ++u) {
      const std::size_t i = static_cast<std::size_t>(v) * im.width + u;
      if (!out[i]) continue;
      int n = 0;
      for (int dv = -1; dv <= 1; ++dv)
        for (int du = -1; du <= 1; ++du) {
          const int uu = u + du, vv = v + dv;
          if ((du != 0 || dv != 0) && uu >= 0 && vv >= 0 && uu < im.width && vv < im.height)
            n += out[static_cast<std::size_t>(vv) * im.width + uu];
        }
      kept[i] = n >= o.min_neighbours ? 1 : 0;
    }
  return kept;
}

LaserScan virtual_scan(const std::vector<Eigen::Vector3f>& obstacles, const Eigen::Isometry3d& building_from_sensor,
                       const VirtualScanOptions& o) {
  o.check();
  LaserScan s;
  const double fov = core::rad_from_deg(o.field_of_view_deg);
  s.angle_increment_rad = fov / o.readings;
  s.angle_min_rad = -0.5 * fov + 0.5 * s.angle_increment_rad;
  s.range_min_m = o.range_min_m, s.range_max_m = o.range_max_m;
  s.ranges.assign(static_cast<std::size_t>(o.readings), kInf);
  // The level frame: forward is the optical axis on the floor, left is up × forward.
  const Eigen::Vector3d centre = building_from_sensor.translation();
  Eigen::Vector3d forward = building_from_sensor.linear().col(2);
  forward.z() = 0;
  if (forward.norm() < 1e-6) return s;  // looking straight up or down: no horizontal bearing
  forward.normalize();
  const Eigen::Vector3d left = Eigen::Vector3d::UnitZ().cross(forward);
  for (const Eigen::Vector3f& p : obstacles) {
    if (!p.allFinite()) continue;
    const Eigen::Vector3d d = p.cast<double>() - centre;
    const double x = d.dot(forward), y = d.dot(left);
    const double r = std::hypot(x, y);
    if (r < o.range_min_m || r > o.range_max_m) continue;
    const double a = std::atan2(y, x);
    const double bin = std::floor((a + 0.5 * fov) / s.angle_increment_rad);
    if (bin < 0 || bin >= o.readings) continue;
    float& slot = s.ranges[static_cast<std::size_t>(bin)];
    slot = std::min(slot, static_cast<float>(r));
  }
  // Near the image centre a pinhole's pixel columns are wider than the equal-angle bins (SR4000:
  // 0.285° against 0.248°), so a bin between two with returns can get no point: it takes the
  // closer of its neighbours (the conservative reading for a robot).
  std::vector<float> filled = s.ranges;
  for (std::size_t i = 1; i + 1 < s.ranges.size(); ++i)
    if (std::isinf(s.ranges[i]) && !std::isinf(s.ranges[i - 1]) && !std::isinf(s.ranges[i + 1]))
      filled[i] = std::min(s.ranges[i - 1], s.ranges[i + 1]);
  s.ranges = std::move(filled);
  return s;
}

LaserScan fuse_scans(const LaserScan& real, const LaserScan& virt) {
  for (const LaserScan* s : {&real, &virt})
    if (s->ranges.empty() || !(s->angle_increment_rad > 0))
      throw std::invalid_argument("fuse_scans: a scan without readings or with a non-positive increment");
  LaserScan out = real;
  const double lo = virt.angle_min_rad - 0.5 * virt.angle_increment_rad;
  for (std::size_t i = 0; i < out.ranges.size(); ++i) {
    const double a = real.angle_min_rad + real.angle_increment_rad * static_cast<double>(i);
    const double bin = std::floor((a - lo) / virt.angle_increment_rad);
    if (bin < 0 || bin >= static_cast<double>(virt.ranges.size())) continue;
    const float r = virt.ranges[static_cast<std::size_t>(bin)];
    if (r >= real.range_min_m && r <= real.range_max_m) out.ranges[i] = std::min(out.ranges[i], r);
  }
  return out;
}

std::string scans_csv(const std::vector<LaserScan>& scans) {
  std::string out = "timestamp,angle_min_rad,angle_increment_rad,range_min_m,range_max_m,count,ranges_m\n";
  char buf[64];
  for (const LaserScan& s : scans) {
    std::snprintf(buf, sizeof buf, "%.6f", s.timestamp);
    out += buf;
    for (double v : {s.angle_min_rad, s.angle_increment_rad}) {
      std::snprintf(buf, sizeof buf, ",%.9g", v);
      out += buf;
    }
    for (double v : {s.range_min_m, s.range_max_m}) {
      std::snprintf(buf, sizeof buf, ",%.6g", v);
      out += buf;
    }
    out += "," + std::to_string(s.ranges.size());
    for (float r : s.ranges) {
      if (std::isinf(r)) {
        out += ",inf";
      } else {
        std::snprintf(buf, sizeof buf, ",%.4f", static_cast<double>(r));
        out += buf;
      }
    }
    out += "\n";
  }
  return out;
}

std::vector<LaserScan> parse_scans_csv(const std::string& text, const std::string& name) {
  std::istringstream in(text);
  std::string line;
  int n = 0;
  std::vector<LaserScan> out;
  while (core::next_line(in, line, n)) {
    const std::string_view t = core::trim(line);
    if (t.empty() || t[0] == '#' || (n == 1 && t.rfind("timestamp", 0) == 0)) continue;
    const std::vector<std::string_view> f = core::split(t, ',');
    auto bad = [&](const std::string& why) { return std::runtime_error(name + ":" + std::to_string(n) + ": " + why); };
    if (f.size() < 7)
      throw bad(
          "a scan needs timestamp, angle_min_rad, angle_increment_rad, range_min_m, range_max_m, count and ranges");
    LaserScan s;
    std::uint32_t count = 0;
    if (!core::parse_number(core::trim(f[0]), s.timestamp) || !core::parse_number(core::trim(f[1]), s.angle_min_rad) ||
        !core::parse_number(core::trim(f[2]), s.angle_increment_rad) ||
        !core::parse_number(core::trim(f[3]), s.range_min_m) || !core::parse_number(core::trim(f[4]), s.range_max_m) ||
        !core::parse_number(core::trim(f[5]), count))
      throw bad("the first six fields must be numbers");
    if (!(s.angle_increment_rad > 0 && s.angle_increment_rad < 7)) throw bad("angle_increment_rad must be in (0, 2π]");
    if (!(s.range_min_m >= 0 && s.range_max_m > s.range_min_m)) throw bad("0 <= range_min_m < range_max_m needed");
    if (count < 1 || count != f.size() - 6)
      throw bad("count " + std::to_string(count) + " but " + std::to_string(f.size() - 6) + " ranges on the line");
    s.ranges.resize(count);
    for (std::uint32_t i = 0; i < count; ++i) {
      const std::string_view v = core::trim(f[6 + i]);
      float r = 0;
      if (v == "inf" || v == "Inf" || v == "nan" || v == "NaN") {
        r = kInf;  // no return
      } else if (!core::parse_number(v, r) || r < 0) {
        throw bad("range " + std::to_string(i) + " is not a non-negative number or inf");
      }
      s.ranges[i] = r;
    }
    out.push_back(std::move(s));
  }
  return out;
}

}  // namespace bimloc::mapping
