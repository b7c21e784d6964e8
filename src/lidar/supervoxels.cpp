// Variable-scale supervoxels (S1 steps 2-4). Everything here is sequential
// or writes per-index slots, so results never depend on the thread count:
//  - neighbour lists: one kNN query per voxel (parallel, own rows);
//  - seeds: voxels grouped by seed cube (sort by cube key), the minimum count
//    from the median count of the cubes nearest in range;
//  - growth: per expansion, bids (candidate, supervoxel, D) are collected in
//    supervoxel order and resolved by (D, id), so the order is defined;
//  - adjacency: touching pairs by one sweep over the sorted voxel keys,
//    reliable pairs through a grid of the centres, each list sorted by a
//    counting pass over the smaller id.
#include "svkit/supervoxels.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <numbers>
#include <string>

#include <Eigen/Eigenvalues>

#include "core/json_internal.h"
#include "core/parallel_internal.h"
#include "svkit/error.h"
#include "svkit/neighbors.h"
#include "core/text_internal.h"

namespace svkit {
namespace {

constexpr int kAxisBits = 21;  // voxel key layout of voxel_grid.h
constexpr std::uint64_t kAxisMask = (std::uint64_t{1} << kAxisBits) - 1;


void require(bool ok, const std::string& what) {
  if (!ok) throw InvalidArgument(what);
}

void check_normals(const Voxels& voxels, std::span<const Eigen::Vector3f> normals, const char* stage) {
  if (normals.size() != voxels.size())
    throw InvalidArgument(std::string(stage) + ": " + std::to_string(normals.size()) + " normals for " +
                          std::to_string(voxels.size()) + " voxels");
}

std::uint64_t pack_key(std::uint64_t x, std::uint64_t y, std::uint64_t z) {
  return x | (y << kAxisBits) | (z << (2 * kAxisBits));
}

/// Coordinate `axis` (0 = x, 1 = y, 2 = z) of a key made by pack_key.
std::uint64_t key_axis(std::uint64_t key, int axis) { return (key >> (axis * kAxisBits)) & kAxisMask; }

}  // namespace

// ---------------------------------------------------------------------------
// Seeding

namespace {

/// (cube key, voxel) for every voxel, ascending: by cube, then by voxel.
using CubeOrder = std::vector<std::pair<std::uint64_t, std::uint32_t>>;

/// An occupied seed cube: its run [begin, end) of the cube order.
struct Cube {
  std::uint64_t key = 0;
  std::size_t begin = 0, end = 0;
  double range = 0.0;  ///< distance from the sensor to the mean of its voxel centroids
  std::uint32_t count = 0;
};

// Cube grouping, first half: the cube order. A voxel's cube comes from its
// centroid relative to the grid origin, so the cubes move with a translated
// input.
CubeOrder cube_order(const Voxels& voxels, double S) {
  const std::size_t n = voxels.size();
  CubeOrder order(n);
  for (std::size_t v = 0; v < n; ++v) {
    const Eigen::Vector3d local = (voxels.centroids[v] - voxels.origin) / S;
    std::uint64_t c[3];
    for (int a = 0; a < 3; ++a)
      c[a] = static_cast<std::uint64_t>(std::clamp(std::floor(local[a]), 0.0, double(kAxisMask)));
    order[v] = {pack_key(c[0], c[1], c[2]), static_cast<std::uint32_t>(v)};
  }
  std::sort(order.begin(), order.end());
  return order;
}

// Cube grouping, second half: one Cube per run of equal keys, in key order.
// The mean is summed relative to the grid origin, for precision far from it.
std::vector<Cube> group_cubes(const Voxels& voxels, const CubeOrder& order, const Eigen::Vector3d& sensor) {
  const std::size_t n = order.size();
  std::vector<Cube> cubes;
  for (std::size_t i = 0; i < n;) {
    std::size_t j = i;
    Eigen::Vector3d mean = Eigen::Vector3d::Zero();
    while (j < n && order[j].first == order[i].first) {
      mean += voxels.centroids[order[j].second] - voxels.origin;
      ++j;
    }
    mean /= double(j - i);
    Cube c;
    c.key = order[i].first;
    c.begin = i;
    c.end = j;
    c.count = static_cast<std::uint32_t>(j - i);
    c.range = (mean + voxels.origin - sensor).norm();
    cubes.push_back(c);
    i = j;
  }
  return cubes;
}

// Reference counts by range: per cube, the median count of the
// `range_window` cubes nearest in range. The window is a run of ranks in
// (range, cube) order, centred on the cube's rank and shifted to lie within
// the ranks there are; an even window's median is the mean of its two
// middle counts.
std::vector<double> reference_counts(const std::vector<Cube>& cubes, int range_window) {
  std::vector<std::uint32_t> by_range(cubes.size());
  for (std::size_t i = 0; i < cubes.size(); ++i) by_range[i] = static_cast<std::uint32_t>(i);
  std::sort(by_range.begin(), by_range.end(), [&](std::uint32_t a, std::uint32_t b) {
    return cubes[a].range < cubes[b].range || (cubes[a].range == cubes[b].range && a < b);
  });
  const std::size_t w = std::min<std::size_t>(static_cast<std::size_t>(range_window), cubes.size());
  std::vector<double> reference(cubes.size());
  // The window [lo, lo + w) of ranks only slides forward, one rank at a
  // time: its counts are kept sorted, one count replaced per step.
  std::vector<std::uint32_t> window(w);
  for (std::size_t j = 0; j < w; ++j) window[j] = cubes[by_range[j]].count;
  std::sort(window.begin(), window.end());
  std::size_t window_lo = 0;
  for (std::size_t r = 0; r < by_range.size(); ++r) {
    std::size_t lo = r >= w / 2 ? r - w / 2 : 0;
    lo = std::min(lo, by_range.size() - w);
    for (; window_lo < lo; ++window_lo) {
      auto p = static_cast<std::size_t>(
          std::lower_bound(window.begin(), window.end(), cubes[by_range[window_lo]].count) - window.begin());
      window[p] = cubes[by_range[window_lo + w]].count;
      for (; p + 1 < w && window[p + 1] < window[p]; ++p) std::swap(window[p], window[p + 1]);
      for (; p > 0 && window[p - 1] > window[p]; --p) std::swap(window[p - 1], window[p]);
    }
    double med = window[w / 2];
    if (w % 2 == 0) med = 0.5 * (med + window[w / 2 - 1]);  // the largest of the lower half
    reference[by_range[r]] = med;
  }
  return reference;
}

// Octree splitting and seed choice inside the seed cubes. A cell is a range
// work_[b, e) of voxel ids, first a cube's run of the cube order; a cell
// that splits is reordered in place by octant (a stable counting sort
// through scratch_), so each octant is a sub-range and recurses there.
// Seeds are appended in visiting order: cubes in key order, then octants
// depth first in octant order.
class CellSeeder {
 public:
  CellSeeder(const Voxels& voxels, std::span<const Eigen::Vector3f> normals, const SeedParams& params,
             std::vector<std::uint32_t> work, SupervoxelSeeds& out)
      : voxels_(voxels), normals_(normals), params_(params), work_(std::move(work)), scratch_(work_.size()),
        out_(out) {}

