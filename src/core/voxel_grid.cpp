// Voxel grid: integer voxel coordinates relative to the cloud's minimum
// corner and a dense linear cell number (z slowest, x fastest, so it orders
// like the public 64-bit key); one pass through a hash table of occupied
// cells that accumulates member sums in input order; then a radix sort of the
// distinct cells only (far fewer than the points) gives ascending-key order.
// Sorting (cell, point) pairs of all points instead is slower on a 69k-point
// HDL-32E frame. Deterministic: sums are taken in
// input order whatever the thread count, and the output order is by key.
#include "svkit/voxel_grid.h"

#include <algorithm>
#include <array>
#include <bit>
#include <cmath>
#include <limits>
#include <string>

#include "core/json_internal.h"
#include "core/parallel_internal.h"
#include "core/text_internal.h"
#include "svkit/error.h"

namespace svkit {
namespace {

constexpr int kAxisBits = 21;
constexpr std::int64_t kAxisCells = std::int64_t{1} << kAxisBits;  // cells per axis
// Passes over the points run in parallel, in tasks of kGrain points, from
// kParallelPoints points on (and with two or more workers). Below it they
// run sequentially: on a 69k-point HDL-32E frame, fusing the key computation
// into the accumulation pass beats a parallel key pass (fewer passes and
// allocations). Either way the results are the same, bit for bit.
constexpr std::size_t kParallelPoints = std::size_t{1} << 18;
constexpr std::size_t kGrain = 16384;

// The bounding box of the points and the first non-finite one.
struct Box {
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity());
  Eigen::Vector3d hi = Eigen::Vector3d::Constant(-std::numeric_limits<double>::infinity());
  std::size_t first_bad = std::numeric_limits<std::size_t>::max();
  void add(const Eigen::Vector3d& p) {
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
  void merge(const Box& b) {
    lo = lo.cwiseMin(b.lo);
    hi = hi.cwiseMax(b.hi);
  }
};

Box bounds(std::span<const Eigen::Vector3d> points) {
  auto scan = [&](const detail::Range<std::size_t>& r, Box b) {
    bool finite = true;  // NaN and Inf survive the sum x + y + z
    for (std::size_t i = r.begin(); i != r.end(); ++i) {
      const Eigen::Vector3d& p = points[i];
      finite &= std::isfinite(p.x() + p.y() + p.z());
      b.add(p);
    }
    if (!finite) {
      for (std::size_t i = r.begin(); i != r.end(); ++i)
        if (!points[i].allFinite()) {
          b.first_bad = std::min(b.first_bad, i);
          break;
        }
    }
    return b;
  };
  if (points.size() < kParallelPoints || detail::available_workers() < 2) return scan({0, points.size()}, Box{});
  return detail::parallel_reduce(
      detail::Range<std::size_t>(0, points.size(), kGrain), Box{}, scan,
      [](Box a, const Box& b) {
        a.merge(b);
        a.first_bad = std::min(a.first_bad, b.first_bad);
        return a;
      });
}

using detail::format_number;

// Sorts values by their bits [shift, shift + bits) with an LSD radix sort
// (each pass stable). The bits below `shift` carry a payload (here a slot);
// above shift + bits the values are zero. `tmp` and `count` are working
// buffers (their capacity is reused).
void radix_sort(std::vector<std::uint64_t>& v, int shift, int bits, std::vector<std::uint64_t>& tmp,
                std::vector<std::size_t>& count) {
  if (bits <= 0 || v.size() < 2) return;
  const int passes = (bits + 10) / 11;
  const int digit = (bits + passes - 1) / passes;
  const std::size_t buckets = std::size_t{1} << digit;
  const std::uint64_t mask = buckets - 1;
  tmp.resize(v.size());
  count.resize(buckets);
  for (int pass = 0; pass < passes; ++pass) {
    const int s = shift + pass * digit;
    std::fill(count.begin(), count.end(), 0);
    for (const std::uint64_t x : v) ++count[(x >> s) & mask];
    std::size_t sum = 0;
    for (auto& c : count) {
      const std::size_t here = c;
      c = sum;
      sum += here;
    }
    for (const std::uint64_t x : v) tmp[count[(x >> s) & mask]++] = x;
    v.swap(tmp);
  }
}

// Running sum and count of an occupied cell's members.
struct Acc {
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  std::uint32_t count = 0;
};

// Hash-table entries, cell number -> slot in the accumulator list. Grids of
// up to 2^32 cells pack both into one word (half the memory, which matters:
// the table is probed once per point).
struct PackedEntry {
  std::uint64_t bits = ~std::uint64_t{0};  // cell << 32 | slot; all ones = empty (slot < 2^32 - 1)
  [[nodiscard]] bool empty() const { return bits == ~std::uint64_t{0}; }
  [[nodiscard]] std::uint64_t cell() const { return bits >> 32; }
  [[nodiscard]] std::uint32_t slot() const { return static_cast<std::uint32_t>(bits); }
  static PackedEntry make(std::uint64_t cell, std::uint32_t slot) { return {cell << 32 | slot}; }
};
struct WideEntry {
  std::uint64_t c = 0;
  std::uint32_t s = std::numeric_limits<std::uint32_t>::max();
  [[nodiscard]] bool empty() const { return s == std::numeric_limits<std::uint32_t>::max(); }
  [[nodiscard]] std::uint64_t cell() const { return c; }
  [[nodiscard]] std::uint32_t slot() const { return s; }
  static WideEntry make(std::uint64_t cell, std::uint32_t slot) { return {cell, slot}; }
};

// Open addressing with linear probing, kept at most half full. Probed about
// once per voxel only (the recent-cell table in front answers the rest: on
// the HDL-32E frame 8.5 k lookups reach it for 7.9 k voxels and 63 k cell
// changes), so its size matters more than its probe chains: half the memory
// of a quarter-full table, and 4% faster on ten merged frames.
template <class Entry>
class CellTable {
 public:
  // `storage` holds the table (its capacity is reused).
  CellTable(std::size_t points, std::vector<Entry>& storage) : table_(storage) {
    std::size_t cap = 4096;
    while (cap < points / 4 && cap < (std::size_t{1} << 20)) cap <<= 1;  // room for n/8 cells before growing
    resize(cap);
  }

