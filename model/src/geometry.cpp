// Polygon geometry without CGAL: Newell normals, plane fits, ring cleaning and validation.
//
// Validation projects each ring on its best-fit plane and works in 2D. Small rings are checked
// with the obvious quadratic loops; larger ones with plane sweeps (Shamos-Hoey for "does any pair
// of edges intersect", and a sweep-line point location for hole vertices), so that a hostile file
// cannot make validation quadratic. Both variants are exposed in `detail` and compared in tests.
#include "bimloc/model/geometry.h"

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <iterator>
#include <set>
#include <stdexcept>

namespace bimloc::model {

namespace {

// 2D work happens on a plain struct: Eigen's expression templates are slow in unoptimised builds,
// and these loops are the hot part of validation.
struct Pt {
  double x, y;
};
using Pts = std::vector<Pt>;
Pt operator-(const Pt& a, const Pt& b) { return {a.x - b.x, a.y - b.y}; }
Pt operator+(const Pt& a, const Pt& b) { return {a.x + b.x, a.y + b.y}; }
Pt operator*(double t, const Pt& a) { return {t * a.x, t * a.y}; }
bool operator==(const Pt& a, const Pt& b) { return a.x == b.x && a.y == b.y; }
double dot(const Pt& a, const Pt& b) { return a.x * b.x + a.y * b.y; }
double norm(const Pt& a) { return std::hypot(a.x, a.y); }
Pts to_pts(const detail::Ring2& ring) {
  Pts out;
  out.reserve(ring.size());
  for (const Eigen::Vector2d& q : ring) out.push_back({q.x(), q.y()});
  return out;
}
using detail::PointLocation;
using detail::Ring2;
using EdgePair = std::pair<std::size_t, std::size_t>;

// Rings up to this size use the quadratic reference checks; beyond it, the sweeps. Low enough that
// a file made of many mid-size rings stays cheap (cost per point <= this constant).
constexpr std::size_t kBruteForceMax = 256;
// Largest coordinate difference validation accepts (m): keeps every 2D product far from overflow.
constexpr double kMaxExtent = 1e100;

std::string fmt(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.3g", v);
  return buf;
}

bool is_finite(const Eigen::Vector3d& p) {
  return std::isfinite(p.x()) && std::isfinite(p.y()) && std::isfinite(p.z());
}

// > 0 when c lies left of a->b. Written so that swapping b and c negates the result exactly, which
// keeps the sweep comparator antisymmetric in floating point.
double orient(const Pt& a, const Pt& b, const Pt& c) { return (b.x - a.x) * (c.y - a.y) - (b.y - a.y) * (c.x - a.x); }

// Lexicographic (x, then y): the sweep order. Ties in x are broken by y, which treats vertical
// edges as if the sweep line were slightly rotated, so no special case is needed for them.
bool lex_less(const Pt& p, const Pt& q) { return p.x < q.x || (p.x == q.x && p.y < q.y); }

double distance_point_segment(const Pt& p, const Pt& a, const Pt& b) {
  const Pt d = b - a;
  const double len2 = dot(d, d);
  double t = len2 > 0.0 ? dot(p - a, d) / len2 : 0.0;
  t = std::clamp(t, 0.0, 1.0);
  return norm(p - (a + t * d));
}

// Exact test first (so that exact touches count even with tolerance 0), then the distance.
bool point_touches_segment(const Pt& p, const Pt& a, const Pt& b, double tolerance) {
  if (orient(a, b, p) == 0.0 && p.x >= std::min(a.x, b.x) && p.x <= std::max(a.x, b.x) && p.y >= std::min(a.y, b.y) &&
      p.y <= std::max(a.y, b.y)) {
    return true;
  }
  return distance_point_segment(p, a, b) <= tolerance;
}

// Closed segments: a proper crossing, or one endpoint on (or within tolerance of) the other segment.
// Without a proper crossing the distance between two segments is an endpoint-to-segment distance.
bool segments_touch(const Pt& a0, const Pt& a1, const Pt& b0, const Pt& b1, double tolerance) {
  const double o1 = orient(a0, a1, b0), o2 = orient(a0, a1, b1);
  const double o3 = orient(b0, b1, a0), o4 = orient(b0, b1, a1);
  const bool straddle_a = (o1 > 0 && o2 < 0) || (o1 < 0 && o2 > 0);
  const bool straddle_b = (o3 > 0 && o4 < 0) || (o3 < 0 && o4 > 0);
  if (straddle_a && straddle_b) return true;
  return point_touches_segment(b0, a0, a1, tolerance) || point_touches_segment(b1, a0, a1, tolerance) ||
         point_touches_segment(a0, b0, b1, tolerance) || point_touches_segment(a1, b0, b1, tolerance);
}

// Adjacent edges share a vertex and may only meet there; they overlap when the ring turns back
// on itself (angle 0 at the vertex).
std::optional<EdgePair> find_spike(const Pts& ring, double tolerance) {
  const std::size_t n = ring.size();
  for (std::size_t k = 0; k < n; ++k) {
    const Pt u = ring[(k + n - 1) % n] - ring[k];
    const Pt w = ring[(k + 1) % n] - ring[k];
    if (dot(u, w) <= 0.0) continue;
    const double cross = u.x * w.y - u.y * w.x;
    if (cross == 0.0 || std::abs(cross) <= tolerance * std::max(norm(u), norm(w))) {
      const std::size_t prev = (k + n - 1) % n;
      return EdgePair{std::min(prev, k), std::max(prev, k)};
    }
  }
  return std::nullopt;
}

bool edges_adjacent(std::size_t i, std::size_t j, std::size_t n) {
  if (n <= 3) return true;
  const std::size_t lo = std::min(i, j), hi = std::max(i, j);
  return hi == lo + 1 || (lo == 0 && hi == n - 1);
}

struct Segment {
  Pt l, r;               // l lex-before r
  bool forward = false;  // the ring runs from l to r
};

std::vector<Segment> ring_segments(const Pts& ring) {
  const std::size_t n = ring.size();
  std::vector<Segment> segs(n);
  for (std::size_t i = 0; i < n; ++i) {
    const Pt& a = ring[i];
    const Pt& b = ring[(i + 1) % n];
    segs[i] = lex_less(a, b) ? Segment{a, b, true} : Segment{b, a, false};
  }
  return segs;
}

// Vertical order of two segments that are both cut by the sweep line and do not cross: decided by
// where the later-starting one lies relative to the earlier one. Independent of the sweep position,
// so the set stays ordered as long as no two active segments cross (the sweep stops at the first
// crossing it finds). Exact collinear overlaps fall back to the index, keeping the order strict.
struct BelowOrder {
  const std::vector<Segment>* segs;
  using is_transparent = void;

