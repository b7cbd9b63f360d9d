#include "bimloc/mapping/compare.h"

#include <Eigen/Geometry>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <optional>
#include <stdexcept>
#include <unordered_map>

#include "bimloc/model/building_derive.h"
#include "bimloc/model/geometry.h"
#include "bimloc/model/sample.h"

namespace bimloc::mapping {
namespace {

// Points hashed on a cubic grid; neighbours by scanning the cells around a query.
class Grid {
 public:
  Grid(const std::vector<Eigen::Vector3f>& points, double cell) : points_(points), inv_(1.0 / cell) {
    cells_.reserve(points.size() / 4 + 1);
    for (std::size_t i = 0; i < points.size(); ++i)
      cells_[key(cell_of(points[i]))].push_back(static_cast<std::uint32_t>(i));
  }
  Eigen::Vector3i cell_of(const Eigen::Vector3f& p) const {
    return {static_cast<int>(std::floor(p.x() * inv_)), static_cast<int>(std::floor(p.y() * inv_)),
            static_cast<int>(std::floor(p.z() * inv_))};
  }
  // Calls f(index) for every point in the cells within `ring` cells of p's cell.
  template <class F>
  void around(const Eigen::Vector3f& p, int ring, F&& f) const {
    const Eigen::Vector3i c = cell_of(p);
    for (int dz = -ring; dz <= ring; ++dz)
      for (int dy = -ring; dy <= ring; ++dy)
        for (int dx = -ring; dx <= ring; ++dx) {
          const auto it = cells_.find(key(c + Eigen::Vector3i(dx, dy, dz)));
          if (it == cells_.end()) continue;
          for (std::uint32_t i : it->second) f(i);
        }
  }

