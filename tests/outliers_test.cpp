// Outlier filters: the statistical criterion against brute force, planted
// outliers removed, kept/removed partition the input, thread independence,
// radius filter boundaries, bad parameters.
#include "svkit/outliers.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <random>
#include <vector>

#include <gtest/gtest.h>

#include "svkit/error.h"
#include "svkit/neighbors.h"
#include "svkit/parallel.h"

namespace svkit {
namespace {

using Cloud = std::vector<Eigen::Vector3d>;

Cloud random_cloud(std::size_t n, double extent, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0.0, extent);
  Cloud c(n);
  for (auto& p : c) p = Eigen::Vector3d(u(rng), u(rng), u(rng));
  return c;
}

void expect_partition(const FilterResult& r, std::size_t n) {
  EXPECT_TRUE(std::is_sorted(r.kept.begin(), r.kept.end()));
  EXPECT_TRUE(std::is_sorted(r.removed.begin(), r.removed.end()));
  std::vector<std::uint32_t> all = r.kept;
  all.insert(all.end(), r.removed.begin(), r.removed.end());
  std::sort(all.begin(), all.end());
  std::vector<std::uint32_t> want(n);
  std::iota(want.begin(), want.end(), 0u);
  EXPECT_EQ(all, want);
}

// S2 Eq. 3 by brute force: mean distance to the k nearest other points, kept
// when <= mean + std_mul * (sample) stddev.
std::vector<char> brute_statistical(const Cloud& c, int k, double std_mul) {
  std::vector<double> md(c.size());
  for (std::size_t i = 0; i < c.size(); ++i) {
    std::vector<double> d;
    for (std::size_t j = 0; j < c.size(); ++j)
      if (j != i) d.push_back((c[j] - c[i]).norm());
    std::sort(d.begin(), d.end());
    const std::size_t m = std::min<std::size_t>(k, d.size());
    md[i] = std::accumulate(d.begin(), d.begin() + static_cast<std::ptrdiff_t>(m), 0.0) / static_cast<double>(m);
  }
  const double mean = std::accumulate(md.begin(), md.end(), 0.0) / static_cast<double>(md.size());
  double sq = 0;
  for (const double x : md) sq += (x - mean) * (x - mean);
  const double thr = mean + std_mul * std::sqrt(sq / static_cast<double>(md.size() - 1));
  std::vector<char> keep(c.size());
  for (std::size_t i = 0; i < c.size(); ++i) keep[i] = md[i] <= thr;
  return keep;
}

TEST(StatisticalOutliers, MatchesBruteForce) {
  const Cloud c = random_cloud(1500, 1.0, 1);
  for (const int k : {1, 6, 20}) {
    for (const double mul : {0.0, 0.5, 1.0, 2.0}) {
      const FilterResult r = remove_statistical_outliers(c, {k, mul});
      expect_partition(r, c.size());
      const auto keep = brute_statistical(c, k, mul);
      for (const auto i : r.kept) EXPECT_TRUE(keep[i]) << "k " << k << " mul " << mul << " point " << i;
      for (const auto i : r.removed) EXPECT_FALSE(keep[i]) << "k " << k << " mul " << mul << " point " << i;
    }
  }
}

TEST(StatisticalOutliers, RemovesPlantedOutliers) {
  // A dense 20x20x20 lattice (spacing 0.05) and 10 far, isolated points.
  Cloud c;
  for (int z = 0; z < 20; ++z)
    for (int y = 0; y < 20; ++y)
      for (int x = 0; x < 20; ++x) c.emplace_back(0.05 * x, 0.05 * y, 0.05 * z);
  std::vector<std::uint32_t> planted;
  for (int i = 0; i < 10; ++i) {
    planted.push_back(static_cast<std::uint32_t>(c.size()));
    c.emplace_back(5.0 + 3.0 * i, -4.0, 2.0 * i);
  }
  const FilterResult r = remove_statistical_outliers(c, {6, 1.0});
  expect_partition(r, c.size());
  EXPECT_EQ(r.removed, planted);
  // The index overload gives the same answer.
  const FilterResult r2 = remove_statistical_outliers(NeighborIndex(c), {6, 1.0});
  EXPECT_EQ(r2.kept, r.kept);
  EXPECT_EQ(r2.removed, r.removed);
}

TEST(StatisticalOutliers, DuplicatesAndTinyInputs) {
  // 50 copies of one point: all mean distances 0, nothing removed.
  const Cloud same(50, Eigen::Vector3d(1, 2, 3));
  const FilterResult r = remove_statistical_outliers(same, {6, 0.0});
  EXPECT_EQ(r.kept.size(), 50u);
  EXPECT_TRUE(remove_statistical_outliers(Cloud{}, {}).kept.empty());
  const FilterResult one = remove_statistical_outliers(Cloud{{1, 1, 1}}, {});
  EXPECT_EQ(one.kept, std::vector<std::uint32_t>{0});
}

TEST(StatisticalOutliers, SameResultForAnyThreadCount) {
  const Cloud c = random_cloud(20000, 3.0, 2);
  FilterResult a, b;
  {
    ThreadLimit limit(1);
    a = remove_statistical_outliers(c, {8, 0.7});
  }
  {
    ThreadLimit limit(8);
    b = remove_statistical_outliers(c, {8, 0.7});
  }
  EXPECT_EQ(a.kept, b.kept);
  EXPECT_EQ(a.removed, b.removed);
  EXPECT_FALSE(a.removed.empty());
}

TEST(RadiusOutliers, CountsOtherPointsWithinRadiusInclusive) {
  // A row at unit spacing: inner points have 2 neighbours at distance 1, the
  // ends 1; an isolated point has none.
  Cloud c;
  for (int i = 0; i < 5; ++i) c.emplace_back(i, 0, 0);
  c.emplace_back(100, 0, 0);
  FilterResult r = remove_radius_outliers(c, {1.0, 2});
  expect_partition(r, c.size());
  EXPECT_EQ(r.kept, (std::vector<std::uint32_t>{1, 2, 3}));
  EXPECT_EQ(r.removed, (std::vector<std::uint32_t>{0, 4, 5}));
  r = remove_radius_outliers(c, {1.0, 1});
  EXPECT_EQ(r.removed, (std::vector<std::uint32_t>{5}));
  r = remove_radius_outliers(c, {0.999, 1});
  EXPECT_EQ(r.kept.size(), 0u);
  const NeighborIndex index(c);
  EXPECT_EQ(remove_radius_outliers(index, {2.0, 4}).kept, (std::vector<std::uint32_t>{2}));
}

TEST(RadiusOutliers, MatchesBruteForce) {
  const Cloud c = random_cloud(1500, 1.0, 3);
  const double radius = 0.08;
  const FilterResult r = remove_radius_outliers(c, {radius, 3});
  expect_partition(r, c.size());
  for (std::size_t i = 0; i < c.size(); ++i) {
    int others = 0;
    for (std::size_t j = 0; j < c.size(); ++j) others += j != i && (c[j] - c[i]).norm() <= radius;
    const bool kept = std::binary_search(r.kept.begin(), r.kept.end(), static_cast<std::uint32_t>(i));
    EXPECT_EQ(kept, others >= 3) << i;
  }
}

TEST(Outliers, BadParametersThrow) {
  const Cloud c = random_cloud(10, 1.0, 4);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW((void)remove_statistical_outliers(c, {0, 1.0}), InvalidArgument);
  EXPECT_THROW((void)remove_statistical_outliers(c, {6, -0.5}), InvalidArgument);
  EXPECT_THROW((void)remove_statistical_outliers(c, {6, nan}), InvalidArgument);
  EXPECT_THROW((void)remove_radius_outliers(c, {0.0, 2}), InvalidArgument);
  EXPECT_THROW((void)remove_radius_outliers(c, {-1.0, 2}), InvalidArgument);
  EXPECT_THROW((void)remove_radius_outliers(c, {nan, 2}), InvalidArgument);
  EXPECT_THROW((void)remove_radius_outliers(c, {1.0, 0}), InvalidArgument);
  EXPECT_THROW(RadiusOutlierParams{}.validate(), InvalidArgument);  // radius has no usable default
}

}  // namespace
}  // namespace svkit
