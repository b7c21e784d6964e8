#pragma once
/// \file neighbors.h
/// The one neighbour-search structure every svkit stage uses: k-nearest and
/// fixed-radius queries over a static set of 3D points. Results are sorted by
/// squared distance, ties broken by index, so they are deterministic.
#include <cstddef>
#include <cstdint>
#include <functional>
#include <memory>
#include <span>
#include <vector>

#include <Eigen/Core>

namespace svkit {

class NeighborIndex {
 public:
  NeighborIndex();
  /// Builds the index over a copy of `points` (recentred internally, so
  /// coordinates far from the origin keep their precision).
  explicit NeighborIndex(std::span<const Eigen::Vector3d> points);
  ~NeighborIndex();
  NeighborIndex(NeighborIndex&&) noexcept;
  NeighborIndex& operator=(NeighborIndex&&) noexcept;
  NeighborIndex(const NeighborIndex&) = delete;
  NeighborIndex& operator=(const NeighborIndex&) = delete;

  [[nodiscard]] std::size_t size() const;
  [[nodiscard]] std::span<const Eigen::Vector3d> points() const;

  /// The min(k, size()) points nearest to q (q itself included when it is in
  /// the set), nearest first. Thread-safe (const).
  void knn(const Eigen::Vector3d& q, std::size_t k, std::vector<std::uint32_t>& indices,
           std::vector<double>& dist_sq) const;
  /// All points within distance r of q (|p - q| <= r), nearest first.
  void radius(const Eigen::Vector3d& q, double r, std::vector<std::uint32_t>& indices,
              std::vector<double>& dist_sq) const;

  using KnnVisitor = std::function<void(std::size_t i, std::span<const std::uint32_t> indices,
                                        std::span<const double> dist_sq)>;
  /// knn(points()[i], k, ...) for every point i, handed to visit(i, indices,
  /// dist_sq) once per point (the same results, bit for bit). Runs in
  /// parallel: visit is called concurrently for different i and must only
  /// write state of its own i. Faster than one knn() call per point (the
  /// points of a kd-tree leaf share one traversal; see doc/stages.md).
  void knn_all(std::size_t k, const KnnVisitor& visit) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// Median distance from a point to its nearest other point, over up to
/// `max_samples` points taken at a fixed stride (deterministic). 0 for fewer
/// than two points.
[[nodiscard]] double median_spacing(const NeighborIndex& index, std::size_t max_samples = 10000);

}  // namespace svkit
