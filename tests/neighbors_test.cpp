// NeighborIndex against brute force: kNN and radius queries on random clouds,
// lattices (many exactly equal distances), duplicates, k > n, r = 0 and
// coordinates near 1e6.
#include "svkit/neighbors.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>
#include <thread>
#include <utility>
#include <vector>

#include <gtest/gtest.h>

#include "svkit/error.h"
#include "svkit/parallel.h"

namespace svkit {
namespace {

using Cloud = std::vector<Eigen::Vector3d>;

Cloud random_cloud(std::size_t n, double extent, std::uint64_t seed,
                   const Eigen::Vector3d& offset = Eigen::Vector3d::Zero()) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0.0, extent);
  Cloud c(n);
  for (auto& p : c) p = offset + Eigen::Vector3d(u(rng), u(rng), u(rng));
  return c;
}

// Integer lattice: squared distances are exact, so ties are exact too.
Cloud lattice(int side) {
  Cloud c;
  for (int z = 0; z < side; ++z)
    for (int y = 0; y < side; ++y)
      for (int x = 0; x < side; ++x) c.emplace_back(x, y, z);
  return c;
}

struct Hit {
  double d2;
  std::uint32_t i;
  bool operator<(const Hit& o) const { return d2 < o.d2 || (d2 == o.d2 && i < o.i); }
};

std::vector<Hit> brute_sorted(const Cloud& c, const Eigen::Vector3d& q) {
  std::vector<Hit> all;
  for (std::size_t i = 0; i < c.size(); ++i) all.push_back({(c[i] - q).squaredNorm(), static_cast<std::uint32_t>(i)});
  std::sort(all.begin(), all.end());
  return all;
}

// Relative tolerance on squared distances: the index measures them in
// recentred coordinates, the brute force in the input's; both round.
constexpr double kDistRel = 1e-9;

void expect_knn_matches(const NeighborIndex& index, const Cloud& c, const Eigen::Vector3d& q, std::size_t k,
                        double abs_tol) {
  std::vector<std::uint32_t> idx;
  std::vector<double> d2;
  index.knn(q, k, idx, d2);
  const auto brute = brute_sorted(c, q);
  const std::size_t want = std::min(k, c.size());
  ASSERT_EQ(idx.size(), want);
  ASSERT_EQ(d2.size(), want);
  for (std::size_t j = 0; j < want; ++j) {
    EXPECT_EQ(idx[j], brute[j].i) << "rank " << j;
    EXPECT_NEAR(d2[j], brute[j].d2, abs_tol + kDistRel * brute[j].d2) << "rank " << j;
  }
}

void expect_radius_matches(const NeighborIndex& index, const Cloud& c, const Eigen::Vector3d& q, double r,
                           double abs_tol) {
  std::vector<std::uint32_t> idx;
  std::vector<double> d2;
  index.radius(q, r, idx, d2);
  std::vector<Hit> brute;
  for (const Hit& h : brute_sorted(c, q))
    if (h.d2 <= r * r) brute.push_back(h);
  ASSERT_EQ(idx.size(), brute.size());
  for (std::size_t j = 0; j < brute.size(); ++j) {
    EXPECT_EQ(idx[j], brute[j].i) << "rank " << j;
    EXPECT_NEAR(d2[j], brute[j].d2, abs_tol + kDistRel * brute[j].d2);
  }
}

TEST(Neighbors, KnnMatchesBruteForceOnRandomCloud) {
  const Cloud c = random_cloud(2000, 10.0, 1);
  const NeighborIndex index(c);
  ASSERT_EQ(index.size(), c.size());
  const Cloud queries = random_cloud(100, 12.0, 2, Eigen::Vector3d::Constant(-1.0));
  for (const std::size_t k : {1u, 2u, 7u, 16u, 50u}) {
    for (const auto& q : queries) expect_knn_matches(index, c, q, k, 1e-12);
    for (std::size_t i = 0; i < c.size(); i += 97) expect_knn_matches(index, c, c[i], k, 1e-12);
  }
}

TEST(Neighbors, RadiusMatchesBruteForceOnRandomCloud) {
  const Cloud c = random_cloud(2000, 10.0, 3);
  const NeighborIndex index(c);
  const Cloud queries = random_cloud(100, 10.0, 4);
  for (const double r : {0.1, 0.7, 2.5}) {
    for (const auto& q : queries) expect_radius_matches(index, c, q, r, 1e-12);
  }
}