  struct Query {
    Pt p;
  };

  bool operator()(std::size_t a, std::size_t b) const {
    if (a == b) return false;
    const Segment& sa = (*segs)[a];
    const Segment& sb = (*segs)[b];
    const bool a_first = !lex_less(sb.l, sa.l);
    const Segment& ref = a_first ? sa : sb;
    const Segment& other = a_first ? sb : sa;
    double s = orient(ref.l, ref.r, other.l);
    if (s == 0.0) s = orient(ref.l, ref.r, other.r);
    if (s == 0.0) return a < b;
    return a_first ? s > 0.0 : s < 0.0;
  }
  // Segment below point / point below segment, for point location.
  bool operator()(std::size_t a, const Query& q) const {
    const Segment& s = (*segs)[a];
    return orient(s.l, s.r, q.p) > 0.0;
  }
  bool operator()(const Query& q, std::size_t a) const {
    const Segment& s = (*segs)[a];
    return orient(s.l, s.r, q.p) < 0.0;
  }
};

double signed_area2(const Pts& ring) {
  double a = 0.0;
  for (std::size_t i = 1; i + 1 < ring.size(); ++i) a += orient(ring[0], ring[i], ring[i + 1]);
  return a;
}

// Smallest principal axis of the points of the given rings (least-squares plane).
PlaneFit fit_rings(const std::vector<const Ring*>& rings, const Ring& exterior) {
  PlaneFit fit;
  std::size_t count = 0;
  const Eigen::Vector3d* ref = nullptr;
  for (const Ring* r : rings) {
    for (const Eigen::Vector3d& p : *r) {
      if (!is_finite(p)) return fit;
      if (!ref) ref = &p;
      ++count;
    }
  }
  if (count < 3) return fit;
  // Work relative to a ring point: no precision lost to LV95-size magnitudes.
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const Ring* r : rings)
    for (const Eigen::Vector3d& p : *r) mean += p - *ref;
  mean /= static_cast<double>(count);
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  for (const Ring* r : rings) {
    for (const Eigen::Vector3d& p : *r) {
      const Eigen::Vector3d d = (p - *ref) - mean;
      cov += d * d.transpose();
    }
  }
  if (!cov.allFinite()) return fit;  // overflow: coordinates far beyond any building
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(cov);
  if (eig.info() != Eigen::Success) return fit;
  const Eigen::Vector3d& lambda = eig.eigenvalues();  // ascending
  // Collinear (or coincident) points: the middle spread vanishes too. The eigenvalues are only
  // accurate to ~1e-16 of the largest, and the normal degrades as (that error / middle spread), so
  // a ring thinner than 1e-6 of its length (in standard deviation) counts as collinear.
  if (!(lambda(2) > 0.0) || lambda(1) <= 1e-12 * lambda(2)) return fit;
  Eigen::Vector3d normal = eig.eigenvectors().col(0).normalized();
  if (normal.dot(newell_vector(exterior)) < 0.0) normal = -normal;
  double max_distance = 0.0;
  for (const Ring* r : rings)
    for (const Eigen::Vector3d& p : *r) max_distance = std::max(max_distance, std::abs(normal.dot((p - *ref) - mean)));
  fit.normal = normal;
  fit.centroid = *ref + mean;
  fit.max_distance = max_distance;
  fit.ok = true;
  return fit;
}

}  // namespace

