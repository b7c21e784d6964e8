// Dual Delaunay mesh of supervoxel centres (S1 step 5), CGAL exact predicates.
//
// Spherical domain: CGAL::Delaunay_triangulation_on_sphere_2 with
// Projection_on_sphere_traits_3 centred at the sensor, so the predicates work
// on the centres' directions and the triangulation has no seam. Xy domain:
// CGAL::Delaunay_triangulation_2 on the centres' x, y. Both decide
// co-circular cases by a symbolic perturbation over the points' order, so the
// triangulation does not depend on the insertion order; the spherical one
// inserts the centres in Hilbert order on the sphere (no random shuffle: the
// same order on every run), which keeps each insertion's walk from the
// previous vertex short, the xy one in id order. The faces are then listed in
// one canonical order (by their vertex ids), not in CGAL's storage order.
// Coordinates are taken relative to the sensor, so a frame far from the
// origin keeps its precision.
#include "svkit/surface.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <string>
#include <unordered_map>

#include <Eigen/Geometry>
#include <CGAL/Delaunay_triangulation_2.h>
#include <CGAL/Delaunay_triangulation_on_sphere_2.h>
#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/Projection_on_sphere_traits_3.h>
#include <CGAL/Triangulation_data_structure_2.h>
#include <CGAL/Triangulation_on_sphere_face_base_2.h>
#include <CGAL/Triangulation_on_sphere_vertex_base_2.h>
#include <CGAL/Triangulation_vertex_base_with_info_2.h>
#include <CGAL/spatial_sort_on_sphere.h>

#include "core/json_internal.h"
#include "core/text_internal.h"
#include "svkit/error.h"

