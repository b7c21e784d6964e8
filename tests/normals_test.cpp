// Normals: unit length, exact on planes, close to the truth on spheres (PCA
// and jet, which also agree with each other), oriented to the viewpoint,
// identical for 1 and 8 threads, invariant under rescaling by 1e-6 / 1e6 and
// under a far offset, fallbacks for degenerate neighbourhoods, bad params.
#include "svkit/normals.h"

#include <cmath>
#include <limits>
#include <random>
#include <vector>

#include <Eigen/Geometry>
#include <gtest/gtest.h>

#include "svkit/error.h"
#include "svkit/io.h"
#include "svkit/neighbors.h"
#include "svkit/parallel.h"
#include "test_support.h"

namespace svkit {
namespace {

using Cloud = std::vector<Eigen::Vector3d>;

// Unit sphere sampled on a Fibonacci spiral (near-uniform, deterministic).
Cloud sphere(int n, double radius = 1.0, const Eigen::Vector3d& centre = Eigen::Vector3d::Zero()) {
  Cloud c;
  const double golden = M_PI * (3.0 - std::sqrt(5.0));
  for (int i = 0; i < n; ++i) {
    const double z = 1.0 - 2.0 * (i + 0.5) / n;
    const double r = std::sqrt(1.0 - z * z);
    c.push_back(centre + radius * Eigen::Vector3d(r * std::cos(golden * i), r * std::sin(golden * i), z));
  }
  return c;
}

// Jittered grid on the plane through `o` spanned by e1, e2.
Cloud plane(int side, const Eigen::Vector3d& o, const Eigen::Vector3d& e1, const Eigen::Vector3d& e2,
            std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> j(-0.3, 0.3);
  Cloud c;
  for (int y = 0; y < side; ++y)
    for (int x = 0; x < side; ++x) c.push_back(o + (x + j(rng)) * e1 + (y + j(rng)) * e2);
  return c;
}

// Float output: 1e-6 covers the cast; the double computation is exact to ~1e-12.
constexpr float kUnitTol = 1e-6f;

void expect_unit(const std::vector<Eigen::Vector3f>& n) {
  for (std::size_t i = 0; i < n.size(); ++i) ASSERT_NEAR(n[i].norm(), 1.0f, kUnitTol) << i;
}

TEST(Normals, PlaneNormalsAreExact) {
  const Eigen::Vector3d e1 = Eigen::Vector3d(1, 2, 0).normalized();
  const Eigen::Vector3d e2 = Eigen::Vector3d(-2, 1, 5).normalized();
  const Eigen::Vector3d truth = e1.cross(e2).normalized();
  const Cloud c = plane(60, Eigen::Vector3d(3, -1, 2), e1, e2, 1);
  for (const NormalMethod m : {NormalMethod::Pca, NormalMethod::Jet}) {
    NormalParams p;
    p.method = m;
    p.viewpoint = Eigen::Vector3d(3, -1, 2) + 100.0 * truth;
    const auto n = estimate_normals(c, p);
    ASSERT_EQ(n.size(), c.size());
    expect_unit(n);
    for (std::size_t i = 0; i < n.size(); ++i) ASSERT_NEAR(n[i].cast<double>().dot(truth), 1.0, 1e-6) << i;
  }
}

TEST(Normals, OrientedTowardsTheViewpoint) {
  const Cloud c = plane(30, Eigen::Vector3d::Zero(), Eigen::Vector3d::UnitX(), Eigen::Vector3d::UnitY(), 2);
  NormalParams p;
  p.viewpoint = Eigen::Vector3d(10, 10, 50);
  for (const auto& n : estimate_normals(c, p)) EXPECT_NEAR(n.z(), 1.0f, kUnitTol);
  p.viewpoint = Eigen::Vector3d(10, 10, -50);
  for (const auto& n : estimate_normals(c, p)) EXPECT_NEAR(n.z(), -1.0f, kUnitTol);
}

// A 4000-point unit sphere: spacing ~0.056, a 16-neighbourhood spans ~0.1 rad,
// where the chord-to-tangent asymmetry bends PCA normals by well under 1 deg.
constexpr double kSphereCos = 0.9998;  // cos(1.15 deg)

TEST(Normals, SphereNormalsPointInwardsForInsideViewpoint) {
  const Eigen::Vector3d centre(1, 2, 3);
  const Cloud c = sphere(4000, 1.0, centre);
  for (const NormalMethod m : {NormalMethod::Pca, NormalMethod::Jet}) {
    NormalParams p;
    p.method = m;
    p.viewpoint = centre;
    const auto n = estimate_normals(c, p);
    expect_unit(n);
    for (std::size_t i = 0; i < c.size(); ++i) {
      const Eigen::Vector3d inward = (centre - c[i]).normalized();
      ASSERT_GT(n[i].cast<double>().dot(inward), kSphereCos) << "method " << static_cast<int>(m) << " point " << i;
    }
  }
}

TEST(Normals, JetAgreesWithPcaOnASphere) {
  const Cloud c = sphere(3000, 2.0);
  NormalParams p;
  p.k = 20;
  p.viewpoint = Eigen::Vector3d(0, 0, 0);
  const auto pca = estimate_normals(c, p);
  p.method = NormalMethod::Jet;
  const auto jet = estimate_normals(c, p);
  double worst_jet = 1.0, worst_pca = 1.0;
  for (std::size_t i = 0; i < c.size(); ++i) {
    EXPECT_GT(pca[i].dot(jet[i]), kSphereCos) << i;
    const Eigen::Vector3d truth = -c[i].normalized();
    worst_jet = std::min(worst_jet, jet[i].cast<double>().dot(truth));
    worst_pca = std::min(worst_pca, pca[i].cast<double>().dot(truth));
  }
  // Jets fit the curvature: at least as close to the truth as PCA.
  EXPECT_GE(worst_jet, worst_pca - 1e-6);
  EXPECT_GT(worst_jet, 0.99999);
}

TEST(Normals, SameResultForAnyThreadCount) {
  Cloud c = sphere(20000, 3.0);
  const Cloud extra = plane(100, Eigen::Vector3d(-5, -5, 4), Eigen::Vector3d::UnitX() * 0.1, Eigen::Vector3d::UnitY() * 0.1, 3);
  c.insert(c.end(), extra.begin(), extra.end());
  for (const NormalMethod m : {NormalMethod::Pca, NormalMethod::Jet}) {
    NormalParams p;
    p.method = m;
    p.viewpoint = Eigen::Vector3d(0.5, 0.2, 0.1);
    std::vector<Eigen::Vector3f> one, many;
    {
      ThreadLimit limit(1);
      one = estimate_normals(c, p);
    }
    {
      ThreadLimit limit(8);
      many = estimate_normals(c, p);
    }
    EXPECT_EQ(one, many) << "method " << static_cast<int>(m);  // bit-identical
  }
}

TEST(Normals, InvariantUnderRescaling) {
  std::mt19937_64 rng(4);
  std::normal_distribution<double> g(0.0, 0.01);
  Cloud c = sphere(3000);
  for (auto& p : c) p += Eigen::Vector3d(g(rng), g(rng), g(rng));  // noisy, so no exact ties
  const Eigen::Vector3d view(0.1, -0.2, 0.3);
  for (const NormalMethod m : {NormalMethod::Pca, NormalMethod::Jet}) {
    NormalParams p;
    p.method = m;
    p.viewpoint = view;
    const auto base = estimate_normals(c, p);
    for (const double s : {1e-6, 1e6}) {
      Cloud scaled(c.size());
      for (std::size_t i = 0; i < c.size(); ++i) scaled[i] = s * c[i];
      p.viewpoint = s * view;
      const auto n = estimate_normals(scaled, p);
      for (std::size_t i = 0; i < c.size(); ++i)
        ASSERT_LT((n[i] - base[i]).norm(), 1e-5f) << "scale " << s << " point " << i << " method " << static_cast<int>(m);
    }
  }
}

TEST(Normals, InvariantUnderFarOffset) {
  const Cloud c = sphere(3000, 5.0);
  const Eigen::Vector3d offset(6.5e5, 5.2e6, 100.0);
  Cloud far(c.size());
  for (std::size_t i = 0; i < c.size(); ++i) far[i] = c[i] + offset;
  NormalParams p;
  const auto base = estimate_normals(c, p);
  p.viewpoint = offset;
  const auto n = estimate_normals(far, p);
  // Coordinates near 5e6 carry ~1e-9 of rounding over a ~0.3 m neighbourhood.
  for (std::size_t i = 0; i < c.size(); ++i) ASSERT_LT((n[i] - base[i]).norm(), 1e-5f) << i;
}

TEST(Normals, DegenerateNeighbourhoodsFaceTheViewpoint) {
  const Eigen::Vector3d view(0, 0, 10);
  // Collinear points: no plane, so the normal is the direction to the viewpoint.
  Cloud line;
  for (int i = 0; i < 20; ++i) line.emplace_back(i, 0, 0);
  NormalParams p;
  p.viewpoint = view;
  auto n = estimate_normals(line, p);
  for (std::size_t i = 0; i < line.size(); ++i)
    EXPECT_LT((n[i].cast<double>() - (view - line[i]).normalized()).norm(), 1e-6) << i;
  // Radius cap: an isolated point has < 3 neighbours within the radius.
  Cloud c = plane(10, Eigen::Vector3d::Zero(), Eigen::Vector3d::UnitX(), Eigen::Vector3d::UnitY(), 5);
  c.emplace_back(50, 50, 3);
  p.radius = 2.5;
  for (const NormalMethod m : {NormalMethod::Pca, NormalMethod::Jet}) {
    p.method = m;
    n = estimate_normals(c, p);
    EXPECT_LT((n.back().cast<double>() - (view - c.back()).normalized()).norm(), 1e-6);
    EXPECT_NEAR(n.front().z(), 1.0f, kUnitTol);
  }
  // Duplicates only, and fewer than 3 points.
  const Cloud same(10, Eigen::Vector3d(1, 1, 1));
  p.radius = 0.0;
  for (const auto& v : estimate_normals(same, p)) EXPECT_LT((v.cast<double>() - (view - same[0]).normalized()).norm(), 1e-6);
  EXPECT_EQ(estimate_normals(Cloud{{1, 2, 3}, {2, 3, 4}}, p).size(), 2u);
  EXPECT_TRUE(estimate_normals(Cloud{}, p).empty());
  // The point at the viewpoint itself gets +z rather than NaN.
  const auto at = estimate_normals(Cloud{view}, p);
  EXPECT_EQ(at[0], Eigen::Vector3f::UnitZ());
}

TEST(Normals, IndexOverloadMatches) {
  const Cloud c = sphere(2000);
  const NeighborIndex index(c);
  EXPECT_EQ(estimate_normals(index, {}), estimate_normals(c, {}));
}

TEST(Normals, BadParametersThrow) {
  const Cloud c = sphere(50);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  NormalParams p;
  p.k = 2;
  EXPECT_THROW((void)estimate_normals(c, p), InvalidArgument);
  p.k = 0;
  EXPECT_THROW(p.validate(), InvalidArgument);
  p = {};
  p.radius = -0.1;
  EXPECT_THROW((void)estimate_normals(c, p), InvalidArgument);
  p.radius = nan;
  EXPECT_THROW((void)estimate_normals(c, p), InvalidArgument);
  p.radius = std::numeric_limits<double>::infinity();
  EXPECT_THROW((void)estimate_normals(c, p), InvalidArgument);
  p = {};
  p.viewpoint.x() = nan;
  EXPECT_THROW((void)estimate_normals(c, p), InvalidArgument);
  p = {};
  p.method = static_cast<NormalMethod>(7);
  EXPECT_THROW((void)estimate_normals(c, p), InvalidArgument);
}

TEST(Normals, HdlFrameFacesTheSensor) {
  const PointCloud cloud = read_point_cloud(test::data_path("lidar/251370668.pcd"));
  ASSERT_GT(cloud.size(), 60000u);
  const auto n = estimate_normals(cloud.positions, {});  // sensor at the origin
  ASSERT_EQ(n.size(), cloud.size());
  expect_unit(n);
  for (std::size_t i = 0; i < n.size(); ++i) ASSERT_GE(n[i].cast<double>().dot(-cloud.positions[i]), 0.0) << i;
}

}  // namespace
}  // namespace svkit
