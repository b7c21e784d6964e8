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

// --------------------------------------------------------------------------
// Neighbour lists: every point's k nearest others, in one flat array.

/// The k nearest *other* points of every point of an index, row-major: row i
/// holds the neighbours of point i nearest first (ties by index). Rows of
/// points with fewer than k other points are padded with i itself.
struct NeighborLists {
  std::size_t k = 0;
  std::vector<std::uint32_t> indices;  ///< size() * k entries
  [[nodiscard]] std::size_t size() const { return k ? indices.size() / k : 0; }
  [[nodiscard]] std::span<const std::uint32_t> row(std::size_t i) const {
    return {indices.data() + i * k, k};
  }
};

/// One kNN query per point of `index` (parallel, deterministic). O(N k log N).
[[nodiscard]] NeighborLists neighbor_lists(const NeighborIndex& index, std::size_t k);

/// Called with each row as soon as it is filled (concurrently for different
/// points; it must write only state of its own point i).
using NeighborRowVisitor = std::function<void(std::size_t i, std::span<const std::uint32_t> row)>;
/// The same lists, and visit_row(i, row) for every point: work on a point's
/// neighbours done here finds them still in the cache (the pipeline's normals).
[[nodiscard]] NeighborLists neighbor_lists(const NeighborIndex& index, std::size_t k,
                                           const NeighborRowVisitor& visit_row);

}  // namespace svkit
