#pragma once
/// \file mesh.h
/// A triangle mesh as svkit returns it: plain arrays, so users need no
/// OpenMesh or CGAL to read it (see io.h for the readers and writers).
#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "svkit/point_cloud.h"

namespace svkit {

/// An extra per-vertex scalar written to PLY files (e.g. supervoxel id).
struct VertexProperty {
  enum class Type { Int32, Float32 };
  std::string name;
  Type type = Type::Float32;
  std::vector<double> values;  ///< one per vertex
};

struct TriangleMesh {
  std::vector<Eigen::Vector3d> vertices;
  std::vector<std::array<std::uint32_t, 3>> faces;  ///< counter-clockwise seen from the front
  std::vector<Eigen::Vector3f> vertex_normals;      ///< optional, one per vertex
  std::vector<Rgb> vertex_colors;                   ///< optional, one per vertex
  std::vector<VertexProperty> vertex_properties;    ///< optional extra scalars

  [[nodiscard]] std::size_t num_vertices() const { return vertices.size(); }
  [[nodiscard]] std::size_t num_faces() const { return faces.size(); }
  /// Throws svkit::InvalidArgument when a face index is out of range or an
  /// attribute's length differs from the vertex count.
  void validate() const;
};

}  // namespace svkit
