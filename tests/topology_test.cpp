// Mesh topology figures against meshes whose answers are known mathematically.
#include "svkit/topology.h"

#include <cmath>
#include <fstream>
#include <numbers>

#include <gtest/gtest.h>

#include "svkit/error.h"
#include "svkit/io.h"
#include "test_support.h"

namespace svkit {
namespace {

using Face = std::array<std::uint32_t, 3>;

TriangleMesh tetrahedron() {
  TriangleMesh m;
  m.vertices = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
  m.faces = {Face{0, 2, 1}, Face{0, 1, 3}, Face{0, 3, 2}, Face{1, 2, 3}};  // outward
  return m;
}

/// (n+1) x (m+1) vertices on the unit square, two CCW triangles per cell.
TriangleMesh grid(std::uint32_t n, std::uint32_t m) {
  TriangleMesh g;
  for (std::uint32_t j = 0; j <= m; ++j)
    for (std::uint32_t i = 0; i <= n; ++i) g.vertices.emplace_back(double(i) / n, double(j) / m, 0.0);
  const auto id = [&](std::uint32_t i, std::uint32_t j) { return j * (n + 1) + i; };
  for (std::uint32_t j = 0; j < m; ++j)
    for (std::uint32_t i = 0; i < n; ++i) {
      g.faces.push_back({id(i, j), id(i + 1, j), id(i + 1, j + 1)});
      g.faces.push_back({id(i, j), id(i + 1, j + 1), id(i, j + 1)});
    }
  return g;
}

/// n x m quads on a torus (wrapping in both directions), or on a cylinder
/// (wrapping in u only, m + 1 rings) when `torus` is false.
TriangleMesh wrapped(std::uint32_t n, std::uint32_t m, bool torus) {
  TriangleMesh g;
  const std::uint32_t rings = torus ? m : m + 1;
  for (std::uint32_t j = 0; j < rings; ++j)
    for (std::uint32_t i = 0; i < n; ++i) {
      const double u = 2 * std::numbers::pi * i / n, v = 2 * std::numbers::pi * j / m;
      if (torus) {
        g.vertices.emplace_back((2 + std::cos(v)) * std::cos(u), (2 + std::cos(v)) * std::sin(u), std::sin(v));
      } else {
        g.vertices.emplace_back(std::cos(u), std::sin(u), double(j) / m);
      }
    }
  const auto id = [&](std::uint32_t i, std::uint32_t j) { return (j % rings) * n + (i % n); };
  for (std::uint32_t j = 0; j < m; ++j)
    for (std::uint32_t i = 0; i < n; ++i) {
      g.faces.push_back({id(i, j), id(i + 1, j), id(i + 1, j + 1)});
      g.faces.push_back({id(i, j), id(i + 1, j + 1), id(i, j + 1)});
    }
  return g;
}

void expect_same_topology(const MeshTopology& a, const MeshTopology& b) {
  EXPECT_EQ(a.vertices, b.vertices);
  EXPECT_EQ(a.referenced_vertices, b.referenced_vertices);
  EXPECT_EQ(a.edges, b.edges);
  EXPECT_EQ(a.faces, b.faces);
  EXPECT_EQ(a.euler_characteristic, b.euler_characteristic);
  EXPECT_EQ(a.connected_components, b.connected_components);
  EXPECT_EQ(a.boundary_edges, b.boundary_edges);
  EXPECT_EQ(a.boundary_loops, b.boundary_loops);
  EXPECT_EQ(a.nonmanifold_edges, b.nonmanifold_edges);
  EXPECT_EQ(a.nonmanifold_vertices, b.nonmanifold_vertices);
  EXPECT_EQ(a.degenerate_faces, b.degenerate_faces);
  EXPECT_EQ(a.duplicate_faces, b.duplicate_faces);
  EXPECT_EQ(a.inconsistent_edges, b.inconsistent_edges);
}

TEST(MeshTopology, TetrahedronIsAClosedSphere) {
  const auto t = mesh_topology(tetrahedron());
  EXPECT_EQ(t.vertices, 4u);
  EXPECT_EQ(t.edges, 6u);
  EXPECT_EQ(t.faces, 4u);
  EXPECT_EQ(t.euler_characteristic, 2);
  EXPECT_EQ(t.connected_components, 1u);
  EXPECT_EQ(t.boundary_edges, 0u);
  EXPECT_EQ(t.boundary_loops, 0u);
  EXPECT_TRUE(t.is_clean_manifold());
  EXPECT_DOUBLE_EQ(t.faces_per_vertex(), 1.0);
  EXPECT_DOUBLE_EQ(t.faces_per_edge(), 4.0 / 6.0);
}

TEST(MeshTopology, TorusHasEulerCharacteristicZero) {
  const auto t = mesh_topology(wrapped(12, 8, true));
  EXPECT_EQ(t.vertices, 96u);
  EXPECT_EQ(t.faces, 192u);
  EXPECT_EQ(t.edges, 288u);
  EXPECT_EQ(t.euler_characteristic, 0);
  EXPECT_EQ(t.boundary_edges, 0u);
  EXPECT_EQ(t.boundary_loops, 0u);
  EXPECT_EQ(t.connected_components, 1u);
  EXPECT_TRUE(t.is_clean_manifold());
  EXPECT_DOUBLE_EQ(t.faces_per_vertex(), 2.0);  // closed triangle mesh of genus 1: F = 2V
}

TEST(MeshTopology, GridIsADiskWithOneBoundaryLoop) {
  const auto t = mesh_topology(grid(5, 3));
  EXPECT_EQ(t.vertices, 24u);
  EXPECT_EQ(t.faces, 30u);
  EXPECT_EQ(t.euler_characteristic, 1);
  EXPECT_EQ(t.boundary_edges, 2u * (5 + 3));
  EXPECT_EQ(t.boundary_loops, 1u);
  EXPECT_EQ(t.connected_components, 1u);
  EXPECT_TRUE(t.is_clean_manifold());
}

TEST(MeshTopology, CylinderHasTwoBoundaryLoops) {
  const auto t = mesh_topology(wrapped(10, 4, false));
  EXPECT_EQ(t.euler_characteristic, 0);
  EXPECT_EQ(t.boundary_loops, 2u);
  EXPECT_EQ(t.boundary_edges, 20u);
  EXPECT_TRUE(t.is_clean_manifold());
}

TEST(MeshTopology, TwoGridsAreTwoComponents) {
  TriangleMesh a = grid(2, 2), b = grid(3, 1);
  const auto offset = static_cast<std::uint32_t>(a.vertices.size());
  for (auto p : b.vertices) a.vertices.push_back(p + Eigen::Vector3d(5, 0, 0));
  for (auto f : b.faces) a.faces.push_back({f[0] + offset, f[1] + offset, f[2] + offset});
  const auto t = mesh_topology(a);
  EXPECT_EQ(t.connected_components, 2u);
  EXPECT_EQ(t.boundary_loops, 2u);
  EXPECT_EQ(t.euler_characteristic, 2);
}

TEST(MeshTopology, TrianglesSharingOnlyAVertexMakeItNonManifold) {
  TriangleMesh m;
  m.vertices = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {-1, 0, 0}, {0, -1, 0}};
  m.faces = {Face{0, 1, 2}, Face{0, 3, 4}};
  const auto t = mesh_topology(m);
  EXPECT_EQ(t.nonmanifold_vertices, 1u);
  EXPECT_EQ(t.nonmanifold_edges, 0u);
  EXPECT_EQ(t.connected_components, 2u);  // face-connected through edges only
  EXPECT_EQ(t.boundary_loops, 2u);
  EXPECT_EQ(t.boundary_edges, 6u);
  EXPECT_FALSE(t.is_clean_manifold());
}

TEST(MeshTopology, ThreeFacesOnOneEdgeMakeItNonManifold) {
  TriangleMesh m;
  m.vertices = {{0, 0, 0}, {1, 0, 0}, {0.5, 1, 0}, {0.5, -1, 0}, {0.5, 0, 1}};
  m.faces = {Face{0, 1, 2}, Face{1, 0, 3}, Face{0, 1, 4}};
  const auto t = mesh_topology(m);
  EXPECT_EQ(t.nonmanifold_edges, 1u);
  EXPECT_EQ(t.edges, 7u);
  EXPECT_EQ(t.boundary_edges, 6u);
  EXPECT_EQ(t.connected_components, 1u);
  EXPECT_EQ(t.nonmanifold_vertices, 2u);  // the ends of the non-manifold edge
  EXPECT_FALSE(t.is_clean_manifold());
}

TEST(MeshTopology, FlippedFaceGivesInconsistentEdges) {
  TriangleMesh m = grid(4, 4);
  // Face 2 * (1 * 4 + 1) lies in the interior: all three of its edges are shared.
  auto& f = m.faces[2 * (1 * 4 + 1)];
  std::swap(f[1], f[2]);
  const auto t = mesh_topology(m);
  EXPECT_EQ(t.inconsistent_edges, 3u);
  EXPECT_EQ(t.nonmanifold_edges, 0u);
  EXPECT_EQ(t.euler_characteristic, 1);
  EXPECT_FALSE(t.is_clean_manifold());
}

TEST(MeshTopology, MoebiusStripIsNonOrientableWithOneBoundaryLoop) {
  // A strip of n quads whose ends are glued with a half twist.
  const std::uint32_t n = 10;
  TriangleMesh m;
  for (std::uint32_t i = 0; i < n; ++i) {
    const double u = 2 * std::numbers::pi * i / n;
    for (int s : {-1, 1}) {
      const double w = 0.3 * s;
      m.vertices.emplace_back((1 + w * std::cos(u / 2)) * std::cos(u), (1 + w * std::cos(u / 2)) * std::sin(u),
                              w * std::sin(u / 2));
    }
  }
  for (std::uint32_t i = 0; i < n; ++i) {
    const std::uint32_t a = 2 * i, b = 2 * i + 1;
    std::uint32_t c = 2 * (i + 1), d = 2 * (i + 1) + 1;
    if (i + 1 == n) {  // the twist swaps the two sides
      c = 1;
      d = 0;
    }
    m.faces.push_back({a, c, d});
    m.faces.push_back({a, d, b});
  }
  const auto t = mesh_topology(m);
  EXPECT_EQ(t.euler_characteristic, 0);
  EXPECT_EQ(t.boundary_loops, 1u);
  EXPECT_EQ(t.boundary_edges, 2u * n);
  EXPECT_GE(t.inconsistent_edges, 1u);
  EXPECT_EQ(t.nonmanifold_edges, 0u);
}

TEST(MeshTopology, RepeatedIndexAndCollinearCornersAreDegenerate) {
  TriangleMesh m;
  m.vertices = {{0, 0, 0}, {1, 1, 1}, {3, 3, 3}, {0, 1, 0}, {1, 1, 1}};
  m.faces = {Face{0, 1, 2},   // collinear corners
             Face{0, 0, 3},   // repeated index
             Face{0, 1, 4},   // two corners at the same position
             Face{0, 1, 3}};  // fine
  const auto t = mesh_topology(m);
  EXPECT_EQ(t.degenerate_faces, 3u);
  EXPECT_FALSE(t.is_clean_manifold());
  // The repeated-index face takes no part in edges: edges of faces 0, 2, 3.
  EXPECT_EQ(t.edges, 7u);
}

TEST(MeshTopology, NearlyCollinearCornersAreNotDegenerate) {
  // The exact predicate tells a one-ulp bend from a straight line.
  TriangleMesh m;
  const double x = 1e6;
  m.vertices = {{x, x, x}, {x + 1, x + 1, x + 1}, {x + 3, x + 3, std::nextafter(x + 3, 2 * x)}};
  m.faces = {Face{0, 1, 2}};
  EXPECT_EQ(mesh_topology(m).degenerate_faces, 0u);
  m.vertices[2].z() = x + 3;
  EXPECT_EQ(mesh_topology(m).degenerate_faces, 1u);
}

TEST(MeshTopology, SameCornerSetInAnotherOrderIsADuplicate) {
  TriangleMesh m = tetrahedron();
  m.faces.push_back(Face{2, 1, 0});  // face 0 rotated: same orientation
  m.faces.push_back(Face{0, 1, 2});  // face 0 reversed
  const auto t = mesh_topology(m);
  EXPECT_EQ(t.duplicate_faces, 2u);
  EXPECT_EQ(t.nonmanifold_edges, 3u);  // the three edges of face 0 now carry three faces
  EXPECT_FALSE(t.is_clean_manifold());
}

TEST(MeshTopology, EdgeLengths) {
  TriangleMesh m;
  m.vertices = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {1, 1, 0}};
  m.faces = {Face{0, 1, 2}, Face{1, 3, 2}};
  const auto t = mesh_topology(m);
  EXPECT_EQ(t.edges, 5u);
  EXPECT_DOUBLE_EQ(t.edge_length_min, 1.0);
  EXPECT_DOUBLE_EQ(t.edge_length_max, std::sqrt(2.0));
  EXPECT_DOUBLE_EQ(t.edge_length_mean, (4.0 + std::sqrt(2.0)) / 5.0);
}

