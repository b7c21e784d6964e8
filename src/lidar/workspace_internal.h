#pragma once
// Private: buffers that the LiDAR mesh pipeline keeps from one frame to the
// next (svkit::LidarMeshWorkspace). Each stage that takes one fills it as it
// would fill fresh local vectors, so the results are the same bit for bit;
// only the memory is reused (no page faults for it after the first frame).
#include <cstddef>
#include <cstdint>
#include <limits>
#include <memory>
#include <span>
#include <vector>

#include <Eigen/Core>

#include "svkit/neighbors.h"
#include "svkit/supervoxels.h"
#include "svkit/voxel_grid.h"

namespace svkit::detail {

/// Bytes of memory a vector holds.
template <class T>
[[nodiscard]] std::size_t capacity_bytes(const std::vector<T>& v) {
  return v.capacity() * sizeof(T);
}

/// The kd-tree, the duplicate groups and the hash table of knn_all (opaque).
struct KnnScratch {
  KnnScratch();
  ~KnnScratch();
  KnnScratch(KnnScratch&&) noexcept;
  KnnScratch& operator=(KnnScratch&&) noexcept;
  [[nodiscard]] std::size_t capacity_bytes() const;
  struct Impl;
  std::unique_ptr<Impl> impl;
};

/// NeighborIndex(points).knn_all(k, visit): one visit per point with the same
/// neighbours bit for bit (in parallel, in no fixed order, as there), its
/// buffers in `scratch`.
void knn_all(std::span<const Eigen::Vector3d> points, std::size_t k, const NeighborIndex::KnnVisitor& visit,
             KnnScratch& scratch);

/// neighbor_lists(NeighborIndex(points), k, visit_row) into `out` (its
/// capacity reused), the index's buffers in `scratch`.
void neighbor_lists(std::span<const Eigen::Vector3d> points, std::size_t k, const NeighborRowVisitor& visit_row,
                    NeighborLists& out, KnnScratch& scratch);

/// The working arrays of grow_supervoxels.
struct GrowScratch {
  struct Bid {
    std::uint32_t voxel;
    std::uint32_t sv;
    double d2;  // D^2: the same order as D
  };
  std::vector<Eigen::Vector3d> psum, nsum, centre, snormal;
  std::vector<Eigen::Matrix3d> outer;
  std::vector<double> reach_sq, wspace, best_d;
  std::vector<Bid> bids;
  std::vector<std::uint32_t> count, open, best_s, fresh, fresh_sv, fresh_begin, kept, kept_begin, active,
      open_begin, next_active;
  std::vector<std::uint8_t> scan_from;

  [[nodiscard]] std::size_t capacity_bytes() const {
    std::size_t b = 0;
    for (const auto* v : {&psum, &nsum, &centre, &snormal}) b += detail::capacity_bytes(*v);
    for (const auto* v : {&reach_sq, &wspace, &best_d}) b += detail::capacity_bytes(*v);
    for (const auto* v : {&count, &open, &best_s, &fresh, &fresh_sv, &fresh_begin, &kept, &kept_begin, &active,
                          &open_begin, &next_active})
      b += detail::capacity_bytes(*v);
    return b + detail::capacity_bytes(outer) + detail::capacity_bytes(bids) + detail::capacity_bytes(scan_from);
  }
};

/// grow_supervoxels(...) with its working arrays in `scratch`.
Supervoxels grow_supervoxels(const Voxels& voxels, std::span<const Eigen::Vector3f> normals, const NeighborLists& lists,
                             const SupervoxelSeeds& seeds, const GrowParams& params, const ProgressCallback& progress,
                             GrowScratch& scratch);

/// The pair lists and sort buffers of supervoxel_adjacency.
struct AdjacencyScratch {
  /// sort_pairs' buffers (one per pair list: the two lists are sorted side by side).
  struct Sort {
    std::vector<std::uint32_t> start, larger, fill;
  };
  /// A supervoxel in the reliable-pair search's bucket order.
  struct Entry {
    Eigen::Vector3d c;
    double w;
    std::uint32_t id;
  };
  std::vector<std::uint64_t> pairs, reliable, key;
  std::vector<std::pair<std::uint64_t, std::uint32_t>> bucket;
  std::vector<Entry> entry;
  std::vector<double> radius;
  std::vector<std::uint32_t> fill;
  Sort sort_touching, sort_reliable;

  [[nodiscard]] std::size_t capacity_bytes() const {
    std::size_t b = detail::capacity_bytes(pairs) + detail::capacity_bytes(reliable) + detail::capacity_bytes(key) +
                    detail::capacity_bytes(bucket) + detail::capacity_bytes(entry) + detail::capacity_bytes(radius) +
                    detail::capacity_bytes(fill);
    for (const Sort* s : {&sort_touching, &sort_reliable})
      b += detail::capacity_bytes(s->start) + detail::capacity_bytes(s->larger) + detail::capacity_bytes(s->fill);
    return b;
  }
};

/// supervoxel_adjacency(...) with its working arrays in `scratch`.
SupervoxelAdjacency supervoxel_adjacency(const Voxels& voxels, const Supervoxels& sv, const AdjacencyParams& params,
                                         AdjacencyScratch& scratch);

/// The hash table, accumulators and sort buffers of voxel_grid (opaque).
struct VoxelGridScratch {
  VoxelGridScratch();
  ~VoxelGridScratch();
  VoxelGridScratch(VoxelGridScratch&&) noexcept;
  VoxelGridScratch& operator=(VoxelGridScratch&&) noexcept;
  [[nodiscard]] std::size_t capacity_bytes() const;
  /// false: the per-point cell numbers and the sort's spare buffer are freed
  /// as soon as they are used, as locals would be (lower peak for a single
  /// call); true: kept for the next call.
  bool keep = false;
  struct Impl;
  std::unique_ptr<Impl> impl;
};

/// Passes over a cloud's points run in parallel, in tasks of kPointGrain
/// points, from kParallelPoints points on (and with two or more workers).
/// Below it they run sequentially: measured on the 69k HDL-32E frame,
/// fusing the key computation into the voxel grid's accumulation pass beats
/// a parallel key pass (fewer passes and allocations). Either way the
/// results are the same, bit for bit.
inline constexpr std::size_t kParallelPoints = std::size_t{1} << 18;
inline constexpr std::size_t kPointGrain = 16384;

/// The bounding box of a set of points (empty: lo = +inf, hi = -inf).
struct PointBounds {
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity());
  Eigen::Vector3d hi = Eigen::Vector3d::Constant(-std::numeric_limits<double>::infinity());
  void add(const Eigen::Vector3d& p) {
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
  void merge(const PointBounds& b) {
    lo = lo.cwiseMin(b.lo);
    hi = hi.cwiseMax(b.hi);
  }
};

/// voxel_grid(points, params) into `out` (its capacity reused). `known`, when
/// given, is the bounding box of `points`, which are then all finite (the
/// caller checked): the grid skips its own pass over them for the box.
void voxel_grid(std::span<const Eigen::Vector3d> points, const VoxelGridParams& params, Voxels& out,
                VoxelGridScratch& scratch, const PointBounds* known = nullptr);

}  // namespace svkit::detail
