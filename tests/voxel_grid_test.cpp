// voxel_grid(): centroids and counts against a brute-force map, key order and
// layout, the point map, 64-bit keys (1 km at 1 mm), the overflow error,
// independence of input order and thread count, far offsets, downsample().
#include "svkit/voxel_grid.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <numeric>
#include <random>
#include <tuple>
#include <vector>

#include <gtest/gtest.h>

#include "svkit/error.h"
#include "svkit/io.h"
#include "svkit/parallel.h"
#include "test_support.h"

namespace svkit {
namespace {

using Cloud = std::vector<Eigen::Vector3d>;

Cloud random_cloud(std::size_t n, const Eigen::Vector3d& extent, std::uint64_t seed,
                   const Eigen::Vector3d& offset = Eigen::Vector3d::Zero()) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  Cloud c(n);
  for (auto& p : c) p = offset + Eigen::Vector3d(u(rng), u(rng), u(rng)).cwiseProduct(extent);
  return c;
}

// Centroids are means: the brute force sums in another order, so allow a few
// ulps of the coordinates' magnitude.
constexpr double kCentroidRel = 1e-13;

struct Cell {
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  std::uint32_t count = 0;
};

std::map<std::tuple<int, int, int>, Cell> brute_force(const Cloud& c, double s) {
  Eigen::Vector3d lo = c[0];
  for (const auto& p : c) lo = lo.cwiseMin(p);
  std::map<std::tuple<int, int, int>, Cell> cells;  // (z, y, x): ascending key order
  for (const auto& p : c) {
    const Eigen::Vector3d f = ((p - lo) / s).array().floor();
    auto& cell = cells[{static_cast<int>(f.z()), static_cast<int>(f.y()), static_cast<int>(f.x())}];
    cell.sum += p;
    ++cell.count;
  }
  return cells;
}

void expect_consistent(const Voxels& v, const Cloud& c) {
  ASSERT_EQ(v.centroids.size(), v.size());
  ASSERT_EQ(v.coords.size(), v.size());
  ASSERT_EQ(v.keys.size(), v.size());
  ASSERT_EQ(v.counts.size(), v.size());
  ASSERT_EQ(v.point_to_voxel.size(), c.size());
  for (std::size_t i = 0; i < v.size(); ++i) {
    const auto& q = v.coords[i];
    ASSERT_TRUE((q.array() >= 0).all() && (q.array() < (1 << 21)).all());
    EXPECT_EQ(v.keys[i], static_cast<std::uint64_t>(q.x()) | static_cast<std::uint64_t>(q.y()) << 21 |
                             static_cast<std::uint64_t>(q.z()) << 42);
    if (i > 0) {
      EXPECT_LT(v.keys[i - 1], v.keys[i]);
    }
    EXPECT_EQ(v.find(q), static_cast<std::int64_t>(i));
  }
  std::vector<std::uint32_t> members(v.size(), 0);
  for (std::size_t i = 0; i < c.size(); ++i) {
    const std::uint32_t vox = v.point_to_voxel[i];
    ASSERT_LT(vox, v.size());
    ++members[vox];
    // The point lies in its voxel's cube (up to rounding at the faces).
    const Eigen::Vector3d rel = (c[i] - v.origin) / v.voxel_size - v.coords[vox].cast<double>();
    EXPECT_GE(rel.minCoeff(), -1e-9);
    EXPECT_LE(rel.maxCoeff(), 1.0 + 1e-9);
  }
  EXPECT_EQ(members, v.counts);
}

TEST(VoxelGrid, CentroidsMatchBruteForce) {
  const Cloud c = random_cloud(20000, {10.0, 7.0, 3.0}, 1, {-5.0, 2.0, -1.0});
  const double s = 0.37;
  const Voxels v = voxel_grid(c, {s});
  expect_consistent(v, c);
  const auto cells = brute_force(c, s);
  ASSERT_EQ(v.size(), cells.size());
  std::size_t i = 0;
  for (const auto& [key, cell] : cells) {
    const auto [z, y, x] = key;
    EXPECT_EQ(v.coords[i], Eigen::Vector3i(x, y, z));
    EXPECT_EQ(v.counts[i], cell.count);
    const Eigen::Vector3d mean = cell.sum / cell.count;
    EXPECT_LE((v.centroids[i] - mean).norm(), kCentroidRel * 10.0) << "voxel " << i;
    ++i;
  }
  Eigen::Vector3d lo = c[0];
  for (const auto& p : c) lo = lo.cwiseMin(p);
  EXPECT_EQ(v.origin, lo);
}

TEST(VoxelGrid, OriginIsTheMinimumCorner) {
  const Cloud c{{1, 5, -2}, {3, 2, 7}, {-4, 9, 0}};
  const Voxels v = voxel_grid(c, {1.0});
  EXPECT_EQ(v.origin, Eigen::Vector3d(-4, 2, -2));
  EXPECT_EQ(v.size(), 3u);
  // Ascending key = z, then y, then x: (1, 5, -2), (-4, 9, 0), (3, 2, 7).
  EXPECT_EQ(v.find({5, 3, 0}), 0);
  EXPECT_EQ(v.find({0, 7, 2}), 1);
  EXPECT_EQ(v.find({7, 0, 9}), 2);
  EXPECT_EQ(v.find({-1, 0, 0}), -1);
  EXPECT_EQ(v.find({1, 1, 1}), -1);
  EXPECT_EQ(v.find({1 << 21, 0, 0}), -1);
}

TEST(VoxelGrid, OneKilometreAtOneMillimetreDoesNotOverflow) {
  // 1e6 cells per axis: x | y << 21 | z << 42 needs all 63 bits.
  Cloud c = random_cloud(1000, {1000.0, 1000.0, 1000.0}, 2);
  c.emplace_back(0.0, 0.0, 0.0);
  c.emplace_back(1000.0, 1000.0, 1000.0);
  const Voxels v = voxel_grid(c, {0.001});
  expect_consistent(v, c);
  EXPECT_EQ(v.size(), c.size());
  EXPECT_EQ(v.coords.back(), Eigen::Vector3i(1000000, 1000000, 1000000));
  EXPECT_EQ(v.centroids.back(), Eigen::Vector3d(1000.0, 1000.0, 1000.0));
  const auto cells = brute_force(c, 0.001);
  ASSERT_EQ(cells.size(), v.size());
}

TEST(VoxelGrid, TooFineGridThrows) {
  const Cloud c{{0, 0, 0}, {0, 3000.0, 0}};
  EXPECT_NO_THROW((void)voxel_grid(c, {0.0015}));
  try {
    (void)voxel_grid(c, {0.001});
    FAIL() << "expected InvalidArgument";
  } catch (const InvalidArgument& e) {
    EXPECT_NE(std::string(e.what()).find("2^21"), std::string::npos) << e.what();
  }
}

TEST(VoxelGrid, BadParametersThrow) {
  const Cloud c{{0, 0, 0}};
  for (const double s : {0.0, -0.1, std::numeric_limits<double>::quiet_NaN(), std::numeric_limits<double>::infinity()}) {
    EXPECT_THROW((void)voxel_grid(c, {s}), InvalidArgument) << s;
    EXPECT_THROW(VoxelGridParams{s}.validate(), InvalidArgument) << s;
  }
  Cloud bad{{0, 0, 0}, {1, std::numeric_limits<double>::quiet_NaN(), 0}};
  EXPECT_THROW((void)voxel_grid(bad, {0.1}), InvalidArgument);
}

TEST(VoxelGrid, EmptyAndSinglePoint) {
  const Voxels none = voxel_grid(Cloud{}, {0.5});
  EXPECT_EQ(none.size(), 0u);
  EXPECT_EQ(none.voxel_size, 0.5);
  const Voxels one = voxel_grid(Cloud{{1e6, 2e6, 3.0}}, {0.5});
  ASSERT_EQ(one.size(), 1u);
  EXPECT_EQ(one.centroids[0], Eigen::Vector3d(1e6, 2e6, 3.0));
  EXPECT_EQ(one.keys[0], 0u);
}

TEST(VoxelGrid, OrderIndependentOfInputPermutation) {
  const Cloud c = random_cloud(5000, {4.0, 4.0, 1.0}, 3);
  std::vector<std::uint32_t> perm(c.size());
  std::iota(perm.begin(), perm.end(), 0u);
  std::shuffle(perm.begin(), perm.end(), std::mt19937_64(4));
  Cloud shuffled(c.size());
  for (std::size_t i = 0; i < c.size(); ++i) shuffled[i] = c[perm[i]];
  const Voxels a = voxel_grid(c, {0.25});
  const Voxels b = voxel_grid(shuffled, {0.25});
  EXPECT_EQ(a.keys, b.keys);
  EXPECT_EQ(a.counts, b.counts);
  ASSERT_EQ(a.size(), b.size());
  for (std::size_t i = 0; i < a.size(); ++i) EXPECT_LE((a.centroids[i] - b.centroids[i]).norm(), kCentroidRel * 4.0);
  for (std::size_t i = 0; i < c.size(); ++i) EXPECT_EQ(b.point_to_voxel[i], a.point_to_voxel[perm[i]]);
}

TEST(VoxelGrid, SameResultForAnyThreadCount) {
  const Cloud c = random_cloud(100000, {50.0, 50.0, 5.0}, 5);
  Voxels one, many;
  {
    ThreadLimit limit(1);
    one = voxel_grid(c, {0.2});
  }
  {
    ThreadLimit limit(8);
    many = voxel_grid(c, {0.2});
  }
  EXPECT_EQ(one.keys, many.keys);
  EXPECT_EQ(one.counts, many.counts);
  EXPECT_EQ(one.point_to_voxel, many.point_to_voxel);
  EXPECT_EQ(one.centroids, many.centroids);  // bit-identical
}

TEST(VoxelGrid, FarOffsetChangesNothing) {
  // Points jittered around voxel centres (never near a face), plus the min corner.
  std::mt19937_64 rng(6);
  std::uniform_real_distribution<double> jitter(-0.3, 0.3);
  std::uniform_int_distribution<int> cell(0, 40);
  Cloud c{{0.0, 0.0, 0.0}};
  for (int i = 0; i < 3000; ++i)
    c.emplace_back(0.5 + cell(rng) + jitter(rng), 0.5 + cell(rng) + jitter(rng), 0.5 + cell(rng) / 4 + jitter(rng));
  const Eigen::Vector3d offset(6.5e5, 5.2e6, 1e6);  // UTM-like
  Cloud far(c.size());
  for (std::size_t i = 0; i < c.size(); ++i) far[i] = c[i] + offset;
  const Voxels a = voxel_grid(c, {1.0});
  const Voxels b = voxel_grid(far, {1.0});
  EXPECT_EQ(a.keys, b.keys);
  EXPECT_EQ(a.counts, b.counts);
  EXPECT_EQ(a.point_to_voxel, b.point_to_voxel);
  // Coordinates near 5e6 carry ~1e-9 of rounding.
  for (std::size_t i = 0; i < a.size(); ++i) EXPECT_LE((b.centroids[i] - offset - a.centroids[i]).norm(), 1e-8);
}

TEST(VoxelGrid, DownsampleAveragesAttributes) {
  PointCloud cloud;
  cloud.positions = {{0.1, 0.1, 0.1}, {5.1, 0.1, 0.1}, {0.3, 0.2, 0.1}, {5.2, 0.3, 0.4}, {0.2, 0.4, 0.3}};
  cloud.normals = {{0, 0, 1}, {1, 0, 0}, {0, 1, 0}, {1, 0, 0}, {0, 0, 1}};
  cloud.intensity = {1, 2, 3, 4, 5};
  cloud.ring = {7, 8, 9, 10, 11};
  cloud.labels = {-1, 4, 2, 5, 3};
  cloud.colors = {{10, 20, 30}, {0, 0, 0}, {11, 20, 31}, {255, 255, 255}, {12, 21, 32}};
  cloud.file_index = {0, 2, 3, 4, 6};
  cloud.file_point_count = 7;
  const Voxels v = voxel_grid(cloud.positions, {1.0});
  ASSERT_EQ(v.size(), 2u);
  const PointCloud d = downsample(cloud, v);
  ASSERT_EQ(d.size(), 2u);
  EXPECT_EQ(d.positions, v.centroids);
  // Voxel 0: points 0, 2, 4; voxel 1: points 1, 3.
  EXPECT_EQ(v.point_to_voxel, (std::vector<std::uint32_t>{0, 1, 0, 1, 0}));
  EXPECT_FLOAT_EQ(d.intensity[0], 3.0f);
  EXPECT_FLOAT_EQ(d.intensity[1], 3.0f);
  EXPECT_EQ(d.ring, (std::vector<std::uint16_t>{7, 8}));
  EXPECT_EQ(d.labels, (std::vector<std::int32_t>{-1, 4}));
  EXPECT_EQ(d.colors[0], (Rgb{11, 20, 31}));
  EXPECT_EQ(d.colors[1], (Rgb{128, 128, 128}));  // (0 + 255) / 2 rounded
  const Eigen::Vector3f n0 = Eigen::Vector3f(0, 1, 2).normalized();
  EXPECT_NEAR((d.normals[0] - n0).norm(), 0.0f, 1e-6f);
  EXPECT_NEAR((d.normals[1] - Eigen::Vector3f(1, 0, 0)).norm(), 0.0f, 1e-6f);
  EXPECT_TRUE(d.file_index.empty());
  EXPECT_EQ(d.file_point_count, 0u);

  PointCloud other = cloud;
  other.positions.pop_back();
  EXPECT_THROW((void)downsample(other, v), InvalidArgument);
}

TEST(VoxelGrid, HdlFrame) {
  const PointCloud cloud = read_point_cloud(test::data_path("lidar/251370668.pcd"));
  ASSERT_GT(cloud.size(), 60000u);
  const Voxels v = voxel_grid(cloud.positions, {0.2});
  expect_consistent(v, cloud.positions);
  EXPECT_GT(v.size(), 1000u);
  EXPECT_LT(v.size(), cloud.size());
  const auto cells = brute_force(cloud.positions, 0.2);
  EXPECT_EQ(v.size(), cells.size());
}

}  // namespace
}  // namespace svkit