TEST(Neighbors, LatticeTiesAreBrokenByIndex) {
  const Cloud c = lattice(9);
  const NeighborIndex index(c);
  for (std::size_t i = 0; i < c.size(); i += 13) {
    for (const std::size_t k : {1u, 5u, 7u, 19u, 27u, 33u}) expect_knn_matches(index, c, c[i], k, 0.0);
    expect_radius_matches(index, c, c[i], 1.0, 0.0);  // |p - q| <= r: the 6 face neighbours are in
    expect_radius_matches(index, c, c[i], std::sqrt(3.0), 0.0);
  }
  // Queries between lattice points: 8 corners at exactly equal distance.
  expect_knn_matches(index, c, Eigen::Vector3d(3.5, 3.5, 3.5), 4, 0.0);
  expect_knn_matches(index, c, Eigen::Vector3d(3.5, 3.5, 3.5), 8, 0.0);
}

TEST(Neighbors, DuplicatesKeepTheLowestIndices) {
  Cloud c = random_cloud(300, 1.0, 5);
  const Eigen::Vector3d dup(0.5, 0.5, 0.5);
  for (int i = 0; i < 40; ++i) c.push_back(dup);              // a pile of 40 identical points
  for (std::size_t i = 0; i < 300; i += 3) c.push_back(c[i]);  // and pairs
  std::shuffle(c.begin(), c.end(), std::mt19937_64(6));
  const NeighborIndex index(c);
  for (const std::size_t k : {1u, 2u, 16u, 39u, 40u, 41u, 60u}) {
    expect_knn_matches(index, c, dup, k, 0.0);
    for (std::size_t i = 0; i < c.size(); i += 11) expect_knn_matches(index, c, c[i], k, 1e-12);
  }
  // r = 0 returns exactly the copies of the query.
  std::vector<std::uint32_t> idx;
  std::vector<double> d2;
  index.radius(dup, 0.0, idx, d2);
  EXPECT_EQ(idx.size(), 40u);
  EXPECT_TRUE(std::is_sorted(idx.begin(), idx.end()));
  for (const auto i : idx) EXPECT_EQ(c[i], dup);
  expect_radius_matches(index, c, dup, 0.0, 0.0);
}

TEST(Neighbors, KLargerThanSizeReturnsEverything) {
  const Cloud c = random_cloud(10, 1.0, 7);
  const NeighborIndex index(c);
  expect_knn_matches(index, c, Eigen::Vector3d(0.2, 0.3, 0.4), 1000, 1e-12);
  std::vector<std::uint32_t> idx{1, 2, 3};
  std::vector<double> d2{1, 2, 3};
  index.knn(c[0], 0, idx, d2);
  EXPECT_TRUE(idx.empty());
  EXPECT_TRUE(d2.empty());
}

TEST(Neighbors, RadiusZeroFindsOnlyThePointItself) {
  const Cloud c = random_cloud(500, 1.0, 8);
  const NeighborIndex index(c);
  std::vector<std::uint32_t> idx;
  std::vector<double> d2;
  index.radius(c[17], 0.0, idx, d2);
  ASSERT_EQ(idx.size(), 1u);
  EXPECT_EQ(idx[0], 17u);
  EXPECT_EQ(d2[0], 0.0);
  index.radius(Eigen::Vector3d(5, 5, 5), 0.0, idx, d2);
  EXPECT_TRUE(idx.empty());
}

TEST(Neighbors, FarOffsetMatchesBruteForce) {
  // UTM-like coordinates: 1e6 with millimetre spacing must still resolve.
  const Eigen::Vector3d offset(1e6, -2e6, 5e5);
  const Cloud c = random_cloud(3000, 2.0, 9, offset);
  const NeighborIndex index(c);
  // Distances up to ~12 m^2; coordinates near 2e6 carry 2e6 * 2^-52 ~ 5e-10 m.
  constexpr double kAbs = 1e-8;
  for (std::size_t i = 0; i < c.size(); i += 37) {
    expect_knn_matches(index, c, c[i], 16, kAbs);
    expect_radius_matches(index, c, c[i], 0.15, kAbs);
  }
  // A millimetre lattice near 1e6 keeps its spacing.
  Cloud fine;
  for (int i = 0; i < 1000; ++i) fine.push_back(offset + Eigen::Vector3d(1e-3 * (i % 10), 1e-3 * (i / 10 % 10), 1e-3 * (i / 100)));
  const NeighborIndex fine_index(fine);
  EXPECT_NEAR(median_spacing(fine_index), 1e-3, 1e-9);
}