// Newell's method (M. E. Newell; see F. Tampieri, "Newell's method for computing the plane
// equation of a polygon", Graphics Gems III, 1992): each component is the signed area of the ring's
// projection on a coordinate plane, summed edge by edge. Points are taken relative to the first one.
Eigen::Vector3d newell_vector(const Ring& ring) {
  Eigen::Vector3d n = Eigen::Vector3d::Zero();
  const std::size_t count = ring.size();
  if (count < 3) return n;
  const Eigen::Vector3d& o = ring[0];
  for (std::size_t i = 0; i < count; ++i) {
    const Eigen::Vector3d a = ring[i] - o;
    const Eigen::Vector3d b = ring[(i + 1) % count] - o;
    n.x() += (a.y() - b.y()) * (a.z() + b.z());
    n.y() += (a.z() - b.z()) * (a.x() + b.x());
    n.z() += (a.x() - b.x()) * (a.y() + b.y());
  }
  return n;
}

// stableNorm: the plain norm squares the components and overflows for huge (bogus) coordinates.
double ring_area(const Ring& ring) { return 0.5 * newell_vector(ring).stableNorm(); }

double polygon_area(const Polygon& p) {
  double area = ring_area(p.exterior);
  for (const Ring& hole : p.interiors) area -= ring_area(hole);
  return area;
}

Eigen::Vector3d polygon_normal(const Polygon& p) {
  const Eigen::Vector3d n = newell_vector(p.exterior);
  const double len = n.stableNorm();
  if (!std::isfinite(len) || len == 0.0) return Eigen::Vector3d::Zero();
  // Relative threshold: collinear points leave a rounding-size Newell vector, not an exact zero.
  Eigen::Vector3d lo = p.exterior[0], hi = p.exterior[0];
  for (const Eigen::Vector3d& q : p.exterior) {
    lo = lo.cwiseMin(q);
    hi = hi.cwiseMax(q);
  }
  const double extent = (hi - lo).norm();
  if (len <= 1e-12 * extent * extent) return Eigen::Vector3d::Zero();
  return n / len;
}

