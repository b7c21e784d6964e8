// NeighborIndex: a nanoflann kd-tree over recentred double coordinates, one
// tree point per distinct position, with result sets that order neighbours
// by (squared distance, index) so that equal distances (duplicate points,
// lattices) give the same answer whatever the tree's shape. The choice of nanoflann over a voxel hash grid and CGAL's
// kd-tree was made by measurement: see doc/stages.md, "Neighbour search".
// knn_all() searches its own kd-tree (tight node boxes, one traversal per
// leaf for all of the leaf's points); each tree is built on first use.
#include "svkit/neighbors.h"

#include <algorithm>
#include <bit>
#include <cmath>
#include <limits>
#include <mutex>
#include <string>
#include <utility>

#include <nanoflann.hpp>

#include "core/parallel_internal.h"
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

struct Box3 {
  Eigen::Vector3d lo, hi;
};

// A kd-tree node of knn_all()'s tree (see BatchTree): inner nodes hold
// their children's ids in a, b; leaves their points' range [a, b) in the
// tree's point order.
struct FlatNode {
  Box3 box;
  std::uint32_t a = 0, b = 0;
  bool leaf = false;
};

// Squared distance between two boxes (0 when they overlap): a lower bound of
// the distance between any point of one and any point of the other.
inline double box_gap_sq(const Box3& a, const Box3& b) {
  double d = 0.0;
  for (int i = 0; i < 3; ++i) {
    const double gap = std::max(std::max(b.lo[i] - a.hi[i], a.lo[i] - b.hi[i]), 0.0);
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
// `table`, `id` and `fill` are working buffers (their capacity is reused).
void deduplicate(std::span<const Eigen::Vector3d> pts, std::vector<Eigen::Vector3d>& unique, Groups& groups,
                 std::vector<std::uint32_t>& table, std::vector<std::uint32_t>& id, std::vector<std::uint32_t>& fill) {
  const std::size_t n = pts.size();
  std::size_t cap = 16;
  while (cap < 2 * n) cap <<= 1;
  constexpr std::uint32_t kEmpty = std::numeric_limits<std::uint32_t>::max();
  table.assign(cap, kEmpty);  // unique id per slot
  id.resize(n);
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
  groups.start.clear();
  groups.members.clear();
  if (unique.size() == n) return;
  groups.start.assign(unique.size() + 1, 0);
  for (const auto g : id) ++groups.start[g + 1];
  for (std::size_t g = 0; g < unique.size(); ++g) groups.start[g + 1] += groups.start[g];
  groups.members.resize(n);
  fill.assign(groups.start.begin(), groups.start.end() - 1);
  for (std::size_t i = 0; i < n; ++i) groups.members[fill[id[i]]++] = static_cast<std::uint32_t>(i);
}

// knn_all()'s own kd-tree over the distinct recentred points: midpoint
// splits of each node's widest axis (a median split where that would leave
// under 1/16 of the points on one side, which bounds the depth), every node
// with the tight bounding box of its points. Only speed depends on it: the
// batched search is exact for any tree.
struct BatchTree {
  std::vector<Eigen::Vector3d> pts;  // recentred points in tree order (leaf by leaf, contiguous)
  std::vector<std::uint32_t> order;  // tree position -> distinct point
  std::vector<FlatNode> nodes;       // pre-order: nodes[0] is the root
  std::vector<std::uint32_t> leaves;
};

void check_query(const Eigen::Vector3d& q) {
  if (!q.allFinite()) throw InvalidArgument("neighbour query point is not finite");
}

void check_size(std::size_t n) {
  if (n >= std::numeric_limits<std::uint32_t>::max())
    throw InvalidArgument("NeighborIndex: " + std::to_string(n) + " points exceed the 32-bit index range");
}

// The centre of the points' bounding box (recentred coordinates are then
// differences of nearby doubles); throws on a non-finite point.
Eigen::Vector3d checked_centre(std::span<const Eigen::Vector3d> points) {
  Eigen::Vector3d lo = points[0], hi = points[0];
  for (std::size_t i = 0; i < points.size(); ++i) {
    if (!points[i].allFinite())
      throw InvalidArgument("NeighborIndex: point " + std::to_string(i) + " has a non-finite coordinate");
    lo = lo.cwiseMin(points[i]);
    hi = hi.cwiseMax(points[i]);
  }
  return 0.5 * (lo + hi);
}

}  // namespace

struct NeighborIndex::Impl {
  std::vector<Eigen::Vector3d> original;
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();
  LocalPoints local;  // distinct positions, recentred
  Groups groups;      // input indices per distinct position (empty: all distinct)
  // Each search structure is built on first use (knn() and radius() use
  // nanoflann's tree, knn_all() its own), so a caller pays only for the one
  // it uses. Impl never moves (held by pointer): `tree` refers to `local`.
  std::once_flag tree_once, batch_once;
  std::unique_ptr<Tree> tree;
  BatchTree batch;
  const Tree& kd_tree();
  const BatchTree& batch_tree();
};

namespace {

// Points per leaf of the batched search's tree.
constexpr std::uint32_t kBatchLeaf = 10;

Box3 bounds_of(const Eigen::Vector3d* p, std::size_t n) {
  Box3 box{p[0], p[0]};
  for (std::size_t c = 1; c < n; ++c) {
    box.lo = box.lo.cwiseMin(p[c]);
    box.hi = box.hi.cwiseMax(p[c]);
  }
  return box;
}

// Builds the subtree of tree positions [a, b) (reordering them) and returns
// its node id.
std::uint32_t build_batch_node(BatchTree& t, std::uint32_t a, std::uint32_t b) {
  const auto id = static_cast<std::uint32_t>(t.nodes.size());
  t.nodes.emplace_back();
  const Box3 box = bounds_of(&t.pts[a], b - a);
  if (b - a <= kBatchLeaf) {
    t.nodes[id] = FlatNode{box, a, b, true};
    t.leaves.push_back(id);
    return id;
  }
  const Eigen::Vector3d extent = box.hi - box.lo;
  Eigen::Index dim = 0;
  extent.maxCoeff(&dim);
  const double cut = 0.5 * (box.lo[dim] + box.hi[dim]);
  std::uint32_t i = a, j = b;
  for (;;) {
    while (i < j && t.pts[i][dim] <= cut) ++i;
    while (i < j && t.pts[j - 1][dim] > cut) --j;
    if (i >= j) break;
    std::swap(t.pts[i], t.pts[j - 1]);
    std::swap(t.order[i], t.order[j - 1]);
  }
  std::uint32_t mid = i;
  if (std::min(mid - a, b - mid) < (b - a) / 16 || mid == a || mid == b) {
    // Too unbalanced: split at the median along dim instead.
    std::vector<std::pair<double, std::uint32_t>> key(b - a);  // (coordinate, position - a)
    for (std::uint32_t c = a; c < b; ++c) key[c - a] = {t.pts[c][dim], c - a};
    const auto half = static_cast<std::ptrdiff_t>((b - a) / 2);
    std::nth_element(key.begin(), key.begin() + half, key.end());
    const std::vector<Eigen::Vector3d> pts(t.pts.begin() + a, t.pts.begin() + b);
    const std::vector<std::uint32_t> order(t.order.begin() + a, t.order.begin() + b);
    for (std::uint32_t c = a; c < b; ++c) {
      t.pts[c] = pts[key[c - a].second];
      t.order[c] = order[key[c - a].second];
    }
    mid = a + static_cast<std::uint32_t>(half);
  }
  const std::uint32_t c1 = build_batch_node(t, a, mid);
  const std::uint32_t c2 = build_batch_node(t, mid, b);
  t.nodes[id] = FlatNode{box, c1, c2, false};
  return id;
}

// Squared distance from a point to a box (0 inside): never above the
// distance dist_sq3 gives to any point of the box (each term is rounded from
// a smaller or equal exact value, and the terms are summed in the same order).
[[gnu::always_inline]] inline double point_gap_sq(const Eigen::Vector3d& q, const Box3& b) {
  double s = 0.0;
  for (int d = 0; d < 3; ++d) {
    const double g = std::max(std::max(b.lo[d] - q[d], q[d] - b.hi[d]), 0.0);
    s += g * g;
  }
  return s;
}

// k nearest of every point of one leaf: one traversal for all of them, pruned
// by the farthest current k-th distance among them (so exact for each). Each
// query keeps its k best (distance, index) sorted by insertion in its own
// slice of dist_ / idx_, behind a sentinel slot (distance -1, below every
// distance) that ends the insertion shift without a bounds test.
class LeafBatch {
 public:
  LeafBatch(const std::vector<FlatNode>& nodes, const std::vector<Eigen::Vector3d>& tree_pts,
            const std::vector<std::uint32_t>& vacc, const Groups& groups, std::size_t k)
      : nodes_(nodes), tree_pts_(tree_pts), vacc_(vacc), groups_(groups), k_(k) {}

  void run(std::uint32_t leaf_id, const NeighborIndex::KnnVisitor& visit) {
    const FlatNode& leaf = nodes_[leaf_id];
    const std::size_t b = leaf.a;
    const std::size_t q = leaf.b - leaf.a;
    const std::size_t stride = k_ + 1;
    idx_.resize(q * stride);
    dist_.resize(q * stride);
    sets_.resize(q);
    for (std::size_t j = 0; j < q; ++j) {
      dist_[j * stride] = -1.0;
      idx_[j * stride] = 0;
      sets_[j] = Set{&dist_[j * stride + 1], &idx_[j * stride + 1], 0, std::numeric_limits<double>::max()};
    }
    query_ = &tree_pts_[b];
    box_ = leaf.box;  // the queries' own bounding box
    bound_ = std::numeric_limits<double>::max();
    search(0);
    for (std::size_t j = 0; j < q; ++j) {
      const std::uint32_t t = vacc_[b + j];
      const std::span<const std::uint32_t> idx(sets_[j].idx, k_);
      const std::span<const double> dist(sets_[j].dist, k_);
      if (groups_.empty()) {
        visit(t, idx, dist);
      } else {
        for (std::uint32_t g = groups_.start[t]; g < groups_.start[t + 1]; ++g) visit(groups_.members[g], idx, dist);
      }
    }
  }

 private:
  // One query's k best (distance, index), sorted by insertion; dist[-1] is a
  // sentinel (-1, below every distance) that ends the insertion shift
  // without a bounds test.
  struct Set {
    double* dist;
    std::uint32_t* idx;
    std::size_t count;
    double worst;  // admit bound of the k-th (max() until full)
  };

  // Offers (d, i) to s; false when it is not among the k best.
  [[gnu::always_inline]] bool insert(Set& s, double d, std::uint32_t i) const {
    std::size_t pos;
    if (s.count == k_) {
      if (!before(d, i, s.dist[k_ - 1], s.idx[k_ - 1])) return false;
      pos = k_ - 1;
    } else {
      pos = s.count++;
    }
    while (before(d, i, s.dist[pos - 1], s.idx[pos - 1])) {
      s.dist[pos] = s.dist[pos - 1];
      s.idx[pos] = s.idx[pos - 1];
      --pos;
    }
    s.dist[pos] = d;
    s.idx[pos] = i;
    if (s.count == k_) s.worst = admit_bound(s.dist[k_ - 1]);
    return true;
  }

  // Every node reached here may hold a candidate for some query; a child
  // farther from the batch's box than the largest current k-th bound among
  // the queries (bound_, refreshed after each leaf scan, the only place it
  // changes) holds none.
  void search(std::uint32_t id) {
    const FlatNode& node = nodes_[id];
    if (node.leaf) {
      scan(node);
      return;
    }
    const double d1 = box_gap_sq(box_, nodes_[node.a].box);
    const double d2 = box_gap_sq(box_, nodes_[node.b].box);
    if (d1 <= d2) {
      if (d1 <= bound_) search(node.a);
      if (d2 <= bound_) search(node.b);
    } else {
      if (d2 <= bound_) search(node.b);
      if (d1 <= bound_) search(node.a);
    }
  }

  void scan(const FlatNode& leaf) {
    double bound = 0.0;
    for (std::size_t j = 0; j < sets_.size(); ++j) {
      Set& s = sets_[j];
      const Eigen::Vector3d& q = query_[j];
      // A query whose own bound the leaf's box cannot beat skips the leaf:
      // a point of the leaf is never closer than its box.
      if (point_gap_sq(q, leaf.box) <= s.worst) {
        for (std::uint32_t c = leaf.a; c < leaf.b; ++c) {
          const double d = dist_sq3(q.data(), tree_pts_[c]);
          if (!(d < s.worst)) continue;
          const std::uint32_t t = vacc_[c];
          if (groups_.empty()) {
            insert(s, d, t);
          } else {
            // Members ascend: once one is rejected, the rest would be too.
            for (std::uint32_t g = groups_.start[t]; g < groups_.start[t + 1]; ++g)
              if (!insert(s, d, groups_.members[g])) break;
          }
        }
      }
      bound = std::max(bound, s.worst);
    }
    bound_ = bound;
  }

  const std::vector<FlatNode>& nodes_;
  const std::vector<Eigen::Vector3d>& tree_pts_;
  const std::vector<std::uint32_t>& vacc_;
  const Groups& groups_;
  std::size_t k_;
  std::vector<std::uint32_t> idx_;  // per query: sentinel slot, then k slots
  std::vector<double> dist_;
  std::vector<Set> sets_;
  const Eigen::Vector3d* query_ = nullptr;
  Box3 box_;
  double bound_ = std::numeric_limits<double>::max();
};

// The tree over t.pts (filled): t.order, t.nodes and t.leaves are rebuilt
// (their capacity reused).
void build_batch_tree(BatchTree& t) {
  t.order.resize(t.pts.size());
  for (std::size_t j = 0; j < t.order.size(); ++j) t.order[j] = static_cast<std::uint32_t>(j);
  t.nodes.clear();
  t.leaves.clear();
  // On the HDL-32E frames a leaf holds 6.8 points on average (1-10), which
  // makes 0.29 n nodes, for voxel centres at 0.05-0.2 m and for the raw
  // points alike. Room for n / 2: reserving touches no memory, and regrowing
  // copies every node. A worst-case 2 n reservation would ask a system that
  // does not overcommit for 128 bytes of address space per point.
  t.nodes.reserve(t.pts.size() / 2 + 64);
  build_batch_node(t, 0, static_cast<std::uint32_t>(t.pts.size()));
}

// k >= 1 nearest of every tree point, one traversal per leaf, in parallel.
void batched_knn(const BatchTree& t, const Groups& groups, std::size_t k, const NeighborIndex::KnnVisitor& visit) {
  detail::parallel_for(detail::Range<std::size_t>(0, t.leaves.size(), 16),
                       [&](const detail::Range<std::size_t>& range) {
                         LeafBatch batch(t.nodes, t.pts, t.order, groups, k);
                         for (std::size_t l = range.begin(); l != range.end(); ++l) batch.run(t.leaves[l], visit);
                       });
}

}  // namespace

NeighborIndex::NeighborIndex() : impl_(std::make_unique<Impl>()) {}

NeighborIndex::NeighborIndex(std::span<const Eigen::Vector3d> points) : impl_(std::make_unique<Impl>()) {
  check_size(points.size());
  Impl& m = *impl_;
  m.original.assign(points.begin(), points.end());
  if (points.empty()) return;
  m.centre = checked_centre(points);
  std::vector<std::uint32_t> table, id, fill;
  deduplicate(m.original, m.local.pts, m.groups, table, id, fill);
  for (auto& p : m.local.pts) p -= m.centre;
}

const Tree& NeighborIndex::Impl::kd_tree() {
  std::call_once(tree_once, [this] {
    tree = std::make_unique<Tree>(3, local, nanoflann::KDTreeSingleIndexAdaptorParams(kLeafSize));
  });
  return *tree;
}

const BatchTree& NeighborIndex::Impl::batch_tree() {
  std::call_once(batch_once, [this] {
    batch.pts = local.pts;
    build_batch_tree(batch);
  });
  return batch;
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
  impl_->kd_tree().findNeighbors(set, local.data(), nanoflann::SearchParams());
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
  impl_->kd_tree().findNeighbors(set, local.data(), nanoflann::SearchParams());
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
  batched_knn(impl_->batch_tree(), impl_->groups, n, visit);
}

NeighborLists neighbor_lists(const NeighborIndex& index, std::size_t k) { return neighbor_lists(index, k, {}); }

// Rows from knn_all(k + 1, ...): knn(points()[i], k + 1) for every i, bit for
// bit, with one tree traversal per kd-tree leaf instead of one per point.
// Every row is written whole.
NeighborLists neighbor_lists(const NeighborIndex& index, std::size_t k, const NeighborRowVisitor& visit_row) {
  NeighborLists out;
  out.k = k;
  const std::size_t n = index.size();
  if (k == 0 || n == 0) return out;
  out.indices.resize(n * k);
  index.knn_all(k + 1, [&](std::size_t i, std::span<const std::uint32_t> idx, std::span<const double>) {
    std::uint32_t* row = out.indices.data() + i * k;
    std::size_t m = 0;
    if (idx.size() == k + 1 && idx[0] == i) {  // the usual case: i itself first
      std::copy(idx.begin() + 1, idx.end(), row);
      m = k;
    } else {
      for (const std::uint32_t j : idx)
        if (j != i && m < k) row[m++] = j;
    }
    for (; m < k; ++m) row[m] = static_cast<std::uint32_t>(i);
    if (visit_row) visit_row(i, std::span<const std::uint32_t>(row, k));
  });
  return out;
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
