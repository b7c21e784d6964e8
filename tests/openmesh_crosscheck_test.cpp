// svkit's topology figures checked against an independent implementation:
// OpenMesh's halfedge mesh (Debian's libopenmesh-dev, linked by this test
// only). OpenMesh refuses, in add_face, any face that would make an edge or a
// vertex non-manifold or flip the orientation against a neighbour; so a mesh
// that mesh_topology() calls a clean manifold must go into OpenMesh whole, and
// OpenMesh's boundary and Euler figures must equal ours.
#include <gtest/gtest.h>

#include <OpenMesh/Core/Mesh/TriMesh_ArrayKernelT.hh>

#include "svkit/io.h"
#include "svkit/lidar_mesh.h"
#include "svkit/topology.h"
#include "test_support.h"

namespace {

using OmMesh = OpenMesh::TriMesh_ArrayKernelT<>;

struct OmFigures {
  std::size_t refused_faces = 0;
  std::size_t faces = 0, edges = 0, boundary_edges = 0;
  long long euler = 0;  // over vertices used by a face
};

OmFigures load_into_openmesh(const svkit::TriangleMesh& mesh) {
  OmMesh om;
  std::vector<OmMesh::VertexHandle> vh;
  vh.reserve(mesh.vertices.size());
  for (const auto& v : mesh.vertices) vh.push_back(om.add_vertex(OmMesh::Point(v.x(), v.y(), v.z())));
  OmFigures f;
  for (const auto& t : mesh.faces) {
    if (!om.add_face(vh[t[0]], vh[t[1]], vh[t[2]]).is_valid()) ++f.refused_faces;
  }
  f.faces = om.n_faces();
  f.edges = om.n_edges();
  std::size_t used = 0;
  for (auto v : om.vertices()) used += om.is_isolated(v) ? 0 : 1;
  for (auto e : om.edges()) f.boundary_edges += om.is_boundary(e) ? 1 : 0;
  f.euler = static_cast<long long>(used) - static_cast<long long>(f.edges) + static_cast<long long>(f.faces);
  return f;
}

void expect_same_figures(const svkit::TriangleMesh& mesh) {
  const svkit::MeshTopology t = svkit::mesh_topology(mesh);
  ASSERT_TRUE(t.is_clean_manifold());
  const OmFigures om = load_into_openmesh(mesh);
  EXPECT_EQ(om.refused_faces, 0u);
  EXPECT_EQ(om.faces, t.faces);
  EXPECT_EQ(om.edges, t.edges);
  EXPECT_EQ(om.boundary_edges, t.boundary_edges);
  EXPECT_EQ(om.euler, t.euler_characteristic);
}

TEST(OpenMeshCrossCheck, MeshedRealFramesAreManifoldForOpenMeshToo) {
  for (const char* frame : {"lidar/251370668.pcd", "lidar/251371071.pcd"}) {
    SCOPED_TRACE(frame);
    const svkit::PointCloud cloud = svkit::read_point_cloud(svkit::test::data_path(frame));
    const svkit::LidarMeshResult r = svkit::reconstruct_lidar_frame(cloud);
    ASSERT_GT(r.mesh.num_faces(), 1000u);
    expect_same_figures(r.mesh);
  }
}

TEST(OpenMeshCrossCheck, WrittenAndReadBackMeshKeepsItsTopology) {
  const svkit::PointCloud cloud = svkit::read_point_cloud(svkit::test::data_path("lidar/251370668.pcd"));
  const svkit::LidarMeshResult r = svkit::reconstruct_lidar_frame(cloud);
  svkit::test::TempDir tmp;
  for (const char* name : {"m.ply", "m.off", "m.obj"}) {
    SCOPED_TRACE(name);
    svkit::write_mesh(tmp / name, r.mesh);
    expect_same_figures(svkit::read_mesh(tmp / name));
  }
}

TEST(OpenMeshCrossCheck, EdgeWithThreeFacesIsRefusedByOpenMeshAndCountedByUs) {
  svkit::TriangleMesh m;
  m.vertices = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, -1, 0}, {0, 0, 1}};
  m.faces = {{0, 1, 2}, {1, 0, 3}, {0, 1, 4}};
  const svkit::MeshTopology t = svkit::mesh_topology(m);
  EXPECT_EQ(t.nonmanifold_edges, 1u);
  EXPECT_FALSE(t.is_clean_manifold());
  EXPECT_GE(load_into_openmesh(m).refused_faces, 1u);
}

TEST(OpenMeshCrossCheck, FlippedNeighbourIsRefusedByOpenMeshAndCountedByUs) {
  svkit::TriangleMesh m;
  m.vertices = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}};
  m.faces = {{0, 1, 2}, {0, 2, 3}};
  EXPECT_EQ(svkit::mesh_topology(m).inconsistent_edges, 0u);
  EXPECT_EQ(load_into_openmesh(m).refused_faces, 0u);
  m.faces[1] = {0, 3, 2};  // traverses edge 0-2 in the same direction as face 0
  EXPECT_EQ(svkit::mesh_topology(m).inconsistent_edges, 1u);
  EXPECT_EQ(load_into_openmesh(m).refused_faces, 1u);
}

}  // namespace
