#include "svkit/mesh.h"

#include <string>

#include "svkit/error.h"

namespace svkit {

void TriangleMesh::validate() const {
  const std::size_t n = vertices.size();
  auto check = [n](std::size_t size, const std::string& what) {
    if (size != n)
      throw InvalidArgument("mesh: " + what + " has " + std::to_string(size) + " entries for " + std::to_string(n) +
                            " vertices");
  };
  if (!vertex_normals.empty()) check(vertex_normals.size(), "vertex_normals");
  if (!vertex_colors.empty()) check(vertex_colors.size(), "vertex_colors");
  for (const auto& p : vertex_properties) {
    if (p.name.empty()) throw InvalidArgument("mesh: a vertex property has no name");
    check(p.values.size(), "vertex property '" + p.name + "'");
  }
  for (std::size_t f = 0; f < faces.size(); ++f)
    for (const std::uint32_t v : faces[f])
      if (v >= n)
        throw InvalidArgument("mesh: face " + std::to_string(f) + " refers to vertex " + std::to_string(v) +
                              " but the mesh has " + std::to_string(n) + " vertices");
}

}  // namespace svkit
