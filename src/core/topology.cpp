// Mesh topology and quality figures (svkit/topology.h).
//
// Definitions used here, beyond the header's one-line ones:
// - A face with a repeated corner index is degenerate and takes no further
//   part in the combinatorics (edges, components, manifold checks, Euler
//   characteristic); it still counts in `faces`, `degenerate_faces`,
//   `duplicate_faces` and `referenced_vertices`. A face with three distinct
//   corners whose positions are collinear (exact predicate, so coinciding
//   positions as well) is degenerate but combinatorially an ordinary face.
// - euler_characteristic = V - E + F over the faces with three distinct
//   corners and the vertices they use.
// - Fans: at a vertex, the incident faces joined across edges that have
//   exactly two faces. A vertex with more than one fan is non-manifold (two
//   cones touching at a tip, the ends of a non-manifold edge, ...).
// - Boundary loops: chains of boundary edges, joined where they meet in the
//   same fan of a vertex. A disk has one, an annulus two, two triangles
//   touching at a corner two (each its own loop through its own fan).
#include "svkit/topology.h"

#include <algorithm>
#include <numeric>
#include <string>
#include <vector>

#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>

#include "core/union_find.h"
#include "svkit/error.h"

namespace svkit {
namespace {

using Kernel = CGAL::Exact_predicates_inexact_constructions_kernel;
using UnionFind = detail::UnionFind<std::size_t>;

struct HalfEdge {
  std::uint32_t lo, hi;  // undirected key
  std::uint32_t face;
  std::uint8_t corner;   // the half-edge runs from corner `corner` to corner + 1 (mod 3)
  bool forward;          // runs lo -> hi
};

std::size_t count_distinct(std::vector<std::size_t>& v) {
  std::sort(v.begin(), v.end());
  return static_cast<std::size_t>(std::unique(v.begin(), v.end()) - v.begin());
}

}  // namespace

MeshTopology mesh_topology(const TriangleMesh& mesh) {
  MeshTopology t;
  const std::size_t nv = mesh.vertices.size(), nf = mesh.faces.size();
  t.vertices = nv;
  t.faces = nf;
  for (std::size_t f = 0; f < nf; ++f)
    for (int k = 0; k < 3; ++k)
      if (mesh.faces[f][k] >= nv)
        throw InvalidArgument("mesh face " + std::to_string(f) + ", corner " + std::to_string(k) + ": vertex index " +
                              std::to_string(mesh.faces[f][k]) + " out of range (" + std::to_string(nv) +
                              " vertices)");

  // Referenced vertices, degenerate and duplicate faces.
  std::vector<std::uint8_t> referenced(nv, 0), used_by_valid(nv, 0), valid(nf, 0);
  std::vector<std::array<std::uint32_t, 3>> sorted_corners(nf);
  for (std::size_t f = 0; f < nf; ++f) {
    const auto& c = mesh.faces[f];
    for (auto v : c) referenced[v] = 1;
    const bool repeated = c[0] == c[1] || c[1] == c[2] || c[0] == c[2];
    if (repeated) {
      ++t.degenerate_faces;
    } else {
      valid[f] = 1;
      for (auto v : c) used_by_valid[v] = 1;
      const auto& a = mesh.vertices[c[0]];
      const auto& b = mesh.vertices[c[1]];
      const auto& d = mesh.vertices[c[2]];
      if (CGAL::collinear(Kernel::Point_3(a.x(), a.y(), a.z()), Kernel::Point_3(b.x(), b.y(), b.z()),
                          Kernel::Point_3(d.x(), d.y(), d.z())))
        ++t.degenerate_faces;
    }
    sorted_corners[f] = c;
    std::sort(sorted_corners[f].begin(), sorted_corners[f].end());
  }
  t.referenced_vertices = static_cast<std::size_t>(std::count(referenced.begin(), referenced.end(), 1));
  {
    std::vector<std::uint32_t> order(nf);
    std::iota(order.begin(), order.end(), 0u);
    std::sort(order.begin(), order.end(), [&](std::uint32_t a, std::uint32_t b) {
      return sorted_corners[a] != sorted_corners[b] ? sorted_corners[a] < sorted_corners[b] : a < b;
    });
    for (std::size_t i = 1; i < order.size(); ++i)
      if (sorted_corners[order[i]] == sorted_corners[order[i - 1]]) ++t.duplicate_faces;
  }

  // Half-edges of the combinatorially valid faces, grouped by undirected edge.
  std::vector<HalfEdge> half;
  half.reserve(3 * nf);
  std::size_t valid_faces = 0;
  for (std::size_t f = 0; f < nf; ++f) {
    if (!valid[f]) continue;
    ++valid_faces;
    const auto& c = mesh.faces[f];
    for (std::uint8_t k = 0; k < 3; ++k) {
      const std::uint32_t a = c[k], b = c[(k + 1) % 3];
      half.push_back({std::min(a, b), std::max(a, b), static_cast<std::uint32_t>(f), k, a < b});
    }
  }
  std::sort(half.begin(), half.end(), [](const HalfEdge& x, const HalfEdge& y) {
    if (x.lo != y.lo) return x.lo < y.lo;
    if (x.hi != y.hi) return x.hi < y.hi;
    if (x.face != y.face) return x.face < y.face;
    return x.corner < y.corner;
  });

  UnionFind faces_uf(nf);
  UnionFind corners_uf(3 * nf);  // corner (face f, k) = 3 f + k
  const auto corner_of = [&](std::uint32_t f, std::uint32_t v) -> std::size_t {
    const auto& c = mesh.faces[f];
    return 3 * std::size_t{f} + (c[0] == v ? 0 : c[1] == v ? 1 : 2);
  };
  std::vector<const HalfEdge*> boundary;
  double length_sum = 0.0;
  bool first_length = true;
  for (std::size_t i = 0; i < half.size();) {
    std::size_t j = i;
    while (j < half.size() && half[j].lo == half[i].lo && half[j].hi == half[i].hi) ++j;
    const std::size_t n = j - i;
    ++t.edges;
    const double len = (mesh.vertices[half[i].lo] - mesh.vertices[half[i].hi]).norm();
    length_sum += len;
    if (first_length) {
      t.edge_length_min = t.edge_length_max = len;
      first_length = false;
    } else {
      t.edge_length_min = std::min(t.edge_length_min, len);
      t.edge_length_max = std::max(t.edge_length_max, len);
    }
    for (std::size_t k = i + 1; k < j; ++k) faces_uf.unite(half[i].face, half[k].face);
    if (n == 1) {
      ++t.boundary_edges;
      boundary.push_back(&half[i]);
    } else if (n == 2) {
      if (half[i].forward == half[i + 1].forward) ++t.inconsistent_edges;
      for (std::uint32_t v : {half[i].lo, half[i].hi})
        corners_uf.unite(corner_of(half[i].face, v), corner_of(half[i + 1].face, v));
    } else {
      ++t.nonmanifold_edges;
    }
    i = j;
  }
  if (t.edges > 0) t.edge_length_mean = length_sum / static_cast<double>(t.edges);

  {
    std::vector<std::size_t> roots;
    roots.reserve(valid_faces);
    for (std::size_t f = 0; f < nf; ++f)
      if (valid[f]) roots.push_back(faces_uf.find(f));
    t.connected_components = count_distinct(roots);
  }

  // Fans per vertex: distinct corner roots among a vertex's corners.
  {
    std::vector<std::pair<std::uint32_t, std::size_t>> vertex_fan;  // (vertex, fan root)
    vertex_fan.reserve(3 * valid_faces);
    for (std::size_t f = 0; f < nf; ++f)
      if (valid[f])
        for (std::size_t k = 0; k < 3; ++k) vertex_fan.emplace_back(mesh.faces[f][k], corners_uf.find(3 * f + k));
    std::sort(vertex_fan.begin(), vertex_fan.end());
    vertex_fan.erase(std::unique(vertex_fan.begin(), vertex_fan.end()), vertex_fan.end());
    for (std::size_t i = 0; i < vertex_fan.size();) {
      std::size_t j = i;
      while (j < vertex_fan.size() && vertex_fan[j].first == vertex_fan[i].first) ++j;
      if (j - i > 1) ++t.nonmanifold_vertices;
      i = j;
    }
  }

  // Boundary loops: boundary edges join the fans of their two ends.
  {
    UnionFind loops(3 * nf);
    std::vector<std::size_t> ends;
    ends.reserve(2 * boundary.size());
    for (const HalfEdge* h : boundary) {
      const std::size_t a = corners_uf.find(corner_of(h->face, h->lo));
      const std::size_t b = corners_uf.find(corner_of(h->face, h->hi));
      loops.unite(a, b);
      ends.push_back(a);
    }
    for (auto& e : ends) e = loops.find(e);
    t.boundary_loops = count_distinct(ends);
  }

  const auto valid_vertices = static_cast<long long>(std::count(used_by_valid.begin(), used_by_valid.end(), 1));
  t.euler_characteristic = valid_vertices - static_cast<long long>(t.edges) + static_cast<long long>(valid_faces);
  return t;
}

}  // namespace svkit
