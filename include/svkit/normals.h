#pragma once
/// \file normals.h
/// Normal estimation, oriented towards a viewpoint.
#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include <Eigen/Core>

namespace svkit {

class NeighborIndex;

enum class NormalMethod {
  Pca,  ///< smallest eigenvector of the neighbourhood covariance
  Jet,  ///< CGAL jet fitting (second method; slower)
};

struct NormalParams {
  int k = 16;            ///< neighbours [count] (the point included), 3..256
  double radius = 0.0;   ///< max neighbour distance [input units]; 0 = unbounded
  Eigen::Vector3d viewpoint = Eigen::Vector3d::Zero();  ///< normals face it
  NormalMethod method = NormalMethod::Pca;
  void validate() const;  ///< throws svkit::InvalidArgument
  /// Every field as a JSON object (field name -> value; nested params as
  /// objects, enums by name, vectors as arrays), as the reports print it.
  [[nodiscard]] std::string to_json() const;
};

/// Unit normals, one per point, with n . (viewpoint - p) >= 0. A point with
/// fewer than 3 neighbours (after the radius cap) or a degenerate
/// neighbourhood gets the unit vector towards the viewpoint. O(N k log N),
/// parallel, deterministic for any thread count.
[[nodiscard]] std::vector<Eigen::Vector3f> estimate_normals(std::span<const Eigen::Vector3d> points,
                                                            const NormalParams& params = {});
/// The same over a prebuilt index (its points).
[[nodiscard]] std::vector<Eigen::Vector3f> estimate_normals(const NeighborIndex& index,
                                                            const NormalParams& params = {});

}  // namespace svkit