TEST(Neighbors, EmptyAndMovedIndex) {
  NeighborIndex empty;
  EXPECT_EQ(empty.size(), 0u);
  std::vector<std::uint32_t> idx{1};
  std::vector<double> d2{1};
  empty.knn(Eigen::Vector3d::Zero(), 5, idx, d2);
  EXPECT_TRUE(idx.empty());
  empty.radius(Eigen::Vector3d::Zero(), 1.0, idx, d2);
  EXPECT_TRUE(idx.empty());
  EXPECT_EQ(median_spacing(empty), 0.0);

  const Cloud c = random_cloud(200, 1.0, 10);
  NeighborIndex a(c);
  NeighborIndex b(std::move(a));
  expect_knn_matches(b, c, c[3], 5, 1e-12);
  NeighborIndex d;
  d = std::move(b);
  expect_knn_matches(d, c, c[4], 5, 1e-12);
  ASSERT_EQ(d.points().size(), c.size());
  EXPECT_TRUE(std::equal(c.begin(), c.end(), d.points().begin()));
}

TEST(Neighbors, MedianSpacing) {
  const NeighborIndex grid(lattice(6));
  EXPECT_DOUBLE_EQ(median_spacing(grid), 1.0);
  EXPECT_DOUBLE_EQ(median_spacing(grid, 7), 1.0);
  const Cloud one{Eigen::Vector3d(1, 2, 3)};
  EXPECT_EQ(median_spacing(NeighborIndex(one)), 0.0);
  // Duplicates: the nearest other point is at distance 0.
  const Cloud twins{Eigen::Vector3d(1, 2, 3), Eigen::Vector3d(1, 2, 3), Eigen::Vector3d(1, 2, 3)};
  EXPECT_EQ(median_spacing(NeighborIndex(twins)), 0.0);
}

TEST(Neighbors, ConcurrentQueriesAgree) {
  const Cloud c = random_cloud(5000, 10.0, 11);
  const NeighborIndex index(c);
  std::vector<std::vector<std::uint32_t>> serial(c.size()), parallel(c.size());
  std::vector<double> d2;
  for (std::size_t i = 0; i < c.size(); ++i) index.knn(c[i], 12, serial[i], d2);
  std::vector<std::thread> threads;
  for (int t = 0; t < 4; ++t) {
    threads.emplace_back([&, t] {
      std::vector<double> dd;
      for (std::size_t i = static_cast<std::size_t>(t); i < c.size(); i += 4) index.knn(c[i], 12, parallel[i], dd);
    });
  }
  for (auto& t : threads) t.join();
  EXPECT_EQ(serial, parallel);
}

// knn_all() must give exactly what one knn() per point gives.
void expect_knn_all_matches(const Cloud& c, std::size_t k) {
  const NeighborIndex index(c);
  std::vector<std::vector<std::uint32_t>> all_idx(c.size());
  std::vector<std::vector<double>> all_d2(c.size());
  std::vector<int> calls(c.size(), 0);
  index.knn_all(k, [&](std::size_t i, std::span<const std::uint32_t> idx, std::span<const double> d2) {
    all_idx[i].assign(idx.begin(), idx.end());
    all_d2[i].assign(d2.begin(), d2.end());
    ++calls[i];
  });
  std::vector<std::uint32_t> idx;
  std::vector<double> d2;
  for (std::size_t i = 0; i < c.size(); ++i) {
    ASSERT_EQ(calls[i], 1) << i;
    index.knn(c[i], k, idx, d2);
    ASSERT_EQ(all_idx[i], idx) << "k " << k << " point " << i;
    ASSERT_EQ(all_d2[i], d2) << "k " << k << " point " << i;  // bit-identical
  }
}

TEST(Neighbors, KnnAllEqualsKnnPerPoint) {
  expect_knn_all_matches(random_cloud(3000, 10.0, 13), 16);
  expect_knn_all_matches(random_cloud(3000, 10.0, 13), 1);
  expect_knn_all_matches(random_cloud(500, 1.0, 14, Eigen::Vector3d(1e6, -2e6, 5e5)), 9);
  Cloud dups = lattice(7);
  for (std::size_t i = 0; i < 200; i += 2) dups.push_back(dups[i]);
  for (int i = 0; i < 30; ++i) dups.emplace_back(3, 3, 3);
  for (const std::size_t k : {0u, 1u, 5u, 27u, 40u, 2000u}) expect_knn_all_matches(dups, k);
  expect_knn_all_matches(Cloud{}, 4);
  expect_knn_all_matches(Cloud{{1, 2, 3}}, 4);
}