  /// The cell [b, e) at octree `level`, with its corner relative to the grid
  /// origin and its edge: split, or else seeded if it holds enough voxels
  /// (min_fraction x its cube's reference count, scaled by the cell's area).
  void visit(std::size_t b, std::size_t e, const Eigen::Vector3d& corner, double edge, int level,
             double reference_count) {
    if (split(b, e, corner, edge, level, reference_count)) return;
    const double need =
        std::max<double>(params_.min_voxels, params_.min_fraction * reference_count * std::pow(0.25, level));
    seed(b, e, corner, edge, need);
  }

 private:
  std::size_t octant(std::uint32_t v, const Eigen::Vector3d& corner, double h) const {
    const Eigen::Vector3d q = voxels_.centroids[v] - voxels_.origin - corner;
    return static_cast<std::size_t>((q.x() >= h) | (q.y() >= h) << 1 | (q.z() >= h) << 2);
  }

  // Octree split: a cell above the last level, whose octants would be at
  // least two voxels wide, splits when two or more octants are full (hold
  // split_fill x (octant edge / voxel size)^2 voxels: a surface crossing
  // them). Returns whether it split.
  bool split(std::size_t b, std::size_t e, const Eigen::Vector3d& corner, double edge, int level,
             double reference_count) {
    const double h = 0.5 * edge;
    const double vs = voxels_.voxel_size;
    if (!(level < params_.seed_levels && h >= 2.0 * vs)) return false;
    std::array<std::size_t, 9> start{};
    for (std::size_t j = b; j < e; ++j) ++start[octant(work_[j], corner, h) + 1];
    const double full = params_.split_fill * (h / vs) * (h / vs);
    int full_octants = 0;
    for (std::size_t k = 0; k < 8; ++k) full_octants += double(start[k + 1]) >= full;
    if (full_octants < 2) return false;
    for (std::size_t k = 0; k < 8; ++k) start[k + 1] += start[k];
    std::array<std::size_t, 9> fill = start;
    for (std::size_t j = b; j < e; ++j) scratch_[b + fill[octant(work_[j], corner, h)]++] = work_[j];  // stable
    std::copy(scratch_.begin() + static_cast<std::ptrdiff_t>(b), scratch_.begin() + static_cast<std::ptrdiff_t>(e),
              work_.begin() + static_cast<std::ptrdiff_t>(b));
    for (std::size_t k = 0; k < 8; ++k) {
      const std::size_t ob = b + start[k], oe = b + start[k + 1];
      if (ob == oe) continue;
      const Eigen::Vector3d c2 = corner + Eigen::Vector3d((k & 1) * h, ((k >> 1) & 1) * h, ((k >> 2) & 1) * h);
      visit(ob, oe, c2, h, level + 1, reference_count);
    }
    return true;
  }

  // Seed choice: a cell with at least `need` voxels seeds at its voxel
  // nearest to the cell's centre (ties: the smaller id), with the normalised
  // sum of its voxels' normals (the seed voxel's own where that sum is zero)
  // and the cell's edge as its size. A cell with fewer is counted as dropped.
  void seed(std::size_t b, std::size_t e, const Eigen::Vector3d& corner, double edge, double need) {
    if (double(e - b) < need) {
      ++out_.dropped_cubes;
      return;
    }
    const Eigen::Vector3d centre = corner + Eigen::Vector3d::Constant(0.5 * edge);
    std::uint32_t best = work_[b];
    double best_d = std::numeric_limits<double>::infinity();
    Eigen::Vector3d nsum = Eigen::Vector3d::Zero();
    for (std::size_t j = b; j < e; ++j) {
      const std::uint32_t v = work_[j];
      const double d = (voxels_.centroids[v] - voxels_.origin - centre).squaredNorm();
      if (d < best_d || (d == best_d && v < best)) {
        best_d = d;
        best = v;
      }
      nsum += normals_[v].cast<double>();
    }
    const double len = nsum.norm();
    out_.voxels.push_back(best);
    out_.normals.push_back(len > 0.0 ? Eigen::Vector3f((nsum / len).cast<float>()) : normals_[best]);
    out_.sizes.push_back(static_cast<float>(edge));
  }

