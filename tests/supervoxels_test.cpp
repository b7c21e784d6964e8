// Variable-scale supervoxels: invariants of seeding, growth and adjacency on
// small synthetic inputs whose answers are known, plus brute-force checks.
#include "svkit/supervoxels.h"

#include <algorithm>
#include <cmath>
#include <set>

#include <gtest/gtest.h>

#include "svkit/error.h"
#include "svkit/neighbors.h"
#include "svkit/normals.h"
#include "svkit/parallel.h"
#include "svkit/voxel_grid.h"

namespace svkit {
namespace {

// Deterministic jitter in [-a, a] (a hash of the index): no exact ties, so
// results do not hinge on rounding.
double jitter(std::size_t i, double a) {
  std::uint64_t h = (i + 1) * 0x9E3779B97F4A7C15ull;
  h ^= h >> 31;
  h *= 0xBF58476D1CE4E5B9ull;
  h ^= h >> 29;
  return a * (double(h % 2001) / 1000.0 - 1.0);
}

// A dense horizontal patch (spacing `step`) of size sx x sy at height z.
std::vector<Eigen::Vector3d> plane(double sx, double sy, double step, double z = -1.8) {
  std::vector<Eigen::Vector3d> pts;
  for (double y = 0.0; y < sy; y += step)
    for (double x = 0.0; x < sx; x += step) {
      const std::size_t i = pts.size();
      pts.emplace_back(x + 3.0 + jitter(3 * i, 0.01), y - 0.5 * sy + jitter(3 * i + 1, 0.01), z + jitter(3 * i + 2, 0.005));
    }
  return pts;
}

// Scan lines along y ("rings") at x = x0 + i * gap, points every `step`.
std::vector<Eigen::Vector3d> rings(int count, double gap, double length, double step, double x0 = 8.0) {
  std::vector<Eigen::Vector3d> pts;
  for (int i = 0; i < count; ++i)
    for (double y = -0.5 * length; y < 0.5 * length; y += step) {
      const std::size_t j = pts.size() + 7919;
      pts.emplace_back(x0 + i * gap + jitter(3 * j, 0.01), y + jitter(3 * j + 1, 0.01), -1.8 + jitter(3 * j + 2, 0.005));
    }
  return pts;
}

struct Built {
  Voxels voxels;
  std::vector<Eigen::Vector3f> normals;
  NeighborLists lists;
  SupervoxelSeeds seeds;
  Supervoxels sv;
};

Built build(const std::vector<Eigen::Vector3d>& pts, const SeedParams& sp = {}, const GrowParams& gp = {},
            const AdjacencyParams& ap = {}, const Eigen::Vector3d& sensor = Eigen::Vector3d::Zero()) {
  Built b;
  b.voxels = voxel_grid(pts, VoxelGridParams{0.2});
  const NeighborIndex index(b.voxels.centroids);
  NormalParams np;
  np.k = 16;
  np.viewpoint = sensor;
  b.normals = estimate_normals(index, np);
  b.lists = neighbor_lists(index, static_cast<std::size_t>(gp.k_max));
  b.seeds = seed_variable_scale(b.voxels, b.normals, sensor, sp);
  b.sv = grow_supervoxels(b.voxels, b.normals, b.lists, b.seeds, gp);
  b.sv.adjacency = supervoxel_adjacency(b.voxels, b.sv, ap);
  return b;
}

void expect_partition(const Built& b) {
  const Supervoxels& sv = b.sv;
  ASSERT_EQ(sv.voxel_labels.size(), b.voxels.size());
  std::vector<std::uint32_t> count(sv.size(), 0), points(sv.size(), 0);
  std::size_t unassigned = 0;
  for (std::size_t v = 0; v < sv.voxel_labels.size(); ++v) {
    const std::int32_t l = sv.voxel_labels[v];
    ASSERT_GE(l, Supervoxels::kUnassigned);
    ASSERT_LT(l, static_cast<std::int32_t>(sv.size()));
    if (l < 0) {
      ++unassigned;
      continue;
    }
    ++count[static_cast<std::size_t>(l)];
    points[static_cast<std::size_t>(l)] += b.voxels.counts[v];
  }
  EXPECT_EQ(unassigned, sv.unassigned_voxels);
  EXPECT_EQ(count, sv.voxel_counts);
  EXPECT_EQ(points, sv.point_counts);
  for (std::size_t s = 0; s < sv.size(); ++s) {
    EXPECT_GE(sv.voxel_counts[s], 1u);
    EXPECT_EQ(sv.voxel_labels[sv.seed_voxels[s]], static_cast<std::int32_t>(s)) << "a seed belongs to its supervoxel";
    EXPECT_NEAR(sv.normals[s].norm(), 1.0f, 1e-5f);
    EXPECT_GE(sv.widths[s], float(b.voxels.voxel_size) * 0.999f);
  }
}

void expect_symmetric_sorted(const SupervoxelAdjacency& adj, std::size_t n) {
  ASSERT_EQ(adj.offsets.size(), n + 1);
  ASSERT_EQ(adj.neighbors.size(), adj.touching.size());
  std::size_t touching = 0, reliable = 0;
  for (std::size_t a = 0; a < n; ++a) {
    const auto nb = adj.of(a);
    for (std::size_t j = 0; j < nb.size(); ++j) {
      EXPECT_NE(nb[j], a) << "no self loop";
      if (j > 0) {
        EXPECT_LT(nb[j - 1], nb[j]) << "ascending and unique";
      }
      const std::uint32_t b = nb[j];
      ASSERT_LT(b, n);
      EXPECT_TRUE(adj.contains(b, static_cast<std::uint32_t>(a))) << "symmetric";
      const auto back = adj.of(b);
      const auto it = std::lower_bound(back.begin(), back.end(), static_cast<std::uint32_t>(a));
      EXPECT_EQ(adj.touching[adj.offsets[b] + std::size_t(it - back.begin())], adj.touching[adj.offsets[a] + j])
          << "same flag both ways";
      (adj.touching[adj.offsets[a] + j] ? touching : reliable) += 1;
    }
  }
  EXPECT_EQ(touching, 2 * adj.touching_pairs);
  EXPECT_EQ(reliable, 2 * adj.reliable_pairs);
}

TEST(NeighborLists, MatchBruteForceWithoutSelf) {
  std::vector<Eigen::Vector3d> pts = plane(2.0, 2.0, 0.23);
  pts.push_back(pts[5]);  // a duplicate: its twin comes first, itself never
  const NeighborIndex index(pts);
  const NeighborLists lists = neighbor_lists(index, 7);
  ASSERT_EQ(lists.size(), pts.size());
  for (std::size_t i = 0; i < pts.size(); ++i) {
    std::vector<std::pair<double, std::uint32_t>> all;
    for (std::size_t j = 0; j < pts.size(); ++j)
      if (j != i) all.emplace_back((pts[j] - pts[i]).squaredNorm(), static_cast<std::uint32_t>(j));
    std::sort(all.begin(), all.end());
    const auto row = lists.row(i);
    for (std::size_t j = 0; j < 7; ++j) EXPECT_EQ(row[j], all[j].second) << "point " << i << " rank " << j;
  }
}

TEST(NeighborLists, PadsSmallSetsWithSelf) {
  const std::vector<Eigen::Vector3d> pts = {{0, 0, 0}, {1, 0, 0}};
  const NeighborLists lists = neighbor_lists(NeighborIndex(pts), 4);
  EXPECT_EQ(lists.row(0)[0], 1u);
  EXPECT_EQ(lists.row(0)[1], 0u);
  EXPECT_EQ(lists.row(1)[3], 1u);
}

TEST(Supervoxels, DensePlaneIsPartitionedAndConnected) {
  const Built b = build(plane(6.0, 6.0, 0.05));
  ASSERT_GT(b.sv.size(), 20u);
  expect_partition(b);
  expect_symmetric_sorted(b.sv.adjacency, b.sv.size());
  EXPECT_EQ(b.sv.unassigned_voxels, 0u) << "a dense plane is reached everywhere";
  EXPECT_EQ(b.sv.adjacency.isolated(), 0u);
  // Dense: cubes are halved (variable scale), seed cells of 0.5 m.
  EXPECT_TRUE(std::all_of(b.seeds.sizes.begin(), b.seeds.sizes.end(), [](float s) { return s == 0.5f; }));
  // Supervoxels are compact: no member farther than reach x cell from its centre.
  for (std::size_t v = 0; v < b.voxels.size(); ++v) {
    const auto s = static_cast<std::size_t>(b.sv.voxel_labels[v]);
    EXPECT_LE((b.voxels.centroids[v] - b.sv.centres[s]).norm(), 0.5 * std::sqrt(3.0) + 0.2);
  }
}

TEST(Supervoxels, TouchingPairsMatchBruteForce) {
  std::vector<Eigen::Vector3d> pts = plane(4.0, 3.0, 0.07);
  const auto extra = rings(3, 0.9, 4.0, 0.05, 9.0);
  pts.insert(pts.end(), extra.begin(), extra.end());
  const Built b = build(pts);
  std::set<std::pair<std::uint32_t, std::uint32_t>> expected;
  for (std::size_t u = 0; u < b.voxels.size(); ++u)
    for (std::size_t v = u + 1; v < b.voxels.size(); ++v) {
      const Eigen::Vector3i d = b.voxels.coords[u] - b.voxels.coords[v];
      if (d.cwiseAbs().maxCoeff() > 1) continue;
      const std::int32_t a = b.sv.voxel_labels[u], c = b.sv.voxel_labels[v];
      if (a < 0 || c < 0 || a == c) continue;
      expected.emplace(std::uint32_t(std::min(a, c)), std::uint32_t(std::max(a, c)));
    }
  std::set<std::pair<std::uint32_t, std::uint32_t>> got;
  for (std::uint32_t a = 0; a < b.sv.size(); ++a) {
    const auto nb = b.sv.adjacency.of(a);
    for (std::size_t j = 0; j < nb.size(); ++j)
      if (b.sv.adjacency.touching[b.sv.adjacency.offsets[a] + j] && a < nb[j]) got.emplace(a, nb[j]);
  }
  EXPECT_EQ(got, expected);
}

TEST(Supervoxels, RingGapsAreBridgedByTheReliableDistance) {
  // Scan lines 0.9 m apart: no voxel of one line touches the next; the gap is
  // bridged by discontinuous neighbours within the reliable distance.
  const Built b = build(rings(4, 0.9, 6.0, 0.03));
  expect_partition(b);
  expect_symmetric_sorted(b.sv.adjacency, b.sv.size());
  ASSERT_GT(b.sv.adjacency.reliable_pairs, 0u);
  bool across = false;
  for (std::uint32_t a = 0; a < b.sv.size(); ++a)
    for (const auto c : b.sv.adjacency.of(a))
      across |= std::abs(b.sv.centres[a].x() - b.sv.centres[c].x()) > 0.5;
  EXPECT_TRUE(across) << "some neighbours lie on the next scan line";
  // Without the reliable distance, lines only touch along themselves.
  AdjacencyParams none;
  none.reliable_factor = 0.0;
  const SupervoxelAdjacency only = supervoxel_adjacency(b.voxels, b.sv, none);
  EXPECT_EQ(only.reliable_pairs, 0u);
  for (std::uint32_t a = 0; a < b.sv.size(); ++a)
    for (const auto c : only.of(a)) EXPECT_LT(std::abs(b.sv.centres[a].x() - b.sv.centres[c].x()), 0.5);
}

TEST(Supervoxels, SparseCubesStillSeedAtRange) {
  // A dense patch near the sensor and a single scan line far away: the far
  // line's cubes hold a handful of voxels, far below the near cubes, yet
  // they seed (the minimum count follows the range).
  std::vector<Eigen::Vector3d> pts = plane(4.0, 4.0, 0.05);
  const auto far = rings(1, 1.0, 20.0, 0.05, 30.0);
  pts.insert(pts.end(), far.begin(), far.end());
  SeedParams sp;
  sp.range_window = 16;
  const Built b = build(pts, sp);
  std::size_t far_seeds = 0;
  for (std::size_t s = 0; s < b.sv.size(); ++s) far_seeds += b.sv.centres[s].x() > 25.0;
  EXPECT_GE(far_seeds, 15u);
  EXPECT_LE(b.sv.adjacency.isolated(), 0u);
}

TEST(Supervoxels, SameResultForAnyThreadCountAndInputOrder) {
  std::vector<Eigen::Vector3d> pts = plane(6.0, 4.0, 0.06);
  const auto extra = rings(4, 1.1, 8.0, 0.04, 10.0);
  pts.insert(pts.end(), extra.begin(), extra.end());
  Built one, many;
  {
    const ThreadLimit t(1);
    one = build(pts);
  }
  {
    const ThreadLimit t(8);
    many = build(pts);
  }
  EXPECT_EQ(one.sv.voxel_labels, many.sv.voxel_labels);
  EXPECT_EQ(one.sv.centres, many.sv.centres);
  EXPECT_EQ(one.sv.widths, many.sv.widths);
  EXPECT_EQ(one.sv.adjacency.neighbors, many.sv.adjacency.neighbors);
  // The voxel grid sorts its output, so the input order does not matter.
  std::reverse(pts.begin(), pts.end());
  const Built reversed = build(pts);
  EXPECT_EQ(reversed.sv.voxel_counts, one.sv.voxel_counts);
  EXPECT_EQ(reversed.sv.adjacency.offsets, one.sv.adjacency.offsets);
}

TEST(Supervoxels, LargeOffsetChangesNothing) {
  // Coordinates near 1e6 (UTM-like): positions shift exactly in double, the
  // grid origin with them; labels and adjacency stay, centres move.
  std::vector<Eigen::Vector3d> pts = plane(5.0, 3.0, 0.06);
  const auto extra = rings(3, 1.0, 6.0, 0.04, 9.0);
  pts.insert(pts.end(), extra.begin(), extra.end());
  const Eigen::Vector3d t(1.0e6, -2.0e6, 300.0);
  std::vector<Eigen::Vector3d> moved;
  for (const auto& p : pts) moved.push_back(p + t);
  const Built a = build(pts), b = build(moved, {}, {}, {}, t);
  ASSERT_EQ(a.sv.size(), b.sv.size());
  EXPECT_EQ(a.sv.voxel_labels, b.sv.voxel_labels);
  EXPECT_EQ(a.sv.adjacency.neighbors, b.sv.adjacency.neighbors);
  constexpr double kTol = 1e-6;  // far above double rounding at 1e6 (~1e-10), far below a voxel
  for (std::size_t s = 0; s < a.sv.size(); ++s) {
    EXPECT_LT((b.sv.centres[s] - t - a.sv.centres[s]).norm(), kTol);
    EXPECT_NEAR(a.sv.widths[s], b.sv.widths[s], 1e-5);
  }
}

TEST(Supervoxels, EmptyAndTinyInputs) {
  const Built empty = build({});
  EXPECT_EQ(empty.sv.size(), 0u);
  EXPECT_TRUE(empty.sv.adjacency.offsets.empty());
  // One point: one voxel, its cube below the minimum count of 2.
  const Built one = build({Eigen::Vector3d(1, 2, 3)});
  EXPECT_EQ(one.sv.size(), 0u);
  EXPECT_EQ(one.sv.unassigned_voxels, 1u);
  EXPECT_EQ(one.sv.adjacency.isolated(), 0u);
}

TEST(Supervoxels, BadParametersThrow) {
  SeedParams sp;
  sp.seed_size = 0.0;
  EXPECT_THROW(sp.validate(), InvalidArgument);
  sp = {};
  sp.min_fraction = 1.5;
  EXPECT_THROW(sp.validate(), InvalidArgument);
  GrowParams gp;
  gp.k_max = 2;
  gp.k_initial = 4;
  EXPECT_THROW(gp.validate(), InvalidArgument);
  gp = {};
  gp.spatial_weight = gp.normal_weight = 0.0;
  EXPECT_THROW(gp.validate(), InvalidArgument);
  gp = {};
  gp.reach_factor = -1.0;
  EXPECT_THROW(gp.validate(), InvalidArgument);
  AdjacencyParams ap;
  ap.max_gap_slope_deg = 120.0;
  EXPECT_THROW(ap.validate(), InvalidArgument);

  // A seed smaller than a voxel, and lists too short for k_max.
  const auto pts = plane(2.0, 2.0, 0.05);
  const Voxels voxels = voxel_grid(pts, VoxelGridParams{0.2});
  const std::vector<Eigen::Vector3f> normals(voxels.size(), Eigen::Vector3f::UnitZ());
  SeedParams tiny;
  tiny.seed_size = 0.1;
  const Eigen::Vector3d origin = Eigen::Vector3d::Zero();
  EXPECT_THROW((void)seed_variable_scale(voxels, normals, origin, tiny), InvalidArgument);
  EXPECT_THROW((void)seed_variable_scale(voxels, normals, Eigen::Vector3d(std::nan(""), 0, 0)), InvalidArgument)
      << "NaN sensor";
  const SupervoxelSeeds seeds = seed_variable_scale(voxels, normals, origin);
  const NeighborLists short_lists = neighbor_lists(NeighborIndex(voxels.centroids), 4);
  EXPECT_THROW((void)grow_supervoxels(voxels, normals, short_lists, seeds), InvalidArgument);
  const std::vector<Eigen::Vector3f> wrong(3, Eigen::Vector3f::UnitZ());
  EXPECT_THROW((void)seed_variable_scale(voxels, wrong, origin), InvalidArgument);
}

TEST(Supervoxels, CancelledByProgress) {
  const auto pts = plane(4.0, 4.0, 0.05);
  const Voxels voxels = voxel_grid(pts, VoxelGridParams{0.2});
  const std::vector<Eigen::Vector3f> normals(voxels.size(), Eigen::Vector3f::UnitZ());
  const NeighborLists lists = neighbor_lists(NeighborIndex(voxels.centroids), 16);
  const SupervoxelSeeds seeds = seed_variable_scale(voxels, normals, Eigen::Vector3d::Zero());
  EXPECT_THROW((void)grow_supervoxels(voxels, normals, lists, seeds, {}, [](double) { return false; }), Cancelled);
}

}  // namespace
}  // namespace svkit