PlaneFit fit_plane(const Polygon& p) {
  std::vector<const Ring*> rings{&p.exterior};
  for (const Ring& hole : p.interiors) rings.push_back(&hole);
  return fit_rings(rings, p.exterior);
}

void ValidateOptions::check() const {
  // !(v >= 0) also rejects NaN.
  if (!(planarity_tolerance >= 0.0))
    throw std::invalid_argument("ValidateOptions: planarity_tolerance must be >= 0, got " + fmt(planarity_tolerance));
  if (!(min_area >= 0.0)) throw std::invalid_argument("ValidateOptions: min_area must be >= 0, got " + fmt(min_area));
  if (!(snap_tolerance >= 0.0))
    throw std::invalid_argument("ValidateOptions: snap_tolerance must be >= 0, got " + fmt(snap_tolerance));
}

Ring clean_ring(const Ring& ring, double snap_tolerance) {
  Ring out;
  out.reserve(ring.size());
  // Compared with the last kept point, so a slow drift of tiny steps still leaves points behind.
  for (const Eigen::Vector3d& p : ring) {
    if (out.empty() || !((p - out.back()).norm() <= snap_tolerance)) out.push_back(p);
  }
  while (out.size() > 1 && (out.back() - out.front()).norm() <= snap_tolerance) out.pop_back();
  return out;
}

namespace {

std::optional<EdgePair> self_intersection_brute(const Pts& ring, double tolerance) {
  const std::size_t n = ring.size();
  if (n < 3) return std::nullopt;
  if (auto spike = find_spike(ring, tolerance)) return spike;
  for (std::size_t i = 0; i < n; ++i) {
    for (std::size_t j = i + 2; j < n; ++j) {
      if (edges_adjacent(i, j, n)) continue;
      if (segments_touch(ring[i], ring[(i + 1) % n], ring[j], ring[(j + 1) % n], tolerance)) return EdgePair{i, j};
    }
  }
  return std::nullopt;
}

// Shamos-Hoey: sweep the edges in lexicographic order keeping the ones cut by the sweep line sorted
// bottom to top; the first intersection (if any) shows up between two segments that are neighbours
// at some point, so only neighbours are tested. Extra tests at removal (the removed segment against
// both neighbours) cover touching configurations; every positive test is a real intersection.
std::optional<EdgePair> self_intersection_sweep(const Pts& ring, double tolerance) {
  const std::size_t n = ring.size();
  if (n < 3) return std::nullopt;
  if (auto spike = find_spike(ring, tolerance)) return spike;

  // A vertex visited twice: its four edges meet in one point, which the neighbour tests need not
  // see (removals come before insertions at equal points), so it is found by sorting.
  std::vector<std::size_t> order(n);
  for (std::size_t i = 0; i < n; ++i) order[i] = i;
  std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return lex_less(ring[a], ring[b]); });
  for (std::size_t k = 0; k + 1 < n; ++k) {
    if (ring[order[k]] == ring[order[k + 1]]) {
      return EdgePair{std::min(order[k], order[k + 1]), std::max(order[k], order[k + 1])};
    }
  }

  const std::vector<Segment> segs = ring_segments(ring);
  struct Event {
    Pt p;
    int type;  // 0 remove, 1 insert
    std::size_t seg;
  };
  std::vector<Event> events;
  events.reserve(2 * n);
  for (std::size_t i = 0; i < n; ++i) {
    if (segs[i].l == segs[i].r) continue;  // zero length (a projection artefact): nothing to cross
    events.push_back({segs[i].l, 1, i});
    events.push_back({segs[i].r, 0, i});
  }
  std::sort(events.begin(), events.end(), [](const Event& a, const Event& b) {
    if (lex_less(a.p, b.p)) return true;
    if (lex_less(b.p, a.p)) return false;
    return a.type != b.type ? a.type < b.type : a.seg < b.seg;
  });

  using Status = std::set<std::size_t, BelowOrder>;
  Status status(BelowOrder{&segs});
  std::vector<Status::iterator> where(n, status.end());
  auto hit = [&](std::size_t a, std::size_t b) {
    if (edges_adjacent(a, b, n)) return false;
    return segments_touch(ring[a], ring[(a + 1) % n], ring[b], ring[(b + 1) % n], tolerance);
  };
  auto pair_of = [](std::size_t a, std::size_t b) { return EdgePair{std::min(a, b), std::max(a, b)}; };

  for (const Event& e : events) {
    if (e.type == 1) {
      const auto it = status.insert(e.seg).first;
      where[e.seg] = it;
      if (it != status.begin()) {
        const std::size_t below = *std::prev(it);
        if (hit(e.seg, below)) return pair_of(e.seg, below);
      }
      if (const auto next = std::next(it); next != status.end()) {
        if (hit(e.seg, *next)) return pair_of(e.seg, *next);
      }
    } else {
      const auto it = where[e.seg];
      const auto next = std::next(it);
      const bool has_above = next != status.end();
      const bool has_below = it != status.begin();
      const std::size_t above = has_above ? *next : 0;
      const std::size_t below = has_below ? *std::prev(it) : 0;
      if (has_above && hit(e.seg, above)) return pair_of(e.seg, above);
      if (has_below && hit(e.seg, below)) return pair_of(e.seg, below);
      if (has_above && has_below && hit(above, below)) return pair_of(above, below);
      status.erase(it);
    }
  }
  return std::nullopt;
}

