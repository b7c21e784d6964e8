// NeighborIndex: a nanoflann kd-tree over recentred double coordinates, one
// tree point per distinct position, with result sets that order neighbours
// by (squared distance, index) so that equal distances (duplicate points,
// lattices) give the same answer whatever the tree's shape. The choice of nanoflann over a voxel hash grid and CGAL's
// kd-tree was made by measurement: see doc/stages.md, "Neighbour search".
#include "svkit/neighbors.h"

#include <algorithm>
#include <bit>
#include <cmath>
#include <limits>
#include <string>

#include <nanoflann.hpp>

#include "parallel_internal.h"
#include "svkit/error.h"

namespace svkit {
namespace {

// Leaf size of the kd-tree: nanoflann's default 10. On the HDL-32E frame
// (k = 16) leaf 4 was clearly slower and 20 or 40 within noise; doc/stages.md.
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

// Squared Euclidean distance, one definition for the tree searches and the
// batched leaf scans so both give bit-identical distances.
inline double dist_sq3(const double* a, const Eigen::Vector3d& b) {
  const double dx = a[0] - b.x();
  const double dy = a[1] - b.y();
  const double dz = a[2] - b.z();
  return dx * dx + dy * dy + dz * dz;
}

// nanoflann distance functor (its L2_Simple_Adaptor, with dist_sq3).
struct Metric {
  using ElementType = double;
  using DistanceType = double;
  const LocalPoints& data;
  explicit Metric(const LocalPoints& d) : data(d) {}
  [[nodiscard]] double evalMetric(const double* a, std::uint32_t b, std::size_t /*dim*/) const {
    return dist_sq3(a, data.pts[b]);
  }
  template <class U, class V>
  [[nodiscard]] double accum_dist(U a, V b, std::size_t /*dim*/) const {
    return (a - b) * (a - b);
  }
};
using Tree = nanoflann::KDTreeSingleIndexAdaptor<Metric, LocalPoints, 3, std::uint32_t>;
using Node = Tree::Node;

struct Box3 {
  Eigen::Vector3d lo, hi;
};

// Squared distance between two boxes (0 when they overlap): a lower bound of
// the distance between any point of one and any point of the other.
inline double box_gap_sq(const Box3& a, const Box3& b) {
  double d = 0.0;
  for (int i = 0; i < 3; ++i) {
    const double gap = std::max({0.0, b.lo[i] - a.hi[i], a.lo[i] - b.hi[i]});
    d += gap * gap;
  }
  return d;
}

// A bound strictly above `d`: nanoflann admits a candidate only when its
// distance is strictly below the bound and prunes a box only when the box is
// farther than the bound (its incremental box distance may round up a little),
// so candidates that tie with the current worst are still offered to the
// result set, which then decides by (distance, index).
inline double admit_bound(double d) { return d + d * 1e-12 + std::numeric_limits<double>::min(); }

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
  // bound_ stays at max() until the set is full.
  [[nodiscard]] double worstDist() const { return bound_; }

  [[gnu::always_inline]] bool addPoint(double d, std::uint32_t tree_index) {
    if (groups_.empty()) {
      insert(d, tree_index);
      return true;
    }
    // Members ascend: once one is rejected, the rest would be too.
    for (std::uint32_t j = groups_.start[tree_index]; j < groups_.start[tree_index + 1]; ++j)
      if (!insert(d, groups_.members[j])) break;
    return true;
  }
  /// addPoint() for an index without duplicates (`groups` empty): the caller
  /// checks that once per leaf instead of once per candidate.
  [[gnu::always_inline]] void add_distinct(double d, std::uint32_t i) { insert(d, i); }

 private:
  [[gnu::always_inline]] bool insert(double d, std::uint32_t i) {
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
  // For knn_all(): the recentred points in the tree's order (leaf by leaf,
  // contiguous), and the leaves.
  std::vector<Eigen::Vector3d> tree_pts;
  std::vector<const Node*> leaves;
};

namespace {

void collect_leaves(const Node* node, std::vector<const Node*>& out) {
  if (node->child1 == nullptr && node->child2 == nullptr) {
    out.push_back(node);
    return;
  }
  collect_leaves(node->child1, out);
  collect_leaves(node->child2, out);
}

// k nearest of every point of one leaf: one traversal for all of them, pruned
// by the farthest current k-th distance among them (so exact for each).
class LeafBatch {
 public:
  LeafBatch(const Tree& tree, const std::vector<Eigen::Vector3d>& tree_pts, const Groups& groups, std::size_t k)
      : tree_(tree), tree_pts_(tree_pts), groups_(groups), k_(k) {}

  void run(const Node* leaf, const NeighborIndex::KnnVisitor& visit) {
    const std::size_t b = leaf->node_type.lr.left;
    const std::size_t q = leaf->node_type.lr.right - b;
    idx_.resize(q * k_);
    dist_.resize(q * k_);
    sets_.clear();
    for (std::size_t j = 0; j < q; ++j) sets_.emplace_back(k_, &idx_[j * k_], &dist_[j * k_], groups_);
    query_ = &tree_pts_[b];
    count_ = q;
    box_ = {query_[0], query_[0]};
    for (std::size_t j = 1; j < q; ++j) {
      box_.lo = box_.lo.cwiseMin(query_[j]);
      box_.hi = box_.hi.cwiseMax(query_[j]);
    }
    Box3 root;
    for (int d = 0; d < 3; ++d) {
      root.lo[d] = tree_.root_bbox[static_cast<std::size_t>(d)].low;
      root.hi[d] = tree_.root_bbox[static_cast<std::size_t>(d)].high;
    }
    bound_ = std::numeric_limits<double>::max();
    search(tree_.root_node, root);
    for (std::size_t j = 0; j < q; ++j) {
      const std::uint32_t t = tree_.vAcc[b + j];
      const std::span<const std::uint32_t> idx(&idx_[j * k_], k_);
      const std::span<const double> dist(&dist_[j * k_], k_);
      if (groups_.empty()) {
        visit(t, idx, dist);
      } else {
        for (std::uint32_t g = groups_.start[t]; g < groups_.start[t + 1]; ++g) visit(groups_.members[g], idx, dist);
      }
    }
  }