  // The slot of `cell`; a new cell gets the next slot and a fresh accumulator.
  [[gnu::always_inline]] std::uint32_t slot(std::uint64_t cell, std::vector<Acc>& acc) {
    std::size_t at = home(cell);
    for (;;) {
      const Entry e = table_[at];
      if (e.empty()) break;
      if (e.cell() == cell) return e.slot();
      at = (at + 1) & mask_;
    }
    const auto s = static_cast<std::uint32_t>(acc.size());
    table_[at] = Entry::make(cell, s);
    acc.emplace_back();
    if (acc.size() * 2 > table_.size()) grow();
    return s;
  }

  [[nodiscard]] const std::vector<Entry>& entries() const { return table_; }

 private:
  [[nodiscard]] std::size_t home(std::uint64_t cell) const {
    return static_cast<std::size_t>((cell * 0x9E3779B97F4A7C15ull) >> shift_);
  }
  void resize(std::size_t cap) {
    table_.assign(cap, Entry{});
    mask_ = cap - 1;
    shift_ = 64 - std::bit_width(mask_);
  }
  [[gnu::noinline]] void grow() {
    const std::vector<Entry> old = std::move(table_);  // table_ keeps a valid, empty vector
    resize(old.size() * 2);
    for (const Entry& e : old) {
      if (e.empty()) continue;
      std::size_t at = home(e.cell());
      while (!table_[at].empty()) at = (at + 1) & mask_;
      table_[at] = e;
    }
  }
  std::vector<Entry>& table_;
  std::size_t mask_ = 0;
  int shift_ = 64;
};

// The working arrays of one voxel_grid call, the accumulators and hash
// tables of both key widths and the sort's buffers.
struct Work {
  std::vector<Acc> acc;
  std::vector<PackedEntry> packed;
  std::vector<WideEntry> wide;
  std::vector<std::uint64_t> slot_cell, cell, order, tmp;
  std::vector<std::pair<std::uint64_t, std::uint32_t>> wide_order;
  std::vector<std::uint32_t> by_key, rank;
  std::vector<std::size_t> count;
};

}  // namespace

void VoxelGridParams::validate() const {
  if (!(voxel_size > 0.0) || !std::isfinite(voxel_size))
    throw InvalidArgument("voxel_size must be finite and > 0, got " + format_number(voxel_size));
}

std::string VoxelGridParams::to_json() const {
  return detail::json_text({
      {"voxel_size", voxel_size}});
}

std::int64_t Voxels::find(const Eigen::Vector3i& c) const {
  if ((c.array() < 0).any() || (c.array() >= static_cast<int>(kAxisCells)).any()) return -1;
  const std::uint64_t key = static_cast<std::uint64_t>(c.x()) | (static_cast<std::uint64_t>(c.y()) << kAxisBits) |
                            (static_cast<std::uint64_t>(c.z()) << (2 * kAxisBits));
  const auto it = std::lower_bound(keys.begin(), keys.end(), key);
  if (it == keys.end() || *it != key) return -1;
  return it - keys.begin();
}

Voxels voxel_grid(std::span<const Eigen::Vector3d> points, const VoxelGridParams& params) {
  params.validate();
  Voxels out;
  out.voxel_size = params.voxel_size;
  out.origin = Eigen::Vector3d::Zero();
  const std::size_t n = points.size();
  if (n == 0) return out;
  if (n >= std::numeric_limits<std::uint32_t>::max())
    throw InvalidArgument("voxel_grid: " + std::to_string(n) + " points exceed the 32-bit index range");

  const Box box = bounds(points);
  Work w;
  if (box.first_bad != std::numeric_limits<std::size_t>::max())
    throw InvalidArgument("voxel_grid: point " + std::to_string(box.first_bad) + " has a non-finite coordinate");
  const double s = params.voxel_size;
  const Eigen::Vector3d origin = box.lo;
  std::array<std::int64_t, 3> cells{};
  for (int a = 0; a < 3; ++a) {
    const double span = (box.hi[a] - origin[a]) / s;
    if (!(span < static_cast<double>(kAxisCells))) {
      throw InvalidArgument("voxel_grid: the cloud spans " + format_number(box.hi[a] - origin[a]) + " along axis " +
                            "xyz"[a] + ", which at voxel_size " + format_number(s) + " needs more than 2^21 voxels; use " +
                            "voxel_size >= " + format_number((box.hi[a] - origin[a]) / static_cast<double>(kAxisCells - 1)));
    }
    cells[a] = static_cast<std::int64_t>(std::floor(span)) + 1;
  }
  const auto nx = static_cast<std::uint64_t>(cells[0]);
  const auto ny = static_cast<std::uint64_t>(cells[1]);
  const std::uint64_t total = nx * ny * static_cast<std::uint64_t>(cells[2]);  // <= 2^63
  const int cell_bits = std::bit_width(total - 1);

  // Dense cell number per point; z slowest, x fastest, like the public key.
  // (p - origin) / s >= 0, so truncation is floor (and a single instruction).
  auto cell_of = [origin, s, cells, nx, ny](const Eigen::Vector3d& p) {  // by value: stays in registers
    std::array<std::uint64_t, 3> c{};
    for (int a = 0; a < 3; ++a) {
      const auto v = static_cast<std::int64_t>((p[a] - origin[a]) / s);
      c[a] = static_cast<std::uint64_t>(std::min<std::int64_t>(v, cells[a] - 1));
    }
    return c[0] + nx * (c[1] + ny * c[2]);
  };

  // Occupied cells in order of first appearance, with their member sums
  // accumulated in input order; afterwards only the distinct cells are sorted
  // (radix on the cell number), giving each slot its rank = voxel index.
  std::vector<Acc>& acc = w.acc;
  acc.clear();
  // Room for a cell per 4 points (LiDAR frames at 0.2 m have one per 8-10):
  // reserving touches no memory, regrowing copies all of it. At most 2^21
  // cells (64 MB of address space) up front: a system that does not
  // overcommit must not refuse a billion-point cloud over a reservation.
  acc.reserve(std::min({n, n / 4 + 4096, std::size_t{1} << 21}));
  std::vector<std::uint32_t>& slot_of = out.point_to_voxel;  // first the slot, later the voxel
  slot_of.resize(n);
  std::vector<std::uint64_t>& slot_cell = w.slot_cell;  // cell number per slot
  auto run = [&](auto table, auto&& cell_at) {
    std::uint64_t last_cell = ~std::uint64_t{0};  // no cell number (< 2^63)
    std::uint32_t last = 0;
    Acc* sum = nullptr;  // &acc[last], taken again after each lookup (acc may grow)
    std::uint32_t* const slot_out = slot_of.data();
    const Eigen::Vector3d* const pts = points.data();
    const Eigen::Vector3d o = origin;
    // The cells met lately, direct-mapped by hash: a scan returns to the
    // cells of the last few sweeps over and over, and this small table stays
    // in the L1 cache where the main one (a few MB for a million points)
    // would miss on every lookup.
    constexpr int kRecentBits = 10;
    std::array<std::uint64_t, std::size_t{1} << kRecentBits> recent_cell;
    std::array<std::uint32_t, std::size_t{1} << kRecentBits> recent_slot;
    recent_cell.fill(~std::uint64_t{0});
    for (std::size_t i = 0; i < n; ++i) {
      const std::uint64_t c = cell_at(i);
      if (c != last_cell) {  // consecutive points often share a cell
        last_cell = c;
        const std::size_t r = static_cast<std::size_t>((c * 0x9E3779B97F4A7C15ull) >> (64 - kRecentBits));
        if (recent_cell[r] == c) {
          last = recent_slot[r];
        } else {
          last = table.slot(c, acc);
          recent_cell[r] = c;
          recent_slot[r] = last;
        }
        sum = &acc[last];
      }
      slot_out[i] = last;
      sum->sum += pts[i] - o;
      ++sum->count;
    }
    slot_cell.resize(acc.size());
    for (const auto& e : table.entries())
      if (!e.empty()) slot_cell[e.slot()] = e.cell();
  };
  auto run_with = [&](auto&& cell_at) {
    if (cell_bits <= 32) {
      run(CellTable<PackedEntry>(n, w.packed), cell_at);
    } else {
      run(CellTable<WideEntry>(n, w.wide), cell_at);
    }
  };
  if (n < kParallelPoints || detail::available_workers() < 2) {
    run_with([&](std::size_t i) { return cell_of(points[i]); });
  } else {
    std::vector<std::uint64_t>& cell = w.cell;
    cell.resize(n);
    detail::parallel_for(detail::Range<std::size_t>(0, n, kGrain), [&](const detail::Range<std::size_t>& r) {
      for (std::size_t i = r.begin(); i != r.end(); ++i) cell[i] = cell_of(points[i]);
    });
    run_with([&](std::size_t i) { return cell[i]; });
    std::vector<std::uint64_t>().swap(cell);  // 8 bytes per point, freed before the sort
  }

  const std::size_t voxels = acc.size();
  std::vector<std::uint32_t>& by_key = w.by_key;  // voxel index -> slot
  by_key.resize(voxels);
  if (cell_bits <= 32) {
    std::vector<std::uint64_t>& order = w.order;  // cell << 32 | slot
    order.resize(voxels);
    for (std::size_t k = 0; k < voxels; ++k) order[k] = slot_cell[k] << 32 | k;
    radix_sort(order, 32, cell_bits, w.tmp, w.count);
    std::vector<std::uint64_t>().swap(w.tmp);
    for (std::size_t v = 0; v < voxels; ++v) by_key[v] = static_cast<std::uint32_t>(order[v]);
  } else {
    std::vector<std::pair<std::uint64_t, std::uint32_t>>& order = w.wide_order;
    order.resize(voxels);
    for (std::size_t k = 0; k < voxels; ++k) order[k] = {slot_cell[k], static_cast<std::uint32_t>(k)};
    std::sort(order.begin(), order.end());
    for (std::size_t v = 0; v < voxels; ++v) by_key[v] = order[v].second;
  }

  out.origin = origin;
  out.centroids.resize(voxels);
  out.coords.resize(voxels);
  out.keys.resize(voxels);
  out.counts.resize(voxels);
  std::vector<std::uint32_t>& rank = w.rank;  // slot -> voxel index
  rank.resize(voxels);
  for (std::size_t v = 0; v < voxels; ++v) {
    const std::uint32_t k = by_key[v];
    rank[k] = static_cast<std::uint32_t>(v);
    const std::uint64_t c = slot_cell[k];
    out.centroids[v] = origin + acc[k].sum / static_cast<double>(acc[k].count);
    out.counts[v] = acc[k].count;
    const std::uint64_t x = c % nx;
    const std::uint64_t y = (c / nx) % ny;
    const std::uint64_t z = c / nx / ny;
    out.coords[v] = Eigen::Vector3i(static_cast<int>(x), static_cast<int>(y), static_cast<int>(z));
    out.keys[v] = x | (y << kAxisBits) | (z << (2 * kAxisBits));
  }
  for (auto& v : slot_of) v = rank[v];
  return out;
}

PointCloud downsample(const PointCloud& cloud, const Voxels& voxels) {
  const std::size_t n = cloud.size();
  const std::size_t m = voxels.size();
  if (voxels.point_to_voxel.size() != n)
    throw InvalidArgument("downsample: the voxels map " + std::to_string(voxels.point_to_voxel.size()) +
                          " points, the cloud has " + std::to_string(n));
  if (voxels.counts.size() != m)
    throw InvalidArgument("downsample: the voxels have " + std::to_string(voxels.counts.size()) + " counts for " +
                          std::to_string(m) + " centroids");
  // First member (in input order) of each voxel; also checks the map.
  constexpr std::uint32_t kNone = std::numeric_limits<std::uint32_t>::max();
  std::vector<std::uint32_t> first(m, kNone);
  for (std::size_t i = 0; i < n; ++i) {
    const std::uint32_t v = voxels.point_to_voxel[i];
    if (v >= m)
      throw InvalidArgument("downsample: point " + std::to_string(i) + " maps to voxel " + std::to_string(v) +
                            " of " + std::to_string(m));
    if (first[v] == kNone) first[v] = static_cast<std::uint32_t>(i);
  }

  PointCloud out;
  out.positions = voxels.centroids;
  if (cloud.has_normals()) {
    std::vector<Eigen::Vector3d> sum(m, Eigen::Vector3d::Zero());
    for (std::size_t i = 0; i < n; ++i) sum[voxels.point_to_voxel[i]] += cloud.normals[i].cast<double>();
    out.normals.resize(m);
    for (std::size_t v = 0; v < m; ++v) {
      const double len = sum[v].norm();
      // Opposite normals cancel: keep the first member's rather than invent one.
      out.normals[v] = len > 0.0 && first[v] != kNone ? Eigen::Vector3f((sum[v] / len).cast<float>())
                       : first[v] != kNone           ? cloud.normals[first[v]]
                                                     : Eigen::Vector3f::UnitZ();
    }
  }
  if (cloud.has_intensity()) {
    std::vector<double> sum(m, 0.0);
    std::vector<std::uint32_t> cnt(m, 0);
    for (std::size_t i = 0; i < n; ++i) {
      sum[voxels.point_to_voxel[i]] += cloud.intensity[i];
      ++cnt[voxels.point_to_voxel[i]];
    }
    out.intensity.resize(m);
    for (std::size_t v = 0; v < m; ++v) out.intensity[v] = cnt[v] ? static_cast<float>(sum[v] / cnt[v]) : 0.0f;
  }
  if (cloud.has_colors()) {
    std::vector<std::array<std::uint64_t, 4>> sum(m, {0, 0, 0, 0});
    for (std::size_t i = 0; i < n; ++i) {
      auto& s = sum[voxels.point_to_voxel[i]];
      s[0] += cloud.colors[i].r;
      s[1] += cloud.colors[i].g;
      s[2] += cloud.colors[i].b;
      ++s[3];
    }
    out.colors.resize(m);
    for (std::size_t v = 0; v < m; ++v) {
      const auto& s = sum[v];
      if (s[3] == 0) continue;
      auto avg = [&](std::uint64_t c) { return static_cast<std::uint8_t>((c + s[3] / 2) / s[3]); };  // rounded
      out.colors[v] = Rgb{avg(s[0]), avg(s[1]), avg(s[2])};
    }
  }
  if (cloud.has_ring()) {
    out.ring.resize(m, 0);
    for (std::size_t v = 0; v < m; ++v)
      if (first[v] != kNone) out.ring[v] = cloud.ring[first[v]];
  }
  if (cloud.has_labels()) {
    out.labels.resize(m, 0);
    for (std::size_t v = 0; v < m; ++v)
      if (first[v] != kNone) out.labels[v] = cloud.labels[first[v]];
  }
  return out;
}

}  // namespace svkit