  const Voxels& voxels_;
  std::span<const Eigen::Vector3f> normals_;
  const SeedParams& params_;
  std::vector<std::uint32_t> work_, scratch_;
  SupervoxelSeeds& out_;
};

}  // namespace

void SeedParams::validate() const {
  require(seed_size > 0.0 && std::isfinite(seed_size), "seed size must be finite and > 0, got " +
      detail::format_number(seed_size, 10));
  require(min_fraction >= 0.0 && min_fraction <= 1.0, "seed min_fraction must be in [0, 1], got " +
      detail::format_number(min_fraction, 10));
  require(min_voxels >= 1, "seed min_voxels must be >= 1, got " + std::to_string(min_voxels));
  require(range_window >= 1, "seed range_window must be >= 1, got " + std::to_string(range_window));
  require(seed_levels >= 0 && seed_levels <= 8, "seed levels must be in [0, 8], got " + std::to_string(seed_levels));
  require(split_fill >= 0.0 && std::isfinite(split_fill), "seed split fill must be finite and >= 0, got " +
      detail::format_number(split_fill, 10));
}

std::string SeedParams::to_json() const {
  return detail::json_text({
      {"seed_size", seed_size}, {"min_fraction", min_fraction}, {"min_voxels", min_voxels},
      {"range_window", range_window}, {"seed_levels", seed_levels}, {"split_fill", split_fill}});
}

SupervoxelSeeds seed_variable_scale(const Voxels& voxels, std::span<const Eigen::Vector3f> normals,
                                    const Eigen::Vector3d& sensor, const SeedParams& params) {
  params.validate();
  require(sensor.allFinite(), "sensor position must be finite");
  check_normals(voxels, normals, "seed_variable_scale");
  if (voxels.size() > 0 && params.seed_size < voxels.voxel_size)
    throw InvalidArgument("seed size " + detail::format_number(params.seed_size, 10) +
        " is smaller than the voxel size " +
                          detail::format_number(voxels.voxel_size, 10));
  SupervoxelSeeds out;
  out.seed_size = params.seed_size;
  const std::size_t n = voxels.size();
  if (n == 0) return out;

  const double S = params.seed_size;
  const CubeOrder order = cube_order(voxels, S);
  const std::vector<Cube> cubes = group_cubes(voxels, order, sensor);
  out.cubes = cubes.size();
  const std::vector<double> reference = reference_counts(cubes, params.range_window);

  std::vector<std::uint32_t> work(n);
  for (std::size_t j = 0; j < n; ++j) work[j] = order[j].second;
  CellSeeder seeder(voxels, normals, params, std::move(work), out);
  for (std::size_t ci = 0; ci < cubes.size(); ++ci) {
    const Cube& c = cubes[ci];
    const Eigen::Vector3d corner(double(key_axis(c.key, 0)) * S, double(key_axis(c.key, 1)) * S,
                                 double(key_axis(c.key, 2)) * S);
    seeder.visit(c.begin, c.end, corner, S, 0, reference[ci]);
  }
  return out;
}

// ---------------------------------------------------------------------------
// Growth

namespace {

// One growth (S1 step 3) from the seeds: the inputs, the labels it writes
// and its working arrays. Invariants between expansions: a voxel's label,
// once set, never changes; each supervoxel's sums, centre and normal are
// those of its current members; the active supervoxels are those with open
// members (members that may still bid), ascending.
class Growth {
 public:
  Growth(const Voxels& voxels, std::span<const Eigen::Vector3f> normals, const NeighborLists& lists,
         const SupervoxelSeeds& seeds, const GrowParams& params, std::vector<std::int32_t>& label)
      : voxels_(voxels), normals_(normals), lists_(lists), seeds_(seeds), params_(params), label_(label),
        n_(voxels.size()), ns_(seeds.size()) {}

  void start();
  /// One expansion with neighbour count K: bid, resolve, update, reopen.
  /// Returns the voxels it assigned.
  std::size_t expand(int K) {
    bid(K);
    resolve();
    update();
    reopen();
    return fresh_.size();
  }
  void finish(Supervoxels& out) const;

 private:
  struct Bid {
    std::uint32_t voxel;
    std::uint32_t sv;
    double d2;  // D^2: the same order as D
  };

  /// Coordinates relative to the grid origin keep the sums accurate far from
  /// the origin; computed where needed (the same bits as a stored copy,
  /// without its n x 24 bytes).
  Eigen::Vector3d local(std::size_t v) const { return voxels_.centroids[v] - voxels_.origin; }

  void bid(int K);
  bool bid_from(std::uint32_t m, std::uint32_t s, int K);
  void resolve();
  void update();
  void reopen();

  const Voxels& voxels_;
  std::span<const Eigen::Vector3f> normals_;
  const NeighborLists& lists_;
  const SupervoxelSeeds& seeds_;
  const GrowParams& params_;
  std::vector<std::int32_t>& label_;
  const std::size_t n_, ns_;