 private:
  // The largest current k-th bound among the batch's queries: a cell farther
  // than this from the batch's box holds no candidate for any of them. Cached
  // (bound_) and refreshed after each leaf scan, the only place it changes.
  [[nodiscard]] double bound() const { return bound_; }
  void refresh_bound() {
    double worst = 0.0;
    for (const auto& s : sets_) worst = std::max(worst, s.worstDist());
    bound_ = worst;
  }

  void search(const Node* node, const Box3& box) {
    if (node->child1 == nullptr && node->child2 == nullptr) {
      const auto& vacc = tree_.vAcc;
      // Queries whose own bound the cell cannot beat skip the cell: the same
      // candidates are offered to each remaining query as before (a point of
      // the cell is never closer than the cell), so results are unchanged.
      active_.clear();
      for (std::size_t j = 0; j < count_; ++j) {
        double gap = 0.0;
        for (int d = 0; d < 3; ++d) {
          const double g = std::max({0.0, box.lo[d] - query_[j][d], query_[j][d] - box.hi[d]});
          gap += g * g;
        }
        if (gap <= sets_[j].worstDist()) active_.push_back(static_cast<std::uint32_t>(j));
      }
      if (active_.empty()) return;
      const auto scan = [&](auto add) {
        for (std::size_t c = node->node_type.lr.left; c < node->node_type.lr.right; ++c) {
          const Eigen::Vector3d& p = tree_pts_[c];
          const std::uint32_t t = vacc[c];
          for (const std::uint32_t j : active_) {
            const double d = dist_sq3(query_[j].data(), p);
            if (d < sets_[j].worstDist()) add(sets_[j], d, t);
          }
        }
      };
      if (groups_.empty())
        scan([](KnnSet& s, double d, std::uint32_t t) { s.add_distinct(d, t); });
      else
        scan([](KnnSet& s, double d, std::uint32_t t) { s.addPoint(d, t); });
      refresh_bound();
      return;
    }
    const auto f = static_cast<Eigen::Index>(node->node_type.sub.divfeat);
    Box3 low = box, high = box;  // nanoflann: child1 holds values <= divlow, child2 >= divhigh
    low.hi[f] = node->node_type.sub.divlow;
    high.lo[f] = node->node_type.sub.divhigh;
    const double d1 = box_gap_sq(box_, low);
    const double d2 = box_gap_sq(box_, high);
    if (d1 <= d2) {
      if (d1 <= bound()) search(node->child1, low);
      if (d2 <= bound()) search(node->child2, high);
    } else {
      if (d2 <= bound()) search(node->child2, high);
      if (d1 <= bound()) search(node->child1, low);
    }
  }

  const Tree& tree_;
  const std::vector<Eigen::Vector3d>& tree_pts_;
  const Groups& groups_;
  std::size_t k_;
  std::vector<std::uint32_t> idx_;
  std::vector<double> dist_;
  std::vector<KnnSet> sets_;
  const Eigen::Vector3d* query_ = nullptr;
  std::size_t count_ = 0;
  Box3 box_;
  double bound_ = std::numeric_limits<double>::max();
  std::vector<std::uint32_t> active_;
};

}  // namespace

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
  m.tree_pts.resize(m.local.pts.size());
  for (std::size_t j = 0; j < m.tree_pts.size(); ++j) m.tree_pts[j] = m.local.pts[m.tree->vAcc[j]];
  collect_leaves(m.tree->root_node, m.leaves);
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

void NeighborIndex::knn_all(std::size_t k, const KnnVisitor& visit) const {
  const std::size_t n = std::min(k, size());
  if (size() == 0) return;
  if (n == 0) {
    for (std::size_t i = 0; i < size(); ++i) visit(i, {}, {});
    return;
  }
  const Impl& m = *impl_;
  detail::parallel_for(detail::Range<std::size_t>(0, m.leaves.size(), 16),
                    [&](const detail::Range<std::size_t>& range) {
                      LeafBatch batch(*m.tree, m.tree_pts, m.groups, n);
                      for (std::size_t l = range.begin(); l != range.end(); ++l) batch.run(m.leaves[l], visit);
                    });
}

double median_spacing(const NeighborIndex& index, std::size_t max_samples) {
  const std::size_t n = index.size();
  if (n < 2 || max_samples == 0) return 0.0;
  const std::size_t stride = (n + max_samples - 1) / max_samples;
  const std::size_t m = (n + stride - 1) / stride;
  std::vector<double> spacing(m);
  const auto pts = index.points();
  detail::parallel_for(detail::Range<std::size_t>(0, m, 256), [&](const detail::Range<std::size_t>& range) {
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
