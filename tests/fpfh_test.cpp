// FPFH descriptors (fpfh.h): invariance to rigid motion and to point
// order, a direct computation of the formulas, the closed-form descriptor of a plane, normalisation, keypoint
// subsets, thread-count independence, the descriptor index against brute
// force, and bad parameters.
#include <algorithm>
#include <array>
#include <cmath>
#include <numbers>
#include <numeric>
#include <random>
#include <vector>

#include <Eigen/Geometry>
#include <gtest/gtest.h>

#include "svkit/error.h"
#include "svkit/fpfh.h"
#include "svkit/io.h"
#include "svkit/neighbors.h"
#include "svkit/parallel.h"
#include "test_support.h"

namespace svkit {
namespace {

// The bunny scan (397 points with normals): radius 0.02 m holds ~15 neighbours.
constexpr double kRadius = 0.02;
// Rounding of a rotated/permuted input moves a pair angle across a bin edge
// only when it lies within ~1e-12 of it; per-bin differences are otherwise
// float rounding of sums of ~100 terms.
constexpr float kBinTolerance = 1e-3f;

PointCloud bunny() { return read_point_cloud(test::data_path("registration/bun0.pcd")); }

// Share of descriptors that agree bin for bin within the tolerance.
double share_equal(const std::vector<Fpfh>& a, const std::vector<Fpfh>& b) {
  std::size_t same = 0;
  for (std::size_t i = 0; i < a.size(); ++i) {
    bool eq = true;
    for (std::size_t k = 0; k < kFpfhBins; ++k) eq &= std::abs(a[i][k] - b[i][k]) <= kBinTolerance;
    same += eq ? 1 : 0;
  }
  return static_cast<double>(same) / static_cast<double>(a.size());
}

TEST(Fpfh, InvariantToRigidMotionFarFromTheOrigin) {
  const PointCloud c = bunny();
  ASSERT_TRUE(c.has_normals());
  const auto base = fpfh(NeighborIndex(c.positions), c.normals, FpfhParams{kRadius});
  const Eigen::Matrix3d r = Eigen::AngleAxisd(2.1, Eigen::Vector3d(0.3, -0.5, 0.8).normalized()).toRotationMatrix();
  const Eigen::Vector3d t(4.5e5, -1.2e5, 3.0e3);  // UTM-like offset
  std::vector<Eigen::Vector3d> p;
  std::vector<Eigen::Vector3f> n;
  for (std::size_t i = 0; i < c.size(); ++i) {
    p.push_back(r * c.positions[i] + t);
    n.push_back((r * c.normals[i].cast<double>()).cast<float>());
  }
  const auto moved = fpfh(NeighborIndex(p), n, FpfhParams{kRadius});
  ASSERT_EQ(moved.size(), base.size());
  EXPECT_GE(share_equal(base, moved), 0.99);
}

TEST(Fpfh, InvariantToPointOrder) {
  const PointCloud c = bunny();
  std::vector<std::uint32_t> perm(c.size());
  std::iota(perm.begin(), perm.end(), 0u);
  std::mt19937_64 rng(7);
  std::shuffle(perm.begin(), perm.end(), rng);
  std::vector<Eigen::Vector3d> p;
  std::vector<Eigen::Vector3f> n;
  for (const auto i : perm) {
    p.push_back(c.positions[i]);
    n.push_back(c.normals[i]);
  }
  const auto base = fpfh(NeighborIndex(c.positions), c.normals, FpfhParams{kRadius});
  const auto shuffled = fpfh(NeighborIndex(p), n, FpfhParams{kRadius});
  std::vector<Fpfh> back(c.size());
  for (std::size_t j = 0; j < perm.size(); ++j) back[perm[j]] = shuffled[j];
  EXPECT_GE(share_equal(base, back), 0.99);
}

TEST(Fpfh, PlaneGivesTheCentreBins) {
  // On a plane with one normal every pair has theta = alpha = phi = 0: all
  // of each 11-bin part in its centre bin (5).
  std::vector<Eigen::Vector3d> p;
  for (int y = 0; y < 20; ++y)
    for (int x = 0; x < 20; ++x) p.emplace_back(0.01 * x, 0.01 * y + 0.003 * x, 0.0);
  const std::vector<Eigen::Vector3f> n(p.size(), Eigen::Vector3f::UnitZ());
  const auto f = fpfh(NeighborIndex(p), n, FpfhParams{0.035});
  for (const auto& d : f) {
    ASSERT_TRUE(is_valid(d));
    for (std::size_t k = 0; k < kFpfhBins; ++k) {
      const bool centre = k % 11 == 5;
      EXPECT_NEAR(d[k], centre ? 100.0f : 0.0f, 1e-3f) << "bin " << k;
    }
  }
}

TEST(Fpfh, PartsSumTo100AndIsolatedPointsAreZero) {
  PointCloud c = bunny();
  c.positions.emplace_back(10.0, 10.0, 10.0);  // far from everything
  c.normals.emplace_back(0.0f, 0.0f, 1.0f);
  const auto f = fpfh(NeighborIndex(c.positions), c.normals, FpfhParams{kRadius});
  for (std::size_t i = 0; i + 1 < f.size(); ++i) {
    if (!is_valid(f[i])) continue;
    for (int part = 0; part < 3; ++part) {
      double s = 0.0;
      for (int b = 0; b < 11; ++b) s += f[i][static_cast<std::size_t>(part * 11 + b)];
      EXPECT_NEAR(s, 100.0, 1e-3);
    }
  }
  EXPECT_FALSE(is_valid(f.back()));
}

TEST(Fpfh, KeypointsAreRowsOfTheFullResultForAnyThreadCount) {
  const PointCloud c = bunny();
  const NeighborIndex index(c.positions);
  std::vector<Fpfh> all, all1;
  {
    const ThreadLimit one(1);
    all1 = fpfh(index, c.normals, FpfhParams{kRadius});
  }
  all = fpfh(index, c.normals, FpfhParams{kRadius});
  ASSERT_EQ(all, all1);  // bit for bit
  const std::vector<std::uint32_t> keys = {396, 0, 200, 17, 17};
  const auto sub = fpfh(index, c.normals, keys, FpfhParams{kRadius});
  ASSERT_EQ(sub.size(), keys.size());
  for (std::size_t i = 0; i < keys.size(); ++i) EXPECT_EQ(sub[i], all[keys[i]]);
}

// The paper's formulas computed directly: every pair (p, q) within the
// radius found by brute force, the Darboux frame at the point whose normal
// makes the smaller angle with the line (acos), theta by atan2, each SPFH
// from its own pairs. fpfh() computes a pair once for both points, from a
// grid; bins may differ only where an angle lies on a bin edge.
TEST(Fpfh, MatchesADirectComputationOfTheFormulas) {
  const PointCloud c = bunny();
  const std::size_t n = c.size();
  const auto bin = [](double v, double lo, double hi) {
    return std::clamp(static_cast<int>(std::floor(11.0 * (v - lo) / (hi - lo))), 0, 10);
  };
  std::vector<std::vector<std::uint32_t>> nbr(n);
  std::vector<std::array<double, kFpfhBins>> spfh(n);
  for (std::size_t i = 0; i < n; ++i) {
    spfh[i].fill(0.0);
    std::vector<std::array<int, 3>> pairs;
    for (std::size_t j = 0; j < n; ++j) {
      const Eigen::Vector3d d = c.positions[j] - c.positions[i];
      if (j == i || d.norm() > kRadius || !(d.norm() > 0.0)) continue;
      nbr[i].push_back(static_cast<std::uint32_t>(j));
      Eigen::Vector3d ps = c.positions[i], pt = c.positions[j];
      Eigen::Vector3d ns = c.normals[i].cast<double>(), nt = c.normals[j].cast<double>();
      const double ang_s = std::acos(std::clamp(ns.dot(d.normalized()), -1.0, 1.0));
      const double ang_t = std::acos(std::clamp(nt.dot(d.normalized()), -1.0, 1.0));
      if (std::min(ang_t, std::numbers::pi - ang_t) < std::min(ang_s, std::numbers::pi - ang_s)) {
        std::swap(ps, pt);
        std::swap(ns, nt);
      }
      const Eigen::Vector3d line = (pt - ps).normalized();
      const Eigen::Vector3d u = ns, v = line.cross(u).normalized(), w = u.cross(v);
      pairs.push_back({bin(std::atan2(w.dot(nt), u.dot(nt)), -std::numbers::pi, std::numbers::pi), bin(v.dot(nt), -1.0, 1.0),
                       bin(u.dot(line), -1.0, 1.0)});
    }
    for (const auto& b : pairs)
      for (int a = 0; a < 3; ++a) spfh[i][static_cast<std::size_t>(11 * a + b[static_cast<std::size_t>(a)])] += 100.0 / pairs.size();
  }
  std::vector<std::uint32_t> keys;
  for (std::uint32_t i = 0; i < n; i += 3) keys.push_back(i);
  std::vector<Fpfh> expected;
  for (const std::uint32_t k : keys) {
    std::array<double, kFpfhBins> acc = spfh[k];
    for (const std::uint32_t q : nbr[k])
      for (std::size_t b = 0; b < kFpfhBins; ++b)
        acc[b] += spfh[q][b] / (c.positions[q] - c.positions[k]).norm() / static_cast<double>(nbr[k].size());
    Fpfh f{};
    for (std::size_t a = 0; a < 3; ++a) {
      const double sum = std::accumulate(acc.begin() + 11 * a, acc.begin() + 11 * a + 11, 0.0);
      for (std::size_t b = 0; b < 11; ++b) f[11 * a + b] = static_cast<float>(sum > 0.0 ? 100.0 * acc[11 * a + b] / sum : 0.0);
    }
    expected.push_back(f);
  }
  const auto got = fpfh(NeighborIndex(c.positions), c.normals, keys, FpfhParams{kRadius});
  ASSERT_EQ(got.size(), expected.size());
  EXPECT_GE(share_equal(got, expected), 0.99);
}

TEST(Fpfh, FeatureIndexMatchesBruteForce) {
  const PointCloud c = bunny();
  const auto f = fpfh(NeighborIndex(c.positions), c.normals, FpfhParams{kRadius});
  const FeatureIndex index(f);
  ASSERT_EQ(index.size(), f.size());
  std::vector<std::uint32_t> idx;
  std::vector<float> d2;
  for (std::size_t q = 0; q < f.size(); q += 7) {
    index.knn(f[q], 5, idx, d2);
    ASSERT_EQ(idx.size(), 5u);
    std::vector<float> brute;
    for (const auto& g : f) {
      float s = 0.0f;
      for (std::size_t k = 0; k < kFpfhBins; ++k) s += (g[k] - f[q][k]) * (g[k] - f[q][k]);
      brute.push_back(s);
    }
    std::sort(brute.begin(), brute.end());
    for (std::size_t j = 0; j < 5; ++j) EXPECT_NEAR(d2[j], brute[j], 1e-3f * (1.0f + brute[j]));
    EXPECT_LE(d2[0], 1e-6f);  // itself
  }
}

TEST(Fpfh, BadParametersThrow) {
  const PointCloud c = bunny();
  const NeighborIndex index(c.positions);
  EXPECT_THROW((void)fpfh(index, c.normals, FpfhParams{0.0}), InvalidArgument);
  EXPECT_THROW((void)fpfh(index, c.normals, FpfhParams{std::nan("")}), InvalidArgument);
  const std::vector<Eigen::Vector3f> few(3, Eigen::Vector3f::UnitZ());
  EXPECT_THROW((void)fpfh(index, few, FpfhParams{kRadius}), InvalidArgument);
  const std::vector<std::uint32_t> bad = {static_cast<std::uint32_t>(c.size())};
  EXPECT_THROW((void)fpfh(index, c.normals, bad, FpfhParams{kRadius}), InvalidArgument);
  // No points, no keypoints: nothing to do, no error.
  EXPECT_TRUE(fpfh(NeighborIndex(std::vector<Eigen::Vector3d>{}), {}, FpfhParams{kRadius}).empty());
}

}  // namespace
}  // namespace svkit