 private:
  static std::uint64_t key(const Eigen::Vector3i& c) {
    constexpr std::uint64_t kMask = (1u << 21) - 1;
    return ((static_cast<std::uint64_t>(c.x() + (1 << 20)) & kMask) << 42) |
           ((static_cast<std::uint64_t>(c.y() + (1 << 20)) & kMask) << 21) |
           (static_cast<std::uint64_t>(c.z() + (1 << 20)) & kMask);
  }
  const std::vector<Eigen::Vector3f>& points_;
  double inv_;
  std::unordered_map<std::uint64_t, std::vector<std::uint32_t>> cells_;
};

// A polygon in its own plane: exact point-to-polygon distances (samples only find the candidates).
struct Face {
  Eigen::Vector3d n, origin, u, w;
  std::vector<std::vector<Eigen::Vector2d>> rings;  // exterior first, then holes
};

std::optional<Face> make_face(const model::Polygon& poly) {
  const Eigen::Vector3d n = model::polygon_normal(poly);
  if (n.isZero() || poly.exterior.size() < 3) return std::nullopt;
  Face f;
  f.n = n;
  f.origin = poly.exterior[0];
  f.u = n.unitOrthogonal();
  f.w = n.cross(f.u);
  auto flat = [&](const model::Ring& r) {
    std::vector<Eigen::Vector2d> out;
    for (const auto& v : r) out.emplace_back((v - f.origin).dot(f.u), (v - f.origin).dot(f.w));
    return out;
  };
  f.rings.push_back(flat(poly.exterior));
  for (const auto& h : poly.interiors)
    if (h.size() >= 3) f.rings.push_back(flat(h));
  return f;
}

bool inside_ring(const std::vector<Eigen::Vector2d>& r, const Eigen::Vector2d& q) {
  bool in = false;
  for (std::size_t i = 0, j = r.size() - 1; i < r.size(); j = i++)
    if ((r[i].y() > q.y()) != (r[j].y() > q.y()) &&
        q.x() < (r[j].x() - r[i].x()) * (q.y() - r[i].y()) / (r[j].y() - r[i].y()) + r[i].x())
      in = !in;
  return in;
}

// Distance from p to the polygon (m), and the signed distance to its plane along f.n.
std::pair<double, double> face_distance(const Face& f, const Eigen::Vector3d& p) {
  const Eigen::Vector3d d = p - f.origin;
  const double plane = d.dot(f.n);
  const Eigen::Vector2d q(d.dot(f.u), d.dot(f.w));
  bool in = inside_ring(f.rings[0], q);
  for (std::size_t h = 1; in && h < f.rings.size(); ++h) in = !inside_ring(f.rings[h], q);
  if (in) return {std::abs(plane), plane};
  double edge2 = std::numeric_limits<double>::infinity();
  for (const auto& r : f.rings)
    for (std::size_t i = 0, j = r.size() - 1; i < r.size(); j = i++) {
      const Eigen::Vector2d e = r[i] - r[j];
      const double len2 = e.squaredNorm();
      const double t = len2 > 0 ? std::clamp((q - r[j]).dot(e) / len2, 0.0, 1.0) : 0.0;
      edge2 = std::min(edge2, (q - (r[j] + t * e)).squaredNorm());
    }
  return {std::sqrt(plane * plane + edge2), plane};
}

}  // namespace

void CompareOptions::check() const {
  if (!(max_distance_m > 0 && max_distance_m <= 5))
    throw std::invalid_argument("CompareOptions: max_distance_m in (0, 5]");
  if (!(coverage_distance_m > 0 && coverage_distance_m <= max_distance_m))
    throw std::invalid_argument("CompareOptions: coverage_distance_m in (0, max_distance_m]");
  if (!(sample_density >= 1 && sample_density <= 10000))
    throw std::invalid_argument("CompareOptions: sample_density in [1, 10000] points per m²");
}

CompareResult compare_to_model(const model::Building& b, const std::vector<Eigen::Vector3f>& scan,
                               const CompareOptions& o) {
  o.check();
  CompareResult r;
  r.scan_points = scan.size();
  // The model's surfaces as a scanner sees them: doors stand open and glass is not measured.
  model::SampleOptions so;
  so.density = o.sample_density;
  for (int c = 0; c < model::kObjectClassCount; ++c) {
    const auto cls = static_cast<model::ObjectClass>(c);
    if (cls == model::ObjectClass::Building || cls == model::ObjectClass::BuildingPart ||
        cls == model::ObjectClass::Room || cls == model::ObjectClass::Door || cls == model::ObjectClass::Window ||
        cls == model::ObjectClass::ClosureSurface)
      continue;
    so.classes.push_back(cls);
  }
  const model::LabelledCloud cloud = model::sample(b, so);
  std::vector<Eigen::Vector3f> model_points(cloud.points.size());
  for (std::size_t i = 0; i < cloud.points.size(); ++i) model_points[i] = cloud.points[i].position;

  // Surfaces: one per sampled object.
  std::vector<int> surface_of_object(b.objects.size(), -1);
  std::vector<std::size_t> samples_per_surface;
  for (const auto& lp : cloud.points) {
    const auto obj = static_cast<std::size_t>(lp.object);
    if (obj >= b.objects.size()) continue;
    if (surface_of_object[obj] < 0) {
      surface_of_object[obj] = static_cast<int>(r.surfaces.size());
      SurfaceDeviation s;
      s.object = model::ObjectId{lp.object};
      const model::CityObject& co = b.objects[obj];
      s.id = model::object_label(b, s.object);
      if (co.room.valid() && static_cast<std::size_t>(co.room.value) < b.rooms.size()) s.room = b.room(co.room).gml_id;
      s.cls = co.cls;
      r.surfaces.push_back(std::move(s));
      samples_per_surface.push_back(0);
    }
    samples_per_surface[static_cast<std::size_t>(surface_of_object[obj])] += 1;
  }
  for (std::size_t s = 0; s < r.surfaces.size(); ++s)
    r.surfaces[s].area_m2 = static_cast<double>(samples_per_surface[s]) / o.sample_density;
  std::vector<std::vector<Face>> faces(r.surfaces.size());
  for (std::size_t s = 0; s < r.surfaces.size(); ++s)
    for (const model::PolygonUse& u : model::own_polygons(b.object(r.surfaces[s].object)))
      if (u.polygon < b.polygons.size())
        if (auto f = make_face(b.polygons[u.polygon])) faces[s].push_back(std::move(*f));
  if (cloud.points.empty() || scan.empty()) {
    r.deviation_m.assign(scan.size(), std::numeric_limits<float>::quiet_NaN());
    r.surface.assign(scan.size(), -1);
    return r;
  }

  // Each scan point to the nearest model sample within reach: first the cells next to it (enough
  // when the nearest lies within one cell), then every cell within max_distance_m.
  const double cell = std::max(0.05, std::min(o.max_distance_m, 0.1));
  const int far_ring = static_cast<int>(std::ceil(o.max_distance_m / cell));
  const Grid model_grid(model_points, cell);
  const auto max2 = static_cast<float>(o.max_distance_m * o.max_distance_m);
  const auto cell2 = static_cast<float>(cell * cell);
  constexpr float kTie = 0.01f;  // m
  std::vector<bool> exterior(model::kObjectClassCount, false);
  for (const auto c : {model::ObjectClass::WallSurface, model::ObjectClass::RoofSurface,
                       model::ObjectClass::GroundSurface, model::ObjectClass::OuterFloorSurface,
                       model::ObjectClass::OuterCeilingSurface, model::ObjectClass::BuildingInstallation})
    exterior[static_cast<std::size_t>(c)] = true;
  r.deviation_m.assign(scan.size(), std::numeric_limits<float>::quiet_NaN());
  r.surface.assign(scan.size(), -1);
  const auto spacing = static_cast<float>(1.5 / std::sqrt(o.sample_density));
  struct Candidate {
    std::int32_t object;
    float d2;
    std::uint32_t sample;
  };
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, scan.size(), 4096), [&](const auto& range) {
    std::vector<Candidate> candidates;
    for (std::size_t i = range.begin(); i != range.end(); ++i) {
      const Eigen::Vector3f& p = scan[i];
      if (!p.allFinite()) continue;
      // The nearest sample of each surface within reach. Samples are sparse (10 cm apart at 100 per
      // m²), so among the surfaces whose nearest sample is no more than a sample spacing farther than
      // the nearest of all, the one whose plane is nearest wins. Walls of zero thickness put two
      // surfaces in one plane (a room's wall and the next room's, or the façade): a point then goes to
      // the one it lies in front of and, indoors, to the room's side rather than the building's shell.
      candidates.clear();
      float nearest = std::numeric_limits<float>::infinity();
      auto visit = [&](std::uint32_t k) {
        const float d2 = (model_points[k] - p).squaredNorm();
        if (d2 > max2) return;
        nearest = std::min(nearest, d2);
        const std::int32_t obj = cloud.points[k].object;
        for (auto& c : candidates)
          if (c.object == obj) {
            if (d2 < c.d2) c.d2 = d2, c.sample = k;
            return;
          }
        candidates.push_back({obj, d2, k});
      };
      model_grid.around(p, 1, visit);
      if (!(nearest <= cell2)) {
        candidates.clear();
        nearest = std::numeric_limits<float>::infinity();
        model_grid.around(p, far_ring, visit);
      }
      if (!(nearest <= max2)) continue;
      const float reach = std::sqrt(nearest) + spacing;
      double best_score = std::numeric_limits<double>::infinity(), best_dev = 0;
      int best_surface = -1;
      const Eigen::Vector3d pd = p.cast<double>();
      for (const auto& c : candidates) {
        if (std::sqrt(c.d2) > reach) continue;
        const model::LabelledPoint& q = cloud.points[c.sample];
        const int sid = surface_of_object[static_cast<std::size_t>(q.object)];
        // The exact distance to the surface's nearest polygon, signed as the surface's sample normals
        // face (into the room for a room's surfaces).
        double dist = std::numeric_limits<double>::infinity(), dev = 0;
        for (const Face& f : faces[static_cast<std::size_t>(sid)]) {
          const auto [d, plane] = face_distance(f, pd);
          if (d < dist) dist = d, dev = (f.n.dot(q.normal.cast<double>()) < 0 ? -1.0 : 1.0) * (plane < 0 ? -d : d);
        }
        if (!std::isfinite(dist)) continue;
        double score = dist;
        if (dev < 0) score += kTie;
        if (o.indoor && exterior[static_cast<std::size_t>(q.label)]) score += kTie;
        if (score < best_score) best_score = score, best_dev = dev, best_surface = sid;
      }
      if (best_surface < 0 || std::abs(best_dev) > o.max_distance_m) continue;
      r.deviation_m[i] = static_cast<float>(best_dev);
      r.surface[i] = best_surface;
    }
  });

  // Per surface: mean, RMS, 95th percentile of |deviation|.
  std::vector<std::vector<float>> abs_dev(r.surfaces.size());
  std::vector<double> sum(r.surfaces.size(), 0.0), sum2(r.surfaces.size(), 0.0);
  std::vector<float> all;
  for (std::size_t i = 0; i < scan.size(); ++i) {
    const int s = r.surface[i];
    if (s < 0) continue;
    const float d = r.deviation_m[i];
    sum[static_cast<std::size_t>(s)] += d;
    sum2[static_cast<std::size_t>(s)] += static_cast<double>(d) * d;
    abs_dev[static_cast<std::size_t>(s)].push_back(std::abs(d));
    all.push_back(std::abs(d));
  }
  auto p95 = [](std::vector<float>& v) {
    if (v.empty()) return 0.0;
    const std::size_t k = static_cast<std::size_t>(std::ceil(0.95 * static_cast<double>(v.size()))) - 1;
    std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(k), v.end());
    return static_cast<double>(v[k]);
  };
  for (std::size_t s = 0; s < r.surfaces.size(); ++s) {
    SurfaceDeviation& sd = r.surfaces[s];
    sd.points = abs_dev[s].size();
    if (sd.points == 0) continue;
    sd.mean_m = sum[s] / static_cast<double>(sd.points);
    sd.rms_m = std::sqrt(sum2[s] / static_cast<double>(sd.points));
    sd.p95_abs_m = p95(abs_dev[s]);
  }
  r.matched_points = all.size();
  if (!all.empty()) {
    double acc = 0;
    for (float v : all) acc += v;
    r.mean_abs_m = acc / static_cast<double>(all.size());
    r.p95_abs_m = p95(all);
  }

  // Coverage: a surface sample point is covered when a scan point lies within coverage_distance_m.
  const Grid scan_grid(scan, o.coverage_distance_m);
  const auto cov2 = static_cast<float>(o.coverage_distance_m * o.coverage_distance_m);
  std::vector<std::uint8_t> covered(cloud.points.size(), 0);
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, cloud.points.size(), 4096), [&](const auto& range) {
    for (std::size_t k = range.begin(); k != range.end(); ++k) {
      bool hit = false;
      scan_grid.around(model_points[k], 1,
                       [&](std::uint32_t i) { hit = hit || (scan[i] - model_points[k]).squaredNorm() <= cov2; });
      covered[k] = hit;
    }
  });
  std::vector<std::size_t> covered_per_surface(r.surfaces.size(), 0);
  for (std::size_t k = 0; k < cloud.points.size(); ++k) {
    const auto obj = static_cast<std::size_t>(cloud.points[k].object);
    if (obj < b.objects.size() && covered[k])
      covered_per_surface[static_cast<std::size_t>(surface_of_object[obj])] += 1;
  }
  for (std::size_t s = 0; s < r.surfaces.size(); ++s)
    r.surfaces[s].coverage = samples_per_surface[s] ? static_cast<double>(covered_per_surface[s]) /
                                                          static_cast<double>(samples_per_surface[s])
                                                    : 0;
  return r;
}

}  // namespace bimloc::mapping
