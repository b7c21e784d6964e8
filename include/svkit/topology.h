#pragma once
/// \file topology.h
/// Mesh topology and quality checks: what "regression tests on mesh topology"
/// means for svkit users. `svkit stats` prints the same figures.
#include <cstddef>

#include "svkit/mesh.h"

namespace svkit {

struct MeshTopology {
  std::size_t vertices = 0;            ///< all vertices, isolated ones included
  std::size_t referenced_vertices = 0; ///< vertices used by at least one face
  std::size_t edges = 0;               ///< undirected edges of the faces
  std::size_t faces = 0;
  long long euler_characteristic = 0;  ///< V - E + F over referenced vertices
  std::size_t connected_components = 0;  ///< face-connected through shared edges
  std::size_t boundary_edges = 0;      ///< edges with exactly one face
  std::size_t boundary_loops = 0;      ///< closed chains of boundary edges
  std::size_t nonmanifold_edges = 0;   ///< edges with more than two faces
  std::size_t nonmanifold_vertices = 0;///< vertices whose face fan is not a single disk/half-disk
  std::size_t degenerate_faces = 0;    ///< repeated corner index or zero area (exact test)
  std::size_t duplicate_faces = 0;     ///< same corner set as an earlier face
  std::size_t inconsistent_edges = 0;  ///< interior edges whose two faces traverse it in the same direction
  double edge_length_min = 0.0, edge_length_mean = 0.0, edge_length_max = 0.0;
  [[nodiscard]] double faces_per_vertex() const { return referenced_vertices ? double(faces) / double(referenced_vertices) : 0.0; }
  [[nodiscard]] double faces_per_edge() const { return edges ? double(faces) / double(edges) : 0.0; }
  /// Edge-manifold, no non-manifold vertex, consistently oriented, no degenerate or duplicate face.
  [[nodiscard]] bool is_clean_manifold() const {
    return nonmanifold_edges == 0 && nonmanifold_vertices == 0 && inconsistent_edges == 0 && degenerate_faces == 0 &&
           duplicate_faces == 0;
  }
};

/// Computes all figures above. O(F log F). Throws InvalidArgument when a face
/// index is out of range.
[[nodiscard]] MeshTopology mesh_topology(const TriangleMesh& mesh);

}  // namespace svkit
