// RANSAC plane: a noisy plane with outliers recovered, seeded determinism,
// thread independence, "no plane" as data, tiny inputs, far offsets, early
// termination, bad parameters.
#include "svkit/plane.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>
#include <vector>

#include <Eigen/Geometry>
#include <gtest/gtest.h>

#include "svkit/error.h"
#include "svkit/parallel.h"

namespace svkit {
namespace {

using Cloud = std::vector<Eigen::Vector3d>;

const Eigen::Vector3d kNormal = Eigen::Vector3d(0.3, -0.2, 1.0).normalized();
constexpr double kOffset = -2.0;  // the plane n . p + kOffset = 0
constexpr double kNoise = 0.002;  // plane noise sigma [m]

struct Scene {
  Cloud points;
  std::vector<std::uint32_t> truth;  // indices on the plane, ascending
};

// `on` points on the plane n . p = 2 (noise kNoise), `off` uniform in a box.
Scene make_scene(int on, int off, std::uint64_t seed, const Eigen::Vector3d& shift = Eigen::Vector3d::Zero()) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(-5.0, 5.0);
  std::normal_distribution<double> noise(0.0, kNoise);
  const Eigen::Vector3d e1 = kNormal.unitOrthogonal();
  const Eigen::Vector3d e2 = kNormal.cross(e1);
  Scene s;
  for (int i = 0; i < on + off; ++i) {
    if (i % 10 < 10 * on / (on + off)) {
      s.truth.push_back(static_cast<std::uint32_t>(s.points.size()));
      s.points.push_back(shift + -kOffset * kNormal + u(rng) * e1 + u(rng) * e2 + noise(rng) * kNormal);
    } else {
      s.points.push_back(shift + Eigen::Vector3d(u(rng), u(rng), u(rng)));
    }
  }
  return s;
}

double angle_deg(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  return std::acos(std::min(1.0, std::abs(a.normalized().dot(b.normalized())))) * 180.0 / M_PI;
}

void expect_recovers(const PlaneResult& r, const Scene& s, const Eigen::Vector3d& shift) {
  ASSERT_TRUE(r.success);
  const Eigen::Vector3d n = r.coefficients.head<3>();
  EXPECT_NEAR(n.norm(), 1.0, 1e-12);
  EXPECT_LT(angle_deg(n, kNormal), 0.2);  // 0.2 deg: noise 2 mm over a 10 m plane
  // Distance of the shifted plane's point from the fitted plane.
  const Eigen::Vector3d on_plane = shift - kOffset * kNormal;
  EXPECT_LT(std::abs(n.dot(on_plane) + r.coefficients[3]), 2e-3);
  EXPECT_GE(r.coefficients[3], 0.0);  // faces the origin
  EXPECT_TRUE(std::is_sorted(r.inliers.begin(), r.inliers.end()));
  // With a 1 cm threshold (5 sigma), nearly all true inliers are found, and
  // few box points happen to lie within 1 cm of the plane.
  std::vector<std::uint32_t> common;
  std::set_intersection(r.inliers.begin(), r.inliers.end(), s.truth.begin(), s.truth.end(), std::back_inserter(common));
  EXPECT_GE(common.size(), 0.99 * static_cast<double>(s.truth.size()));
  EXPECT_LE(r.inliers.size() - common.size(), 0.01 * static_cast<double>(s.points.size()));
  EXPECT_NEAR(r.rms, kNoise, 0.5 * kNoise);
  EXPECT_GE(r.iterations, 1);
}

TEST(Plane, RecoversNoisyPlaneWithOutliers) {
  const Scene s = make_scene(6000, 4000, 1);
  const PlaneResult r = fit_plane_ransac(s.points, {});
  expect_recovers(r, s, Eigen::Vector3d::Zero());
  EXPECT_LT(r.iterations, 1000);  // adaptive: 60 % inliers needs ~30 samples
}

TEST(Plane, WithoutRefitStillRecovers) {
  const Scene s = make_scene(6000, 4000, 2);
  PlaneParams p;
  p.refine = false;
  const PlaneResult r = fit_plane_ransac(s.points, p);
  ASSERT_TRUE(r.success);
  EXPECT_LT(angle_deg(r.coefficients.head<3>(), kNormal), 1.0);
}

TEST(Plane, SameSeedSameResult) {
  const Scene s = make_scene(3000, 7000, 3);
  PlaneParams p;
  p.seed = 42;
  const PlaneResult a = fit_plane_ransac(s.points, p);
  const PlaneResult b = fit_plane_ransac(s.points, p);
  EXPECT_EQ(a.coefficients, b.coefficients);
  EXPECT_EQ(a.inliers, b.inliers);
  EXPECT_EQ(a.iterations, b.iterations);
  p.seed = 43;
  const PlaneResult c = fit_plane_ransac(s.points, p);
  expect_recovers(c, s, Eigen::Vector3d::Zero());
}

TEST(Plane, SameResultForAnyThreadCount) {
  const Scene s = make_scene(30000, 30000, 4);
  PlaneResult a, b;
  {
    ThreadLimit limit(1);
    a = fit_plane_ransac(s.points, {});
  }
  {
    ThreadLimit limit(8);
    b = fit_plane_ransac(s.points, {});
  }
  EXPECT_EQ(a.coefficients, b.coefficients);
  EXPECT_EQ(a.inliers, b.inliers);
  EXPECT_EQ(a.iterations, b.iterations);
}

TEST(Plane, FarOffsetRecovered) {
  const Eigen::Vector3d shift(6.5e5, 5.2e6, 300.0);  // UTM-like
  const Scene s = make_scene(6000, 4000, 5, shift);
  const PlaneResult r = fit_plane_ransac(s.points, {});
  ASSERT_TRUE(r.success);
  EXPECT_LT(angle_deg(r.coefficients.head<3>(), kNormal), 0.2);
  const Eigen::Vector3d on_plane = shift - kOffset * kNormal;
  EXPECT_LT(std::abs(r.coefficients.head<3>().dot(on_plane) + r.coefficients[3]), 2e-3);
}

TEST(Plane, NoPlaneIsReportedAsData) {
  // Uniform in a 10 m box: a 1 mm slab holds ~0.01 % of the points.
  const Scene s = make_scene(0, 5000, 6);
  PlaneParams p;
  p.distance_threshold = 0.001;
  const PlaneResult r = fit_plane_ransac(s.points, p);
  EXPECT_FALSE(r.success);
  EXPECT_EQ(r.iterations, p.max_iterations);
  // Collinear points define no plane.
  Cloud line;
  for (int i = 0; i < 100; ++i) line.emplace_back(i, 2.0 * i, -i);
  EXPECT_FALSE(fit_plane_ransac(line, {}).success);
}

TEST(Plane, TinyInputs) {
  for (std::size_t n = 0; n < 3; ++n) {
    const Cloud c(n, Eigen::Vector3d(1, 2, 3));
    const PlaneResult r = fit_plane_ransac(c, {});
    EXPECT_FALSE(r.success) << n;
    EXPECT_TRUE(r.inliers.empty());
  }
  const Cloud tri{{0, 0, 1}, {1, 0, 1}, {0, 1, 1}};
  const PlaneResult r = fit_plane_ransac(tri, {});
  ASSERT_TRUE(r.success);
  EXPECT_NEAR((r.coefficients - Eigen::Vector4d(0, 0, -1, 1)).norm(), 0.0, 1e-12);  // faces the origin
  EXPECT_EQ(r.inliers, (std::vector<std::uint32_t>{0, 1, 2}));
  EXPECT_NEAR(r.rms, 0.0, 1e-12);
  const Cloud same(3, Eigen::Vector3d(1, 2, 3));
  EXPECT_FALSE(fit_plane_ransac(same, {}).success);
}

TEST(Plane, MinInlierFraction) {
  const Scene s = make_scene(2000, 8000, 7);  // 20 % on the plane
  PlaneParams p;
  p.min_inlier_fraction = 0.15;
  EXPECT_TRUE(fit_plane_ransac(s.points, p).success);
  p.min_inlier_fraction = 0.5;
  const PlaneResult r = fit_plane_ransac(s.points, p);
  EXPECT_FALSE(r.success);
}

TEST(Plane, BadParametersThrow) {
  const Cloud c{{0, 0, 0}, {1, 0, 0}, {0, 1, 0}};
  const double nan = std::numeric_limits<double>::quiet_NaN();
  auto with = [](auto edit) {
    PlaneParams p;
    edit(p);
    return p;
  };
  EXPECT_THROW((void)fit_plane_ransac(c, with([](PlaneParams& p) { p.distance_threshold = 0; })), InvalidArgument);
  EXPECT_THROW((void)fit_plane_ransac(c, with([](PlaneParams& p) { p.distance_threshold = -1; })), InvalidArgument);
  EXPECT_THROW((void)fit_plane_ransac(c, with([&](PlaneParams& p) { p.distance_threshold = nan; })), InvalidArgument);
  EXPECT_THROW((void)fit_plane_ransac(c, with([](PlaneParams& p) { p.max_iterations = 0; })), InvalidArgument);
  EXPECT_THROW((void)fit_plane_ransac(c, with([](PlaneParams& p) { p.confidence = 1.0; })), InvalidArgument);
  EXPECT_THROW((void)fit_plane_ransac(c, with([](PlaneParams& p) { p.confidence = 0.0; })), InvalidArgument);
  EXPECT_THROW((void)fit_plane_ransac(c, with([&](PlaneParams& p) { p.confidence = nan; })), InvalidArgument);
  EXPECT_THROW((void)fit_plane_ransac(c, with([](PlaneParams& p) { p.min_inlier_fraction = -0.1; })), InvalidArgument);
  EXPECT_THROW((void)fit_plane_ransac(c, with([](PlaneParams& p) { p.min_inlier_fraction = 1.5; })), InvalidArgument);
  EXPECT_THROW((void)fit_plane_ransac(c, with([&](PlaneParams& p) { p.min_inlier_fraction = nan; })), InvalidArgument);
  const Cloud bad{{0, 0, 0}, {1, nan, 0}, {0, 1, 0}};
  EXPECT_THROW((void)fit_plane_ransac(bad, {}), InvalidArgument);
}

}  // namespace
}  // namespace svkit