TEST(MeshTopology, IsolatedVerticesAreCountedButNotReferenced) {
  TriangleMesh m = tetrahedron();
  m.vertices.emplace_back(5, 5, 5);
  const auto t = mesh_topology(m);
  EXPECT_EQ(t.vertices, 5u);
  EXPECT_EQ(t.referenced_vertices, 4u);
  EXPECT_EQ(t.euler_characteristic, 2);
}

TEST(MeshTopology, RescaledBy1e8And1eMinus8KeepsTheTopology) {
  for (const TriangleMesh& base : {tetrahedron(), wrapped(9, 7, true), grid(4, 6), wrapped(8, 3, false)}) {
    const auto ref = mesh_topology(base);
    for (double s : {1e8, 1e-8}) {
      TriangleMesh m = base;
      for (auto& p : m.vertices) p = p * s + Eigen::Vector3d(0.5, -2.0, 3.0) * s;
      const auto t = mesh_topology(m);
      expect_same_topology(ref, t);
      EXPECT_NEAR(t.edge_length_mean, ref.edge_length_mean * s, 1e-12 * ref.edge_length_mean * s);
      EXPECT_NEAR(t.edge_length_max, ref.edge_length_max * s, 1e-12 * ref.edge_length_max * s);
    }
  }
}

TEST(MeshTopology, ResultDoesNotDependOnFaceOrder) {
  TriangleMesh m = wrapped(7, 5, true);
  m.faces.push_back(Face{0, 0, 1});
  const auto a = mesh_topology(m);
  std::reverse(m.faces.begin(), m.faces.end());
  const auto b = mesh_topology(m);
  expect_same_topology(a, b);
  EXPECT_DOUBLE_EQ(a.edge_length_mean, b.edge_length_mean);
}