  // Per supervoxel.
  std::vector<Eigen::Vector3d> psum_, nsum_, centre_, snormal_;
  std::vector<Eigen::Matrix3d> outer_;  // sum of (p - seed)(p - seed)^T
  std::vector<std::uint32_t> count_;
  std::vector<double> reach_sq_, wspace_;
  // Per voxel.
  std::vector<std::uint8_t> scan_from_;  // the start of the row's unassigned part (k_max <= 255)
  std::vector<double> best_d_;           // infinity except during resolve
  std::vector<std::uint32_t> best_s_;
  // Open members, grouped by active supervoxel: active_[i]'s are
  // open_[open_begin_[i] .. open_begin_[i + 1]), in the order they joined
  // (kept members first, then the new ones). One flat list, so the growth
  // allocates nothing per supervoxel.
  std::vector<std::uint32_t> active_, open_, open_begin_, next_active_;
  // One expansion.
  std::vector<Bid> bids_;
  std::vector<std::uint32_t> kept_, kept_begin_;  // members staying open, grouped like open_
  std::vector<std::uint32_t> fresh_;              // new members, grouped by supervoxel
  std::vector<std::uint32_t> fresh_sv_;           // the supervoxels of the groups, ascending
  std::vector<std::uint32_t> fresh_begin_;
};

// Initialise: each seed voxel is the only member, and the only open member,
// of its supervoxel, and every supervoxel is active. Per supervoxel, R = its
// seed cell's edge (variable scale) gives the reach (reach_factor R)^2 of
// its bids and the spatial weight mu / (3 R^2). Throws on a seed voxel out
// of range or used twice.
void Growth::start() {
  psum_.resize(ns_);
  nsum_.resize(ns_);
  centre_.resize(ns_);
  snormal_.resize(ns_);
  count_.assign(ns_, 1);
  outer_.assign(ns_, Eigen::Matrix3d::Zero());
  open_.reserve(ns_);
  for (std::size_t s = 0; s < ns_; ++s) {
    const std::uint32_t v = seeds_.voxels[s];
    if (v >= n_) throw InvalidArgument("grow_supervoxels: seed voxel " + std::to_string(v) + " out of range");
    if (label_[v] != Supervoxels::kUnassigned)
      throw InvalidArgument("grow_supervoxels: voxel " + std::to_string(v) + " seeds twice");
    label_[v] = static_cast<std::int32_t>(s);
    psum_[s] = local(v);
    centre_[s] = local(v);
    nsum_[s] = normals_[v].cast<double>();
    snormal_[s] = seeds_.normals[s].cast<double>().normalized();
    if (!snormal_[s].allFinite()) snormal_[s] = normals_[v].cast<double>();
    open_.push_back(v);
  }
  reach_sq_.resize(ns_);
  wspace_.resize(ns_);
  for (std::size_t s = 0; s < ns_; ++s) {
    const double R = seeds_.sizes.size() == ns_ ? double(seeds_.sizes[s]) : seeds_.seed_size;
    reach_sq_[s] = std::pow(params_.reach_factor * R, 2);
    wspace_[s] = params_.spatial_weight / (3.0 * R * R);
  }
  scan_from_.assign(n_, 0);
  best_d_.assign(n_, std::numeric_limits<double>::infinity());
  best_s_.assign(n_, 0);
  active_.resize(ns_);
  open_begin_.resize(ns_ + 1);
  for (std::size_t s = 0; s < ns_; ++s) active_[s] = static_cast<std::uint32_t>(s);
  for (std::size_t s = 0; s <= ns_; ++s) open_begin_[s] = static_cast<std::uint32_t>(s);
}

// Bid: every open member of every active supervoxel bids for its unassigned
// neighbours within reach (bid_from). Bids come in active order, so in
// ascending supervoxel order. kept_ receives the members that stay open: a
// member stays open while K can still grow or a candidate may come into
// reach as the centre moves. Every voxel bid on is assigned in this
// expansion, so a member whose candidates all got a bid would find none
// next time: it closes now (the same bids, one row read fewer per member).
void Growth::bid(int K) {
  const bool last_k = K == params_.k_max;
  bids_.clear();
  kept_.clear();
  kept_begin_.clear();
  for (std::size_t ai = 0; ai < active_.size(); ++ai) {
    const std::uint32_t s = active_[ai];
    kept_begin_.push_back(static_cast<std::uint32_t>(kept_.size()));
    for (std::uint32_t oi = open_begin_[ai]; oi < open_begin_[ai + 1]; ++oi) {
      const std::uint32_t m = open_[oi];
      const bool out_of_reach = bid_from(m, s, K);
      if (out_of_reach || (!last_k && scan_from_[m] < params_.k_max)) kept_.push_back(m);
    }
  }
  kept_begin_.push_back(static_cast<std::uint32_t>(kept_.size()));
}

// Member m of supervoxel s bids, with D^2 = mu / (3 R^2) ds^2 + theta dn^2,
// for each unassigned voxel among its K nearest neighbours within reach of
// the centre, in row order. Returns whether an unassigned one was out of
// reach. The row's assigned prefix is skipped for good (labels never go back).
bool Growth::bid_from(std::uint32_t m, std::uint32_t s, int K) {
  const auto row = lists_.row(m);
  const Eigen::Vector3d& c = centre_[s];
  const Eigen::Vector3d& normal = snormal_[s];
  bool out_of_reach = false;
  int j = scan_from_[m];
  while (j < K && label_[row[j]] != Supervoxels::kUnassigned) ++j;
  scan_from_[m] = static_cast<std::uint8_t>(j);
  for (; j < K; ++j) {
    const std::uint32_t q = row[j];
    if (label_[q] != Supervoxels::kUnassigned) continue;
    const double ds2 = (local(q) - c).squaredNorm();
    if (ds2 > reach_sq_[s]) {
      out_of_reach = true;
      continue;
    }
    const double dn = 1.0 - normal.dot(normals_[q].cast<double>());
    bids_.push_back(Bid{q, s, wspace_[s] * ds2 + params_.normal_weight * dn * dn});
  }
  return out_of_reach;
}

// Resolve: each voxel bid on joins the supervoxel of its smallest (D, id)
// bid. Bids come in supervoxel order, so the winners come grouped by
// supervoxel: fresh_[fresh_begin_[g] .. fresh_begin_[g + 1]) joined
// fresh_sv_[g], ascending. best_d_ is back to infinity afterwards.
void Growth::resolve() {
  for (const Bid& b : bids_) {
    if (b.d2 < best_d_[b.voxel] || (b.d2 == best_d_[b.voxel] && b.sv < best_s_[b.voxel])) {
      best_d_[b.voxel] = b.d2;
      best_s_[b.voxel] = b.sv;
    }
  }
  fresh_.clear();
  fresh_sv_.clear();
  fresh_begin_.clear();
  for (const Bid& b : bids_) {
    if (label_[b.voxel] != Supervoxels::kUnassigned || best_s_[b.voxel] != b.sv) continue;
    label_[b.voxel] = static_cast<std::int32_t>(b.sv);
    if (fresh_sv_.empty() || fresh_sv_.back() != b.sv) {
      fresh_sv_.push_back(b.sv);
      fresh_begin_.push_back(static_cast<std::uint32_t>(fresh_.size()));
    }
    fresh_.push_back(b.voxel);
  }
  fresh_begin_.push_back(static_cast<std::uint32_t>(fresh_.size()));
  for (const Bid& b : bids_) best_d_[b.voxel] = std::numeric_limits<double>::infinity();
}

// Update: the sums, count, centre and normal of each supervoxel that gained
// members, the new members added in the order they joined.
void Growth::update() {
  for (std::size_t g = 0; g < fresh_sv_.size(); ++g) {
    const std::uint32_t s = fresh_sv_[g];
    const std::uint32_t b = fresh_begin_[g], e = fresh_begin_[g + 1];
    const Eigen::Vector3d base = local(seeds_.voxels[s]);
    for (std::uint32_t i = b; i < e; ++i) {
      const std::uint32_t v = fresh_[i];
      const Eigen::Vector3d q = local(v) - base;
      outer_[s].noalias() += q * q.transpose();
      psum_[s] += local(v);
      nsum_[s] += normals_[v].cast<double>();
    }
    count_[s] += e - b;
    centre_[s] = psum_[s] / double(count_[s]);
    const double len = nsum_[s].norm();
    if (len > 0.0) snormal_[s] = nsum_[s] / len;
  }
}

// Reopen: the next open lists, per active supervoxel its kept members, then
// its new ones (fresh_sv_ is ascending, a subsequence of active_).
// Supervoxels left without open members can never grow again and drop out
// of the active set, so each expansion's work follows the frontier, not the
// number of supervoxels.
void Growth::reopen() {
  open_.clear();
  next_active_.clear();
  std::size_t g = 0;
  for (std::size_t ai = 0; ai < active_.size(); ++ai) {
    const std::uint32_t s = active_[ai];
    const auto begin = static_cast<std::uint32_t>(open_.size());
    open_.insert(open_.end(), kept_.begin() + kept_begin_[ai], kept_.begin() + kept_begin_[ai + 1]);
    if (g < fresh_sv_.size() && fresh_sv_[g] == s) {
      open_.insert(open_.end(), fresh_.begin() + fresh_begin_[g], fresh_.begin() + fresh_begin_[g + 1]);
      ++g;
    }
    if (open_.size() == begin) continue;
    open_begin_[next_active_.size()] = begin;
    next_active_.push_back(s);
  }
  open_begin_[next_active_.size()] = static_cast<std::uint32_t>(open_.size());
  active_.swap(next_active_);
}

// Finish: per supervoxel its centre (back in input coordinates), normal,
// width and voxel and point counts, and its seed voxel.
void Growth::finish(Supervoxels& out) const {
  out.centres.resize(ns_);
  out.normals.resize(ns_);
  out.widths.resize(ns_);
  out.voxel_counts = count_;
  out.point_counts.assign(ns_, 0);
  out.seed_voxels = seeds_.voxels;
  for (std::size_t s = 0; s < ns_; ++s) {
    out.centres[s] = centre_[s] + voxels_.origin;
    out.normals[s] = snormal_[s].cast<float>();
    // Variance-equivalent length along the principal axis: sqrt(12 lambda_1)
    // of the members' covariance (relative to the seed voxel for precision).
    const Eigen::Vector3d m = centre_[s] - local(seeds_.voxels[s]);
    const Eigen::Matrix3d cov = outer_[s] / double(count_[s]) - m * m.transpose();
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es;
    es.computeDirect(cov, Eigen::EigenvaluesOnly);
    const double l1 = std::max(0.0, es.eigenvalues()(2));
    out.widths[s] = static_cast<float>(std::max(voxels_.voxel_size, std::sqrt(12.0 * l1)));
  }
  for (std::size_t v = 0; v < n_; ++v)
    if (label_[v] >= 0)
      out.point_counts[static_cast<std::size_t>(label_[v])] += voxels_.counts.empty() ? 1 : voxels_.counts[v];
}

}  // namespace

void GrowParams::validate() const {
  require(spatial_weight >= 0.0 && std::isfinite(spatial_weight),
          "spatial weight mu must be finite and >= 0, got " + detail::format_number(spatial_weight, 10));
  require(normal_weight >= 0.0 && std::isfinite(normal_weight),
          "normal weight theta must be finite and >= 0, got " + detail::format_number(normal_weight, 10));
  require(spatial_weight + normal_weight > 0.0, "spatial and normal weights must not both be 0");
  require(reach_factor > 0.0 && std::isfinite(reach_factor),
          "reach factor must be finite and > 0, got " + detail::format_number(reach_factor, 10));
  require(k_initial >= 1, "k_initial must be >= 1, got " + std::to_string(k_initial));
  require(k_step >= 0, "k_step must be >= 0, got " + std::to_string(k_step));
  require(k_max >= k_initial, "k_max (" + std::to_string(k_max) + ") must be >= k_initial (" +
                                  std::to_string(k_initial) + ")");
  require(max_expansions >= 1, "max_expansions must be >= 1, got " + std::to_string(max_expansions));
}

std::string GrowParams::to_json() const {
  return detail::json_text({
      {"spatial_weight", spatial_weight}, {"normal_weight", normal_weight}, {"reach_factor", reach_factor},
      {"k_initial", k_initial}, {"k_step", k_step}, {"k_max", k_max}, {"max_expansions", max_expansions}});
}

Supervoxels grow_supervoxels(const Voxels& voxels, std::span<const Eigen::Vector3f> normals,
                             const NeighborLists& lists, const SupervoxelSeeds& seeds, const GrowParams& params,
                             const ProgressCallback& progress) {
  params.validate();
  check_normals(voxels, normals, "grow_supervoxels");
  const std::size_t n = voxels.size();
  const std::size_t ns = seeds.size();
  if (seeds.normals.size() != ns) throw InvalidArgument("grow_supervoxels: seed normals do not match the seeds");
  if (n > 0 && lists.size() != n)
    throw InvalidArgument("grow_supervoxels: neighbour lists for " + std::to_string(lists.size()) + " points, " +
                          std::to_string(n) + " voxels");
  if (n > 0 && lists.k < static_cast<std::size_t>(params.k_max))
    throw InvalidArgument("grow_supervoxels: neighbour lists have k = " + std::to_string(lists.k) +
                          " < k_max = " + std::to_string(params.k_max));
  if (ns > 0 && !(seeds.seed_size > 0.0)) throw InvalidArgument("grow_supervoxels: seeds carry no seed size");

  Supervoxels out;
  out.voxel_size = voxels.voxel_size;
  out.voxel_labels.assign(n, Supervoxels::kUnassigned);
  out.unassigned_voxels = n;
  if (ns == 0) return out;
  // A member's scan position in its row is kept in a byte.
  if (params.k_max > 255) throw InvalidArgument("k_max must be <= 255, got " + std::to_string(params.k_max));

  Growth growth(voxels, normals, lists, seeds, params, out.voxel_labels);
  growth.start();
  std::size_t assigned = ns;
  // Expansions until two in a row assign nothing; K grows by k_step per
  // expansion up to k_max.
  int idle = 0;
  int t = 1;
  for (; t <= params.max_expansions && idle < 2; ++t) {
    const int K = std::min(params.k_max, params.k_initial + (t - 1) * params.k_step);
    const std::size_t added = growth.expand(K);
    assigned += added;
    idle = added == 0 ? idle + 1 : 0;
    if (progress && !progress(double(assigned) / double(n))) throw Cancelled();
  }
  out.expansions = t - 1;
  growth.finish(out);
  out.unassigned_voxels = n - assigned;
  return out;
}

// ---------------------------------------------------------------------------
// Adjacency

namespace {

/// The pair a << 32 | b of two supervoxels, a < b.
std::uint64_t pair_of(std::uint32_t a, std::uint32_t b) { return std::uint64_t(std::min(a, b)) << 32 | std::max(a, b); }

// Sorts pairs a << 32 | b (a < b < ns) ascending and drops repeats, without
// a comparison sort of the whole list: a counting pass by a (dense in
// [0, ns)), then each a's short list of b sorted.
void sort_pairs(std::vector<std::uint64_t>& pairs, std::size_t ns) {
  std::vector<std::uint32_t> start(ns + 1, 0);
  for (const std::uint64_t p : pairs) ++start[(p >> 32) + 1];
  for (std::size_t a = 0; a < ns; ++a) start[a + 1] += start[a];
  std::vector<std::uint32_t> larger(pairs.size());
  {
    std::vector<std::uint32_t> fill(start.begin(), start.end() - 1);
    for (const std::uint64_t p : pairs) larger[fill[p >> 32]++] = static_cast<std::uint32_t>(p & 0xffffffffu);
  }
  std::size_t o = 0;
  for (std::size_t a = 0; a < ns; ++a) {
    const auto b = larger.begin() + start[a], e = larger.begin() + start[a + 1];
    std::sort(b, e);
    for (auto it = b; it != e; ++it)
      if (it == b || *it != it[-1]) pairs[o++] = std::uint64_t(a) << 32 | *it;
  }
  pairs.resize(o);
}

// The pairs of distinct labels (both assigned) met by a sweep. Neighbouring
// voxels mostly repeat a pair met shortly before: a small direct-mapped
// table of the pairs added lately drops most repeats here (sort_pairs drops
// the rest), so the list stays a few times the number of distinct pairs
// instead of one entry per touching voxel pair.
class RecentPairs {
 public:
  RecentPairs() { recent_.fill(~std::uint64_t{0}); }  // no pair: a < b < 2^31

