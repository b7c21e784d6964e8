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

#include "core/parallel_internal.h"
#include "svkit/error.h"
#include "svkit/neighbors.h"
#include "core/text_internal.h"

namespace svkit {
namespace {

constexpr int kAxisBits = 21;  // voxel key layout of voxel_grid.h
constexpr std::uint64_t kAxisMask = (std::uint64_t{1} << kAxisBits) - 1;

std::string num(double v) { return detail::format_number(v, 10); }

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

// The working arrays of grow_supervoxels, kept together so the growth's
// phases share them.
struct GrowArrays {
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
};

// The pair lists and sort buffers of supervoxel_adjacency.
struct AdjacencyArrays {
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
};

// Sorts pairs a << 32 | b (a < b < ns) ascending and drops repeats, without
// a comparison sort of the whole list: a counting pass by a (dense in
// [0, ns)), then each a's short list of b sorted.
void sort_pairs(std::vector<std::uint64_t>& pairs, std::size_t ns, AdjacencyArrays::Sort& w) {
  std::vector<std::uint32_t>& start = w.start;
  start.assign(ns + 1, 0);
  for (const std::uint64_t p : pairs) ++start[(p >> 32) + 1];
  for (std::size_t a = 0; a < ns; ++a) start[a + 1] += start[a];
  std::vector<std::uint32_t>& larger = w.larger;
  larger.resize(pairs.size());  // every slot written below
  {
    std::vector<std::uint32_t>& fill = w.fill;
    fill.assign(start.begin(), start.end() - 1);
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

}  // namespace

// ---------------------------------------------------------------------------

// ---------------------------------------------------------------------------
// Seeding

void SeedParams::validate() const {
  require(seed_size > 0.0 && std::isfinite(seed_size), "seed size must be finite and > 0, got " + num(seed_size));
  require(min_fraction >= 0.0 && min_fraction <= 1.0, "seed min_fraction must be in [0, 1], got " + num(min_fraction));
  require(min_voxels >= 1, "seed min_voxels must be >= 1, got " + std::to_string(min_voxels));
  require(range_window >= 1, "seed range_window must be >= 1, got " + std::to_string(range_window));
  require(seed_levels >= 0 && seed_levels <= 8, "seed levels must be in [0, 8], got " + std::to_string(seed_levels));
  require(split_fill >= 0.0 && std::isfinite(split_fill), "seed split fill must be finite and >= 0, got " + num(split_fill));
  require(sensor.allFinite(), "sensor position must be finite");
}

SupervoxelSeeds seed_variable_scale(const Voxels& voxels, std::span<const Eigen::Vector3f> normals,
                                    const SeedParams& params) {
  params.validate();
  check_normals(voxels, normals, "seed_variable_scale");
  if (voxels.size() > 0 && params.seed_size < voxels.voxel_size)
    throw InvalidArgument("seed size " + num(params.seed_size) + " is smaller than the voxel size " +
                          num(voxels.voxel_size));
  SupervoxelSeeds out;
  out.seed_size = params.seed_size;
  const std::size_t n = voxels.size();
  if (n == 0) return out;

  // (cube key, voxel) pairs; the cube of a voxel from its centroid relative
  // to the grid origin, so the cubes move with a translated input.
  const double S = params.seed_size;
  const double vs = voxels.voxel_size;
  std::vector<std::pair<std::uint64_t, std::uint32_t>> order(n);
  for (std::size_t v = 0; v < n; ++v) {
    const Eigen::Vector3d local = (voxels.centroids[v] - voxels.origin) / S;
    std::uint64_t c[3];
    for (int a = 0; a < 3; ++a)
      c[a] = static_cast<std::uint64_t>(std::clamp(std::floor(local[a]), 0.0, double(kAxisMask)));
    order[v] = {pack_key(c[0], c[1], c[2]), static_cast<std::uint32_t>(v)};
  }
  std::sort(order.begin(), order.end());

  struct Cube {
    std::size_t begin = 0, end = 0;  // run in `order`
    double range = 0.0;
    std::uint32_t count = 0;
  };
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
    c.begin = i;
    c.end = j;
    c.count = static_cast<std::uint32_t>(j - i);
    c.range = (mean + voxels.origin - params.sensor).norm();
    cubes.push_back(c);
    i = j;
  }
  out.cubes = cubes.size();

  // Reference count: the median count of the `range_window` cubes nearest in
  // range (rank window in (range, cube) order).
  std::vector<std::uint32_t> by_range(cubes.size());
  for (std::size_t i = 0; i < cubes.size(); ++i) by_range[i] = static_cast<std::uint32_t>(i);
  std::sort(by_range.begin(), by_range.end(), [&](std::uint32_t a, std::uint32_t b) {
    return cubes[a].range < cubes[b].range || (cubes[a].range == cubes[b].range && a < b);
  });
  const std::size_t w = std::min<std::size_t>(static_cast<std::size_t>(params.range_window), cubes.size());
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

  // Cells are processed in place: `work[b, e)` holds a cell's voxels; a
  // halved cell is reordered by octant (counting sort through `scratch`) and
  // its octants recurse on their sub-ranges.
  std::vector<std::uint32_t> work(n), scratch(n);
  for (std::size_t j = 0; j < n; ++j) work[j] = order[j].second;
  const auto seed_cell = [&](std::size_t b, std::size_t e, const Eigen::Vector3d& corner, double edge, double need) {
    if (double(e - b) < need) {
      ++out.dropped_cubes;
      return;
    }
    const Eigen::Vector3d centre = corner + Eigen::Vector3d::Constant(0.5 * edge);
    std::uint32_t best = work[b];
    double best_d = std::numeric_limits<double>::infinity();
    Eigen::Vector3d nsum = Eigen::Vector3d::Zero();
    for (std::size_t j = b; j < e; ++j) {
      const std::uint32_t v = work[j];
      const double d = (voxels.centroids[v] - voxels.origin - centre).squaredNorm();
      if (d < best_d || (d == best_d && v < best)) {
        best_d = d;
        best = v;
      }
      nsum += normals[v].cast<double>();
    }
    const double len = nsum.norm();
    out.voxels.push_back(best);
    out.normals.push_back(len > 0.0 ? Eigen::Vector3f((nsum / len).cast<float>()) : normals[best]);
    out.sizes.push_back(static_cast<float>(edge));
  };
  struct Visitor {
    const SeedParams& params;
    const Voxels& voxels;
    std::vector<std::uint32_t>& work;
    std::vector<std::uint32_t>& scratch;
    const decltype(seed_cell)& seed;
    double vs;
    void operator()(std::size_t b, std::size_t e, const Eigen::Vector3d& corner, double edge, int level,
                    double reference_count) const {
      const double h = 0.5 * edge;
      if (level < params.seed_levels && h >= 2.0 * vs) {
        std::array<std::size_t, 9> start{};
        const auto octant = [&](std::uint32_t v) {
          const Eigen::Vector3d q = voxels.centroids[v] - voxels.origin - corner;
          return static_cast<std::size_t>((q.x() >= h) | (q.y() >= h) << 1 | (q.z() >= h) << 2);
        };
        for (std::size_t j = b; j < e; ++j) ++start[octant(work[j]) + 1];
        const double full = params.split_fill * (h / vs) * (h / vs);
        int full_octants = 0;
        for (int k = 0; k < 8; ++k) full_octants += double(start[static_cast<std::size_t>(k) + 1]) >= full;
        if (full_octants >= 2) {
          for (int k = 0; k < 8; ++k) start[static_cast<std::size_t>(k) + 1] += start[static_cast<std::size_t>(k)];
          std::array<std::size_t, 9> fill = start;
          for (std::size_t j = b; j < e; ++j) scratch[b + fill[octant(work[j])]++] = work[j];  // stable
          std::copy(scratch.begin() + static_cast<std::ptrdiff_t>(b), scratch.begin() + static_cast<std::ptrdiff_t>(e),
                    work.begin() + static_cast<std::ptrdiff_t>(b));
          for (int k = 0; k < 8; ++k) {
            const std::size_t ob = b + start[static_cast<std::size_t>(k)], oe = b + start[static_cast<std::size_t>(k) + 1];
            if (ob == oe) continue;
            const Eigen::Vector3d c2 = corner + Eigen::Vector3d((k & 1) * h, ((k >> 1) & 1) * h, ((k >> 2) & 1) * h);
            (*this)(ob, oe, c2, h, level + 1, reference_count);
          }
          return;
        }
      }
      const double need =
          std::max<double>(params.min_voxels, params.min_fraction * reference_count * std::pow(0.25, level));
      seed(b, e, corner, edge, need);
    }
  };
  const Visitor visit{params, voxels, work, scratch, seed_cell, vs};

  for (std::size_t ci = 0; ci < cubes.size(); ++ci) {
    const Cube& c = cubes[ci];
    const std::uint64_t key = order[c.begin].first;
    const Eigen::Vector3d corner(double(key & kAxisMask) * S, double((key >> kAxisBits) & kAxisMask) * S,
                                 double((key >> (2 * kAxisBits)) & kAxisMask) * S);
    visit(c.begin, c.end, corner, S, 0, reference[ci]);
  }
  return out;
}

// ---------------------------------------------------------------------------
// Growth

void GrowParams::validate() const {
  require(spatial_weight >= 0.0 && std::isfinite(spatial_weight),
          "spatial weight mu must be finite and >= 0, got " + num(spatial_weight));
  require(normal_weight >= 0.0 && std::isfinite(normal_weight),
          "normal weight theta must be finite and >= 0, got " + num(normal_weight));
  require(spatial_weight + normal_weight > 0.0, "spatial and normal weights must not both be 0");
  require(reach_factor > 0.0 && std::isfinite(reach_factor),
          "reach factor must be finite and > 0, got " + num(reach_factor));
  require(k_initial >= 1, "k_initial must be >= 1, got " + std::to_string(k_initial));
  require(k_step >= 0, "k_step must be >= 0, got " + std::to_string(k_step));
  require(k_max >= k_initial, "k_max (" + std::to_string(k_max) + ") must be >= k_initial (" +
                                  std::to_string(k_initial) + ")");
  require(max_expansions >= 1, "max_expansions must be >= 1, got " + std::to_string(max_expansions));
}

Supervoxels grow_supervoxels(const Voxels& voxels, std::span<const Eigen::Vector3f> normals,
                             const NeighborLists& lists, const SupervoxelSeeds& seeds, const GrowParams& params,
                             const ProgressCallback& progress) {
  GrowArrays w;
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

  // Local coordinates (relative to the grid origin) keep sums accurate far
  // from the origin; computed where needed (the same bits as a stored copy,
  // without its n x 24 bytes).
  const auto local = [&centroids = voxels.centroids, origin = voxels.origin](std::size_t v) -> Eigen::Vector3d {
    return centroids[v] - origin;
  };

  std::vector<std::int32_t>& label = out.voxel_labels;
  // The sums, centres and normals are all set per seed below.
  std::vector<Eigen::Vector3d>& psum = w.psum;
  std::vector<Eigen::Vector3d>& nsum = w.nsum;
  std::vector<Eigen::Vector3d>& centre = w.centre;
  std::vector<Eigen::Vector3d>& snormal = w.snormal;
  psum.resize(ns);
  nsum.resize(ns);
  centre.resize(ns);
  snormal.resize(ns);
  std::vector<std::uint32_t>& count = w.count;
  count.assign(ns, 0);
  std::vector<Eigen::Matrix3d>& outer = w.outer;  // sum of (p - seed)(p - seed)^T
  outer.assign(ns, Eigen::Matrix3d::Zero());
  // Open members (those that may still bid), grouped by active supervoxel:
  // active[i]'s are open[open_begin[i] .. open_begin[i + 1]), in the order
  // they joined (kept members first, then the new ones). One flat list, so
  // the growth allocates nothing per supervoxel.
  std::vector<std::uint32_t>& open = w.open;
  open.clear();
  open.reserve(ns);
  std::vector<std::uint8_t>& scan_from = w.scan_from;  // k_max <= 255 checked below
  scan_from.assign(n, 0);

  if (params.k_max > 255) throw InvalidArgument("k_max must be <= 255, got " + std::to_string(params.k_max));

  for (std::size_t s = 0; s < ns; ++s) {
    const std::uint32_t v = seeds.voxels[s];
    if (v >= n) throw InvalidArgument("grow_supervoxels: seed voxel " + std::to_string(v) + " out of range");
    if (label[v] != Supervoxels::kUnassigned)
      throw InvalidArgument("grow_supervoxels: voxel " + std::to_string(v) + " seeds twice");
    label[v] = static_cast<std::int32_t>(s);
    psum[s] = local(v);
    centre[s] = local(v);
    nsum[s] = normals[v].cast<double>();
    snormal[s] = seeds.normals[s].cast<double>().normalized();
    if (!snormal[s].allFinite()) snormal[s] = normals[v].cast<double>();
    count[s] = 1;
    open.push_back(v);
  }
  std::size_t assigned = ns;

  // Per supervoxel: R_seed = its seed cell's edge (variable scale).
  std::vector<double>& reach_sq = w.reach_sq;
  std::vector<double>& wspace = w.wspace;
  reach_sq.resize(ns);
  wspace.resize(ns);
  for (std::size_t s = 0; s < ns; ++s) {
    const double R = seeds.sizes.size() == ns ? double(seeds.sizes[s]) : seeds.seed_size;
    reach_sq[s] = std::pow(params.reach_factor * R, 2);
    wspace[s] = params.spatial_weight / (3.0 * R * R);
  }
  const double wnormal = params.normal_weight;

  using Bid = GrowArrays::Bid;
  std::vector<Bid>& bids = w.bids;
  bids.clear();
  std::vector<double>& best_d = w.best_d;
  best_d.assign(n, std::numeric_limits<double>::infinity());
  std::vector<std::uint32_t>& best_s = w.best_s;
  best_s.assign(n, 0);
  std::vector<std::uint32_t>& fresh = w.fresh;        // new members, grouped by supervoxel
  std::vector<std::uint32_t>& fresh_sv = w.fresh_sv;  // the supervoxels of the groups, ascending
  std::vector<std::uint32_t>& fresh_begin = w.fresh_begin;
  std::vector<std::uint32_t>& kept = w.kept;              // still-open members of each active supervoxel, grouped
  std::vector<std::uint32_t>& kept_begin = w.kept_begin;  // like open_begin
  fresh.clear();
  fresh_sv.clear();
  fresh_begin.clear();
  kept.clear();
  kept_begin.clear();

  // Supervoxels with open members, ascending. One without any can never
  // grow again (it bids only from open members), so each expansion visits
  // only these: the work per expansion follows the frontier, not the number
  // of supervoxels.
  std::vector<std::uint32_t>& active = w.active;
  std::vector<std::uint32_t>& open_begin = w.open_begin;
  std::vector<std::uint32_t>& next_active = w.next_active;
  active.resize(ns);
  open_begin.resize(ns + 1);
  next_active.clear();
  for (std::size_t s = 0; s < ns; ++s) active[s] = static_cast<std::uint32_t>(s);
  for (std::size_t s = 0; s <= ns; ++s) open_begin[s] = static_cast<std::uint32_t>(s);

  int idle = 0;
  int t = 1;
  for (; t <= params.max_expansions && idle < 2; ++t) {
    const int K = std::min(params.k_max, params.k_initial + (t - 1) * params.k_step);
    const bool last_k = K == params.k_max;
    bids.clear();
    kept.clear();
    kept_begin.clear();
    for (std::size_t ai = 0; ai < active.size(); ++ai) {
      const std::uint32_t s = active[ai];
      kept_begin.push_back(static_cast<std::uint32_t>(kept.size()));
      const Eigen::Vector3d& c = centre[s];
      const Eigen::Vector3d& ns_ = snormal[s];
      for (std::uint32_t oi = open_begin[ai]; oi < open_begin[ai + 1]; ++oi) {
        const std::uint32_t m = open[oi];
        const auto row = lists.row(m);
        bool out_of_reach = false;  // an unassigned candidate too far from the centre (for now)
        int j = scan_from[m];
        // Skip the assigned prefix for good: labels never go back.
        while (j < K && label[row[j]] != Supervoxels::kUnassigned) ++j;
        scan_from[m] = static_cast<std::uint8_t>(j);
        for (; j < K; ++j) {
          const std::uint32_t q = row[j];
          if (label[q] != Supervoxels::kUnassigned) continue;
          const double ds2 = (local(q) - c).squaredNorm();
          if (ds2 > reach_sq[s]) {
            out_of_reach = true;
            continue;
          }
          const double dn = 1.0 - ns_.dot(normals[q].cast<double>());
          bids.push_back(Bid{q, static_cast<std::uint32_t>(s), wspace[s] * ds2 + wnormal * dn * dn});
        }
        // A member stays open while K can still grow or a candidate may come
        // into reach as the centre moves. Every voxel bid on is assigned in
        // this expansion, so a member whose candidates all got a bid would
        // find none next time: it closes now (the same bids, one row read
        // fewer per member).
        if (out_of_reach || (!last_k && scan_from[m] < params.k_max)) kept.push_back(m);
      }
    }
    kept_begin.push_back(static_cast<std::uint32_t>(kept.size()));
    // Resolve: each voxel to the smallest (D, id).
    for (const Bid& b : bids) {
      if (b.d2 < best_d[b.voxel] || (b.d2 == best_d[b.voxel] && b.sv < best_s[b.voxel])) {
        best_d[b.voxel] = b.d2;
        best_s[b.voxel] = b.sv;
      }
    }
    fresh.clear();
    fresh_sv.clear();
    fresh_begin.clear();
    // Bids come in supervoxel order, so winners come grouped by supervoxel:
    // fresh[fresh_begin[g] .. fresh_begin[g + 1]) joined fresh_sv[g].
    for (const Bid& b : bids) {
      if (label[b.voxel] != Supervoxels::kUnassigned || best_s[b.voxel] != b.sv) continue;
      label[b.voxel] = static_cast<std::int32_t>(b.sv);
      if (fresh_sv.empty() || fresh_sv.back() != b.sv) {
        fresh_sv.push_back(b.sv);
        fresh_begin.push_back(static_cast<std::uint32_t>(fresh.size()));
      }
      fresh.push_back(b.voxel);
    }
    const std::size_t added = fresh.size();
    fresh_begin.push_back(static_cast<std::uint32_t>(added));
    for (const Bid& b : bids) best_d[b.voxel] = std::numeric_limits<double>::infinity();
    // Update centres and normals (the new members join the open lists below).
    for (std::size_t g = 0; g < fresh_sv.size(); ++g) {
      const std::uint32_t s = fresh_sv[g];
      const std::uint32_t b = fresh_begin[g], e = fresh_begin[g + 1];
      const Eigen::Vector3d base = local(seeds.voxels[s]);
      for (std::uint32_t i = b; i < e; ++i) {
        const std::uint32_t v = fresh[i];
        const Eigen::Vector3d q = local(v) - base;
        outer[s].noalias() += q * q.transpose();
        psum[s] += local(v);
        nsum[s] += normals[v].cast<double>();
      }
      count[s] += e - b;
      centre[s] = psum[s] / double(count[s]);
      const double len = nsum[s].norm();
      if (len > 0.0) snormal[s] = nsum[s] / len;
    }
    // The next open lists: per active supervoxel its kept members, then its
    // new ones (fresh_sv is ascending, a subsequence of active); supervoxels
    // left without any drop out.
    open.clear();
    next_active.clear();
    std::size_t g = 0;
    for (std::size_t ai = 0; ai < active.size(); ++ai) {
      const std::uint32_t s = active[ai];
      const auto begin = static_cast<std::uint32_t>(open.size());
      open.insert(open.end(), kept.begin() + kept_begin[ai], kept.begin() + kept_begin[ai + 1]);
      if (g < fresh_sv.size() && fresh_sv[g] == s) {
        open.insert(open.end(), fresh.begin() + fresh_begin[g], fresh.begin() + fresh_begin[g + 1]);
        ++g;
      }
      if (open.size() == begin) continue;
      open_begin[next_active.size()] = begin;
      next_active.push_back(s);
    }
    open_begin[next_active.size()] = static_cast<std::uint32_t>(open.size());
    active.swap(next_active);
    assigned += added;
    idle = added == 0 ? idle + 1 : 0;
    if (progress && !progress(double(assigned) / double(n))) throw Cancelled();
  }
  out.expansions = t - 1;

  out.centres.resize(ns);
  out.normals.resize(ns);
  out.widths.resize(ns);
  out.voxel_counts = count;
  out.point_counts.assign(ns, 0);
  out.seed_voxels = seeds.voxels;
  for (std::size_t s = 0; s < ns; ++s) {
    out.centres[s] = centre[s] + voxels.origin;
    out.normals[s] = snormal[s].cast<float>();
    // Variance-equivalent length along the principal axis: sqrt(12 lambda_1)
    // of the members' covariance (relative to the seed voxel for precision).
    const Eigen::Vector3d m = centre[s] - local(seeds.voxels[s]);
    const Eigen::Matrix3d cov = outer[s] / double(count[s]) - m * m.transpose();
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es;
    es.computeDirect(cov, Eigen::EigenvaluesOnly);
    const double l1 = std::max(0.0, es.eigenvalues()(2));
    out.widths[s] = static_cast<float>(std::max(voxels.voxel_size, std::sqrt(12.0 * l1)));
  }
  for (std::size_t v = 0; v < n; ++v)
    if (label[v] >= 0) out.point_counts[static_cast<std::size_t>(label[v])] += voxels.counts.empty() ? 1 : voxels.counts[v];
  out.unassigned_voxels = n - assigned;
  return out;
}

// ---------------------------------------------------------------------------
// Adjacency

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
          "reliable factor must be finite and >= 0, got " + num(reliable_factor));
  require(max_gap_slope_deg >= 0.0 && max_gap_slope_deg <= 90.0,
          "max gap slope must be in [0, 90] degrees, got " + num(max_gap_slope_deg));
  require(max_distance > 0.0, "adjacency max distance must be > 0, got " + num(max_distance));
}