namespace svkit {
namespace {

// A face whose height over its longest edge is below this share of that
// edge's length counts as degenerate (see triangulate_dual).
constexpr double kSliver = 1e-9;

using K = CGAL::Exact_predicates_inexact_constructions_kernel;
constexpr std::uint32_t kNoId = std::numeric_limits<std::uint32_t>::max();

// Spherical domain.
using SphereTraits = CGAL::Projection_on_sphere_traits_3<K>;
using SphereVb = CGAL::Triangulation_vertex_base_with_info_2<std::uint32_t, SphereTraits,
                                                             CGAL::Triangulation_on_sphere_vertex_base_2<SphereTraits>>;
using SphereFb = CGAL::Triangulation_on_sphere_face_base_2<SphereTraits>;
using SphereTds = CGAL::Triangulation_data_structure_2<SphereVb, SphereFb>;
using SphereDt = CGAL::Delaunay_triangulation_on_sphere_2<SphereTraits, SphereTds>;

// Ground-plane domain.
using PlaneVb = CGAL::Triangulation_vertex_base_with_info_2<std::uint32_t, K>;
using PlaneTds = CGAL::Triangulation_data_structure_2<PlaneVb>;
using PlaneDt = CGAL::Delaunay_triangulation_2<K, PlaneTds>;

using Tri = std::array<std::uint32_t, 3>;

struct Candidates {
  std::vector<Tri> faces;  // as the triangulation orients them
  std::size_t merged = 0, at_sensor = 0;
};

// A centre's unit direction from the sensor and its id, for CGAL's Hilbert
// sort on the sphere (which reads the coordinates through x(), y(), z()).
struct Direction : K::Point_3 {
  Direction(const Eigen::Vector3d& d, std::uint32_t i) : K::Point_3(d.x(), d.y(), d.z()), id(i) {}
  std::uint32_t id;
};

Candidates sphere_faces(std::span<const Eigen::Vector3d> rel) {
  Candidates out;
  std::vector<Direction> order;
  order.reserve(rel.size());
  for (std::size_t i = 0; i < rel.size(); ++i) {
    if (rel[i].squaredNorm() == 0.0) {
      ++out.at_sensor;
      continue;
    }
    order.emplace_back(rel[i].normalized(), static_cast<std::uint32_t>(i));
  }
  CGAL::spatial_sort_on_sphere(order.begin(), order.end(), K(), 1.0, K::Point_3(0, 0, 0));
  SphereTraits traits(K::Point_3(0, 0, 0), 1.0);
  SphereDt dt(traits);
  SphereDt::Face_handle hint;
  for (const Direction& d : order) {
    const std::size_t i = d.id;
    const Eigen::Vector3d& p = rel[i];  // the predicates see the centre itself, as before the sort
    const std::size_t before = dt.number_of_vertices();
    const SphereDt::Vertex_handle v = dt.insert(SphereTraits::Point_on_sphere_2(K::Point_3(p.x(), p.y(), p.z())), hint);
    if (v == SphereDt::Vertex_handle()) {
      ++out.merged;
      continue;
    }
    if (dt.number_of_vertices() == before) {
      // Too close to an existing direction: merged into it. The group keeps
      // its lowest id, as insertion in id order would.
      ++out.merged;
      v->info() = std::min(v->info(), static_cast<std::uint32_t>(i));
      continue;
    }
    v->info() = static_cast<std::uint32_t>(i);
    hint = v->face();
  }
  if (dt.dimension() < 2) return out;
  for (auto f = dt.solid_faces_begin(); f != dt.solid_faces_end(); ++f)
    out.faces.push_back(Tri{f->vertex(0)->info(), f->vertex(1)->info(), f->vertex(2)->info()});
  return out;
}

Candidates plane_faces(std::span<const Eigen::Vector3d> rel) {
  Candidates out;
  PlaneDt dt;
  PlaneDt::Face_handle hint;
  for (std::size_t i = 0; i < rel.size(); ++i) {
    const std::size_t before = dt.number_of_vertices();
    const PlaneDt::Vertex_handle v = dt.insert(K::Point_2(rel[i].x(), rel[i].y()), hint);
    if (dt.number_of_vertices() == before) {
      ++out.merged;
      continue;
    }
    v->info() = static_cast<std::uint32_t>(i);
    hint = v->face();
  }
  if (dt.dimension() < 2) return out;
  for (auto f = dt.finite_faces_begin(); f != dt.finite_faces_end(); ++f)
    out.faces.push_back(Tri{f->vertex(0)->info(), f->vertex(1)->info(), f->vertex(2)->info()});
  return out;
}

// Splits bow-tie vertices: the faces around a vertex fall into fans (faces
// connected through an edge at that vertex); every fan but the one with the
// lowest face index moves to a new copy of the vertex.
std::size_t split_bow_ties(std::vector<Tri>& faces, std::size_t vertex_count, std::vector<std::uint32_t>& sources,
                           bool split) {
  std::vector<std::uint32_t> start(vertex_count + 1, 0);
  for (const Tri& f : faces)
    for (const auto v : f) ++start[v + 1];
  for (std::size_t v = 0; v < vertex_count; ++v) start[v + 1] += start[v];
  std::vector<std::uint32_t> incident(start.back());
  {
    std::vector<std::uint32_t> fill(start.begin(), start.end() - 1);
    for (std::size_t fi = 0; fi < faces.size(); ++fi)
      for (const auto v : faces[fi]) incident[fill[v]++] = static_cast<std::uint32_t>(fi);
  }
  std::size_t bow_ties = 0;
  std::vector<std::uint32_t> parent;
  std::vector<std::pair<std::uint32_t, std::uint32_t>> spoke;  // (other vertex, local face)
  const auto next_id = [&]() { return static_cast<std::uint32_t>(vertex_count + sources.size()); };
  for (std::size_t v = 0; v < vertex_count; ++v) {
    const std::uint32_t b = start[v], e = start[v + 1];
    const std::uint32_t m = e - b;
    if (m < 2) continue;
    parent.resize(m);
    std::iota(parent.begin(), parent.end(), 0u);
    const auto root = [&](std::uint32_t x) {
      while (parent[x] != x) x = parent[x] = parent[parent[x]];
      return x;
    };
    spoke.clear();
    for (std::uint32_t j = 0; j < m; ++j) {
      const Tri& f = faces[incident[b + j]];
      for (const auto w : f)
        if (w != v) spoke.emplace_back(w, j);
    }
    std::sort(spoke.begin(), spoke.end());
    for (std::size_t j = 1; j < spoke.size(); ++j)
      if (spoke[j].first == spoke[j - 1].first) {
        const auto ra = root(spoke[j].second), rb = root(spoke[j - 1].second);
        if (ra != rb) parent[std::max(ra, rb)] = std::min(ra, rb);
      }
    // Fans in order of their lowest local face (incident faces are ascending).
    std::vector<std::uint32_t> fan_vertex(m, kNoId);
    bool found = false;
    for (std::uint32_t j = 0; j < m; ++j) {
      const auto r = root(j);
      if (r == 0) continue;  // the first fan keeps v
      found = true;
      if (!split) break;
      if (fan_vertex[r] == kNoId) {
        fan_vertex[r] = next_id();
        sources.push_back(static_cast<std::uint32_t>(v));
      }
      for (auto& c : faces[incident[b + j]])
        if (c == v) c = fan_vertex[r];
    }
    bow_ties += found;
  }
  return bow_ties;
}

// 3D aspect ratio of a face: longest edge / shortest altitude (infinite when
// degenerate).
double aspect_of(std::span<const Eigen::Vector3d> rel, const Tri& f) {
  const Eigen::Vector3d& a = rel[f[0]];
  const Eigen::Vector3d& b = rel[f[1]];
  const Eigen::Vector3d& c = rel[f[2]];
  const double longest_sq = std::max({(b - a).squaredNorm(), (c - b).squaredNorm(), (a - c).squaredNorm()});
  const double twice_area = (b - a).cross(c - a).norm();
  return twice_area > 0.0 ? longest_sq / twice_area : std::numeric_limits<double>::infinity();
}

// Orientation of three centres in the domain: the sign of det[p, q, r] of
// the centres relative to the sensor (spherical: their directions), or of
// (x, y, 1) (xy). Exact (CGAL's orientation predicate).
int domain_orientation(std::span<const Eigen::Vector3d> rel, Projection projection, std::uint32_t a, std::uint32_t b,
                       std::uint32_t c) {
  const auto pt = [&](std::uint32_t i) {
    return projection == Projection::Xy ? K::Point_3(rel[i].x(), rel[i].y(), 1.0)
                                        : K::Point_3(rel[i].x(), rel[i].y(), rel[i].z());
  };
  return static_cast<int>(CGAL::orientation(K::Point_3(0, 0, 0), pt(a), pt(b), pt(c)));
}

// Lawson-style flips for 3D face shape over the triangulation's faces (all
// consistently oriented): where the worse of two faces sharing an edge is
// above `limit`, the pair is replaced by the other diagonal's pair when that
// lowers the worse aspect ratio and the quadrilateral is strictly convex in
// the domain, so the faces remain a triangulation of the same centres.
// Passes in face order until nothing flips (at most 8); a face flipped in a
// pass is not looked at again in it. The edge map is only looked up, never
// iterated: deterministic.
std::size_t flip_for_aspect(std::vector<Tri>& faces, std::span<const Eigen::Vector3d> rel, Projection projection,
                            double limit, double max_edge_sq) {
  if (!std::isfinite(limit)) return 0;
  std::size_t flips = 0;
  const auto key = [](std::uint32_t a, std::uint32_t b) { return (std::uint64_t(a) << 32) | b; };
  std::unordered_map<std::uint64_t, std::uint32_t> face_of_edge;  // directed edge -> its face
  face_of_edge.reserve(faces.size() * 3);
  for (std::size_t fi = 0; fi < faces.size(); ++fi)
    for (int e = 0; e < 3; ++e) face_of_edge[key(faces[fi][e], faces[fi][(e + 1) % 3])] = static_cast<std::uint32_t>(fi);
  const auto face_of = [&](std::uint32_t a, std::uint32_t b) -> std::uint32_t {
    const auto it = face_of_edge.find(key(a, b));
    return it == face_of_edge.end() ? kNoId : it->second;
  };
  std::vector<double> aspect(faces.size());
  for (std::size_t fi = 0; fi < faces.size(); ++fi) aspect[fi] = aspect_of(rel, faces[fi]);
  std::vector<std::uint8_t> touched;
  for (int pass = 0; pass < 8; ++pass) {
    touched.assign(faces.size(), 0);
    std::size_t flipped = 0;
    for (std::size_t fi = 0; fi < faces.size(); ++fi) {
      if (touched[fi] || !(aspect[fi] > limit)) continue;
      // The edge to flip: the face's longest.
      const Tri f = faces[fi];
      int longest = 0;
      double best = -1.0;
      for (int e = 0; e < 3; ++e) {
        const double l = (rel[f[(e + 1) % 3]] - rel[f[e]]).squaredNorm();
        if (l > best) best = l, longest = e;
      }
      const std::uint32_t a = f[longest], b = f[(longest + 1) % 3], c = f[(longest + 2) % 3];
      const std::uint32_t gi = face_of(b, a);
      if (gi == kNoId || touched[gi]) continue;
      const Tri g = faces[gi];
      std::uint32_t d = kNoId;
      for (const auto v : g)
        if (v != a && v != b) d = v;
      if (d == kNoId || d == c) continue;
      if ((rel[c] - rel[d]).squaredNorm() > max_edge_sq) continue;  // the new edge could never be kept
      if (face_of(c, d) != kNoId || face_of(d, c) != kNoId) continue;  // already an edge elsewhere
      const Tri n1{a, d, c}, n2{d, b, c};
      const double q1 = aspect_of(rel, n1), q2 = aspect_of(rel, n2);
      if (!(std::max(q1, q2) < std::max(aspect[fi], aspect[gi]))) continue;
      const int s = domain_orientation(rel, projection, a, b, c);
      if (s == 0 || domain_orientation(rel, projection, a, d, c) != s || domain_orientation(rel, projection, d, b, c) != s)
        continue;  // not strictly convex in the domain
      face_of_edge.erase(key(a, b));
      face_of_edge.erase(key(b, a));
      face_of_edge[key(a, d)] = static_cast<std::uint32_t>(fi);
      face_of_edge[key(d, c)] = static_cast<std::uint32_t>(fi);
      face_of_edge[key(c, a)] = static_cast<std::uint32_t>(fi);
      face_of_edge[key(d, b)] = gi;
      face_of_edge[key(b, c)] = gi;
      face_of_edge[key(c, d)] = gi;
      faces[fi] = n1;
      faces[gi] = n2;
      aspect[fi] = q1;
      aspect[gi] = q2;
      touched[fi] = touched[gi] = 1;
      ++flipped;
    }
    flips += flipped;
    if (flipped == 0) break;
  }
  if (flips > 0) {
    for (Tri& f : faces) std::rotate(f.begin(), std::min_element(f.begin(), f.end()), f.end());
    std::sort(faces.begin(), faces.end());
  }
  return flips;
}

}  // namespace

Projection parse_projection(std::string_view name) {
  if (name == "spherical") return Projection::Spherical;
  if (name == "xy") return Projection::Xy;
  throw InvalidArgument("unknown projection '" + std::string(name) + "' (expected spherical or xy)");
}

std::string_view to_string(Projection projection) {
  return projection == Projection::Xy ? "xy" : "spherical";
}

void SurfaceParams::validate() const {
  if (!(max_edge > 0.0) || !std::isfinite(max_edge))
    throw InvalidArgument("max edge must be finite and > 0, got " + detail::format_number(max_edge, 10));
  if (!(max_normal_deviation_deg >= 0.0 && max_normal_deviation_deg <= 180.0))
    throw InvalidArgument("max normal deviation must be in [0, 180] degrees, got " +
        detail::format_number(max_normal_deviation_deg, 10));
  if (!(plane_tolerance >= 0.0) || !std::isfinite(plane_tolerance))
    throw InvalidArgument("plane tolerance must be finite and >= 0, got " + detail::format_number(plane_tolerance, 10));
  if (!(plane_slope_deg >= 0.0 && plane_slope_deg <= 90.0))
    throw InvalidArgument("plane slope must be in [0, 90] degrees, got " + detail::format_number(plane_slope_deg, 10));
  if (!(scan_line_gap_deg >= 0.0 && scan_line_gap_deg <= 90.0))
    throw InvalidArgument("scan line gap must be in [0, 90] degrees, got " + detail::format_number(scan_line_gap_deg, 10));
  if (!(flip_aspect_ratio >= 1.0))
    throw InvalidArgument("flip aspect ratio must be >= 1, got " + detail::format_number(flip_aspect_ratio, 10));
  if (!(max_aspect_ratio >= 1.0))
    throw InvalidArgument("max aspect ratio must be >= 1, got " + detail::format_number(max_aspect_ratio, 10));
  if (projection != Projection::Spherical && projection != Projection::Xy)
    throw InvalidArgument("unknown projection " + std::to_string(static_cast<int>(projection)));
}

std::string DualTriangulation::counts_json() const {
  return detail::json_text({{"delaunay_faces", delaunay_faces},
                            {"rejected_not_adjacent", rejected_not_adjacent},
                            {"rejected_long_edge", rejected_long_edge},
                            {"rejected_degenerate", rejected_degenerate},
                            {"rejected_normal", rejected_normal},
                            {"rejected_aspect", rejected_aspect},
                            {"flips", flips},
                            {"plane_edges", plane_edges},
                            {"merged_centres", merged_centres},
                            {"centres_at_sensor", centres_at_sensor}});
}

std::string SurfaceParams::to_json() const {
  return detail::json_text({
      {"projection", std::string(to_string(projection))}, {"max_edge", max_edge},
      {"split_nonmanifold_vertices", split_nonmanifold_vertices},
      {"max_normal_deviation_deg", max_normal_deviation_deg}, {"plane_tolerance", plane_tolerance},
      {"plane_slope_deg", plane_slope_deg}, {"scan_line_gap_deg", scan_line_gap_deg},
      {"flip_aspect_ratio", detail::json_extended(flip_aspect_ratio)},
      {"max_aspect_ratio", detail::json_extended(max_aspect_ratio)}});
}

DualTriangulation triangulate_dual(std::span<const Eigen::Vector3d> centres, const SupervoxelAdjacency& adjacency,
                                   const Eigen::Vector3d& sensor, const SurfaceParams& params,
                                   std::span<const Eigen::Vector3f> normals,
                                   std::span<const std::uint8_t> surface_normal) {
  params.validate();
  if (!sensor.allFinite()) throw InvalidArgument("triangulate_dual: sensor position must be finite");
  const std::size_t n = centres.size();
  if (n > 0 && adjacency.offsets.size() != n + 1)
    throw InvalidArgument("triangulate_dual: adjacency for " +
                          std::to_string(adjacency.offsets.empty() ? 0 : adjacency.offsets.size() - 1) +
                          " supervoxels, " + std::to_string(n) + " centres");
  if (n >= kNoId) throw InvalidArgument("triangulate_dual: too many centres");
  if (!normals.empty() && normals.size() != n)
    throw InvalidArgument("triangulate_dual: " + std::to_string(normals.size()) + " normals for " +
        std::to_string(n) +
                          " centres");
  if (!surface_normal.empty() && surface_normal.size() != n)
    throw InvalidArgument("triangulate_dual: " + std::to_string(surface_normal.size()) + " surface flags for " +
                          std::to_string(n) + " centres");
  const auto judged = [&](std::uint32_t i) { return surface_normal.empty() || surface_normal[i] != 0; };
  const bool normal_test = !normals.empty() && params.max_normal_deviation_deg < 180.0;
  const double min_cos = std::cos(params.max_normal_deviation_deg * 3.14159265358979323846 / 180.0);
  DualTriangulation out;
  std::vector<Eigen::Vector3d> rel(n);
  for (std::size_t i = 0; i < n; ++i) {
    if (!centres[i].allFinite()) throw InvalidArgument("triangulate_dual: centre " + std::to_string(i) +
        " is not finite");
    rel[i] = centres[i] - sensor;
  }
  if (n < 3) return out;

  Candidates cand = params.projection == Projection::Spherical ? sphere_faces(rel) : plane_faces(rel);
  // Canonical order: each face starts at its smallest id (same orientation),
  // faces sorted by their ids.
  for (Tri& f : cand.faces) std::rotate(f.begin(), std::min_element(f.begin(), f.end()), f.end());
  std::sort(cand.faces.begin(), cand.faces.end());
  out.delaunay_faces = cand.faces.size();
  out.merged_centres = cand.merged;
  out.centres_at_sensor = cand.at_sensor;

  const double max_sq = params.max_edge * params.max_edge;
  out.flips = flip_for_aspect(cand.faces, rel, params.projection, params.flip_aspect_ratio, max_sq);
  const bool plane_test = !normals.empty() && params.plane_tolerance > 0.0;
  const double plane_sin = std::sin(params.plane_slope_deg * 3.14159265358979323846 / 180.0);
  // Two scan-line supervoxels on neighbouring rings: their directions from
  // the sensor differ in elevation by at most scan_line_gap_deg (the gap
  // between rings grows with range on the ground, their angle does not).
  const double max_gap = params.scan_line_gap_deg * 3.14159265358979323846 / 180.0;
  const auto elevation = [&](std::uint32_t i) { return std::atan2(rel[i].z(), rel[i].head<2>().norm()); };
  // Only where the corners are known to be scan lines (surface flags given,
  // neither has a measured normal).
  const auto next_scan_line = [&](std::uint32_t a, std::uint32_t b) {
    return max_gap > 0.0 && !surface_normal.empty() && !judged(a) && !judged(b) &&
           std::abs(elevation(a) - elevation(b)) <= max_gap;
  };
  // How a pair is linked in the adjacency: touching voxels, within the
  // reliable distance, or not at all.
  constexpr int kTouching = 0, kReliable = 1, kNotAdjacent = 2;
  const auto pair_link = [&](std::uint32_t a, std::uint32_t b) {
    if (a + 1 >= adjacency.offsets.size()) return kNotAdjacent;
    const auto nb = adjacency.of(a);
    const auto it = std::lower_bound(nb.begin(), nb.end(), b);
    if (it == nb.end() || *it != b) return kNotAdjacent;
    return adjacency.touching[adjacency.offsets[a] + static_cast<std::size_t>(it - nb.begin())] ? kTouching : kReliable;
  };
  // A pair that is not adjacent is still an edge where both centres lie on
  // the other's tangent plane.
  const auto on_planes = [&](std::uint32_t a, std::uint32_t b) {
    const Eigen::Vector3d d = rel[b] - rel[a];
    const bool ja = judged(a), jb = judged(b);
    if (!ja && !jb) return false;  // no surface to agree with
    const double tol = params.plane_tolerance + d.norm() * plane_sin;
    return (!ja || std::abs(d.dot(normals[a].cast<double>())) <= tol) &&
           (!jb || std::abs(d.dot(normals[b].cast<double>())) <= tol);
  };
  std::vector<Tri> kept;
  for (const Tri& f : cand.faces) {
    bool adjacent = true, short_edges = true;
    std::size_t by_plane = 0;
    for (int e = 0; e < 3; ++e) {
      const std::uint32_t a = f[e], b = f[(e + 1) % 3];
      const int link = pair_link(a, b);
      if (link != kTouching) {
        // Not touching: where a corner has a measured normal, the planes
        // decide (a depth jump runs along a normal); between two scan lines
        // the reliable distance does.
        if (plane_test && (judged(a) || judged(b))) {
          if (on_planes(a, b))
            by_plane += link == kNotAdjacent;
          else
            adjacent = false;
        } else if (link == kNotAdjacent && !next_scan_line(a, b)) {
          adjacent = false;
        }
      }
      if ((rel[a] - rel[b]).squaredNorm() > max_sq) short_edges = false;
    }
    if (!adjacent) {
      ++out.rejected_not_adjacent;
      continue;
    }
    if (!short_edges) {
      ++out.rejected_long_edge;
      continue;
    }
    const K::Point_3 p0(rel[f[0]].x(), rel[f[0]].y(), rel[f[0]].z());
    const K::Point_3 p1(rel[f[1]].x(), rel[f[1]].y(), rel[f[1]].z());
    const K::Point_3 p2(rel[f[2]].x(), rel[f[2]].y(), rel[f[2]].z());
    // Exactly collinear, or so nearly that the height over the longest edge
    // is below kSliver x its length: such a face only shows rounding (e.g.
    // three centres of a straight line of points) and would be a sliver once
    // the corners are moved back by the recentring offset.
    const Eigen::Vector3d e01 = rel[f[1]] - rel[f[0]], e02 = rel[f[2]] - rel[f[0]], e12 = rel[f[2]] - rel[f[1]];
    const double longest_sq = std::max({e01.squaredNorm(), e02.squaredNorm(), e12.squaredNorm()});
    if (CGAL::collinear(p0, p1, p2) || e01.cross(e02).norm() <= kSliver * longest_sq) {
      ++out.rejected_degenerate;
      continue;
    }
    if (normal_test) {
      // Orientation-free: corners' normals face the sensor, the face normal
      // is compared up to sign.
      const Eigen::Vector3d fn = (rel[f[1]] - rel[f[0]]).cross(rel[f[2]] - rel[f[0]]).normalized();
      bool ok = fn.allFinite();
      for (int c = 0; c < 3 && ok; ++c)
        ok = !judged(f[c]) || std::abs(fn.dot(normals[f[c]].cast<double>())) >= min_cos;
      if (!ok) {
        ++out.rejected_normal;
        continue;
      }
    }
    if (aspect_of(rel, f) > params.max_aspect_ratio) {
      ++out.rejected_aspect;
      continue;
    }
    out.plane_edges += by_plane;
    kept.push_back(f);
  }

  // One orientation for all faces (they come consistently oriented from the
  // triangulation): the one most faces agree with, seen from the sensor.
  // Spherical faces all agree (their plane never passes through the sensor).
  std::size_t towards = 0;
  for (const Tri& f : kept) {
    const Eigen::Vector3d nrm = (rel[f[1]] - rel[f[0]]).cross(rel[f[2]] - rel[f[0]]);
    const Eigen::Vector3d mid = (rel[f[0]] + rel[f[1]] + rel[f[2]]) / 3.0;
    towards += nrm.dot(-mid) > 0.0;
  }
  if (2 * towards < kept.size())
    for (Tri& f : kept) std::swap(f[1], f[2]);

  out.nonmanifold_vertices = split_bow_ties(kept, n, out.split_sources, params.split_nonmanifold_vertices);
  out.faces = std::move(kept);
  return out;
}

}  // namespace svkit