// knn_all() against brute force, without duplicates (its distinct-point
// path): lattices (exact ties everywhere, broken by index) and a cloud of
// thin lines and planes like a LiDAR frame's voxels.
void expect_knn_all_brute(const Cloud& c, std::size_t k, double abs_tol) {
  const NeighborIndex index(c);
  std::vector<int> calls(c.size(), 0);
  std::vector<std::vector<Hit>> got(c.size());
  index.knn_all(k, [&](std::size_t i, std::span<const std::uint32_t> idx, std::span<const double> d2) {
    ++calls[i];
    for (std::size_t j = 0; j < idx.size(); ++j) got[i].push_back({d2[j], idx[j]});
  });
  for (std::size_t i = 0; i < c.size(); ++i) {
    ASSERT_EQ(calls[i], 1) << i;
    const std::vector<Hit> all = brute_sorted(c, c[i]);
    ASSERT_EQ(got[i].size(), std::min(k, c.size())) << i;
    for (std::size_t j = 0; j < got[i].size(); ++j) {
      if (abs_tol == 0.0) {
        ASSERT_EQ(got[i][j].i, all[j].i) << "k " << k << " point " << i << " rank " << j;
        ASSERT_EQ(got[i][j].d2, all[j].d2) << "k " << k << " point " << i << " rank " << j;
      } else {
        ASSERT_NEAR(got[i][j].d2, all[j].d2, abs_tol + kDistRel * all[j].d2) << "k " << k << " point " << i;
      }
    }
  }
}

TEST(Neighbors, KnnAllMatchesBruteForceWithTies) {
  const Cloud grid = lattice(8);
  for (const std::size_t k : {1u, 2u, 7u, 17u, 19u, 27u, 33u}) expect_knn_all_brute(grid, k, 0.0);
  // A flat lattice: ties in two dimensions only, and many equal leaf boxes.
  Cloud plane;
  for (int y = 0; y < 30; ++y)
    for (int x = 0; x < 30; ++x) plane.emplace_back(x, y, 0);
  for (const std::size_t k : {4u, 9u, 17u}) expect_knn_all_brute(plane, k, 0.0);
  // Scan-line-like: points on rings and a ground plane, random otherwise.
  std::mt19937_64 rng(21);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  Cloud lines;
  for (int r = 0; r < 6; ++r)
    for (int i = 0; i < 120; ++i) {
      const double a = 6.283185307179586 * u(rng), rad = 3.0 + r + 0.01 * u(rng);
      lines.emplace_back(rad * std::cos(a), rad * std::sin(a), 0.3 * r);
    }
  for (int i = 0; i < 300; ++i) lines.emplace_back(20.0 * u(rng) - 10.0, 20.0 * u(rng) - 10.0, -1.5);
  for (const std::size_t k : {3u, 17u, 40u}) {
    expect_knn_all_brute(lines, k, 1e-12);
    expect_knn_all_matches(lines, k);
  }
  // Geometrically spaced along x: every midpoint split is lopsided, so the
  // tree falls back to median splits.
  Cloud skewed;
  for (int i = 0; i < 300; ++i) skewed.emplace_back(std::pow(1.04, i), 0.25 * (i % 7), 0.5 * (i % 3));
  for (const std::size_t k : {1u, 5u, 17u}) {
    expect_knn_all_brute(skewed, k, 1e-12);
    expect_knn_all_matches(skewed, k);
  }
}

TEST(Neighbors, KnnAllSameForAnyThreadCount) {
  const Cloud c = random_cloud(20000, 5.0, 15);
  const NeighborIndex index(c);
  auto run = [&](int threads) {
    ThreadLimit limit(threads);
    std::vector<std::uint32_t> flat(c.size() * 8);
    index.knn_all(8, [&](std::size_t i, std::span<const std::uint32_t> idx, std::span<const double>) {
      std::copy(idx.begin(), idx.end(), flat.begin() + static_cast<std::ptrdiff_t>(8 * i));
    });
    return flat;
  };
  EXPECT_EQ(run(1), run(8));
}

TEST(Neighbors, BadInputThrows) {
  Cloud c = random_cloud(10, 1.0, 12);
  const NeighborIndex index(c);
  std::vector<std::uint32_t> idx;
  std::vector<double> d2;
  const double nan = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(index.radius(c[0], -1.0, idx, d2), InvalidArgument);
  EXPECT_THROW(index.radius(c[0], nan, idx, d2), InvalidArgument);
  EXPECT_THROW(index.knn(Eigen::Vector3d(nan, 0, 0), 3, idx, d2), InvalidArgument);
  c[5].y() = std::numeric_limits<double>::infinity();
  EXPECT_THROW(NeighborIndex{c}, InvalidArgument);
}

}  // namespace
}  // namespace svkit
