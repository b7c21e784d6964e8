// Dual Delaunay mesh: domains, the adjacency and max_edge filters,
// orientation towards the sensor, manifoldness (bow ties split), duplicate
// and degenerate inputs.
#include "svkit/surface.h"

#include <algorithm>
#include <cmath>
#include <numbers>

#include <Eigen/Geometry>
#include <gtest/gtest.h>

#include "svkit/error.h"
#include "svkit/topology.h"

namespace svkit {
namespace {

using Tri = std::array<std::uint32_t, 3>;
const Eigen::Vector3d kOrigin = Eigen::Vector3d::Zero();  // the sensor

// Every pair closer than `r` is adjacent (touching).
SupervoxelAdjacency all_within(std::span<const Eigen::Vector3d> c, double r) {
  SupervoxelAdjacency adj;
  adj.offsets.assign(c.size() + 1, 0);
  for (std::size_t a = 0; a < c.size(); ++a) {
    for (std::size_t b = 0; b < c.size(); ++b)
      if (a != b && (c[a] - c[b]).norm() < r) {
        adj.neighbors.push_back(static_cast<std::uint32_t>(b));
        adj.touching.push_back(1);
      }
    adj.offsets[a + 1] = static_cast<std::uint32_t>(adj.neighbors.size());
  }
  return adj;
}

TriangleMesh as_mesh(std::span<const Eigen::Vector3d> c, const DualTriangulation& t) {
  TriangleMesh m;
  m.vertices.assign(c.begin(), c.end());
  for (const auto s : t.split_sources) m.vertices.push_back(c[s]);
  m.faces = t.faces;
  return m;
}

// Ground grid below a sensor at the origin, rows at x = 3 .. , jittered.
std::vector<Eigen::Vector3d> ground(int nx, int ny, double step) {
  std::vector<Eigen::Vector3d> c;
  for (int j = 0; j < ny; ++j)
    for (int i = 0; i < nx; ++i)
      c.emplace_back(3.0 + i * step + 0.013 * std::sin(7.0 * i + 3.0 * j), (j - ny / 2) * step + 0.011 * std::cos(5.0 * i + j),
                     -1.8);
  return c;
}

void expect_faces_face_sensor(std::span<const Eigen::Vector3d> c, const DualTriangulation& t,
                              const Eigen::Vector3d& sensor) {
  for (const Tri& f : t.faces) {
    const auto p = [&](std::uint32_t v) { return v < c.size() ? c[v] : c[t.split_sources[v - c.size()]]; };
    const Eigen::Vector3d n = (p(f[1]) - p(f[0])).cross(p(f[2]) - p(f[0]));
    EXPECT_GT(n.dot(sensor - (p(f[0]) + p(f[1]) + p(f[2])) / 3.0), 0.0);
  }
}

// A wall grid facing the sensor (x = 6), jittered: nearly isotropic in the
// directions from the sensor, like the ground grid in x, y.
std::vector<Eigen::Vector3d> wall(int ny, int nz, double step) {
  std::vector<Eigen::Vector3d> c;
  for (int k = 0; k < nz; ++k)
    for (int j = 0; j < ny; ++j)
      c.emplace_back(6.0 + 0.01 * std::sin(3.0 * j + k), (j - ny / 2) * step + 0.011 * std::cos(5.0 * j + k),
                     (k - nz / 2) * step + 0.012 * std::sin(2.0 * j + 3.0 * k));
  return c;
}

std::uint32_t source(std::span<const Eigen::Vector3d> c, const DualTriangulation& t, std::uint32_t v) {
  return v < c.size() ? v : t.split_sources[v - c.size()];
}

TEST(Surface, GridsAreCleanOrientedSheets) {
  // Ground in x, y and a wall in the spherical domain: a disk each, two
  // triangles per grid cell, all facing the sensor.
  const auto g = ground(10, 12, 0.5);
  const auto w = wall(10, 12, 0.5);
  for (const Projection proj : {Projection::Spherical, Projection::Xy}) {
    const auto& c = proj == Projection::Xy ? g : w;
    SurfaceParams p;
    p.projection = proj;
    const DualTriangulation t = triangulate_dual(c, all_within(c, 0.75), kOrigin, p);
    const MeshTopology topo = mesh_topology(as_mesh(c, t));
    EXPECT_TRUE(topo.is_clean_manifold()) << to_string(proj);
    EXPECT_EQ(topo.connected_components, 1u) << to_string(proj);
    EXPECT_EQ(topo.boundary_loops, 1u) << to_string(proj);
    EXPECT_EQ(topo.euler_characteristic, 1) << "a disk";
    EXPECT_EQ(t.faces.size(), 2u * 9u * 11u) << "two triangles per grid cell";
    expect_faces_face_sensor(c, t, Eigen::Vector3d::Zero());
  }
  // The ground seen from the sensor is foreshortened (scan lines are closer
  // in elevation than neighbours in azimuth), so the spherical Delaunay
  // triangulation has edges that skip a row; they are not adjacent pairs and
  // are rejected. What is kept is still clean and faces the sensor.
  const DualTriangulation sg = triangulate_dual(g, all_within(g, 0.75), kOrigin);
  EXPECT_GT(sg.rejected_not_adjacent, 0u);
  EXPECT_TRUE(mesh_topology(as_mesh(g, sg)).is_clean_manifold());
  expect_faces_face_sensor(g, sg, Eigen::Vector3d::Zero());
}

TEST(Surface, OnlyAdjacentPairsAndShortEdges) {
  const auto c = wall(8, 8, 0.5);
  SupervoxelAdjacency adj = all_within(c, 0.75);
  // Remove the pair (9, 10) both ways.
  SupervoxelAdjacency cut;
  cut.offsets.assign(c.size() + 1, 0);
  for (std::uint32_t a = 0; a < c.size(); ++a) {
    for (const auto b : adj.of(a))
      if (!((a == 9 && b == 10) || (a == 10 && b == 9))) {
        cut.neighbors.push_back(b);
        cut.touching.push_back(1);
      }
    cut.offsets[a + 1] = static_cast<std::uint32_t>(cut.neighbors.size());
  }
  const DualTriangulation t = triangulate_dual(c, cut, kOrigin);
  EXPECT_GT(t.rejected_not_adjacent, 0u);
  for (const Tri& f : t.faces)
    for (int e = 0; e < 3; ++e) {
      const std::uint32_t a = source(c, t, f[e]), b = source(c, t, f[(e + 1) % 3]);
      EXPECT_TRUE(cut.contains(a, b));
      EXPECT_FALSE((a == 9 && b == 10) || (a == 10 && b == 9));
    }
  SurfaceParams shortp;
  shortp.max_edge = 0.6;  // diagonals (0.71 m) are too long
  const DualTriangulation s = triangulate_dual(c, adj, kOrigin, shortp);
  EXPECT_GT(s.rejected_long_edge, 0u);
  for (const Tri& f : s.faces)
    for (int e = 0; e < 3; ++e) EXPECT_LE((c[source(c, s, f[e])] - c[source(c, s, f[(e + 1) % 3])]).norm(), 0.6);
}

TEST(Surface, SphericalDomainHasNoSeamAndMeshesWalls) {
  // A ring of ground points all around the sensor (azimuth wraps at +-180)
  // and a wall in front of it: the spherical domain meshes both, the
  // ground-plane domain cannot mesh the wall (it projects to a line).
  std::vector<Eigen::Vector3d> c;
  for (int ring = 0; ring < 4; ++ring)
    for (int k = 0; k < 72; ++k) {
      const double a = 2.0 * std::numbers::pi * (k + 0.3 * ring) / 72.0;
      const double r = 4.0 + 0.4 * ring;
      c.emplace_back(r * std::cos(a), r * std::sin(a), -1.8);
    }
  const std::size_t wall_begin = c.size();
  for (int i = 0; i < 8; ++i)
    for (int j = 0; j < 6; ++j) c.emplace_back(10.0, -2.0 + 0.5 * i + 0.02 * j, -1.0 + 0.5 * j);
  const SupervoxelAdjacency adj = all_within(c, 0.8);
  const DualTriangulation sph = triangulate_dual(c, adj, kOrigin);
  std::size_t seam = 0, wall = 0;
  for (const Tri& f : sph.faces) {
    bool w = true, behind = true;
    for (const auto v : f) {
      w &= v >= wall_begin;
      behind &= c[v].x() < 0.0 && std::abs(c[v].y()) < 0.6;
    }
    wall += w;
    seam += behind;
  }
  EXPECT_GT(seam, 0u) << "faces across azimuth 180";
  EXPECT_EQ(wall, 2u * 7u * 5u);
  EXPECT_TRUE(mesh_topology(as_mesh(c, sph)).is_clean_manifold());
  expect_faces_face_sensor(c, sph, Eigen::Vector3d::Zero());
  SurfaceParams xy;
  xy.projection = Projection::Xy;
  const DualTriangulation flat = triangulate_dual(c, adj, kOrigin, xy);
  for (const Tri& f : flat.faces) EXPECT_FALSE(f[0] >= wall_begin && f[1] >= wall_begin && f[2] >= wall_begin);
}

TEST(Surface, BowTieVerticesAreSplit) {
  // Two triangles that share only vertex 0: with only their own edges
  // adjacent, the rest of the triangulation is rejected, leaving a bow tie.
  const std::vector<Eigen::Vector3d> c = {{5, 0, -1.8}, {5.8, 0.5, -1.8}, {5.8, -0.5, -1.8},
                                          {4.2, 0.5, -1.8}, {4.2, -0.5, -1.8}};
  SupervoxelAdjacency adj;
  const std::vector<std::vector<std::uint32_t>> nb = {{1, 2, 3, 4}, {0, 2}, {0, 1}, {0, 4}, {0, 3}};
  adj.offsets = {0};
  for (const auto& n : nb) {
    for (const auto b : n) {
      adj.neighbors.push_back(b);
      adj.touching.push_back(1);
    }
    adj.offsets.push_back(static_cast<std::uint32_t>(adj.neighbors.size()));
  }
  const DualTriangulation t = triangulate_dual(c, adj, kOrigin);
  ASSERT_EQ(t.faces.size(), 2u);
  EXPECT_EQ(t.nonmanifold_vertices, 1u);
  ASSERT_EQ(t.split_sources.size(), 1u);
  EXPECT_EQ(t.split_sources[0], 0u);
  const MeshTopology topo = mesh_topology(as_mesh(c, t));
  EXPECT_EQ(topo.nonmanifold_vertices, 0u);
  EXPECT_TRUE(topo.is_clean_manifold());
  SurfaceParams keep;
  keep.split_nonmanifold_vertices = false;
  const DualTriangulation k = triangulate_dual(c, adj, kOrigin, keep);
  EXPECT_EQ(k.nonmanifold_vertices, 1u);
  EXPECT_TRUE(k.split_sources.empty());
  EXPECT_EQ(mesh_topology(as_mesh(c, k)).nonmanifold_vertices, 1u);
}

TEST(Surface, DuplicatesDegenerateAndTinyInputs) {
  auto c = ground(5, 5, 0.5);
  c.push_back(c[7]);                      // the same centre twice
  c.push_back(c[3] * 2.0);                // the same direction from the sensor, farther
  c.push_back(Eigen::Vector3d::Zero());   // at the sensor
  const SupervoxelAdjacency adj = all_within(c, 0.75);
  const DualTriangulation t = triangulate_dual(c, adj, kOrigin);
  EXPECT_EQ(t.merged_centres, 2u);
  EXPECT_EQ(t.centres_at_sensor, 1u);
  for (const Tri& f : t.faces)
    for (const auto v : f) EXPECT_LT(v, 25u) << "merged centres get no face";
  EXPECT_TRUE(mesh_topology(as_mesh(c, t)).is_clean_manifold());

  // Collinear, and coplanar through the sensor (a vertical plane seen edge-on
  // in both domains): no face, no crash.
  std::vector<Eigen::Vector3d> line, vertical;
  for (int i = 0; i < 20; ++i) line.emplace_back(2.0 + 0.3 * i, 1.0 + 0.15 * i, -1.0);
  for (int i = 0; i < 5; ++i)
    for (int j = 0; j < 5; ++j) vertical.emplace_back(3.0 + 0.4 * i, 0.0, -1.0 + 0.4 * j);
  for (const Projection proj : {Projection::Spherical, Projection::Xy}) {
    SurfaceParams p;
    p.projection = proj;
    EXPECT_TRUE(triangulate_dual(line, all_within(line, 1.0), kOrigin, p).faces.empty());
    if (proj == Projection::Xy) {
      EXPECT_TRUE(triangulate_dual(vertical, all_within(vertical, 1.0), kOrigin, p).faces.empty());
    }
  }
  SurfaceParams sph;
  EXPECT_TRUE(triangulate_dual(vertical, all_within(vertical, 1.0), kOrigin, sph).faces.empty())
      << "a plane through the sensor is one great circle";
  EXPECT_TRUE(triangulate_dual({}, SupervoxelAdjacency{}, kOrigin).faces.empty());
  const std::vector<Eigen::Vector3d> two = {{1, 0, 0}, {0, 1, 0}};
  EXPECT_TRUE(triangulate_dual(two, all_within(two, 5.0), kOrigin).faces.empty());
}

TEST(Surface, LargeOffsetGivesTheSameFaces) {
  const auto c = ground(9, 9, 0.5);
  const SupervoxelAdjacency adj = all_within(c, 0.75);
  const Eigen::Vector3d t(7.0e5, 5.3e6, 120.0);
  std::vector<Eigen::Vector3d> far;
  for (const auto& p : c) far.push_back(p + t);
  for (const Projection proj : {Projection::Spherical, Projection::Xy}) {
    SurfaceParams p;
    p.projection = proj;
    EXPECT_EQ(triangulate_dual(c, adj, kOrigin, p).faces, triangulate_dual(far, adj, t, p).faces) << to_string(proj);
  }
}

TEST(Surface, CornerCuttingFacesAreDropped) {
  // Ground meets a wall: faces spanning both tilt away from every corner's
  // normal and are dropped when normals are given.
  std::vector<Eigen::Vector3d> c;
  std::vector<Eigen::Vector3f> n;
  for (int i = 0; i < 4; ++i)
    for (int j = 0; j < 6; ++j) {
      c.emplace_back(3.0 + 0.5 * i, -1.5 + 0.5 * j + 0.01 * i, -1.8);
      n.emplace_back(0, 0, 1);
    }
  for (int k = 1; k < 4; ++k)
    for (int j = 0; j < 6; ++j) {
      c.emplace_back(4.6, -1.5 + 0.5 * j + 0.013 * k, -1.8 + 0.5 * k);
      n.emplace_back(-1, 0, 0);
    }
  const SupervoxelAdjacency adj = all_within(c, 0.8);
  SurfaceParams p;
  p.max_normal_deviation_deg = 180.0;
  const DualTriangulation all = triangulate_dual(c, adj, kOrigin, p, n);
  p.max_normal_deviation_deg = 60.0;
  const DualTriangulation kept = triangulate_dual(c, adj, kOrigin, p, n);
  EXPECT_GT(kept.rejected_normal, 0u);
  EXPECT_EQ(kept.faces.size() + kept.rejected_normal, all.faces.size());
  for (const Tri& f : kept.faces) {
    const Eigen::Vector3d fn = (c[f[1]] - c[f[0]]).cross(c[f[2]] - c[f[0]]).normalized();
    for (const auto v : f) EXPECT_GE(std::abs(fn.dot(n[v].cast<double>())), std::cos(60.0 * std::numbers::pi / 180.0));
  }
}

TEST(Surface, BadInputThrows) {
  SurfaceParams p;
  p.max_edge = 0.0;
  EXPECT_THROW(p.validate(), InvalidArgument);
  p = {};
  p.max_normal_deviation_deg = -1.0;
  EXPECT_THROW(p.validate(), InvalidArgument);
  EXPECT_THROW((void)parse_projection("cylindrical"), InvalidArgument);
  EXPECT_EQ(parse_projection("xy"), Projection::Xy);
  const auto c = ground(3, 3, 0.5);
  EXPECT_THROW((void)triangulate_dual(c, SupervoxelAdjacency{}, kOrigin), InvalidArgument) << "adjacency of another size";
  auto bad = c;
  bad[4].x() = std::nan("");
  EXPECT_THROW((void)triangulate_dual(bad, all_within(c, 1.0), kOrigin), InvalidArgument);
  EXPECT_THROW((void)triangulate_dual(c, all_within(c, 1.0), Eigen::Vector3d(0, std::nan(""), 0)), InvalidArgument)
      << "NaN sensor";
  const std::vector<Eigen::Vector3f> few(2, Eigen::Vector3f::UnitZ());
  EXPECT_THROW((void)triangulate_dual(c, all_within(c, 1.0), kOrigin, {}, few), InvalidArgument);
}

}  // namespace
}  // namespace svkit