// Winding number with orientation tests only (no division), boundary first.
std::vector<PointLocation> locate_brute(const Pts& ring, const Pts& points, double tolerance) {
  const std::size_t n = ring.size();
  std::vector<PointLocation> out(points.size(), PointLocation::Outside);
  if (n < 3) return out;
  for (std::size_t k = 0; k < points.size(); ++k) {
    const Pt& q = points[k];
    int winding = 0;
    bool boundary = false;
    for (std::size_t i = 0; i < n && !boundary; ++i) {
      const Pt& a = ring[i];
      const Pt& b = ring[(i + 1) % n];
      if (point_touches_segment(q, a, b, tolerance)) {
        boundary = true;
      } else if (a.y <= q.y) {
        if (b.y > q.y && orient(a, b, q) > 0.0) ++winding;
      } else if (b.y <= q.y && orient(a, b, q) < 0.0) {
        --winding;
      }
    }
    out[k] = boundary ? PointLocation::Boundary : (winding != 0 ? PointLocation::Inside : PointLocation::Outside);
  }
  return out;
}

// Sweep-line point location in a simple ring: at a query point, the nearest edge below it decides,
// since the interior lies on one fixed side of each edge (left of the ring's direction when the
// ring is counter-clockwise). O((n + m) log n).
std::vector<PointLocation> locate_sweep(const Pts& ring, const Pts& points, double tolerance) {
  const std::size_t n = ring.size();
  std::vector<PointLocation> out(points.size(), PointLocation::Outside);
  if (n < 3) return out;
  const std::vector<Segment> segs = ring_segments(ring);
  const bool ccw = signed_area2(ring) > 0.0;

  struct Event {
    Pt p;
    int type;  // 0 insert, 1 query, 2 remove: a query sees every edge through its point
    std::size_t index;
  };
  std::vector<Event> events;
  events.reserve(2 * n + points.size());
  for (std::size_t i = 0; i < n; ++i) {
    if (segs[i].l == segs[i].r) continue;
    events.push_back({segs[i].l, 0, i});
    events.push_back({segs[i].r, 2, i});
  }
  for (std::size_t k = 0; k < points.size(); ++k) events.push_back({points[k], 1, k});
  std::sort(events.begin(), events.end(), [](const Event& a, const Event& b) {
    if (lex_less(a.p, b.p)) return true;
    if (lex_less(b.p, a.p)) return false;
    return a.type != b.type ? a.type < b.type : a.index < b.index;
  });

  using Status = std::set<std::size_t, BelowOrder>;
  Status status(BelowOrder{&segs});
  std::vector<Status::iterator> where(n, status.end());
  auto touches = [&](const Pt& q, std::size_t s) {
    return point_touches_segment(q, ring[s], ring[(s + 1) % n], tolerance);
  };
  for (const Event& e : events) {
    // An edge ending and one starting at the same vertex are briefly both in the set; they meet
    // only there (the ring is simple), so their relative order is harmless.
    if (e.type == 0) {
      where[e.index] = status.insert(e.index).first;
    } else if (e.type == 2) {
      status.erase(where[e.index]);
    } else {
      const Pt& q = e.p;
      const auto it = status.lower_bound(BelowOrder::Query{q});  // first edge through or above q
      PointLocation loc = PointLocation::Outside;
      if (it != status.end() && touches(q, *it)) {
        loc = PointLocation::Boundary;
      } else if (it != status.begin()) {
        const std::size_t below = *std::prev(it);
        if (touches(q, below)) {
          loc = PointLocation::Boundary;
        } else {
          const bool interior_above = segs[below].forward == ccw;
          loc = interior_above ? PointLocation::Inside : PointLocation::Outside;
        }
      }
      out[e.index] = loc;
    }
  }
  return out;
}

}  // namespace