  void add(std::int32_t a, std::int32_t b) {
    if (a < 0 || b < 0 || b == a) return;
    const std::uint64_t p = pair_of(static_cast<std::uint32_t>(a), static_cast<std::uint32_t>(b));
    std::uint64_t& slot = recent_[static_cast<std::size_t>((p * 0x9E3779B97F4A7C15ull) >> (64 - kBits))];
    if (slot == p) return;
    slot = p;
    pairs.push_back(p);
  }

  std::vector<std::uint64_t> pairs;

 private:
  static constexpr int kBits = 9;
  std::array<std::uint64_t, std::size_t{1} << kBits> recent_;
};

// Touching pairs, sorted: supervoxels with 26-neighbouring voxels. Each
// voxel pair is met once, through the 13 "forward" offsets of the
// 26-neighbourhood: x + 1 in the voxel's own line of keys (same y, z),
// x - 1 .. x + 1 in 4 other lines. Voxels come in ascending key order
// (x fastest), so lines come in ascending (z, y) and each neighbour line's
// start only moves forward: one sweep, no hashing; within a pair of lines,
// both sides ascend in x.
std::vector<std::uint64_t> touching_pairs(const Voxels& voxels, const std::vector<std::int32_t>& label,
                                          std::size_t ns) {
  const std::size_t n = voxels.size();
  const auto& keys = voxels.keys;
  if (keys.size() != n || voxels.coords.size() != n)
    throw InvalidArgument("supervoxel_adjacency: voxel keys or coordinates missing");
  for (std::size_t v = 1; v < n; ++v)
    if (keys[v] <= keys[v - 1]) throw InvalidArgument("supervoxel_adjacency: voxel keys are not ascending");
  RecentPairs found;
  struct Row {
    int dy, dz;
  };
  static constexpr Row kRows[4] = {{1, 0}, {-1, 1}, {0, 1}, {1, 1}};
  std::size_t at[4] = {0, 0, 0, 0};  // per neighbour line: where its keys start, or after
  const auto limit = static_cast<std::int64_t>(kAxisMask);
  for (std::size_t lb = 0, le = 0; lb < n; lb = le) {
    const std::uint64_t line = keys[lb] >> kAxisBits;
    for (le = lb + 1; le < n && (keys[le] >> kAxisBits) == line; ++le)
      if (keys[le] == keys[le - 1] + 1) found.add(label[le - 1], label[le]);  // x + 1
    const Eigen::Vector3i& c = voxels.coords[lb];
    for (int r = 0; r < 4; ++r) {
      const std::int64_t y = c.y() + kRows[r].dy, z = c.z() + kRows[r].dz;
      if (y < 0 || z < 0 || y > limit || z > limit) continue;
      std::size_t& j = at[r];
      const std::uint64_t row_first = pack_key(0, std::uint64_t(y), std::uint64_t(z));
      while (j < n && keys[j] < row_first) ++j;
      if (j == n || (keys[j] >> kAxisBits) != (row_first >> kAxisBits)) continue;  // no voxel in that line
      std::size_t u0 = j;
      for (std::size_t v = lb; v < le; ++v) {
        const std::int64_t x = voxels.coords[v].x();
        const std::uint64_t lo =
            pack_key(std::uint64_t(std::max<std::int64_t>(x - 1, 0)), std::uint64_t(y), std::uint64_t(z));
        const std::uint64_t hi =
            pack_key(std::uint64_t(std::min<std::int64_t>(x + 1, limit)), std::uint64_t(y), std::uint64_t(z));
        while (u0 < n && keys[u0] < lo) ++u0;
        for (std::size_t u = u0; u < n && keys[u] <= hi; ++u) found.add(label[v], label[u]);
      }
    }
  }
  sort_pairs(found.pairs, ns);
  return std::move(found.pairs);
}

// Reliable pairs, sorted: centres within reliable_factor x the mean width of
// the two (at most max_distance) and, with a slope limit below 90 degrees,
// a gap direction within max_gap_slope_deg of both tangent planes. Each pair
// is searched from its wider member (ties: the smaller id): its limit is
// then at most radius_[a] = min(factor x w_a, max_distance). The centres are
// bucketed in cubes of half the largest radius, so a search visits at most
// 5 x 5 rows of 5 cubes around its centre's.
class ReliableSearch {
 public:
  ReliableSearch(const Supervoxels& sv, const AdjacencyParams& params);
  std::vector<std::uint64_t> pairs();