TEST(MeshTopology, EmptyMesh) {
  const auto t = mesh_topology(TriangleMesh{});
  EXPECT_EQ(t.vertices, 0u);
  EXPECT_EQ(t.edges, 0u);
  EXPECT_EQ(t.connected_components, 0u);
  EXPECT_EQ(t.euler_characteristic, 0);
  EXPECT_EQ(t.faces_per_vertex(), 0.0);
  EXPECT_TRUE(t.is_clean_manifold());
}

TEST(MeshTopology, OutOfRangeIndexThrows) {
  TriangleMesh m = tetrahedron();
  m.faces.push_back(Face{0, 1, 4});
  EXPECT_THROW((void)mesh_topology(m), InvalidArgument);
}

TEST(StatsCli, PrintsTheFiguresOfAnOffMesh) {
  test::TempDir tmp;
  {
    // Tetrahedron plus a triangle touching it at vertex 0 only.
    std::ofstream off(tmp / "m.off");
    off << "OFF\n6 5 0\n0 0 0\n1 0 0\n0 1 0\n0 0 1\n-1 -1 0\n-1 0 -1\n"
        << "3 0 2 1\n3 0 1 3\n3 0 3 2\n3 1 2 3\n3 0 4 5\n";
  }
  const auto j = test::run_svkit("stats '" + (tmp / "m.off").string() + "' --json");
  ASSERT_EQ(j.exit_code, 0) << j.err;
  EXPECT_NE(j.out.find("\"euler_characteristic\": 2"), std::string::npos) << j.out;  // sphere + disk - shared vertex
  EXPECT_NE(j.out.find("\"connected_components\": 2"), std::string::npos) << j.out;
  EXPECT_NE(j.out.find("\"nonmanifold_vertices\": 1"), std::string::npos) << j.out;
  EXPECT_NE(j.out.find("\"boundary_loops\": 1"), std::string::npos) << j.out;
  EXPECT_NE(j.out.find("\"clean_manifold\": false"), std::string::npos) << j.out;
  const auto h = test::run_svkit("stats '" + (tmp / "m.off").string() + "'");
  ASSERT_EQ(h.exit_code, 0) << h.err;
  EXPECT_NE(h.out.find("euler characteristic  2"), std::string::npos) << h.out;
  EXPECT_NE(h.out.find("faces                 5"), std::string::npos) << h.out;
  const auto missing = test::run_svkit("stats '" + (tmp / "none.off").string() + "'");
  EXPECT_EQ(missing.exit_code, 2);
}

// A point cloud has vertices only: no faces, so no clean manifold.
TEST(StatsCli, APointCloudSaysItHasNoFaces) {
  test::TempDir tmp;
  write_point_cloud(tmp / "c.ply", read_point_cloud(test::data_path("registration/bun0.pcd")));
  const auto h = test::run_svkit("stats " + test::q(tmp / "c.ply"));
  ASSERT_EQ(h.exit_code, 0) << h.err;
  EXPECT_NE(h.out.find("faces                 0 (a point cloud: no faces)"), std::string::npos) << h.out;
  EXPECT_NE(h.out.find("clean manifold        no (no faces)"), std::string::npos) << h.out;
  const auto j = test::run_svkit("stats " + test::q(tmp / "c.ply") + " --json");
  EXPECT_NE(j.out.find("\"clean_manifold\": false"), std::string::npos) << j.out;
}

}  // namespace
}  // namespace svkit
