// NeighborIndex: a nanoflann kd-tree over recentred double coordinates, with
// result sets that order neighbours by (squared distance, index) so that
// equal distances (duplicate points, lattices) give the same answer whatever
// the tree's shape. The choice of nanoflann over a voxel hash grid and CGAL's
// kd-tree was made by measurement: see doc/stages.md, "Neighbour search".
#include "svkit/neighbors.h"

#include <algorithm>
#include <bit>
#include <cmath>
#include <limits>
#include <string>

#include <nanoflann.hpp>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include "svkit/error.h"

namespace svkit {
namespace {

// Leaf size of the kd-tree: 10 (nanoflann's default) measured within noise of
// 8..20 for k = 16 on the HDL-32E frame; see doc/stages.md.
constexpr std::size_t kLeafSize = 10;

// nanoflann dataset adaptor over the recentred points.
struct LocalPoints {
  std::vector<Eigen::Vector3d> pts;
  [[nodiscard]] std::size_t kdtree_get_point_count() const { return pts.size(); }
  [[nodiscard]] double kdtree_get_pt(std::uint32_t i, std::size_t dim) const { return pts[i][static_cast<Eigen::Index>(dim)]; }
  template <class Box>
  bool kdtree_get_bbox(Box& /*box*/) const {
    return false;
  }
};

using Metric = nanoflann::L2_Simple_Adaptor<double, LocalPoints, double, std::uint32_t>;
using Tree = nanoflann::KDTreeSingleIndexAdaptor<Metric, LocalPoints, 3, std::uint32_t>;

// A bound strictly above `d`: nanoflann admits a candidate only when its
// distance is strictly below the bound and prunes a box only when the box is
// farther than the bound (its incremental box distance may round up a little),
// so candidates that tie with the current worst are still offered to the
// result set, which then decides by (distance, index).
inline double admit_bound(double d) {
  return std::nextafter(d * (1.0 + 1e-12), std::numeric_limits<double>::infinity());
}

inline bool before(double da, std::uint32_t ia, double db, std::uint32_t ib) {
  return da < db || (da == db && ia < ib);
}

// Exact duplicates are stored once in the tree (LiDAR frames hold thousands
// of copies of (0,0,0) for missing returns, which would otherwise make every
// query near them visit all copies); each tree point stands for a group of
// input indices, ascending. `Groups` is empty when the input has no duplicates.
struct Groups {
  std::vector<std::uint32_t> start;    // group g = members[start[g] .. start[g + 1])
  std::vector<std::uint32_t> members;  // input indices, ascending within a group
  [[nodiscard]] bool empty() const { return start.empty(); }
};

// k nearest by (distance, index), kept sorted by insertion.
class KnnSet {
 public:
  using DistanceType = double;
  using IndexType = std::uint32_t;
  using CountType = std::size_t;

  KnnSet(std::size_t k, std::uint32_t* idx, double* dist, const Groups& groups)
      : k_(k), idx_(idx), dist_(dist), groups_(groups) {}

  [[nodiscard]] std::size_t size() const { return count_; }
  [[nodiscard]] bool full() const { return count_ == k_; }
  [[nodiscard]] double worstDist() const { return full() ? bound_ : std::numeric_limits<double>::max(); }

  bool addPoint(double d, std::uint32_t tree_index) {
    if (groups_.empty()) {
      insert(d, tree_index);
      return true;
    }
    // Members ascend: once one is rejected, the rest would be too.
    for (std::uint32_t j = groups_.start[tree_index]; j < groups_.start[tree_index + 1]; ++j)
      if (!insert(d, groups_.members[j])) break;
    return true;
  }

 private:
  bool insert(double d, std::uint32_t i) {
    std::size_t pos;
    if (count_ == k_) {
      if (!before(d, i, dist_[k_ - 1], idx_[k_ - 1])) return false;
      pos = k_ - 1;
    } else {
      pos = count_++;
    }
    while (pos > 0 && before(d, i, dist_[pos - 1], idx_[pos - 1])) {
      dist_[pos] = dist_[pos - 1];
      idx_[pos] = idx_[pos - 1];
      --pos;
    }
    dist_[pos] = d;
    idx_[pos] = i;
    if (count_ == k_) bound_ = admit_bound(dist_[k_ - 1]);
    return true;
  }

