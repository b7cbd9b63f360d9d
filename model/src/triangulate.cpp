// Polygon triangulation with CGAL's constrained Delaunay triangulation. The only file of the model
// module that includes CGAL; nothing CGAL leaks into a header.
//
// The polygon is projected on its best-fit plane, every ring goes in as a closed chain of
// constraints, and the faces are classified by nesting depth: the number of constrained edges
// crossed on the way from the unbounded face (odd = inside). That handles holes, and for a
// self-intersecting ring it gives the even-odd reading instead of failing.
#include <CGAL/Constrained_Delaunay_triangulation_2.h>
#include <CGAL/Constrained_triangulation_face_base_2.h>
#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/Triangulation_data_structure_2.h>
#include <CGAL/Triangulation_face_base_with_info_2.h>
#include <CGAL/Triangulation_vertex_base_with_info_2.h>
#include <Eigen/Geometry>

#include <cmath>
#include <deque>
#include <exception>
#include <limits>
#include <new>

#include "bimloc/model/geometry.h"

namespace bimloc::model {

namespace {

using Kernel = CGAL::Exact_predicates_inexact_constructions_kernel;

constexpr std::size_t kNoSource = std::numeric_limits<std::size_t>::max();

// Which input point a CDT vertex came from. Vertices CGAL creates itself (where constraints
// cross) keep kNoSource and are lifted from the plane instead.
struct VertexInfo {
  std::size_t source = kNoSource;
};
struct FaceInfo {
  int depth = -1;  // nesting depth; -1 = not reached yet
};

using Vb = CGAL::Triangulation_vertex_base_with_info_2<VertexInfo, Kernel>;
using FbInfo = CGAL::Triangulation_face_base_with_info_2<FaceInfo, Kernel>;
using Fb = CGAL::Constrained_triangulation_face_base_2<Kernel, FbInfo>;
using Tds = CGAL::Triangulation_data_structure_2<Vb, Fb>;
// Exact_predicates_tag: crossing constraints (invalid input) are split instead of rejected.
using Cdt = CGAL::Constrained_Delaunay_triangulation_2<Kernel, Tds, CGAL::Exact_predicates_tag>;

// Nesting depth of every face: a 0-1 breadth-first search from the unbounded face where crossing
// a constrained edge costs 1 and any other edge 0, so each face gets the fewest constraints that
// separate it from the outside.
void mark_depth(Cdt& cdt) {
  std::deque<Cdt::Face_handle> queue;
  cdt.infinite_face()->info().depth = 0;
  queue.push_back(cdt.infinite_face());
  while (!queue.empty()) {
    const Cdt::Face_handle f = queue.front();
    queue.pop_front();
    const int depth = f->info().depth;
    for (int i = 0; i < 3; ++i) {
      const Cdt::Face_handle g = f->neighbor(i);
      const bool wall = cdt.is_constrained(Cdt::Edge(f, i));
      const int d = depth + (wall ? 1 : 0);
      if (g->info().depth == -1 || d < g->info().depth) {
        g->info().depth = d;
        if (wall) {
          queue.push_back(g);
        } else {
          queue.push_front(g);
        }
      }
    }
  }
}

TriangulationResult triangulate_checked(const Polygon& p) {
  TriangulationResult result;
  auto fail = [&](std::string why) {
    result.triangles.clear();
    result.reason = std::move(why);
    return result;
  };

  // Same cleaning as validation: exact duplicates only matter to CGAL, but a snap keeps a nearly
  // repeated point from producing a needle triangle.
  constexpr double kSnap = 1e-9;
  std::vector<Ring> rings;
  rings.push_back(clean_ring(p.exterior, kSnap));
  for (const Ring& hole : p.interiors) rings.push_back(clean_ring(hole, kSnap));
  for (std::size_t k = 0; k < rings.size(); ++k) {
    for (const Eigen::Vector3d& q : rings[k]) {
      if (!q.allFinite()) return fail("non-finite coordinate");
    }
    if (rings[k].size() < 3) {
      return fail((k == 0 ? std::string("exterior ring") : "interior ring " + std::to_string(k)) +
                  " has fewer than 3 distinct points");
    }
  }

  Polygon work;
  work.exterior = rings[0];
  work.interiors.assign(rings.begin() + 1, rings.end());
  const Eigen::Vector3d normal = polygon_normal(work);
  if (normal.isZero()) return fail("degenerate polygon: exterior ring has no area");
  const PlaneFit plane = fit_plane(work);
  if (!plane.ok) return fail("degenerate polygon: points are collinear");

  // 2D frame with u x v = plane normal (oriented like the exterior ring), so CGAL's
  // counter-clockwise faces come out with the exterior's orientation once lifted.
  const Eigen::Vector3d& n = plane.normal;
  Eigen::Index axis = 0;
  n.cwiseAbs().minCoeff(&axis);
  const Eigen::Vector3d u = n.cross(Eigen::Vector3d::Unit(axis)).normalized();
  const Eigen::Vector3d v = n.cross(u);

  std::vector<Eigen::Vector3d> source;  // the 3D point behind each vertex with a source
  Cdt cdt;
  Cdt::Vertex_handle last;  // vertices live as long as the triangulation; faces may be replaced
  for (const Ring& ring : rings) {
    std::vector<Cdt::Vertex_handle> handles;
    handles.reserve(ring.size());
    for (const Eigen::Vector3d& q : ring) {
      const Eigen::Vector3d d = q - plane.centroid;
      // Consecutive points are close: start the point location at the previous vertex.
      const Cdt::Face_handle start = last != Cdt::Vertex_handle() ? last->face() : Cdt::Face_handle();
      const Cdt::Vertex_handle h = cdt.insert(Kernel::Point_2(d.dot(u), d.dot(v)), start);
      last = h;
      if (h->info().source == kNoSource) {
        h->info().source = source.size();
        source.push_back(q);
      }
      handles.push_back(h);
    }
    for (std::size_t i = 0; i < handles.size(); ++i) {
      const Cdt::Vertex_handle a = handles[i];
      const Cdt::Vertex_handle b = handles[(i + 1) % handles.size()];
      if (a != b) cdt.insert_constraint(a, b);  // points that project together give no edge
    }
  }
  if (cdt.dimension() < 2) return fail("degenerate polygon: projected points are collinear");

  mark_depth(cdt);

  auto lift = [&](const Cdt::Vertex_handle& h) -> Eigen::Vector3d {
    if (h->info().source != kNoSource) return source[h->info().source];
    const Kernel::Point_2& q = h->point();
    return plane.centroid + q.x() * u + q.y() * v;
  };
  for (const Cdt::Face_handle f : cdt.finite_face_handles()) {
    if (f->info().depth % 2 == 1) {
      result.triangles.push_back(Triangle{lift(f->vertex(0)), lift(f->vertex(1)), lift(f->vertex(2))});
    }
  }
  if (result.triangles.empty()) return fail("no triangle inside the polygon");
  return result;
}

}  // namespace

TriangulationResult triangulate(const Polygon& p) {
  // CGAL reports violated preconditions with exceptions; the caller gets an error instead.
  try {
    return triangulate_checked(p);
  } catch (const std::bad_alloc&) {
    TriangulationResult r;
    r.reason = "out of memory";
    return r;
  } catch (const std::exception& e) {
    TriangulationResult r;
    r.reason = std::string("triangulation failed: ") + e.what();
    return r;
  }
}

}  // namespace bimloc::model