namespace detail {

std::optional<EdgePair> ring_self_intersection_brute(const Ring2& ring, double tolerance) {
  return self_intersection_brute(to_pts(ring), tolerance);
}
std::optional<EdgePair> ring_self_intersection_sweep(const Ring2& ring, double tolerance) {
  return self_intersection_sweep(to_pts(ring), tolerance);
}
std::vector<PointLocation> locate_points_brute(const Ring2& ring, const Ring2& points, double tolerance) {
  return locate_brute(to_pts(ring), to_pts(points), tolerance);
}
std::vector<PointLocation> locate_points_sweep(const Ring2& ring, const Ring2& points, double tolerance) {
  return locate_sweep(to_pts(ring), to_pts(points), tolerance);
}

}  // namespace detail

std::vector<PolygonIssue> validate_polygon(const Polygon& p, const ValidateOptions& options) {
  options.check();
  std::vector<PolygonIssue> issues;
  auto add = [&](Code code, std::string message) { issues.push_back({code, std::move(message)}); };

  std::vector<const Ring*> rings{&p.exterior};
  for (const Ring& hole : p.interiors) rings.push_back(&hole);
  auto ring_name = [](std::size_t k) {
    return k == 0 ? std::string("exterior ring") : "interior ring " + std::to_string(k);
  };

  // Non-finite coordinates make every later measure meaningless: report and stop.
  for (std::size_t k = 0; k < rings.size(); ++k) {
    const Ring& r = *rings[k];
    for (std::size_t i = 0; i < r.size(); ++i) {
      if (!is_finite(r[i])) {
        add(Code::NonFiniteCoordinate, ring_name(k) + " point " + std::to_string(i) + " is (" + fmt(r[i].x()) + ", " +
                                           fmt(r[i].y()) + ", " + fmt(r[i].z()) + ")");
        break;
      }
    }
  }
  if (!issues.empty()) return issues;

  // Distinct points. A ring that is too short is reported and left out of the later checks.
  std::vector<Ring> clean(rings.size());
  std::vector<bool> usable(rings.size(), true);
  for (std::size_t k = 0; k < rings.size(); ++k) {
    clean[k] = clean_ring(*rings[k], options.snap_tolerance);
    if (clean[k].size() < 3) {
      add(Code::RingTooFewPoints,
          ring_name(k) + " has " + std::to_string(clean[k].size()) + " distinct points, at least 3 needed");
      usable[k] = false;
    }
  }
  if (!usable[0]) return issues;

  // Far beyond any building, products in the 2D tests could overflow: refuse before projecting.
  double extent = 0.0;
  for (std::size_t k = 0; k < clean.size(); ++k) {
    if (!usable[k]) continue;
    for (const Eigen::Vector3d& q : clean[k]) extent = std::max(extent, (q - clean[0][0]).cwiseAbs().maxCoeff());
  }
  if (extent > kMaxExtent) {
    add(Code::DegeneratePolygon, "points " + fmt(extent) + " m apart, beyond " + fmt(kMaxExtent) + " m");
    return issues;
  }

  std::vector<const Ring*> fit_input{&clean[0]};
  for (std::size_t k = 1; k < clean.size(); ++k)
    if (usable[k]) fit_input.push_back(&clean[k]);
  const PlaneFit plane = fit_rings(fit_input, clean[0]);
  if (!plane.ok) {
    add(Code::DegeneratePolygon, "all points are collinear: no plane");
    return issues;
  }
  // A zero area does not stop the checks: a symmetric bow-tie has zero signed area, and its
  // self-intersection is the more useful message.
  for (std::size_t k = 0; k < clean.size(); ++k) {
    if (!usable[k]) continue;
    const double area = ring_area(clean[k]);
    if (area < options.min_area) {
      add(Code::DegeneratePolygon, ring_name(k) + " area " + fmt(area) + " m² < " + fmt(options.min_area) + " m²");
      if (k > 0) usable[k] = false;
    }
  }

  if (plane.max_distance > options.planarity_tolerance) {
    add(Code::NonPlanarPolygon,
        "max distance " + fmt(plane.max_distance) + " m > " + fmt(options.planarity_tolerance) + " m");
  }

  // 2D frame in the plane with u x v = normal, so the exterior runs counter-clockwise in 2D.
  const Eigen::Vector3d& nrm = plane.normal;
  Eigen::Index axis = 0;
  nrm.cwiseAbs().minCoeff(&axis);
  const Eigen::Vector3d u = nrm.cross(Eigen::Vector3d::Unit(axis)).normalized();
  const Eigen::Vector3d v = nrm.cross(u);
  std::vector<Pts> flat(clean.size());
  for (std::size_t k = 0; k < clean.size(); ++k) {
    if (!usable[k]) continue;
    flat[k].reserve(clean[k].size());
    for (const Eigen::Vector3d& q : clean[k]) {
      const Eigen::Vector3d d = q - plane.centroid;
      flat[k].push_back({d.dot(u), d.dot(v)});
    }
  }

  bool exterior_simple = true;
  for (std::size_t k = 0; k < flat.size(); ++k) {
    if (!usable[k]) continue;
    const auto hit = flat[k].size() <= kBruteForceMax ? self_intersection_brute(flat[k], options.snap_tolerance)
                                                      : self_intersection_sweep(flat[k], options.snap_tolerance);
    if (hit) {
      add(Code::SelfIntersection, ring_name(k) + ": edges " + std::to_string(hit->first) + " and " +
                                      std::to_string(hit->second) + " intersect");
      if (k == 0) exterior_simple = false;
    }
  }

  // Hole vertices against the exterior; only meaningful when the exterior is a simple ring.
  if (exterior_simple && flat.size() > 1) {
    Pts queries;
    std::vector<std::pair<std::size_t, std::size_t>> owner;  // (hole, point)
    for (std::size_t k = 1; k < flat.size(); ++k) {
      if (!usable[k]) continue;
      for (std::size_t i = 0; i < flat[k].size(); ++i) {
        queries.push_back(flat[k][i]);
        owner.emplace_back(k, i);
      }
    }
    const bool small = flat[0].size() <= kBruteForceMax && queries.size() <= kBruteForceMax;
    const std::vector<PointLocation> where = small ? locate_brute(flat[0], queries, options.snap_tolerance)
                                                   : locate_sweep(flat[0], queries, options.snap_tolerance);
    std::size_t reported = 0;  // holes are in order in `owner`, so one report per hole is easy
    for (std::size_t q = 0; q < queries.size(); ++q) {
      const std::size_t hole = owner[q].first;
      if (where[q] == PointLocation::Outside && hole != reported) {
        add(Code::HoleOutsideExterior,
            ring_name(hole) + " point " + std::to_string(owner[q].second) + " lies outside the exterior ring");
        reported = hole;
      }
    }
  }
  return issues;
}

}  // namespace bimloc::model