  std::size_t k_;
  std::uint32_t* idx_;
  double* dist_;
  const Groups& groups_;
  std::size_t count_ = 0;
  double bound_ = std::numeric_limits<double>::max();
};

// Every tree point with distance^2 <= r_sq, unsorted (sorted afterwards).
class RadiusSet {
 public:
  using DistanceType = double;
  using IndexType = std::uint32_t;
  using CountType = std::size_t;

  RadiusSet(double r_sq, std::vector<std::pair<double, std::uint32_t>>& out)
      : r_sq_(r_sq), bound_(admit_bound(r_sq)), out_(out) {}

  [[nodiscard]] std::size_t size() const { return out_.size(); }
  [[nodiscard]] bool full() const { return true; }
  [[nodiscard]] double worstDist() const { return bound_; }
  bool addPoint(double d, std::uint32_t i) {
    if (d <= r_sq_) out_.emplace_back(d, i);
    return true;
  }

 private:
  double r_sq_;
  double bound_;
  std::vector<std::pair<double, std::uint32_t>>& out_;
};

// Distinct positions in order of first appearance, and their groups (left
// empty when all points are distinct). An open-addressing hash table of the
// coordinates' bit patterns: O(N) expected, no allocation per point.
void deduplicate(const std::vector<Eigen::Vector3d>& pts, std::vector<Eigen::Vector3d>& unique, Groups& groups) {
  const std::size_t n = pts.size();
  std::size_t cap = 16;
  while (cap < 2 * n) cap <<= 1;
  constexpr std::uint32_t kEmpty = std::numeric_limits<std::uint32_t>::max();
  std::vector<std::uint32_t> table(cap, kEmpty);  // unique id per slot
  std::vector<std::uint32_t> id(n);
  unique.clear();
  unique.reserve(n);
  auto bits = [](double v) { return std::bit_cast<std::uint64_t>(v + 0.0); };  // -0.0 -> +0.0
  for (std::size_t i = 0; i < n; ++i) {
    const Eigen::Vector3d& p = pts[i];
    std::uint64_t h = bits(p.x()) * 0x9E3779B97F4A7C15ull;
    h = (h ^ (h >> 29) ^ bits(p.y())) * 0xBF58476D1CE4E5B9ull;
    h = (h ^ (h >> 32) ^ bits(p.z())) * 0x94D049BB133111EBull;
    h ^= h >> 31;
    std::size_t slot = h & (cap - 1);
    while (table[slot] != kEmpty && unique[table[slot]] != p) slot = (slot + 1) & (cap - 1);
    if (table[slot] == kEmpty) {
      table[slot] = static_cast<std::uint32_t>(unique.size());
      unique.push_back(p);
    }
    id[i] = table[slot];
  }
  groups = {};
  if (unique.size() == n) return;
  groups.start.assign(unique.size() + 1, 0);
  for (const auto g : id) ++groups.start[g + 1];
  for (std::size_t g = 0; g < unique.size(); ++g) groups.start[g + 1] += groups.start[g];
  groups.members.resize(n);
  std::vector<std::uint32_t> fill(groups.start.begin(), groups.start.end() - 1);
  for (std::size_t i = 0; i < n; ++i) groups.members[fill[id[i]]++] = static_cast<std::uint32_t>(i);
}

void check_query(const Eigen::Vector3d& q) {
  if (!q.allFinite()) throw InvalidArgument("neighbour query point is not finite");
}

}  // namespace

struct NeighborIndex::Impl {
  std::vector<Eigen::Vector3d> original;
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();
  LocalPoints local;  // distinct positions, recentred
  Groups groups;      // input indices per distinct position (empty: all distinct)
  std::unique_ptr<Tree> tree;  // refers to `local`; Impl never moves (held by pointer)
};

NeighborIndex::NeighborIndex() : impl_(std::make_unique<Impl>()) {}

NeighborIndex::NeighborIndex(std::span<const Eigen::Vector3d> points) : impl_(std::make_unique<Impl>()) {
  if (points.size() >= std::numeric_limits<std::uint32_t>::max())
    throw InvalidArgument("NeighborIndex: " + std::to_string(points.size()) + " points exceed the 32-bit index range");
  Impl& m = *impl_;
  m.original.assign(points.begin(), points.end());
  if (points.empty()) return;
  Eigen::Vector3d lo = points[0], hi = points[0];
  for (std::size_t i = 0; i < points.size(); ++i) {
    if (!points[i].allFinite())
      throw InvalidArgument("NeighborIndex: point " + std::to_string(i) + " has a non-finite coordinate");
    lo = lo.cwiseMin(points[i]);
    hi = hi.cwiseMax(points[i]);
  }
  // The box centre: recentred coordinates are differences of nearby doubles.
  m.centre = 0.5 * (lo + hi);
  deduplicate(m.original, m.local.pts, m.groups);
  for (auto& p : m.local.pts) p -= m.centre;
  m.tree = std::make_unique<Tree>(3, m.local, nanoflann::KDTreeSingleIndexAdaptorParams(kLeafSize));
}

NeighborIndex::~NeighborIndex() = default;
NeighborIndex::NeighborIndex(NeighborIndex&&) noexcept = default;
NeighborIndex& NeighborIndex::operator=(NeighborIndex&&) noexcept = default;

std::size_t NeighborIndex::size() const { return impl_ ? impl_->original.size() : 0; }

std::span<const Eigen::Vector3d> NeighborIndex::points() const {
  if (!impl_) return {};
  return impl_->original;
}

void NeighborIndex::knn(const Eigen::Vector3d& q, std::size_t k, std::vector<std::uint32_t>& indices,
                        std::vector<double>& dist_sq) const {
  check_query(q);
  const std::size_t n = std::min(k, size());
  indices.resize(n);
  dist_sq.resize(n);
  if (n == 0) return;
  const Eigen::Vector3d local = q - impl_->centre;
  KnnSet set(n, indices.data(), dist_sq.data(), impl_->groups);
  impl_->tree->findNeighbors(set, local.data(), nanoflann::SearchParams());
}

void NeighborIndex::radius(const Eigen::Vector3d& q, double r, std::vector<std::uint32_t>& indices,
                           std::vector<double>& dist_sq) const {
  check_query(q);
  if (!(r >= 0.0) || !std::isfinite(r))
    throw InvalidArgument("neighbour search radius must be finite and >= 0, got " + std::to_string(r));
  indices.clear();
  dist_sq.clear();
  if (size() == 0) return;
  const Eigen::Vector3d local = q - impl_->centre;
  thread_local std::vector<std::pair<double, std::uint32_t>> found;
  found.clear();
  RadiusSet set(r * r, found);
  impl_->tree->findNeighbors(set, local.data(), nanoflann::SearchParams());
  const Groups& groups = impl_->groups;
  if (!groups.empty()) {  // expand each distinct position into its input indices
    const std::size_t distinct = found.size();
    for (std::size_t f = 0; f < distinct; ++f) {
      const std::uint32_t g = found[f].second;
      found[f].second = groups.members[groups.start[g]];
      for (std::uint32_t j = groups.start[g] + 1; j < groups.start[g + 1]; ++j)
        found.emplace_back(found[f].first, groups.members[j]);
    }
  }
  std::sort(found.begin(), found.end());
  indices.resize(found.size());
  dist_sq.resize(found.size());
  for (std::size_t i = 0; i < found.size(); ++i) {
    dist_sq[i] = found[i].first;
    indices[i] = found[i].second;
  }
}

double median_spacing(const NeighborIndex& index, std::size_t max_samples) {
  const std::size_t n = index.size();
  if (n < 2 || max_samples == 0) return 0.0;
  const std::size_t stride = (n + max_samples - 1) / max_samples;
  const std::size_t m = (n + stride - 1) / stride;
  std::vector<double> spacing(m);
  const auto pts = index.points();
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, m, 256), [&](const tbb::blocked_range<std::size_t>& range) {
    std::vector<std::uint32_t> idx;
    std::vector<double> d2;
    for (std::size_t s = range.begin(); s != range.end(); ++s) {
      const std::size_t i = s * stride;
      index.knn(pts[i], 2, idx, d2);
      // The nearest *other* point: skip i itself (a duplicate may come first).
      spacing[s] = std::sqrt(idx[0] == i ? d2[1] : d2[0]);
    }
  });
  const std::size_t mid = m / 2;
  std::nth_element(spacing.begin(), spacing.begin() + static_cast<std::ptrdiff_t>(mid), spacing.end());
  if (m % 2 == 1) return spacing[mid];
  const double upper = spacing[mid];
  const double lower = *std::max_element(spacing.begin(), spacing.begin() + static_cast<std::ptrdiff_t>(mid));
  return 0.5 * (lower + upper);
}

}  // namespace svkit
