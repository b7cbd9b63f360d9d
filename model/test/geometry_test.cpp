// Tests of model/geometry.h. Expected numbers are worked out by hand in the comments (rectangle
// areas, right-hand-rule normals, regular-polygon area r²·n/2·sin(2π/n), ...), not taken from the
// code under test.
#include "bimloc/model/geometry.h"

#include <Eigen/Geometry>
#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <random>

namespace bimloc::model {
namespace {

using Eigen::Vector3d;
constexpr double kPi = 3.14159265358979323846;

bool has_code(const std::vector<PolygonIssue>& issues, Code code) {
  for (const PolygonIssue& i : issues)
    if (i.code == code) return true;
  return false;
}

std::string message_of(const std::vector<PolygonIssue>& issues, Code code) {
  for (const PolygonIssue& i : issues)
    if (i.code == code) return i.message;
  return {};
}

std::string describe(const std::vector<PolygonIssue>& issues) {
  std::string s;
  for (const PolygonIssue& i : issues) s += std::to_string(static_cast<int>(i.code)) + " " + i.message + "; ";
  return s;
}

Vector3d tri_cross(const Triangle& t) { return (t.b - t.a).cross(t.c - t.a); }
double tri_area(const Triangle& t) { return 0.5 * tri_cross(t).norm(); }
double total_area(const TriangulationResult& r) {
  double a = 0.0;
  for (const Triangle& t : r.triangles) a += tri_area(t);
  return a;
}
Vector3d centroid(const Triangle& t) { return (t.a + t.b + t.c) / 3.0; }

double seconds_since(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

// 4 x 3 m wall in the plane y = 0, counter-clockwise seen from -y: x then z, so by the right-hand
// rule the normal is x × z = -y.
Polygon wall() {
  Polygon p;
  p.exterior = {{0, 0, 0}, {4, 0, 0}, {4, 0, 3}, {0, 0, 3}};
  return p;
}

// Rectangle hole in the wall plane, clockwise seen from the front (GML's convention for holes).
Ring wall_hole(double x0, double z0, double x1, double z1) {
  return {{x0, 0, z0}, {x0, 0, z1}, {x1, 0, z1}, {x1, 0, z0}};
}

// Door 1 x 2 m (x 0.5..1.5, z 0.5..2.5) and window 0.5 x 0.5 m (x 2.5..3, z 1.5..2).
Polygon wall_with_holes() {
  Polygon p = wall();
  p.interiors.push_back(wall_hole(0.5, 0.5, 1.5, 2.5));
  p.interiors.push_back(wall_hole(2.5, 1.5, 3.0, 2.0));
  return p;
}

// L-shaped floor, counter-clockwise seen from above: a 6 x 3 slab plus a 2 x 4 arm = 18 + 8 = 26 m².
Polygon l_floor() {
  Polygon p;
  p.exterior = {{0, 0, 0}, {6, 0, 0}, {6, 3, 0}, {2, 3, 0}, {2, 7, 0}, {0, 7, 0}};
  return p;
}

// Roof over a 10 x 6 m footprint rising 30° towards +y: area = 60 / cos 30°.
Polygon roof(const Vector3d& offset = Vector3d::Zero()) {
  const double h = 6.0 * std::tan(kPi / 6.0);
  Polygon p;
  p.exterior = {{0, 0, 0}, {10, 0, 0}, {10, 6, h}, {0, 6, h}};
  for (Vector3d& q : p.exterior) q += offset;
  return p;
}

// Regular n-gon of radius r in z = 0, counter-clockwise; area r²·n/2·sin(2π/n).
Ring circle(std::size_t n, double r, double cx = 0.0, double cy = 0.0, bool ccw = true) {
  Ring ring;
  for (std::size_t i = 0; i < n; ++i) {
    const double a = 2.0 * kPi * static_cast<double>(i) / static_cast<double>(n) * (ccw ? 1.0 : -1.0);
    ring.emplace_back(cx + r * std::cos(a), cy + r * std::sin(a), 0.0);
  }
  return ring;
}
double ngon_area(std::size_t n, double r) {
  return r * r * static_cast<double>(n) / 2.0 * std::sin(2.0 * kPi / static_cast<double>(n));
}

// A 4 x 3 floor rectangle in z = 0 with the corner (4, 3) raised by `lift`.
Polygon lifted_quad(double lift) {
  Polygon p;
  p.exterior = {{0, 0, 0}, {4, 0, 0}, {4, 3, lift}, {0, 3, 0}};
  return p;
}

// ---------------------------------------------------------------------------------------------
// Areas, normals, plane fit

TEST(Geometry, WallRectangleAreaAndNormal) {
  const Polygon p = wall();
  const Vector3d n = newell_vector(p.exterior);
  EXPECT_NEAR((n - Vector3d(0, -24, 0)).norm(), 0.0, 1e-12);  // 2 * area along -y
  EXPECT_DOUBLE_EQ(ring_area(p.exterior), 12.0);
  EXPECT_DOUBLE_EQ(polygon_area(p), 12.0);
  EXPECT_NEAR((polygon_normal(p) - Vector3d(0, -1, 0)).norm(), 0.0, 1e-15);
  EXPECT_TRUE(validate_polygon(p).empty()) << describe(validate_polygon(p));
}

TEST(Geometry, ReversedRingFlipsNormalNotArea) {
  Polygon p = wall();
  std::reverse(p.exterior.begin(), p.exterior.end());
  EXPECT_DOUBLE_EQ(polygon_area(p), 12.0);
  EXPECT_NEAR((polygon_normal(p) - Vector3d(0, 1, 0)).norm(), 0.0, 1e-15);
}

TEST(Geometry, WallWithTwoHoles) {
  const Polygon p = wall_with_holes();
  EXPECT_NEAR(polygon_area(p), 12.0 - 2.0 - 0.25, 1e-12);
  EXPECT_TRUE(validate_polygon(p).empty()) << describe(validate_polygon(p));
}

TEST(Geometry, LShapedFloor) {
  const Polygon p = l_floor();
  EXPECT_NEAR(polygon_area(p), 26.0, 1e-12);
  EXPECT_NEAR((polygon_normal(p) - Vector3d(0, 0, 1)).norm(), 0.0, 1e-15);
  EXPECT_TRUE(validate_polygon(p).empty()) << describe(validate_polygon(p));
}

TEST(Geometry, TiltedRoofThirtyDegrees) {
  const Polygon p = roof();
  const double expected = 60.0 / std::cos(kPi / 6.0);  // 69.282...
  EXPECT_NEAR(polygon_area(p), expected, 1e-12);
  // Edge x (10, 0, 0) × edge y (0, 6, 6 tan30) ∝ (0, -tan30, 1): (0, -sin30, cos30).
  EXPECT_NEAR((polygon_normal(p) - Vector3d(0, -0.5, std::sqrt(3.0) / 2.0)).norm(), 0.0, 1e-15);
  EXPECT_TRUE(validate_polygon(p).empty()) << describe(validate_polygon(p));
}

TEST(Geometry, TiltedRoofAtLv95Magnitudes) {
  // The same roof at LV95 coordinates: reducing to a ring point keeps the area to ~1e-9 m².
  const Polygon p = roof(Vector3d(2600000.0, 1200000.0, 500.0));
  EXPECT_NEAR(polygon_area(p), 60.0 / std::cos(kPi / 6.0), 1e-6);
  EXPECT_NEAR((polygon_normal(p) - Vector3d(0, -0.5, std::sqrt(3.0) / 2.0)).norm(), 0.0, 1e-9);
  const PlaneFit fit = fit_plane(p);
  ASSERT_TRUE(fit.ok);
  EXPECT_LT(fit.max_distance, 1e-8);
  EXPECT_TRUE(validate_polygon(p).empty()) << describe(validate_polygon(p));
}

TEST(Geometry, FitPlaneOfWall) {
  const PlaneFit fit = fit_plane(wall_with_holes());
  ASSERT_TRUE(fit.ok);
  EXPECT_NEAR((fit.normal - Vector3d(0, -1, 0)).norm(), 0.0, 1e-12);  // oriented like Newell
  EXPECT_NEAR(fit.max_distance, 0.0, 1e-12);
  EXPECT_NEAR(fit.centroid.y(), 0.0, 1e-12);
  // Orientation follows the point order.
  Polygon reversed = wall();
  std::reverse(reversed.exterior.begin(), reversed.exterior.end());
  EXPECT_NEAR((fit_plane(reversed).normal - Vector3d(0, 1, 0)).norm(), 0.0, 1e-12);
  // Centroid of the 4 corners alone: (2, 0, 1.5).
  EXPECT_NEAR((fit_plane(wall()).centroid - Vector3d(2, 0, 1.5)).norm(), 0.0, 1e-12);
}

TEST(Geometry, FitPlaneRejectsCollinearAndShortInput) {
  Polygon line;
  line.exterior = {{0, 0, 0}, {1, 1, 1}, {2, 2, 2}, {3, 3, 3}};
  EXPECT_FALSE(fit_plane(line).ok);
  EXPECT_TRUE(polygon_normal(line).isZero(0.0));
  Polygon two;
  two.exterior = {{0, 0, 0}, {1, 0, 0}};
  EXPECT_FALSE(fit_plane(two).ok);
  EXPECT_TRUE(polygon_normal(two).isZero(0.0));
  EXPECT_TRUE(polygon_normal(Polygon{}).isZero(0.0));
}

TEST(Geometry, CleanRing) {
  const Vector3d a(0, 0, 0), b(1, 0, 0), c(1, 1, 0);
  // Consecutive duplicates and a repeated closing point (twice).
  const Ring r = clean_ring({a, a, b, b, c, a, a}, 1e-9);
  ASSERT_EQ(r.size(), 3u);
  EXPECT_EQ(r[0], a);
  EXPECT_EQ(r[1], b);
  EXPECT_EQ(r[2], c);
  // Within the snap tolerance counts as a duplicate; beyond it does not.
  EXPECT_EQ(clean_ring({a, Vector3d(5e-10, 0, 0), b, c}, 1e-9).size(), 3u);
  EXPECT_EQ(clean_ring({a, Vector3d(2e-9, 0, 0), b, c}, 1e-9).size(), 4u);
  EXPECT_TRUE(clean_ring({}, 1e-9).empty());
  EXPECT_EQ(clean_ring({a, a, a}, 1e-9).size(), 1u);
}

TEST(Geometry, OptionsCheck) {
  ValidateOptions o;
  EXPECT_NO_THROW(o.check());
  o.planarity_tolerance = -0.01;
  EXPECT_THROW(o.check(), std::invalid_argument);
  EXPECT_THROW(validate_polygon(wall(), o), std::invalid_argument);
  o = {};
  o.min_area = -1;
  EXPECT_THROW(o.check(), std::invalid_argument);
  o = {};
  o.snap_tolerance = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(o.check(), std::invalid_argument);
}

// ---------------------------------------------------------------------------------------------
// Validation

TEST(Geometry, NonPlanarQuad) {
  // A single raised corner of a rectangle is a pure twist: the least-squares plane leaves the
  // residuals +h/4, -h/4, +h/4, -h/4 (the twist pattern is orthogonal to 1, x and y over the four
  // corners), so the largest distance is h/4, not h.
  {
    const Polygon p = lifted_quad(0.06);  // 6 cm: 15 mm > 10 mm
    const PlaneFit fit = fit_plane(p);
    ASSERT_TRUE(fit.ok);
    EXPECT_NEAR(fit.max_distance, 0.015, 1e-5);
    const auto issues = validate_polygon(p);
    ASSERT_TRUE(has_code(issues, Code::NonPlanarPolygon)) << describe(issues);
    EXPECT_NE(message_of(issues, Code::NonPlanarPolygon).find("max distance 0.015 m > 0.01 m"), std::string::npos)
        << message_of(issues, Code::NonPlanarPolygon);
    EXPECT_EQ(issues.size(), 1u) << describe(issues);
  }
  {
    // 3 cm: 7.5 mm, within val3dity's default 1 cm, flagged at 5 mm.
    const Polygon p = lifted_quad(0.03);
    EXPECT_NEAR(fit_plane(p).max_distance, 0.0075, 1e-5);
    EXPECT_FALSE(has_code(validate_polygon(p), Code::NonPlanarPolygon));
    ValidateOptions strict;
    strict.planarity_tolerance = 0.005;
    const auto issues = validate_polygon(p, strict);
    ASSERT_TRUE(has_code(issues, Code::NonPlanarPolygon)) << describe(issues);
    EXPECT_NE(message_of(issues, Code::NonPlanarPolygon).find("max distance 0.0075 m > 0.005 m"), std::string::npos)
        << message_of(issues, Code::NonPlanarPolygon);
  }
  {
    // Lifting one vertex of a many-vertex ring by 3 cm leaves it nearly 3 cm off the plane.
    Polygon p;
    p.exterior = circle(64, 3.0);
    p.exterior[10].z() = 0.03;
    const auto issues = validate_polygon(p);
    EXPECT_TRUE(has_code(issues, Code::NonPlanarPolygon)) << describe(issues);
  }
}

TEST(Geometry, BowTieSelfIntersection) {
  // Edges 1 ((3,0)-(0,1)) and 3 ((1,1)-(0,0)) cross at (0.75, 0.75).
  Polygon p;
  p.exterior = {{0, 0, 0}, {3, 0, 0}, {0, 1, 0}, {1, 1, 0}};
  const auto issues = validate_polygon(p);
  ASSERT_TRUE(has_code(issues, Code::SelfIntersection)) << describe(issues);
  EXPECT_NE(message_of(issues, Code::SelfIntersection).find("edges 1 and 3"), std::string::npos);
  EXPECT_FALSE(has_code(issues, Code::DegeneratePolygon));  // net signed area 1.125 - 0.125 = 1

  // Symmetric bow-tie: the lobes cancel (zero Newell area), both problems are reported.
  Polygon sym;
  sym.exterior = {{0, 0, 0}, {2, 0, 0}, {0, 1, 0}, {2, 1, 0}};
  const auto sym_issues = validate_polygon(sym);
  EXPECT_TRUE(has_code(sym_issues, Code::SelfIntersection)) << describe(sym_issues);
  EXPECT_TRUE(has_code(sym_issues, Code::DegeneratePolygon)) << describe(sym_issues);
}

TEST(Geometry, SelfTouchingRings) {
  // Vertex (2, 0) lies on edge 0 ((0,0)-(4,0)).
  Polygon t;
  t.exterior = {{0, 0, 0}, {4, 0, 0}, {4, 3, 0}, {2, 0, 0}, {0, 3, 0}};
  EXPECT_TRUE(has_code(validate_polygon(t), Code::SelfIntersection));
  // The same vertex visited twice (two squares joined at (1, 1)).
  Polygon v;
  v.exterior = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {2, 1, 0}, {2, 2, 0}, {1, 2, 0}, {1, 1, 0}, {0, 1, 0}};
  EXPECT_TRUE(has_code(validate_polygon(v), Code::SelfIntersection));
  // A spike: the ring runs out to (6, 0) and straight back.
  Polygon s;
  s.exterior = {{0, 0, 0}, {4, 0, 0}, {6, 0, 0}, {4, 0, 0}, {4, 3, 0}, {0, 3, 0}};
  EXPECT_TRUE(has_code(validate_polygon(s), Code::SelfIntersection));
}

TEST(Geometry, RingTooFewPoints) {
  Polygon p;
  p.exterior = {{0, 0, 0}, {1, 0, 0}};
  auto issues = validate_polygon(p);
  ASSERT_TRUE(has_code(issues, Code::RingTooFewPoints)) << describe(issues);
  EXPECT_NE(message_of(issues, Code::RingTooFewPoints).find("2 distinct points"), std::string::npos);
  // Five points but only two distinct ones.
  p.exterior = {{0, 0, 0}, {0, 0, 0}, {1, 0, 0}, {1, 0, 0}, {0, 0, 0}};
  EXPECT_TRUE(has_code(validate_polygon(p), Code::RingTooFewPoints));
  // A short hole is reported, the exterior still checked.
  Polygon h = wall();
  h.interiors.push_back({{1, 0, 1}, {2, 0, 1}});
  issues = validate_polygon(h);
  ASSERT_EQ(issues.size(), 1u) << describe(issues);
  EXPECT_EQ(issues[0].code, Code::RingTooFewPoints);
  EXPECT_NE(issues[0].message.find("interior ring 1"), std::string::npos);
  EXPECT_TRUE(has_code(validate_polygon(Polygon{}), Code::RingTooFewPoints));
}

TEST(Geometry, NonFiniteCoordinate) {
  Polygon p = wall();
  p.exterior[2].x() = std::numeric_limits<double>::quiet_NaN();
  const auto issues = validate_polygon(p);
  ASSERT_EQ(issues.size(), 1u) << describe(issues);
  EXPECT_EQ(issues[0].code, Code::NonFiniteCoordinate);
  EXPECT_NE(issues[0].message.find("point 2"), std::string::npos);
  Polygon q = wall_with_holes();
  q.interiors[1][0].z() = std::numeric_limits<double>::infinity();
  EXPECT_TRUE(has_code(validate_polygon(q), Code::NonFiniteCoordinate));
}

TEST(Geometry, CollinearIsDegenerate) {
  Polygon p;
  p.exterior = {{0, 0, 0}, {1, 1, 1}, {2, 2, 2}, {3, 3, 3}};
  EXPECT_TRUE(has_code(validate_polygon(p), Code::DegeneratePolygon));
  // Not collinear but smaller than min_area: a 1e-5 x 1e-5 square has 1e-10 m².
  Polygon tiny;
  tiny.exterior = {{0, 0, 0}, {1e-5, 0, 0}, {1e-5, 1e-5, 0}, {0, 1e-5, 0}};
  const auto issues = validate_polygon(tiny);
  ASSERT_TRUE(has_code(issues, Code::DegeneratePolygon)) << describe(issues);
  EXPECT_NE(message_of(issues, Code::DegeneratePolygon).find("< 1e-08"), std::string::npos);
}

TEST(Geometry, AbsurdExtentIsRefused) {
  Polygon p = wall();
  for (Vector3d& q : p.exterior) q *= 1e150;  // products of such differences overflow
  const auto issues = validate_polygon(p);
  ASSERT_EQ(issues.size(), 1u) << describe(issues);
  EXPECT_EQ(issues[0].code, Code::DegeneratePolygon);
  EXPECT_NEAR(polygon_area(p), 12e300, 1e288);   // no overflow in the area itself
  const TriangulationResult t = triangulate(p);  // CGAL's exact fallback copes; no crash either way
  EXPECT_TRUE(t.ok() || t.triangles.empty());
}

TEST(Geometry, HoleOutsideExterior) {
  Polygon p;
  p.exterior = {{0, 0, 0}, {4, 0, 0}, {4, 3, 0}, {0, 3, 0}};
  p.interiors.push_back({{5, 1, 0}, {5, 2, 0}, {6, 2, 0}, {6, 1, 0}});
  auto issues = validate_polygon(p);
  ASSERT_TRUE(has_code(issues, Code::HoleOutsideExterior)) << describe(issues);
  EXPECT_NE(message_of(issues, Code::HoleOutsideExterior).find("interior ring 1"), std::string::npos);
  // Only partly outside: one vertex at x = 4.5.
  p.interiors[0] = {{3, 1, 0}, {3, 2, 0}, {4.5, 2, 0}, {3.5, 1, 0}};
  EXPECT_TRUE(has_code(validate_polygon(p), Code::HoleOutsideExterior));
  // A hole touching the exterior at one point is allowed (OGC simple features).
  p.interiors[0] = {{3, 1, 0}, {3, 2, 0}, {4, 1.5, 0}};
  issues = validate_polygon(p);
  EXPECT_TRUE(issues.empty()) << describe(issues);
}

TEST(Geometry, LargeCircleValidatesQuickly) {
  const std::size_t n = 5000;
  const double r = 10.0;
  Polygon p;
  p.exterior = circle(n, r);
  EXPECT_NEAR(polygon_area(p), ngon_area(n, r), 1e-9);
  EXPECT_NEAR(polygon_area(p), kPi * r * r, 1e-3);  // 314.159..., n-gon is 8.3e-5 smaller
  const auto start = std::chrono::steady_clock::now();
  const auto issues = validate_polygon(p);
  const double s = seconds_since(start);
  EXPECT_TRUE(issues.empty()) << describe(issues);
  EXPECT_LT(s, 2.0);
  // With a 3000-point hole inside (sweep point location) and one poking out.
  p.interiors.push_back(circle(3000, 4.0, 1.0, 0.0, false));
  EXPECT_TRUE(validate_polygon(p).empty()) << describe(validate_polygon(p));
  p.interiors.push_back(circle(3000, 1.0, 9.5, 0.0, false));
  const auto out = validate_polygon(p);
  ASSERT_EQ(out.size(), 1u) << describe(out);
  EXPECT_EQ(out[0].code, Code::HoleOutsideExterior);
  EXPECT_NE(out[0].message.find("interior ring 2"), std::string::npos);
}

// A comb: a spine with many long thin teeth. Every tooth is near every other in x, which makes a
// grid or an x-interval sweep quadratic; the Shamos-Hoey sweep stays O(n log n).
Ring comb(int teeth) {
  Ring r;
  r.emplace_back(0, 0, 0);
  for (int i = 0; i < teeth; ++i) {
    const double y = 1.0 + 2.0 * i;
    r.emplace_back(0, y, 0);
    r.emplace_back(100, y, 0);
    r.emplace_back(100, y + 1.0, 0);
    r.emplace_back(0, y + 1.0, 0);
  }
  r.emplace_back(0, 2.0 * teeth + 1.0, 0);
  r.emplace_back(-1, 2.0 * teeth + 1.0, 0);
  r.emplace_back(-1, 0, 0);
  return r;
}

TEST(Geometry, HostileCombStaysFast) {
  Polygon p;
  // Teeth go right along the x = 0 spine; the spine edges between teeth have length 1.
  p.exterior = comb(20000);  // 80 004 points
  auto start = std::chrono::steady_clock::now();
  auto issues = validate_polygon(p);
  EXPECT_TRUE(issues.empty()) << describe(issues);
  EXPECT_LT(seconds_since(start), 20.0);  // generous for sanitizers; quadratic would take minutes
  // Tooth 12345 (y 24691..24692) gets its lower right corner (100, 24691) moved to (50, 24690):
  // a vertex on the middle of the top edge of tooth 12344 (y = 24690), touching it, crossing nothing.
  const std::size_t k = 4 * 12345 + 2;
  ASSERT_EQ(p.exterior[k], Vector3d(100, 24691, 0));
  p.exterior[k] = Vector3d(50, 24690, 0);
  start = std::chrono::steady_clock::now();
  issues = validate_polygon(p);
  EXPECT_TRUE(has_code(issues, Code::SelfIntersection)) << describe(issues);
  EXPECT_LT(seconds_since(start), 20.0);  // generous for sanitizers; quadratic would take minutes
}

// ---------------------------------------------------------------------------------------------
// The sweeps against the quadratic references on random input full of degeneracies.

detail::Ring2 without_consecutive_duplicates(const detail::Ring2& in) {
  detail::Ring2 out;
  for (const Eigen::Vector2d& q : in)
    if (out.empty() || q != out.back()) out.push_back(q);
  while (out.size() > 1 && out.back() == out.front()) out.pop_back();
  return out;
}

std::string ring_text(const detail::Ring2& ring) {
  std::string s;
  for (const Eigen::Vector2d& q : ring) s += "(" + std::to_string(q.x()) + ", " + std::to_string(q.y()) + ") ";
  return s;
}

TEST(Geometry, SelfIntersectionSweepMatchesBruteForce) {
  std::mt19937 rng(12345);
  int simple = 0, crossing = 0;
  for (int iter = 0; iter < 40000; ++iter) {
    // Small integer grid: collinear edges, shared vertices, vertical edges and T-touches abound.
    const int grid = 3 + iter % 5;
    std::uniform_int_distribution<int> coord(0, grid);
    std::uniform_int_distribution<int> size(3, 9);
    detail::Ring2 ring;
    const int n = size(rng);
    for (int i = 0; i < n; ++i) ring.emplace_back(coord(rng), coord(rng));
    ring = without_consecutive_duplicates(ring);
    if (ring.size() < 3) continue;
    const auto brute = detail::ring_self_intersection_brute(ring, 0.0);
    const auto sweep = detail::ring_self_intersection_sweep(ring, 0.0);
    ASSERT_EQ(brute.has_value(), sweep.has_value()) << "iteration " << iter << " ring " << ring_text(ring);
    (brute ? crossing : simple)++;
  }
  EXPECT_GT(simple, 1000);  // both outcomes well represented
  EXPECT_GT(crossing, 1000);
}

TEST(Geometry, SelfIntersectionSweepMatchesBruteForceOnStars) {
  // Star-shaped rings (simple) with one vertex moved at random, which sometimes breaks them.
  std::mt19937 rng(777);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  int simple = 0, crossing = 0;
  for (int iter = 0; iter < 600; ++iter) {
    const std::size_t n = 10 + iter % 70;
    detail::Ring2 ring;
    for (std::size_t i = 0; i < n; ++i) {
      const double a = 2.0 * kPi * (static_cast<double>(i) + 0.8 * unit(rng)) / static_cast<double>(n);
      const double r = 5.0 + 5.0 * unit(rng);
      ring.emplace_back(r * std::cos(a), r * std::sin(a));
    }
    if (iter % 2 == 1) ring[n / 2] = Eigen::Vector2d(20.0 * unit(rng) - 10.0, 20.0 * unit(rng) - 10.0);
    const auto brute = detail::ring_self_intersection_brute(ring, 1e-9);
    const auto sweep = detail::ring_self_intersection_sweep(ring, 1e-9);
    ASSERT_EQ(brute.has_value(), sweep.has_value()) << "iteration " << iter;
    (brute ? crossing : simple)++;
  }
  EXPECT_GT(simple, 200);
  EXPECT_GT(crossing, 30);
}

TEST(Geometry, PointLocationSweepMatchesBruteForce) {
  std::mt19937 rng(4242);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  int tested = 0;
  int counts[3] = {0, 0, 0};
  for (int iter = 0; iter < 1000; ++iter) {
    // Star-shaped rings snapped to an integer grid; those the snapping broke are skipped.
    const std::size_t n = 3 + iter % 12;
    const double scale = 4.0 + iter % 7;
    detail::Ring2 ring;
    for (std::size_t i = 0; i < n; ++i) {
      const double a = 2.0 * kPi * (static_cast<double>(i) + 0.9 * unit(rng)) / static_cast<double>(n);
      const double r = scale * (0.3 + 0.7 * unit(rng));
      ring.emplace_back(std::round(r * std::cos(a)), std::round(r * std::sin(a)));
    }
    if (iter % 3 == 0) std::reverse(ring.begin(), ring.end());  // clockwise rings too
    ring = without_consecutive_duplicates(ring);
    if (ring.size() < 3 || detail::ring_self_intersection_brute(ring, 0.0)) continue;
    detail::Ring2 points;
    const int s = static_cast<int>(scale) + 1;
    for (int x = -s; x <= s; ++x)
      for (int y = -s; y <= s; ++y) points.emplace_back(x, y);
    const auto brute = detail::locate_points_brute(ring, points, 0.0);
    const auto sweep = detail::locate_points_sweep(ring, points, 0.0);
    ASSERT_EQ(brute.size(), sweep.size());
    for (std::size_t k = 0; k < points.size(); ++k) {
      ASSERT_EQ(brute[k], sweep[k]) << "iteration " << iter << " point " << points[k].transpose() << " ring "
                                    << ring_text(ring);
      counts[static_cast<int>(brute[k])]++;
    }
    ++tested;
  }
  EXPECT_GT(tested, 250);
  EXPECT_GT(counts[0], 1000);  // outside
  EXPECT_GT(counts[1], 1000);  // inside
  EXPECT_GT(counts[2], 1000);  // boundary
}

// ---------------------------------------------------------------------------------------------
// Triangulation

// Every triangle: positive area, oriented along `normal` (unit), vertices in the plane.
void expect_oriented(const TriangulationResult& r, const Vector3d& normal) {
  for (const Triangle& t : r.triangles) {
    const Vector3d c = tri_cross(t);
    ASSERT_GT(c.norm(), 0.0);
    EXPECT_GT(c.normalized().dot(normal), 1.0 - 1e-9);
  }
}

TEST(Triangulate, WallRectangle) {
  const TriangulationResult r = triangulate(wall());
  ASSERT_TRUE(r.ok()) << r.reason;
  EXPECT_EQ(r.triangles.size(), 2u);
  EXPECT_NEAR(total_area(r), 12.0, 1e-12);
  expect_oriented(r, Vector3d(0, -1, 0));
}

TEST(Triangulate, WallWithTwoHoles) {
  const Polygon p = wall_with_holes();
  const TriangulationResult r = triangulate(p);
  ASSERT_TRUE(r.ok()) << r.reason;
  EXPECT_NEAR(total_area(r), 9.75, 1e-9);
  // Without Steiner points a polygon with n vertices and h holes has n + 2h - 2 triangles.
  EXPECT_EQ(r.triangles.size(), 12u + 4u - 2u);
  expect_oriented(r, Vector3d(0, -1, 0));
  auto strictly_in = [](const Vector3d& c, double x0, double z0, double x1, double z1) {
    return c.x() > x0 && c.x() < x1 && c.z() > z0 && c.z() < z1;
  };
  for (const Triangle& t : r.triangles) {
    const Vector3d c = centroid(t);
    EXPECT_FALSE(strictly_in(c, 0.5, 0.5, 1.5, 2.5)) << "centroid in the door: " << c.transpose();
    EXPECT_FALSE(strictly_in(c, 2.5, 1.5, 3.0, 2.0)) << "centroid in the window: " << c.transpose();
    EXPECT_TRUE(strictly_in(c, 0, 0, 4, 3)) << c.transpose();
    // Original vertices are used as they are: y stays exactly 0.
    EXPECT_EQ(t.a.y(), 0.0);
    EXPECT_EQ(t.b.y(), 0.0);
    EXPECT_EQ(t.c.y(), 0.0);
  }
}

TEST(Triangulate, LShapedFloor) {
  const TriangulationResult r = triangulate(l_floor());
  ASSERT_TRUE(r.ok()) << r.reason;
  EXPECT_EQ(r.triangles.size(), 4u);
  EXPECT_NEAR(total_area(r), 26.0, 1e-12);
  expect_oriented(r, Vector3d(0, 0, 1));
  // The notch (x > 2, y > 3) stays empty.
  for (const Triangle& t : r.triangles) {
    const Vector3d c = centroid(t);
    EXPECT_FALSE(c.x() > 2.0 && c.y() > 3.0) << c.transpose();
  }
}

TEST(Triangulate, ClockwiseFloorFacesDown) {
  Polygon p = l_floor();
  std::reverse(p.exterior.begin(), p.exterior.end());
  const TriangulationResult r = triangulate(p);
  ASSERT_TRUE(r.ok()) << r.reason;
  EXPECT_NEAR(total_area(r), 26.0, 1e-12);
  expect_oriented(r, Vector3d(0, 0, -1));
}

TEST(Triangulate, TiltedRoofAtLv95Magnitudes) {
  const Polygon p = roof(Vector3d(2600000.0, 1200000.0, 500.0));
  const TriangulationResult r = triangulate(p);
  ASSERT_TRUE(r.ok()) << r.reason;
  EXPECT_NEAR(total_area(r), 60.0 / std::cos(kPi / 6.0), 1e-6);
  // Input points come back unchanged.
  for (const Triangle& t : r.triangles)
    for (const Vector3d* q : {&t.a, &t.b, &t.c})
      EXPECT_NE(std::find(p.exterior.begin(), p.exterior.end(), *q), p.exterior.end());
}

TEST(Triangulate, NonPlanarKeepsOriginalVertices) {
  const Polygon p = lifted_quad(0.03);
  const TriangulationResult r = triangulate(p);
  ASSERT_TRUE(r.ok()) << r.reason;
  ASSERT_EQ(r.triangles.size(), 2u);
  for (const Triangle& t : r.triangles) {
    for (const Vector3d* q : {&t.a, &t.b, &t.c})
      EXPECT_NE(std::find(p.exterior.begin(), p.exterior.end(), *q), p.exterior.end());
    EXPECT_GT(tri_cross(t).z(), 0.0);
  }
}

TEST(Triangulate, LargeCircle) {
  const std::size_t n = 5000;
  const double r = 10.0;
  Polygon p;
  p.exterior = circle(n, r);
  const auto start = std::chrono::steady_clock::now();
  const TriangulationResult t = triangulate(p);
  const double s = seconds_since(start);
  ASSERT_TRUE(t.ok()) << t.reason;
  EXPECT_EQ(t.triangles.size(), n - 2);
  EXPECT_NEAR(total_area(t), ngon_area(n, r), 1e-9);
  EXPECT_LT(s, 2.0);
  expect_oriented(t, Vector3d(0, 0, 1));
}

TEST(Triangulate, DegenerateInputFails) {
  Polygon line;
  line.exterior = {{0, 0, 0}, {1, 1, 1}, {2, 2, 2}};
  EXPECT_FALSE(triangulate(line).ok());
  Polygon two;
  two.exterior = {{0, 0, 0}, {1, 0, 0}, {1, 0, 0}};
  EXPECT_FALSE(triangulate(two).ok());
  EXPECT_FALSE(triangulate(Polygon{}).ok());
  Polygon nan = wall();
  nan.exterior[1].y() = std::numeric_limits<double>::quiet_NaN();
  EXPECT_FALSE(triangulate(nan).ok());
  Polygon short_hole = wall();
  short_hole.interiors.push_back({{1, 0, 1}, {2, 0, 1}});
  const TriangulationResult r = triangulate(short_hole);
  EXPECT_FALSE(r.ok());
  EXPECT_TRUE(r.triangles.empty());
  EXPECT_NE(r.reason.find("interior ring 1"), std::string::npos) << r.reason;
}

TEST(Triangulate, SelfIntersectingRingGivesEvenOddArea) {
  // The bow-tie of BowTieSelfIntersection: lobes of 1.125 and 0.125 m² around the crossing at
  // (0.75, 0.75), a vertex CGAL creates and the lift places back in the plane.
  Polygon p;
  p.exterior = {{0, 0, 0}, {3, 0, 0}, {0, 1, 0}, {1, 1, 0}};
  const TriangulationResult r = triangulate(p);
  ASSERT_TRUE(r.ok()) << r.reason;
  EXPECT_NEAR(total_area(r), 1.25, 1e-12);
  for (const Triangle& t : r.triangles) EXPECT_NEAR(t.a.z() + t.b.z() + t.c.z(), 0.0, 1e-12);
}

TEST(Triangulate, FloorWithManyHoles) {
  // 10 x 10 m floor with a 5 x 5 grid of 0.5 x 0.5 m holes: 100 - 25 * 0.25 = 93.75 m²; with
  // n = 4 + 100 vertices and h = 25 holes, n + 2h - 2 = 152 triangles.
  Polygon p;
  p.exterior = {{0, 0, 0}, {10, 0, 0}, {10, 10, 0}, {0, 10, 0}};
  for (int i = 0; i < 5; ++i) {
    for (int j = 0; j < 5; ++j) {
      const double x = 1.0 + 2.0 * i, y = 1.0 + 2.0 * j;
      p.interiors.push_back({{x, y, 0}, {x, y + 0.5, 0}, {x + 0.5, y + 0.5, 0}, {x + 0.5, y, 0}});
    }
  }
  EXPECT_TRUE(validate_polygon(p).empty()) << describe(validate_polygon(p));
  const TriangulationResult r = triangulate(p);
  ASSERT_TRUE(r.ok()) << r.reason;
  EXPECT_EQ(r.triangles.size(), 152u);
  EXPECT_NEAR(total_area(r), 93.75, 1e-9);
  expect_oriented(r, Vector3d(0, 0, 1));
}

TEST(Triangulate, RandomPolygonsAgreeWithValidation) {
  // Random rings in a tilted plane: whatever validate_polygon accepts triangulates to exactly the
  // polygon's area; nothing crashes on the rest.
  std::mt19937 rng(99);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  const Vector3d ex = Vector3d(1, 0, 0.3).normalized(), ey = Vector3d(0, 1, -0.5).normalized();
  int valid = 0;
  for (int iter = 0; iter < 1000; ++iter) {
    const int n = 3 + iter % 25;
    Polygon p;
    for (int i = 0; i < n; ++i) {
      double x, y;
      if (iter % 2 == 0) {  // star-shaped, mostly simple
        const double a = 2.0 * kPi * (i + 0.8 * unit(rng)) / n, r = 1.0 + 4.0 * unit(rng);
        x = r * std::cos(a);
        y = r * std::sin(a);
      } else {  // anything
        x = std::round(10.0 * unit(rng));
        y = std::round(10.0 * unit(rng));
      }
      p.exterior.push_back(Vector3d(100, 200, 10) + x * ex + y * ey);
    }
    const bool ok = validate_polygon(p).empty();
    const TriangulationResult t = triangulate(p);
    if (!ok) continue;
    ++valid;
    ASSERT_TRUE(t.ok()) << t.reason;
    EXPECT_NEAR(total_area(t), polygon_area(p), 1e-9 * polygon_area(p)) << "iteration " << iter;
    expect_oriented(t, polygon_normal(p));
  }
  EXPECT_GT(valid, 450);
}

TEST(Triangulate, GarbageNeverCrashes) {
  // Random rings and holes at scales from 1e-300 to 1e300, flat, nearly flat or not at all, with
  // repeated points; validation and triangulation must come back (an error is fine).
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> unit(-1.0, 1.0);
  const double scales[] = {1e-300, 1e-12, 1e-6, 1.0, 1e3, 2.6e6, 1e15, 1e150, 1e300};
  int triangulated = 0;
  for (int iter = 0; iter < 1500; ++iter) {
    const double scale = scales[rng() % 9];
    Polygon p;
    const int rings = 1 + static_cast<int>(rng() % 3);
    for (int k = 0; k < rings; ++k) {
      Ring r;
      const int n = static_cast<int>(rng() % (k == 0 ? 30 : 8));
      const int mode = static_cast<int>(rng() % 4);
      for (int i = 0; i < n; ++i) {
        Vector3d q(unit(rng), unit(rng), mode == 0 ? 0.0 : (mode == 1 ? 1e-3 * unit(rng) : unit(rng)));
        q *= scale;
        if (mode == 3 && i > 0 && rng() % 3 == 0) q = r[rng() % r.size()];
        r.push_back(q);
      }
      (k == 0 ? p.exterior : p.interiors.emplace_back()) = r;
    }
    validate_polygon(p);
    const TriangulationResult t = triangulate(p);
    if (t.ok()) ++triangulated;
    EXPECT_TRUE(t.ok() || t.triangles.empty());
  }
  EXPECT_GT(triangulated, 250);
}

}  // namespace
}  // namespace bimloc::model
