// Voxel grid: integer voxel coordinates relative to the cloud's minimum
// corner, a dense linear cell number (z slowest, x fastest) that orders like
// the public 64-bit key, an LSD radix sort of (cell, point index) pairs, and
// one pass over the sorted runs for counts, centroids and the point map.
// Deterministic: the sort key includes the point index, so the result never
// depends on the thread count, and the output order is ascending key.
#include "svkit/voxel_grid.h"

#include <algorithm>
#include <array>
#include <bit>
#include <cmath>
#include <limits>
#include <sstream>
#include <string>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/parallel_reduce.h>

#include "svkit/error.h"

namespace svkit {
namespace {

constexpr int kAxisBits = 21;
constexpr std::int64_t kAxisCells = std::int64_t{1} << kAxisBits;  // cells per axis
constexpr std::size_t kGrain = 8192;                                // points per parallel task

struct Box {
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity());
  Eigen::Vector3d hi = Eigen::Vector3d::Constant(-std::numeric_limits<double>::infinity());
  std::size_t first_bad = std::numeric_limits<std::size_t>::max();  // first non-finite point
};

Box bounds(std::span<const Eigen::Vector3d> points) {
  return tbb::parallel_reduce(
      tbb::blocked_range<std::size_t>(0, points.size(), kGrain), Box{},
      [&](const tbb::blocked_range<std::size_t>& r, Box b) {
        for (std::size_t i = r.begin(); i != r.end(); ++i) {
          const Eigen::Vector3d& p = points[i];
          if (!p.allFinite()) {
            b.first_bad = std::min(b.first_bad, i);
            continue;
          }
          b.lo = b.lo.cwiseMin(p);
          b.hi = b.hi.cwiseMax(p);
        }
        return b;
      },
      [](Box a, const Box& b) {
        a.lo = a.lo.cwiseMin(b.lo);
        a.hi = a.hi.cwiseMax(b.hi);
        a.first_bad = std::min(a.first_bad, b.first_bad);
        return a;
      });
}

std::string to_str(double v) {
  std::ostringstream s;
  s.precision(17);
  s << v;
  return s.str();
}

// Sorts values by their bits [shift, shift + bits) with an LSD radix sort
// (each pass stable); the low bits below `shift` are the point index, so the
// result equals a full sort of the 64-bit values.
void radix_sort(std::vector<std::uint64_t>& v, int shift, int bits) {
  if (bits <= 0 || v.size() < 2) return;
  const int passes = (bits + 10) / 11;
  const int digit = (bits + passes - 1) / passes;
  const std::size_t buckets = std::size_t{1} << digit;
  const std::uint64_t mask = buckets - 1;
  std::vector<std::uint64_t> tmp(v.size());
  std::vector<std::size_t> count(buckets);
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

}  // namespace

void VoxelGridParams::validate() const {
  if (!(voxel_size > 0.0) || !std::isfinite(voxel_size))
    throw InvalidArgument("voxel_size must be finite and > 0, got " + to_str(voxel_size));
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
  const std::size_t n = points.size();
  if (n == 0) return out;
  if (n >= std::numeric_limits<std::uint32_t>::max())
    throw InvalidArgument("voxel_grid: " + std::to_string(n) + " points exceed the 32-bit index range");

  const Box box = bounds(points);
  if (box.first_bad != std::numeric_limits<std::size_t>::max())
    throw InvalidArgument("voxel_grid: point " + std::to_string(box.first_bad) + " has a non-finite coordinate");
  const double s = params.voxel_size;
  const Eigen::Vector3d origin = box.lo;
  std::array<std::int64_t, 3> cells{};
  for (int a = 0; a < 3; ++a) {
    const double span = (box.hi[a] - origin[a]) / s;
    if (!(span < static_cast<double>(kAxisCells))) {
      throw InvalidArgument("voxel_grid: the cloud spans " + to_str(box.hi[a] - origin[a]) + " along axis " +
                            "xyz"[a] + ", which at voxel_size " + to_str(s) + " needs more than 2^21 voxels; use " +
                            "voxel_size >= " + to_str((box.hi[a] - origin[a]) / static_cast<double>(kAxisCells - 1)));
    }
    cells[a] = static_cast<std::int64_t>(std::floor(span)) + 1;
  }
  const auto nx = static_cast<std::uint64_t>(cells[0]);
  const auto ny = static_cast<std::uint64_t>(cells[1]);
  const std::uint64_t total = nx * ny * static_cast<std::uint64_t>(cells[2]);  // <= 2^63
  const int cell_bits = std::bit_width(total - 1);

  // Dense cell number per point; z slowest, x fastest, like the public key.
  auto cell_of = [&](const Eigen::Vector3d& p) {
    std::array<std::uint64_t, 3> c{};
    for (int a = 0; a < 3; ++a) {
      const auto v = static_cast<std::int64_t>(std::floor((p[a] - origin[a]) / s));
      c[a] = static_cast<std::uint64_t>(std::clamp<std::int64_t>(v, 0, cells[a] - 1));
    }
    return c[0] + nx * (c[1] + ny * c[2]);
  };

  // Sorted (cell, point) pairs. Fast path: both packed in one 64-bit word.
  std::vector<std::uint64_t> packed;
  std::vector<std::pair<std::uint64_t, std::uint32_t>> pairs;
  const bool pack = cell_bits <= 32;
  if (pack) {
    packed.resize(n);
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, kGrain), [&](const tbb::blocked_range<std::size_t>& r) {
      for (std::size_t i = r.begin(); i != r.end(); ++i) packed[i] = (cell_of(points[i]) << 32) | i;
    });
    radix_sort(packed, 32, cell_bits);
  } else {
    pairs.resize(n);
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, kGrain), [&](const tbb::blocked_range<std::size_t>& r) {
      for (std::size_t i = r.begin(); i != r.end(); ++i)
        pairs[i] = {cell_of(points[i]), static_cast<std::uint32_t>(i)};
    });
    std::sort(pairs.begin(), pairs.end());
  }
  auto cell_at = [&](std::size_t j) { return pack ? packed[j] >> 32 : pairs[j].first; };
  auto point_at = [&](std::size_t j) {
    return pack ? static_cast<std::uint32_t>(packed[j] & 0xffffffffu) : pairs[j].second;
  };

  std::size_t voxels = 1;
  for (std::size_t j = 1; j < n; ++j) voxels += cell_at(j) != cell_at(j - 1);
  out.origin = origin;
  out.centroids.resize(voxels);
  out.coords.resize(voxels);
  out.keys.resize(voxels);
  out.counts.resize(voxels);
  out.point_to_voxel.resize(n);

  std::size_t j = 0;
  for (std::size_t v = 0; v < voxels; ++v) {
    const std::uint64_t cell = cell_at(j);
    Eigen::Vector3d sum = Eigen::Vector3d::Zero();
    std::uint32_t count = 0;
    for (; j < n && cell_at(j) == cell; ++j, ++count) {
      const std::uint32_t i = point_at(j);
      sum += points[i] - origin;
      out.point_to_voxel[i] = static_cast<std::uint32_t>(v);
    }
    out.centroids[v] = origin + sum / static_cast<double>(count);
    out.counts[v] = count;
    const std::uint64_t x = cell % nx;
    const std::uint64_t y = (cell / nx) % ny;
    const std::uint64_t z = cell / nx / ny;
    out.coords[v] = Eigen::Vector3i(static_cast<int>(x), static_cast<int>(y), static_cast<int>(z));
    out.keys[v] = x | (y << kAxisBits) | (z << (2 * kAxisBits));
  }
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
