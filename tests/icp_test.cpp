// ICP and the rigid-transform helpers (registration.h): Kabsch against a
// known motion and the reflection case, orthonormalisation, ICP alone from
// 10 degrees / 10 % of the size (both error metrics), identity for identical
// clouds, far from the origin and at 1e-3 scale, thread-count independence,
// too few points and bad parameters; NearestWithin against the kd-tree.
#include <cmath>
#include <limits>
#include <numbers>
#include <random>
#include <vector>

#include <Eigen/Geometry>
#include <Eigen/LU>
#include <gtest/gtest.h>

#include "svkit/error.h"
#include "svkit/io.h"
#include "svkit/neighbors.h"
#include "svkit/normals.h"
#include "svkit/parallel.h"
#include "svkit/registration.h"
#include "test_support.h"

namespace svkit {
namespace {

// A pose is recovered when it is within 1 % of the object's size and 2 degrees.
constexpr double kSizeShare = 0.01;
constexpr double kMaxDeg = 2.0;

Eigen::Matrix4d motion(double deg, const Eigen::Vector3d& axis, const Eigen::Vector3d& t) {
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  m.topLeftCorner<3, 3>() = Eigen::AngleAxisd(deg * std::numbers::pi / 180.0, axis.normalized()).toRotationMatrix();
  m.topRightCorner<3, 1>() = t;
  return m;
}

double diag(const std::vector<Eigen::Vector3d>& p) {
  const BoundingBox b = bounding_box(p);
  return (b.max - b.min).norm();
}

void expect_rigid(const Eigen::Matrix4d& m) {
  const Eigen::Matrix3d r = m.topLeftCorner<3, 3>();
  EXPECT_LT((r.transpose() * r - Eigen::Matrix3d::Identity()).norm(), 1e-12);
  EXPECT_NEAR(r.determinant(), 1.0, 1e-12);
  EXPECT_EQ(m.row(3), Eigen::RowVector4d(0, 0, 0, 1));
}

struct Chef {
  std::vector<Eigen::Vector3d> points;
  std::vector<Eigen::Vector3f> normals;
};

// chef.pcd downsampled to ~1500 points (voxel 6 mm), with its own normals.
Chef chef(double scale = 1.0, const Eigen::Vector3d& offset = Eigen::Vector3d::Zero()) {
  const PointCloud c = read_point_cloud(test::data_path("registration/chef.pcd"));
  Chef out;
  for (std::size_t i = 0; i < c.size(); i += 3) {
    out.points.push_back(c.positions[i] * scale + offset);
    out.normals.push_back(c.normals[i]);
  }
  return out;
}

TEST(RigidTransform, RecoversAKnownMotionAndNeverReflects) {
  std::mt19937_64 rng(3);
  std::normal_distribution<double> g(0.0, 1.0);
  std::vector<Eigen::Vector3d> p, q;
  const Eigen::Matrix4d m = motion(137.0, {1, -2, 0.5}, {3, 4, -5});
  for (int i = 0; i < 50; ++i) {
    p.emplace_back(g(rng), g(rng), g(rng));
    q.push_back(m.topLeftCorner<3, 3>() * p.back() + m.topRightCorner<3, 1>());
  }
  const Eigen::Matrix4d est = rigid_transform(p, q);
  expect_rigid(est);
  EXPECT_LT((est - m).norm(), 1e-9);
  // A mirrored (planar) set: the best orthogonal map is a reflection; the
  // result must still be a proper rotation.
  std::vector<Eigen::Vector3d> a, b;
  for (int i = 0; i < 20; ++i) {
    a.emplace_back(g(rng), g(rng), 0.0);
    b.emplace_back(-a.back().x(), a.back().y(), 0.0);
  }
  expect_rigid(rigid_transform(a, b));
  EXPECT_THROW((void)rigid_transform(a, std::span<const Eigen::Vector3d>(b).first(3)), InvalidArgument);
}

TEST(RigidTransform, OrthonormalizeAndPoseDifference) {
  Eigen::Matrix4d m = motion(30.0, {0, 0, 1}, {1, 2, 3});
  m.topLeftCorner<3, 3>() *= 1.01;  // drifted
  m(3, 0) = 0.5;
  const Eigen::Matrix4d o = orthonormalize(m);
  expect_rigid(o);
  const PoseDifference d = pose_difference(o, motion(30.0, {0, 0, 1}, {1, 2, 3}));
  EXPECT_LT(d.rotation_deg, 1e-9);
  EXPECT_LT(d.translation, 1e-12);
  const PoseDifference e = pose_difference(Eigen::Matrix4d::Identity(), motion(90.0, {1, 1, 0}, {0, 3, 4}));
  EXPECT_NEAR(e.rotation_deg, 90.0, 1e-9);
  EXPECT_NEAR(e.translation, 5.0, 1e-12);
}

// ICP of the chef moved by 10 degrees and 10 % of its size, back onto itself.
void icp_from_offset(IcpMethod method, double scale, const Eigen::Vector3d& offset) {
  const Chef c = chef(scale, offset);
  const double size = diag(c.points);
  const NeighborIndex target(c.points);
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();
  for (const auto& p : c.points) centre += p - offset;
  centre = offset + centre / static_cast<double>(c.points.size());
  // Rotation about the object's centre, then a shift of 10 % of its size.
  const Eigen::Matrix4d rot = motion(10.0, {0.2, 1.0, 0.3}, Eigen::Vector3d::Zero());
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  m.topLeftCorner<3, 3>() = rot.topLeftCorner<3, 3>();
  m.topRightCorner<3, 1>() = centre - rot.topLeftCorner<3, 3>() * centre + Eigen::Vector3d(0.6, -0.5, 0.62).normalized() * 0.1 * size;
  const std::vector<Eigen::Vector3d> moved = transform_points(c.points, m);
  IcpParams p;
  p.method = method;
  p.max_iterations = 100;
  const IcpResult r = icp(moved, target, method == IcpMethod::PointToPlane ? std::span<const Eigen::Vector3f>(c.normals)
                                                                            : std::span<const Eigen::Vector3f>(),
                          Eigen::Matrix4d::Identity(), 0.3 * size, p);
  expect_rigid(r.pose);
  // r.pose maps moved -> original: the inverse of m.
  const PoseDifference d = pose_difference(r.pose * m, Eigen::Matrix4d::Identity());
  EXPECT_LT(d.rotation_deg, kMaxDeg);
  // Translation of the object's centre (the pose's own translation also
  // carries the lever arm of the rotation about the far origin).
  const Eigen::Vector3d back = r.pose.topLeftCorner<3, 3>() * (m.topLeftCorner<3, 3>() * centre + m.topRightCorner<3, 1>()) +
                               r.pose.topRightCorner<3, 1>();
  EXPECT_LT((back - centre).norm(), kSizeShare * size);
  EXPECT_TRUE(r.converged) << r.message;
  EXPECT_GT(r.inlier_fraction, 0.99);
  EXPECT_NEAR(r.inlier_rmse, std::sqrt(r.fitness_mse), 1e-15);
  EXPECT_LT(r.fitness_mse, std::pow(1e-3 * size, 2));
}

TEST(Icp, PointToPlaneFrom10DegreesAnd10Percent) { icp_from_offset(IcpMethod::PointToPlane, 1.0, {0, 0, 0}); }
TEST(Icp, PointToPointFrom10DegreesAnd10Percent) { icp_from_offset(IcpMethod::PointToPoint, 1.0, {0, 0, 0}); }
TEST(Icp, FarFromTheOrigin) { icp_from_offset(IcpMethod::PointToPlane, 1.0, {4.5e5, 5.4e6, 120.0}); }
TEST(Icp, MillimetreScaleOfAMetreObjectAt1e3) { icp_from_offset(IcpMethod::PointToPlane, 1e-3, {0, 0, 0}); }
TEST(Icp, KilometreScale) { icp_from_offset(IcpMethod::PointToPoint, 1e3, {0, 0, 0}); }

// From 0.3 degrees and ~1 mm, a quarter of the source points are clutter:
// copies of source points 12 mm off along +x, within the 20 mm
// correspondence distance. Plain least
// squares is pulled towards them; the redescending kernels (Tukey,
// Geman-McClure at c = 3 mm) are not, point-to-plane and point-to-point.
double clutter_error(IcpMethod method, RobustKernel kernel) {
  const Chef c = chef();
  const NeighborIndex target(c.points);
  const Eigen::Matrix4d m = motion(0.3, {0.3, 1.0, 0.2}, {0.001, -0.0005, 0.0005});
  std::vector<Eigen::Vector3d> src = c.points;
  for (std::size_t i = 0; i < c.points.size(); i += 3) src.push_back(c.points[i] + Eigen::Vector3d(0.012, 0.0, 0.0));
  const std::vector<Eigen::Vector3d> moved = transform_points(src, m);
  IcpParams p;
  p.method = method;
  p.max_iterations = 100;
  p.kernel = kernel;
  p.kernel_scale = 0.003;
  const IcpResult r = icp(moved, target, method == IcpMethod::PointToPlane ? std::span<const Eigen::Vector3f>(c.normals)
                                                                            : std::span<const Eigen::Vector3f>(),
                          Eigen::Matrix4d::Identity(), 0.02, p);
  expect_rigid(r.pose);
  // Error at the points: the largest displacement of a chef point.
  const Eigen::Matrix4d e = r.pose * m;
  double worst = 0.0;
  for (const auto& q : c.points)
    worst = std::max(worst, (e.topLeftCorner<3, 3>() * q + e.topRightCorner<3, 1>() - q).norm());
  return worst;
}

TEST(Icp, RobustKernelsIgnoreClutter) {
  for (const IcpMethod method : {IcpMethod::PointToPlane, IcpMethod::PointToPoint}) {
    const double plain = clutter_error(method, RobustKernel::None);
    const double huber = clutter_error(method, RobustKernel::Huber);
    const double tukey = clutter_error(method, RobustKernel::Tukey);
    const double gm = clutter_error(method, RobustKernel::GemanMcClure);
    SCOPED_TRACE(method == IcpMethod::PointToPlane ? "point-to-plane" : "point-to-point");
    EXPECT_GT(plain, 5e-4);   // pulled by the clutter by more than 0.5 mm
    EXPECT_LT(tukey, 2e-4);   // the redescending kernels: within 0.2 mm, several times closer
    EXPECT_LT(gm, 2e-4);
    EXPECT_LT(4.0 * std::max(tukey, gm), plain);
    EXPECT_LT(huber, plain);  // Huber only damps the pull
  }
  IcpParams p;
  p.kernel_scale = -1.0;
  const Chef c = chef();
  const NeighborIndex target(c.points);
  EXPECT_THROW((void)icp(c.points, target, c.normals, Eigen::Matrix4d::Identity(), 0.01, p), InvalidArgument);
}

TEST(Icp, IdenticalCloudsGiveTheIdentity) {
  const Chef c = chef();
  const NeighborIndex target(c.points);
  const IcpResult r = icp(c.points, target, c.normals, Eigen::Matrix4d::Identity(), 0.01);
  EXPECT_TRUE(r.converged);
  EXPECT_LT((r.pose - Eigen::Matrix4d::Identity()).norm(), 1e-12);
  EXPECT_EQ(r.fitness_mse, 0.0);
  EXPECT_EQ(r.inliers, c.points.size());
}

TEST(Icp, SameResultForAnyThreadCount) {
  const Chef c = chef();
  const NeighborIndex target(c.points);
  const auto moved = transform_points(c.points, motion(5.0, {1, 0, 0}, {0.01, 0, 0}));
  const IcpResult a = icp(moved, target, c.normals, Eigen::Matrix4d::Identity(), 0.05);
  IcpResult b;
  {
    const ThreadLimit one(1);
    b = icp(moved, target, c.normals, Eigen::Matrix4d::Identity(), 0.05);
  }
  EXPECT_EQ(a.pose, b.pose);
  EXPECT_EQ(a.iterations, b.iterations);
  EXPECT_EQ(a.fitness_mse, b.fitness_mse);
}

TEST(Icp, TooFewPointsIsDataNotACrash) {
  const Chef c = chef();
  const NeighborIndex target(c.points);
  const std::vector<Eigen::Vector3d> two = {c.points[0], c.points[1]};
  const IcpResult r = icp(two, target, c.normals, Eigen::Matrix4d::Identity(), 0.01);
  EXPECT_FALSE(r.converged);
  EXPECT_NE(r.message.find("at least 3"), std::string::npos) << r.message;
  // No pair within the distance: reported, pose left at the initial one.
  const auto far = transform_points(c.points, motion(0.0, {1, 0, 0}, {10, 0, 0}));
  const IcpResult f = icp(far, target, c.normals, Eigen::Matrix4d::Identity(), 0.01);
  EXPECT_FALSE(f.converged);
  EXPECT_NE(f.message.find("pairs"), std::string::npos) << f.message;
  EXPECT_EQ(f.pose, Eigen::Matrix4d::Identity());
}

TEST(Icp, BadParametersThrow) {
  const Chef c = chef();
  const NeighborIndex target(c.points);
  const Eigen::Matrix4d id = Eigen::Matrix4d::Identity();
  EXPECT_THROW((void)icp(c.points, target, c.normals, id, 0.0), InvalidArgument);
  EXPECT_THROW((void)icp(c.points, target, c.normals, id, std::numeric_limits<double>::infinity()), InvalidArgument);
  IcpParams p;
  p.max_iterations = 0;
  EXPECT_THROW((void)icp(c.points, target, c.normals, id, 0.01, p), InvalidArgument);
  p = IcpParams{};
  p.relative_tolerance = 1.0;
  EXPECT_THROW((void)icp(c.points, target, c.normals, id, 0.01, p), InvalidArgument);
  const std::vector<Eigen::Vector3f> few(2, Eigen::Vector3f::UnitZ());
  EXPECT_THROW((void)icp(c.points, target, few, id, 0.01), InvalidArgument);
  Eigen::Matrix4d nan = Eigen::Matrix4d::Identity();
  nan(0, 3) = std::nan("");
  EXPECT_THROW((void)icp(c.points, target, c.normals, nan, 0.01), InvalidArgument);
}

// NearestWithin against the kd-tree: the same nearest point (index and
// squared distance up to rounding) whenever one is within the distance, none
// otherwise; near the origin and at 5e6; ICP on either gives the same pose.
void nearest_within_matches_the_kd_tree(const Eigen::Vector3d& offset, double cell_fraction = 0.5) {
  const Chef c = chef(1.0, offset);
  const double dist = 0.012;
  const NearestWithin grid(c.points, dist, cell_fraction);
  const NeighborIndex tree(c.points);
  ASSERT_EQ(grid.size(), c.points.size());
  std::mt19937_64 rng(3);
  std::uniform_int_distribution<std::size_t> pick(0, c.points.size() - 1);
  std::normal_distribution<double> g(0.0, 0.01);
  std::vector<std::uint32_t> idx;
  std::vector<double> d2;
  int found = 0, none = 0;
  for (int t = 0; t < 3000; ++t) {
    const Eigen::Vector3d q = c.points[pick(rng)] + Eigen::Vector3d(g(rng), g(rng), g(rng));
    tree.knn(q, 1, idx, d2);
    std::uint32_t j = 0;
    double dj = 0.0;
    const bool hit = grid.nearest(q, j, dj);
    if (d2[0] <= dist * dist * (1.0 - 1e-9)) {
      ASSERT_TRUE(hit) << "query " << t;
      EXPECT_NEAR(dj, d2[0], 1e-12 * (1.0 + d2[0]));
      if (j != idx[0]) {
        EXPECT_NEAR((c.points[j] - q).squaredNorm(), d2[0], 1e-12);  // a tie
      }
      ++found;
    } else if (d2[0] > dist * dist * (1.0 + 1e-9)) {
      EXPECT_FALSE(hit) << "query " << t;
      ++none;
    }
  }
  EXPECT_GT(found, 500);
  EXPECT_GT(none, 100);
  std::uint32_t j = 0;
  double dj = 0.0;
  EXPECT_FALSE(grid.nearest(c.points[0] + Eigen::Vector3d(1e3, 0, 0), j, dj));
  EXPECT_FALSE(grid.nearest(Eigen::Vector3d(std::nan(""), 0, 0), j, dj));
  // ICP on the grid and on the kd-tree: the same pose up to rounding.
  const auto moved = transform_points(c.points, motion(3.0, {0, 1, 1}, {0.004, 0, 0}));
  const IcpResult a = icp(moved, tree, c.normals, Eigen::Matrix4d::Identity(), dist);
  const IcpResult b = icp(moved, grid, c.normals, Eigen::Matrix4d::Identity(), dist);
  const PoseDifference d = pose_difference(a.pose, b.pose);
  EXPECT_LT(d.rotation_deg, 1e-6);
  EXPECT_LT(d.translation, 1e-6);
  EXPECT_EQ(a.inliers, b.inliers);
  // More than the grid covers.
  EXPECT_THROW((void)icp(moved, grid, c.normals, Eigen::Matrix4d::Identity(), 2.0 * dist), InvalidArgument);
}
TEST(NearestWithin, MatchesTheKdTree) { nearest_within_matches_the_kd_tree({0, 0, 0}); }
TEST(NearestWithin, MatchesTheKdTreeFarFromTheOrigin) { nearest_within_matches_the_kd_tree({4.5e5, 5.4e6, 120.0}); }
TEST(NearestWithin, MatchesTheKdTreeWithLargeCells) { nearest_within_matches_the_kd_tree({0, 0, 0}, 1.0); }
TEST(NearestWithin, MatchesTheKdTreeWithSmallCells) { nearest_within_matches_the_kd_tree({4.5e5, 5.4e6, 120.0}, 0.25); }

TEST(NearestWithin, EmptyAndBadDistance) {
  const NearestWithin empty(std::vector<Eigen::Vector3d>{}, 1.0);
  std::uint32_t j = 0;
  double d = 0.0;
  EXPECT_FALSE(empty.nearest(Eigen::Vector3d::Zero(), j, d));
  const std::vector<Eigen::Vector3d> one = {Eigen::Vector3d(1, 2, 3)};
  EXPECT_THROW((void)NearestWithin(one, 0.0), InvalidArgument);
  EXPECT_THROW((void)NearestWithin(one, std::nan("")), InvalidArgument);
}

}  // namespace
}  // namespace svkit
