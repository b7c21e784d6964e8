#pragma once
/// \file fpfh.h
/// FPFH (Fast Point Feature Histogram, Rusu et al. 2009) descriptors and a
/// nearest-neighbour index over them.
///
/// Conventions
/// - A descriptor has 33 bins: three 11-bin histograms of the pair angles
///   (theta in [-pi, pi], alpha = v.n_t in [-1, 1], phi = u.d in [-1, 1]) of a
///   point and its neighbours within `radius`, each histogram summing to 100
///   (PCL's normalisation, so descriptors compare across neighbourhood sizes).
/// - SPFH(p): the pair angles of p with each neighbour q (|q - p| <= radius,
///   q != p). FPFH(p) = SPFH(p) + (1/m) sum_q SPFH(q) / |q - p| over its m
///   neighbours, then renormalised. The pair angles follow the Darboux frame
///   of the pair, the source being the point whose normal makes the smaller
///   angle with the connecting line, so they are invariant to rigid motion,
///   to the order of the two points and (up to rounding) to the point order.
/// - Normals must be unit length and consistently oriented (the sign changes
///   the angles): e.g. facing the sensor for a scan, outward for a model.
/// - A point without neighbours within the radius gets the zero descriptor
///   (no bin set); `is_valid` tells.
///
/// Complexity: O(N log N) for a grid of cubes of edge `radius` over the
/// index points, then with m neighbours per point O(K c) for the K
/// keypoints' neighbourhoods plus O(U c) for the U distinct points in those
/// neighbourhoods (c = the points of the 27 cubes around one, ~3 m on a
/// surface), and O(U m) pair features, each pair of two such points computed
/// once for both (only where asked: descriptors are computed only at the
/// keypoints). O(U m) memory. Parallel over points, each point's result
/// written to its own slot: identical for any thread count.
/// Errors: InvalidArgument for a bad radius, a normal count different from
/// the index size, or a keypoint out of range.
#include <array>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include <Eigen/Core>

namespace svkit {

class NeighborIndex;

inline constexpr std::size_t kFpfhBins = 33;
using Fpfh = std::array<float, kFpfhBins>;

/// True when the descriptor has any bin set (the point had neighbours).
[[nodiscard]] bool is_valid(const Fpfh& f);

struct FpfhParams {
  double radius = 0.025;  ///< neighbourhood radius [input units], > 0 and finite (PCL's tutorial: 5 x voxel)
  void validate() const;  ///< throws svkit::InvalidArgument
  /// Every field as a JSON object (field name -> value; nested params as
  /// objects, enums by name, vectors as arrays), as the reports print it.
  [[nodiscard]] std::string to_json() const;
};

/// FPFH of the points `keypoints` (indices into index.points()), one per
/// keypoint in the given order. `normals`: one unit normal per index point.
[[nodiscard]] std::vector<Fpfh> fpfh(const NeighborIndex& index, std::span<const Eigen::Vector3f> normals,
                                     std::span<const std::uint32_t> keypoints, const FpfhParams& params = {});
/// FPFH of every point of the index.
[[nodiscard]] std::vector<Fpfh> fpfh(const NeighborIndex& index, std::span<const Eigen::Vector3f> normals,
                                     const FpfhParams& params = {});

/// Exact k-nearest-neighbour search in descriptor space (L2 over the 33
/// bins), a kd-tree over a copy of the descriptors. Results nearest first,
/// ties by index. Thread-safe queries.
class FeatureIndex {
 public:
  FeatureIndex();
  explicit FeatureIndex(std::span<const Fpfh> features);
  ~FeatureIndex();
  FeatureIndex(FeatureIndex&&) noexcept;
  FeatureIndex& operator=(FeatureIndex&&) noexcept;
  FeatureIndex(const FeatureIndex&) = delete;
  FeatureIndex& operator=(const FeatureIndex&) = delete;

  [[nodiscard]] std::size_t size() const;
  /// The min(k, size()) descriptors nearest to `query`; squared L2 distances.
  void knn(const Fpfh& query, std::size_t k, std::vector<std::uint32_t>& indices,
           std::vector<float>& dist_sq) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace svkit