 private:
  /// A supervoxel in bucket order: the candidate loop reads them contiguously.
  struct Entry {
    Eigen::Vector3d c;
    double w;
    std::uint32_t id;
  };

  std::int64_t cell(double v, int axis) const { return static_cast<std::int64_t>(std::floor((v - lo_[axis]) / grid_)); }
  void bucket_centres();
  void search_from(std::size_t i, std::vector<std::uint64_t>& found);
  bool accepts(const Entry& ea, const Entry& eb) const;

  const Supervoxels& sv_;
  const AdjacencyParams& params_;
  const std::size_t ns_;
  const double max_sin_;
  const bool slope_test_;
  std::vector<double> radius_;  // per supervoxel
  Eigen::Vector3d lo_;          // minimum corner of the centres
  double grid_ = 0.0;           // bucket cube edge
  std::vector<std::uint64_t> key_;  // per bucket order position: the centre's cube, as pack_key
  std::vector<Entry> entry_;
  // Per row around the searched centre's cube (index 5 dz + dy, dy, dz in
  // -2 .. 2): a position in bucket order at or before the row's first cube.
  std::array<std::size_t, 25> at_{};
};

ReliableSearch::ReliableSearch(const Supervoxels& sv, const AdjacencyParams& params)
    : sv_(sv), params_(params), ns_(sv.size()),
      max_sin_(std::sin(params.max_gap_slope_deg * std::numbers::pi / 180.0)),
      slope_test_(params.max_gap_slope_deg < 90.0), radius_(ns_) {
  double largest = 0.0;
  for (std::size_t a = 0; a < ns_; ++a) {
    radius_[a] = std::min(params_.reliable_factor * double(sv_.widths[a]), params_.max_distance);
    largest = std::max(largest, radius_[a]);
  }
  lo_ = sv_.centres[0];
  Eigen::Vector3d hi = sv_.centres[0];
  for (const auto& c : sv_.centres) {
    lo_ = lo_.cwiseMin(c);
    hi = hi.cwiseMax(c);
  }
  // No smaller than needed for every cube index (+ 2, the search's reach) to
  // fit a key axis, so rows never wrap.
  grid_ = std::max({0.5 * largest, (hi - lo_).maxCoeff() / double(kAxisMask - 4), 1e-9});
  bucket_centres();
}

// The centres in bucket order: ascending (cube key, id).
void ReliableSearch::bucket_centres() {
  std::vector<std::pair<std::uint64_t, std::uint32_t>> bucket(ns_);
  for (std::size_t a = 0; a < ns_; ++a) {
    const Eigen::Vector3d& c = sv_.centres[a];
    bucket[a] = {pack_key(std::uint64_t(cell(c[0], 0)), std::uint64_t(cell(c[1], 1)), std::uint64_t(cell(c[2], 2))),
                 static_cast<std::uint32_t>(a)};
  }
  std::sort(bucket.begin(), bucket.end());
  key_.resize(ns_);
  entry_.resize(ns_);
  for (std::size_t i = 0; i < ns_; ++i) {
    const std::uint32_t a = bucket[i].second;
    key_[i] = bucket[i].first;
    entry_[i] = {sv_.centres[a], double(sv_.widths[a]), a};
  }
}

// Searches in bucket order: the first key of each of the 25 rows around the
// centre's cube then only moves forward, so each row keeps a cursor (one
// sweep, no binary searches; a row's cursor catches up when the row is next
// visited). Pairs that also touch are removed by the caller; the order found
// is irrelevant (sorted here).
std::vector<std::uint64_t> ReliableSearch::pairs() {
  std::vector<std::uint64_t> found;
  // About 10-15 pairs per supervoxel at the default factor on LiDAR frames:
  // room for 16 up front saves the copies of doubling from empty (reserving
  // touches no memory).
  found.reserve(16 * ns_);
  for (std::size_t i = 0; i < ns_; ++i) search_from(i, found);
  sort_pairs(found, ns_);  // each pair is found once: nothing dropped
  return found;
}

// The accepted pairs searched from entry_[i]. Only the cubes meeting the box
// of half-edge radius_[a] (a hair wider, against rounding) around the centre
// are visited: a pair searched from a is at most radius_[a] apart.
void ReliableSearch::search_from(std::size_t i, std::vector<std::uint64_t>& found) {
  const Entry& ea = entry_[i];
  const std::uint32_t a = ea.id;
  const Eigen::Vector3d& ca = ea.c;
  const std::int64_t cc[3] = {std::int64_t(key_axis(key_[i], 0)), std::int64_t(key_axis(key_[i], 1)),
                              std::int64_t(key_axis(key_[i], 2))};  // the centre's cube
  const double r = radius_[a] * (1.0 + 1e-6) + 1e-6 * grid_;
  std::int64_t box_lo[3], box_hi[3];
  for (int ax = 0; ax < 3; ++ax) {
    box_lo[ax] = std::max(cell(ca[ax] - r, ax), cc[ax] - 2);
    box_hi[ax] = std::min(cell(ca[ax] + r, ax), cc[ax] + 2);
  }
  if (box_hi[0] < 0) return;
  const std::uint64_t x_first = std::uint64_t(std::max<std::int64_t>(cc[0] - 2, 0));
  const std::uint64_t x_lo = std::uint64_t(std::max<std::int64_t>(box_lo[0], 0));
  for (std::int64_t z = std::max<std::int64_t>(box_lo[2], 0); z <= box_hi[2]; ++z)
    for (std::int64_t y = std::max<std::int64_t>(box_lo[1], 0); y <= box_hi[1]; ++y) {
      // Cubes x - 2 .. x + 2 of a row are contiguous in key order.
      std::size_t& k = at_[static_cast<std::size_t>((z - cc[2] + 2) * 5 + (y - cc[1] + 2))];
      const std::uint64_t first = pack_key(x_first, std::uint64_t(y), std::uint64_t(z));
      while (k < ns_ && key_[k] < first) ++k;
      const std::uint64_t from = pack_key(x_lo, std::uint64_t(y), std::uint64_t(z));
      const std::uint64_t last = pack_key(std::uint64_t(box_hi[0]), std::uint64_t(y), std::uint64_t(z));
      std::size_t u = k;
      while (u < ns_ && key_[u] < from) ++u;
      for (; u < ns_ && key_[u] <= last; ++u)
        if (accepts(ea, entry_[u])) found.push_back(pair_of(a, entry_[u].id));
    }
}

// Whether the pair (a, b) is searched from a (b is not wider; ties: a is
// the smaller id) and is reliable: close enough and, with a slope test, its
// gap direction flat enough against both normals.
bool ReliableSearch::accepts(const Entry& ea, const Entry& eb) const {
  const std::uint32_t a = ea.id, b = eb.id;
  const double wa = ea.w, wb = eb.w;
  if (b == a || wb > wa || (wb == wa && b < a)) return false;
  const double lim = std::min(params_.reliable_factor * 0.5 * (wa + wb), params_.max_distance);
  const double d2 = (eb.c - ea.c).squaredNorm();
  if (d2 > lim * lim) return false;
  if (slope_test_ && d2 > 0.0) {
    const Eigen::Vector3d d = (eb.c - ea.c) / std::sqrt(d2);
    if (std::abs(d.dot(sv_.normals[a].cast<double>())) > max_sin_ ||
        std::abs(d.dot(sv_.normals[b].cast<double>())) > max_sin_)
      return false;
  }
  return true;
}

// Removes from `sorted` the entries also in `other` (both ascending).
void remove_common(std::vector<std::uint64_t>& sorted, const std::vector<std::uint64_t>& other) {
  std::size_t kept = 0, t = 0;
  for (const std::uint64_t p : sorted) {
    while (t < other.size() && other[t] < p) ++t;
    if (t < other.size() && other[t] == p) continue;
    sorted[kept++] = p;
  }
  sorted.resize(kept);
}

// CSR, both directions, neighbours ascending. Both pair lists are sorted
// (a < b) and disjoint; walking their merge in ascending (a, b) order and
// appending b to row a and a to row b fills every row in ascending order:
// row x first gets its smaller neighbours (pairs (a, x), a < x, come before
// any pair (x, .)) in ascending a, then its larger ones in ascending b.
void fill_rows(const std::vector<std::uint64_t>& touching, const std::vector<std::uint64_t>& reliable, std::size_t ns,
               SupervoxelAdjacency& adj) {
  adj.offsets.assign(ns + 1, 0);
  for (const auto* list : {&touching, &reliable})
    for (const auto p : *list) {
      ++adj.offsets[(p >> 32) + 1];
      ++adj.offsets[(p & 0xffffffffu) + 1];
    }
  for (std::size_t s = 0; s < ns; ++s) adj.offsets[s + 1] += adj.offsets[s];
  const std::size_t total = adj.offsets[ns];
  adj.neighbors.resize(total);
  adj.touching.resize(total);
  std::vector<std::uint32_t> fill(adj.offsets.begin(), adj.offsets.end() - 1);
  const auto put = [&](std::uint64_t p, std::uint8_t is_touching) {
    const auto a = static_cast<std::uint32_t>(p >> 32), b = static_cast<std::uint32_t>(p & 0xffffffffu);
    const std::uint32_t ia = fill[a]++, ib = fill[b]++;
    adj.neighbors[ia] = b;
    adj.touching[ia] = is_touching;
    adj.neighbors[ib] = a;
    adj.touching[ib] = is_touching;
  };
  std::size_t i = 0, j = 0;
  while (i < touching.size() || j < reliable.size()) {
    if (j == reliable.size() || (i < touching.size() && touching[i] < reliable[j]))
      put(touching[i++], 1);
    else
      put(reliable[j++], 0);
  }
}

}  // namespace

bool SupervoxelAdjacency::contains(std::uint32_t a, std::uint32_t b) const {
  if (a + 1 >= offsets.size()) return false;
  const auto nb = of(a);
  return std::binary_search(nb.begin(), nb.end(), b);
}

std::size_t SupervoxelAdjacency::isolated() const {
  std::size_t k = 0;
  for (std::size_t s = 0; s + 1 < offsets.size(); ++s) k += offsets[s + 1] == offsets[s];
  return k;
}

void AdjacencyParams::validate() const {
  require(reliable_factor >= 0.0 && std::isfinite(reliable_factor),
          "reliable factor must be finite and >= 0, got " + detail::format_number(reliable_factor, 10));
  require(max_gap_slope_deg >= 0.0 && max_gap_slope_deg <= 90.0,
          "max gap slope must be in [0, 90] degrees, got " + detail::format_number(max_gap_slope_deg, 10));
  require(max_distance > 0.0, "adjacency max distance must be > 0, got " + detail::format_number(max_distance, 10));
}

std::string AdjacencyParams::to_json() const {
  return detail::json_text({
      {"reliable_factor", reliable_factor}, {"max_gap_slope_deg", max_gap_slope_deg},
      {"max_distance", detail::json_extended(max_distance)}});
}

SupervoxelAdjacency supervoxel_adjacency(const Voxels& voxels, const Supervoxels& sv, const AdjacencyParams& params) {
  params.validate();
  const std::size_t n = voxels.size();
  const std::size_t ns = sv.size();
  if (sv.voxel_labels.size() != n)
    throw InvalidArgument("supervoxel_adjacency: " + std::to_string(sv.voxel_labels.size()) + " labels for " +
                          std::to_string(n) + " voxels");
  SupervoxelAdjacency adj;
  if (ns == 0) return adj;

  // The two searches are independent: run them side by side.
  std::vector<std::uint64_t> touching, reliable;
  const bool want_reliable = params.reliable_factor > 0.0 && ns > 1;
  detail::parallel_invoke([&] { touching = touching_pairs(voxels, sv.voxel_labels, ns); },
                          [&] {
                            if (want_reliable) reliable = ReliableSearch(sv, params).pairs();
                          });
  adj.touching_pairs = touching.size();
  remove_common(reliable, touching);  // a pair that touches counts as touching only
  adj.reliable_pairs = reliable.size();
  fill_rows(touching, reliable, ns, adj);
  return adj;
}

}  // namespace svkit