SupervoxelAdjacency supervoxel_adjacency(const Voxels& voxels, const Supervoxels& sv, const AdjacencyParams& params) {
  params.validate();
  AdjacencyArrays w;
  const std::size_t n = voxels.size();
  const std::size_t ns = sv.size();
  if (sv.voxel_labels.size() != n)
    throw InvalidArgument("supervoxel_adjacency: " + std::to_string(sv.voxel_labels.size()) + " labels for " +
                          std::to_string(n) + " voxels");
  SupervoxelAdjacency adj;
  if (ns == 0) return adj;

  // Touching pairs: the 13 "forward" offsets of the 26-neighbourhood: x + 1
  // in the voxel's own line of keys (same y, z), x - 1 .. x + 1 in 4 other
  // lines. Voxels come in ascending key order (x fastest), so lines come in
  // ascending (z, y) and each neighbour line's start only moves forward: one
  // sweep, no hashing; within a pair of lines, both sides ascend in x.
  std::vector<std::uint64_t>& pairs = w.pairs;  // a << 32 | b, a < b
  pairs.clear();
  const auto find_touching = [&] {
    const auto& keys = voxels.keys;
    const auto& label = sv.voxel_labels;
    if (keys.size() != n || voxels.coords.size() != n)
      throw InvalidArgument("supervoxel_adjacency: voxel keys or coordinates missing");
    for (std::size_t v = 1; v < n; ++v)
      if (keys[v] <= keys[v - 1]) throw InvalidArgument("supervoxel_adjacency: voxel keys are not ascending");
    // Neighbouring voxels mostly repeat a pair met shortly before: a small
    // direct-mapped table of the pairs added lately drops most repeats here
    // (sort_pairs below drops the rest), so the list stays a few times the
    // number of distinct pairs instead of one entry per touching voxel pair.
    constexpr int kRecentBits = 9;
    std::array<std::uint64_t, std::size_t{1} << kRecentBits> recent;
    recent.fill(~std::uint64_t{0});  // no pair: a < b < 2^31
    const auto add = [&](std::int32_t a, std::int32_t b) {
      if (a < 0 || b < 0 || b == a) return;
      const std::uint64_t p = std::uint64_t(std::min(a, b)) << 32 | std::uint64_t(std::max(a, b));
      std::uint64_t& slot = recent[static_cast<std::size_t>((p * 0x9E3779B97F4A7C15ull) >> (64 - kRecentBits))];
      if (slot == p) return;
      slot = p;
      pairs.push_back(p);
    };
    struct Row {
      int dy, dz;
    };
    static constexpr Row kRows[4] = {{1, 0}, {-1, 1}, {0, 1}, {1, 1}};
    std::size_t at[4] = {0, 0, 0, 0};
    const auto limit = static_cast<std::int64_t>(kAxisMask);
    for (std::size_t lb = 0, le = 0; lb < n; lb = le) {
      const std::uint64_t line = keys[lb] >> kAxisBits;
      for (le = lb + 1; le < n && (keys[le] >> kAxisBits) == line; ++le)
        if (keys[le] == keys[le - 1] + 1) add(label[le - 1], label[le]);  // x + 1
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
          const std::uint64_t lo = pack_key(std::uint64_t(std::max<std::int64_t>(x - 1, 0)), std::uint64_t(y), std::uint64_t(z));
          const std::uint64_t hi = pack_key(std::uint64_t(std::min<std::int64_t>(x + 1, limit)), std::uint64_t(y), std::uint64_t(z));
          while (u0 < n && keys[u0] < lo) ++u0;
          for (std::size_t u = u0; u < n && keys[u] <= hi; ++u) add(label[v], label[u]);
        }
      }
    }
    sort_pairs(pairs, ns, w.sort_touching);
  };
  // Reliable pairs: centres within reliable_factor x mean width.
  std::vector<std::uint64_t>& reliable = w.reliable;
  reliable.clear();
  const bool want_reliable = params.reliable_factor > 0.0 && ns > 1;
  const auto find_reliable = [&] {
    if (!want_reliable) return;
    // Each pair is searched from its wider member (ties: the smaller id):
    // its limit factor x (w_a + w_b) / 2 is then at most factor x w_a. The
    // centres are bucketed in cubes of the largest search radius, so a
    // search visits the 27 cubes around its centre.
    std::vector<double>& radius = w.radius;
    radius.resize(ns);  // every slot written below
    double grid = 0.0;
    for (std::size_t a = 0; a < ns; ++a) {
      radius[a] = std::min(params.reliable_factor * double(sv.widths[a]), params.max_distance);
      grid = std::max(grid, radius[a]);
    }
    Eigen::Vector3d lo = sv.centres[0], hi = sv.centres[0];
    for (const auto& c : sv.centres) {
      lo = lo.cwiseMin(c);
      hi = hi.cwiseMax(c);
    }
    // Cubes of half the largest radius: a search visits 5 x 5 rows of 5.
    grid = std::max({0.5 * grid, (hi - lo).maxCoeff() / double(kAxisMask - 4), 1e-9});
    const auto cell_of = [&](const Eigen::Vector3d& c, int axis) {
      return static_cast<std::int64_t>(std::floor((c[axis] - lo[axis]) / grid));
    };
    std::vector<std::pair<std::uint64_t, std::uint32_t>>& bucket = w.bucket;
    bucket.resize(ns);  // every slot written below
    for (std::size_t a = 0; a < ns; ++a)
      bucket[a] = {pack_key(std::uint64_t(cell_of(sv.centres[a], 0)), std::uint64_t(cell_of(sv.centres[a], 1)),
                            std::uint64_t(cell_of(sv.centres[a], 2))),
                   static_cast<std::uint32_t>(a)};
    std::sort(bucket.begin(), bucket.end());
    // 9.4-14.6 reliable pairs per supervoxel on the real and synthetic HDL-32E
    // frames at the default factor: room for 16 up front saves the copies
    // (and, on large inputs, the fresh pages) of doubling from empty, 4.5 MB
    // per call on ten merged frames. Reserving touches no memory.
    reliable.reserve(16 * ns);
    // The centres, widths and ids in bucket order: the candidate loop reads
    // them contiguously.
    using Entry = AdjacencyArrays::Entry;
    std::vector<std::uint64_t>& key = w.key;
    std::vector<Entry>& entry = w.entry;
    key.resize(ns);  // every slot of both written below
    entry.resize(ns);
    for (std::size_t i = 0; i < ns; ++i) {
      const std::uint32_t a = bucket[i].second;
      key[i] = bucket[i].first;
      entry[i] = {sv.centres[a], double(sv.widths[a]), a};
    }
    const double max_sin = std::sin(params.max_gap_slope_deg * std::numbers::pi / 180.0);
    const bool slope_test = params.max_gap_slope_deg < 90.0;
    // Searches in bucket order: the first key of each of the 25 rows around
    // the centre's cube then only moves forward, so each row keeps a cursor
    // (one sweep, no binary searches; a row's cursor catches up when the row
    // is next visited). Only the cells meeting the box of half-edge radius[a]
    // (a hair wider, against rounding) around the centre are visited: a pair
    // searched from a is at most radius[a] apart. Pairs already touching are
    // removed after the sort; the order found is irrelevant.
    const auto cell_at = [&](double v, int axis) { return static_cast<std::int64_t>(std::floor((v - lo[axis]) / grid)); };
    std::size_t at[25] = {};
    for (std::size_t i = 0; i < ns; ++i) {
      const Entry& ea = entry[i];
      const std::uint32_t a = ea.id;
      const double wa = ea.w;
      const Eigen::Vector3d& ca = ea.c;
      // The bucket key holds the centre's cube (cell_of of each axis).
      const std::int64_t cc[3] = {std::int64_t(key[i] & kAxisMask), std::int64_t((key[i] >> kAxisBits) & kAxisMask),
                                  std::int64_t((key[i] >> (2 * kAxisBits)) & kAxisMask)};
      const double r = radius[a] * (1.0 + 1e-6) + 1e-6 * grid;
      std::int64_t box_lo[3], box_hi[3];
      for (int ax = 0; ax < 3; ++ax) {
        box_lo[ax] = std::max(cell_at(ca[ax] - r, ax), cc[ax] - 2);
        box_hi[ax] = std::min(cell_at(ca[ax] + r, ax), cc[ax] + 2);
      }
      if (box_hi[0] < 0) continue;
      const std::uint64_t x_first = std::uint64_t(std::max<std::int64_t>(cc[0] - 2, 0));
      const std::uint64_t x_lo = std::uint64_t(std::max<std::int64_t>(box_lo[0], 0));
      for (std::int64_t z = std::max<std::int64_t>(box_lo[2], 0); z <= box_hi[2]; ++z)
        for (std::int64_t y = std::max<std::int64_t>(box_lo[1], 0); y <= box_hi[1]; ++y) {
          // Cells x - 2 .. x + 2 of a row are contiguous in key order.
          std::size_t& k = at[(z - cc[2] + 2) * 5 + (y - cc[1] + 2)];
          const std::uint64_t first = pack_key(x_first, std::uint64_t(y), std::uint64_t(z));
          while (k < ns && key[k] < first) ++k;
          const std::uint64_t from = pack_key(x_lo, std::uint64_t(y), std::uint64_t(z));
          // (rows never wrap: cx + 2 stays below 2^21 by the grid size)
          const std::uint64_t last = pack_key(std::uint64_t(box_hi[0]), std::uint64_t(y), std::uint64_t(z));
          std::size_t u = k;
          while (u < ns && key[u] < from) ++u;
          for (; u < ns && key[u] <= last; ++u) {
            const Entry& eb = entry[u];
            const std::uint32_t b = eb.id;
            const double wb = eb.w;
            if (b == a || wb > wa || (wb == wa && b < a)) continue;
            const double lim = std::min(params.reliable_factor * 0.5 * (wa + wb), params.max_distance);
            const double d2 = (eb.c - ca).squaredNorm();
            if (d2 > lim * lim) continue;
            if (slope_test && d2 > 0.0) {
              const Eigen::Vector3d d = (eb.c - ca) / std::sqrt(d2);
              if (std::abs(d.dot(sv.normals[a].cast<double>())) > max_sin ||
                  std::abs(d.dot(sv.normals[b].cast<double>())) > max_sin)
                continue;
            }
            reliable.push_back(std::uint64_t(std::min(a, b)) << 32 | std::max(a, b));
          }
        }
    }
    sort_pairs(reliable, ns, w.sort_reliable);  // each pair is found once: nothing dropped
  };
  // The two searches are independent: run them side by side.
  detail::parallel_invoke(find_touching, find_reliable);
  adj.touching_pairs = pairs.size();
  if (want_reliable) {
    // Drop the touching pairs (both lists sorted).
    std::size_t kept = 0, t = 0;
    for (const std::uint64_t p : reliable) {
      while (t < pairs.size() && pairs[t] < p) ++t;
      if (t < pairs.size() && pairs[t] == p) continue;
      reliable[kept++] = p;
    }
    reliable.resize(kept);
  }
  adj.reliable_pairs = reliable.size();

  // CSR, both directions, neighbours ascending. Both pair lists are sorted
  // (a < b) and disjoint; walking their merge in ascending (a, b) order and
  // appending b to row a and a to row b fills every row in ascending order:
  // row x first gets its smaller neighbours (pairs (a, x), a < x, come before
  // any pair (x, .)) in ascending a, then its larger ones in ascending b.
  adj.offsets.assign(ns + 1, 0);
  for (const auto* list : {&pairs, &reliable})
    for (const auto p : *list) {
      ++adj.offsets[(p >> 32) + 1];
      ++adj.offsets[(p & 0xffffffffu) + 1];
    }
  for (std::size_t s = 0; s < ns; ++s) adj.offsets[s + 1] += adj.offsets[s];
  const std::size_t total = adj.offsets[ns];
  adj.neighbors.resize(total);
  adj.touching.resize(total);
  {
    std::vector<std::uint32_t>& fill = w.fill;
    fill.assign(adj.offsets.begin(), adj.offsets.end() - 1);
    const auto put = [&](std::uint64_t p, std::uint8_t touching) {
      const auto a = static_cast<std::uint32_t>(p >> 32), b = static_cast<std::uint32_t>(p & 0xffffffffu);
      const std::uint32_t ia = fill[a]++, ib = fill[b]++;
      adj.neighbors[ia] = b;
      adj.touching[ia] = touching;
      adj.neighbors[ib] = a;
      adj.touching[ib] = touching;
    };
    std::size_t i = 0, j = 0;
    while (i < pairs.size() || j < reliable.size()) {
      if (j == reliable.size() || (i < pairs.size() && pairs[i] < reliable[j]))
        put(pairs[i++], 1);
      else
        put(reliable[j++], 0);
    }
  }
  return adj;
}

}  // namespace svkit
