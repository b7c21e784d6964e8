// Metrics against brute force and analytic answers.
#include "svkit/metrics.h"

#include <cmath>
#include <numbers>
#include <random>

#include <Eigen/Geometry>
#include <gtest/gtest.h>

#include "svkit/error.h"
#include "svkit/parallel.h"
#include "svkit/synth.h"

namespace svkit {
namespace {

using Face = std::array<std::uint32_t, 3>;

// Distances are computed in double from recentred coordinates: agreement
// with brute force to 1e-9 of the mesh scale (~10 m here).
constexpr double kDistanceTol = 1e-9;

double point_segment(const Eigen::Vector3d& p, const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  const Eigen::Vector3d ab = b - a;
  const double len2 = ab.squaredNorm();
  const double t = len2 > 0 ? std::clamp((p - a).dot(ab) / len2, 0.0, 1.0) : 0.0;
  return (a + t * ab - p).norm();
}

/// Brute force: inside the prism over the triangle -> plane distance; else the nearest edge.
double point_triangle(const Eigen::Vector3d& p, const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                      const Eigen::Vector3d& c) {
  const Eigen::Vector3d n = (b - a).cross(c - a);
  const double edges = std::min({point_segment(p, a, b), point_segment(p, b, c), point_segment(p, c, a)});
  if (n.squaredNorm() == 0.0) return edges;
  const bool inside = (b - a).cross(p - a).dot(n) >= 0 && (c - b).cross(p - b).dot(n) >= 0 &&
                      (a - c).cross(p - c).dot(n) >= 0;
  return inside ? std::abs((p - a).dot(n)) / n.norm() : edges;
}

double brute_force(const TriangleMesh& m, const Eigen::Vector3d& p) {
  double best = std::numeric_limits<double>::infinity();
  for (const auto& f : m.faces)
    best = std::min(best, point_triangle(p, m.vertices[f[0]], m.vertices[f[1]], m.vertices[f[2]]));
  return best;
}

/// A bumpy height field over [0, 10]^2 plus a few random free triangles.
TriangleMesh bumpy_mesh(std::uint64_t seed) {
  std::mt19937_64 eng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  TriangleMesh m;
  const std::uint32_t n = 12;
  for (std::uint32_t j = 0; j <= n; ++j)
    for (std::uint32_t i = 0; i <= n; ++i)
      m.vertices.emplace_back(10.0 * i / n, 10.0 * j / n, std::sin(0.7 * i) * std::cos(0.5 * j) + 0.2 * u(eng));
  for (std::uint32_t j = 0; j < n; ++j)
    for (std::uint32_t i = 0; i < n; ++i) {
      const std::uint32_t a = j * (n + 1) + i;
      m.faces.push_back({a, a + 1, a + n + 2});
      m.faces.push_back({a, a + n + 2, a + n + 1});
    }
  for (int k = 0; k < 10; ++k) {
    const auto base = static_cast<std::uint32_t>(m.vertices.size());
    for (int c = 0; c < 3; ++c) m.vertices.emplace_back(10 * u(eng), 10 * u(eng), 3 + 2 * u(eng));
    m.faces.push_back({base, base + 1, base + 2});
  }
  return m;
}

std::vector<Eigen::Vector3d> random_points(std::uint64_t seed, std::size_t n) {
  std::mt19937_64 eng(seed);
  std::uniform_real_distribution<double> u(-2.0, 12.0);
  std::vector<Eigen::Vector3d> pts;
  for (std::size_t i = 0; i < n; ++i) pts.emplace_back(u(eng), u(eng), 0.5 * u(eng) - 1.0);
  return pts;
}

TEST(DistancesToMesh, AnalyticCases) {
  TriangleMesh m;
  m.vertices = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}};
  m.faces = {Face{0, 1, 2}};
  const std::vector<Eigen::Vector3d> q = {{0.25, 0.25, 2}, {2, 0, 0}, {-1, -1, 0}, {0.5, 0.5, 0}, {1, 1, 0}};
  const auto d = distances_to_mesh(m, q);
  EXPECT_NEAR(d[0], 2.0, 1e-12);
  EXPECT_NEAR(d[1], 1.0, 1e-12);
  EXPECT_NEAR(d[2], std::sqrt(2.0), 1e-12);
  EXPECT_NEAR(d[3], 0.0, 1e-12);
  EXPECT_NEAR(d[4], std::sqrt(0.5), 1e-12);
}

TEST(DistancesToMesh, MatchesBruteForce) {
  const TriangleMesh m = bumpy_mesh(3);
  const auto q = random_points(4, 3000);
  const auto d = distances_to_mesh(m, q);
  ASSERT_EQ(d.size(), q.size());
  for (std::size_t i = 0; i < q.size(); ++i) ASSERT_NEAR(d[i], brute_force(m, q[i]), kDistanceTol) << i;
}

TEST(DistancesToMesh, CollinearFaceCountsAsItsSegment) {
  TriangleMesh m;
  m.vertices = {{0, 0, 0}, {1, 0, 0}, {3, 0, 0}, {5, 5, 5}};
  m.faces = {Face{1, 0, 2}, Face{3, 3, 3}};  // a segment from x = 0 to x = 3, and a point
  const std::vector<Eigen::Vector3d> q = {{2, 1, 0}, {-1, 0, 0}, {4, 0, 0}, {5, 5, 6}};
  const auto d = distances_to_mesh(m, q);
  EXPECT_NEAR(d[0], 1.0, 1e-12);
  EXPECT_NEAR(d[1], 1.0, 1e-12);
  EXPECT_NEAR(d[2], 1.0, 1e-12);
  EXPECT_NEAR(d[3], 1.0, 1e-12);
}

TEST(DistancesToMesh, EmptyMeshIsInfinitelyFar) {
  TriangleMesh m;
  m.vertices = {{0, 0, 0}};
  const std::vector<Eigen::Vector3d> q = {{1, 2, 3}};
  EXPECT_TRUE(std::isinf(distances_to_mesh(m, q)[0]));
  EXPECT_TRUE(distances_to_mesh(m, std::span<const Eigen::Vector3d>{}).empty());
}

TEST(DistancesToMesh, LargeOffsetChangesNothingBeyondTolerance) {
  const TriangleMesh m = bumpy_mesh(5);
  const auto q = random_points(6, 2000);
  const auto d0 = distances_to_mesh(m, q);
  const Eigen::Vector3d offset(5e5, -3e6, 1e6);
  TriangleMesh m1 = m;
  for (auto& v : m1.vertices) v += offset;
  auto q1 = q;
  for (auto& p : q1) p += offset;
  const auto d1 = distances_to_mesh(m1, q1);
  // Input coordinates near 3e6 carry ~5e-10 m of rounding each.
  for (std::size_t i = 0; i < q.size(); ++i) ASSERT_NEAR(d0[i], d1[i], 1e-8);
}

TEST(DistancesToMesh, SameResultForOneAndManyThreads) {
  const TriangleMesh m = bumpy_mesh(7);
  const auto q = random_points(8, 20000);
  std::vector<double> one;
  {
    ThreadLimit limit(1);
    one = distances_to_mesh(m, q);
  }
  EXPECT_EQ(one, distances_to_mesh(m, q));
}

TEST(DistancesToMesh, OutOfRangeIndexThrows) {
  TriangleMesh m;
  m.vertices = {{0, 0, 0}, {1, 0, 0}};
  m.faces = {Face{0, 1, 2}};
  const std::vector<Eigen::Vector3d> q = {{0, 0, 0}};
  EXPECT_THROW((void)distances_to_mesh(m, q), InvalidArgument);
}

TEST(MeshCoverage, CountsPerRangeBand) {
  const std::vector<Eigen::Vector3d> pts = {{1, 0, 0}, {0, 6, 0}, {0, 0, 7}, {12, 0, 0}, {0, 13, 0}, {30, 0, 0}};
  const std::vector<double> d = {0.1, 0.3, 0.2, 0.05, 1.0, 0.0};
  CoverageParams p;
  p.threshold = 0.2;
  p.band_width = 5.0;
  const auto c = mesh_coverage(pts, d, p);
  EXPECT_EQ(c.points, 6u);
  EXPECT_EQ(c.covered, 4u);
  ASSERT_EQ(c.bands.size(), 7u);  // [0,5) ... [30,35)
  EXPECT_EQ(c.bands[0].points, 1u);
  EXPECT_EQ(c.bands[0].covered, 1u);
  EXPECT_EQ(c.bands[1].points, 2u);
  EXPECT_EQ(c.bands[1].covered, 1u);
  EXPECT_EQ(c.bands[2].points, 2u);
  EXPECT_EQ(c.bands[2].covered, 1u);
  EXPECT_EQ(c.bands[3].points, 0u);
  EXPECT_EQ(c.bands[6].covered, 1u);
  EXPECT_DOUBLE_EQ(c.bands[2].range_min, 10.0);
  EXPECT_DOUBLE_EQ(c.bands[2].range_max, 15.0);
  EXPECT_DOUBLE_EQ(c.bands[1].share(), 0.5);
  p.max_range = 12.0;
  const auto near = mesh_coverage(pts, d, p);
  EXPECT_EQ(near.points, 4u);
  EXPECT_EQ(near.covered, 3u);
  EXPECT_DOUBLE_EQ(share_within(d, 0.2), 4.0 / 6.0);
  p.band_width = 0;
  EXPECT_THROW((void)mesh_coverage(pts, d, p), InvalidArgument);
}

TEST(MeshCoverage, FromMeshUsesTheSensorPosition) {
  TriangleMesh m;  // a 20 m square at z = 0
  m.vertices = {{-10, -10, 0}, {10, -10, 0}, {10, 10, 0}, {-10, 10, 0}};
  m.faces = {Face{0, 1, 2}, Face{0, 2, 3}};
  const std::vector<Eigen::Vector3d> pts = {{0, 0, 0.1}, {3, 0, 0.5}, {8, 0, 0.0}, {9, 9, 0.3}};
  CoverageParams p;
  p.sensor = {0, 0, 2};
  p.max_range = 10.0;
  const auto c = mesh_coverage(m, pts, p);
  EXPECT_EQ(c.points, 3u);  // (9, 9, 0.3) is 12.8 m from the sensor
  EXPECT_EQ(c.covered, 2u);
}

TEST(MeshCoverage, MinRangeLeavesOutTheNearPoints) {
  const std::vector<Eigen::Vector3d> pts = {{1, 0, 0}, {2.4, 0, 0}, {0, 2.6, 0}, {0, 0, 7}};
  const std::vector<double> d = {0.0, 0.0, 0.5, 0.1};
  CoverageParams p;
  p.min_range = 2.5;
  const auto c = mesh_coverage(pts, d, p);
  EXPECT_EQ(c.points, 2u);
  EXPECT_EQ(c.covered, 1u);
  EXPECT_DOUBLE_EQ(c.min_range, 2.5);
  p.max_range = 2.0;  // below min_range
  EXPECT_THROW((void)mesh_coverage(pts, d, p), InvalidArgument);
  p.max_range = 0.0;
  p.min_range = -1.0;
  EXPECT_THROW((void)mesh_coverage(pts, d, p), InvalidArgument);
}

TEST(TriangleAspectRatio, AnalyticCases) {
  const Eigen::Vector3d o(0, 0, 0), x(1, 0, 0), y(0, 1, 0);
  // Right isosceles: longest edge sqrt(2), altitude onto it sqrt(2) / 2.
  EXPECT_NEAR(triangle_aspect_ratio(o, x, y), 2.0, 1e-12);
  // Equilateral: 2 / sqrt(3).
  EXPECT_NEAR(triangle_aspect_ratio(o, x, Eigen::Vector3d(0.5, std::sqrt(3.0) / 2, 0)), 2.0 / std::sqrt(3.0), 1e-12);
  // A sliver 10 long and 0.1 high: 10 / 0.1.
  EXPECT_NEAR(triangle_aspect_ratio(o, Eigen::Vector3d(10, 0, 0), Eigen::Vector3d(5, 0.1, 3e-17)), 100.0, 1e-9);
  // Orientation and position do not matter.
  EXPECT_NEAR(triangle_aspect_ratio(y + Eigen::Vector3d(7, 7, 7), x + Eigen::Vector3d(7, 7, 7), Eigen::Vector3d(7, 7, 7)),
              2.0, 1e-9);
  EXPECT_TRUE(std::isinf(triangle_aspect_ratio(o, x, 2 * x)));
}

TEST(MeshQuality, CoverageAspectAndVertexDistances) {
  // Two faces on z = 0: a right isosceles one (aspect 2) and a sliver
  // (aspect 40); one unused vertex far away.
  TriangleMesh m;
  m.vertices = {{3, 0, 0}, {5, 0, 0}, {3, 2, 0}, {5, 0.1, 0}, {100, 0, 0}};
  m.faces = {Face{0, 1, 2}, Face{1, 3, 2}};
  const double sliver = triangle_aspect_ratio(m.vertices[1], m.vertices[3], m.vertices[2]);
  ASSERT_GT(sliver, 10.0);
  // Points: two on the mesh, one 0.5 m above it, one within 2.5 m of the
  // sensor (left out), one at 20 m (left out); the cloud's points nearest
  // the used vertices are 0, 0.1, 0.1 and 0 m away.
  const std::vector<Eigen::Vector3d> pts = {{3, 0, 0}, {4, 0.5, 0.0}, {3.5, 1, 0.5}, {1, 0, 0}, {20, 0, 0},
                                            {5, 0, 0.3}, {3, 2, 0.1}, {5, 0.1, 0}};
  MeshQualityParams p;
  const MeshQuality q = mesh_quality(m, pts, p);
  EXPECT_EQ(q.coverage.points, 6u);   // the 1 m and 20 m points are out of range
  EXPECT_EQ(q.coverage.covered, 4u);  // (3.5, 1, 0.5) and (5, 0, 0.3) are farther than 0.2 m
  ASSERT_EQ(q.coverage.bands.size(), 2u);  // [0, 5) and [5, 10): two points lie just beyond 5 m
  EXPECT_EQ(q.coverage.bands[1].points, 2u);
  EXPECT_EQ(q.aspect.faces, 2u);
  EXPECT_EQ(q.aspect.above_limit, 1u);
  EXPECT_DOUBLE_EQ(q.aspect.share_above(), 0.5);
  EXPECT_NEAR(q.aspect.max, sliver, 1e-9);
  EXPECT_NEAR(q.aspect.p50, 2.0, 1e-9);
  EXPECT_EQ(q.vertex_distance.vertices, 4u);  // the unused vertex is left out
  EXPECT_NEAR(q.vertex_distance.p50, 0.0, 1e-12);  // nearest rank of {0, 0, 0.1, 0.1}
  EXPECT_NEAR(q.vertex_distance.max, 0.1, 1e-9);
  // The JSON carries the same figures.
  const std::string j = q.to_json();
  EXPECT_NE(j.find("\"share_above\":0.5"), std::string::npos) << j;
  p.aspect_limit = 0.5;
  EXPECT_THROW((void)mesh_quality(m, pts, p), InvalidArgument);
}

TEST(SurfaceSampling, UniformByAreaOverTheFaces) {
  TriangleMesh m;  // two disjoint triangles of area 1 and 3
  m.vertices = {{0, 0, 0}, {2, 0, 0}, {0, 1, 0}, {10, 0, 0}, {13, 0, 0}, {10, 2, 0}};
  m.faces = {Face{0, 1, 2}, Face{3, 4, 5}};
  SurfaceSampleParams p;
  p.samples = 40000;
  const auto s = sample_mesh_surface(m, p);
  ASSERT_EQ(s.points.size(), p.samples);
  EXPECT_DOUBLE_EQ(s.candidate_area, 4.0);
  EXPECT_DOUBLE_EQ(s.area(), 4.0);
  std::size_t on_big = 0;
  Eigen::Vector3d mean_small = Eigen::Vector3d::Zero();
  for (std::size_t i = 0; i < s.points.size(); ++i) {
    const auto& x = s.points[i];
    ASSERT_NEAR(brute_force(m, x), 0.0, 1e-12);
    if (s.faces[i] == 1) {
      ++on_big;
    } else {
      mean_small += x;
    }
  }
  EXPECT_NEAR(double(on_big) / double(s.points.size()), 0.75, 0.01);
  mean_small /= double(s.points.size() - on_big);
  EXPECT_NEAR(mean_small.x(), 2.0 / 3.0, 0.01);  // centroid of the small triangle
  EXPECT_NEAR(mean_small.y(), 1.0 / 3.0, 0.01);
  // Seeded: same samples again, others with another seed.
  EXPECT_EQ(sample_mesh_surface(m, p).points, s.points);
  p.seed = 2;
  EXPECT_NE(sample_mesh_surface(m, p).points, s.points);
}

TEST(SurfaceSampling, RadiusKeepsTheDiskAroundTheCentre) {
  TriangleMesh m;  // 10 m square, the ball of 1 m around a point on it cuts a disk
  m.vertices = {{-5, -5, 0}, {5, -5, 0}, {5, 5, 0}, {-5, 5, 0}};
  m.faces = {Face{0, 1, 2}, Face{0, 2, 3}};
  SurfaceSampleParams p;
  p.center = {1, 1, 0};
  p.radius = 1.0;
  p.samples = 200000;
  const auto s = sample_mesh_surface(m, p);
  for (const auto& x : s.points) ASSERT_LE((x - p.center).norm(), 1.0);
  EXPECT_NEAR(s.area(), std::numbers::pi, 0.05 * std::numbers::pi);
}

TEST(SurfaceAccuracy, OffsetPlaneAgainstTheGround) {
  SynthScene scene;
  const auto id = scene.add_object(SynthClass::Ground);
  SynthPrimitive ground;
  ground.kind = SynthPrimitive::Kind::Plane;
  ground.center = {0, 0, -1.8};
  ground.object = id;
  scene.primitives.push_back(ground);

  TriangleMesh flat;  // 3 cm above the ground
  flat.vertices = {{-20, -20, -1.77}, {20, -20, -1.77}, {20, 20, -1.77}, {-20, 20, -1.77}};
  flat.faces = {Face{0, 1, 2}, Face{0, 2, 3}};
  SurfaceAccuracyParams p;
  p.sampling.radius = 12.0;
  p.sampling.samples = 20000;
  const auto a = surface_accuracy(flat, scene, p);
  EXPECT_GT(a.samples, 10000u);
  EXPECT_NEAR(a.p50, 0.03, 1e-9);
  EXPECT_NEAR(a.p95, 0.03, 1e-9);
  EXPECT_NEAR(a.max, 0.03, 1e-9);
  EXPECT_DOUBLE_EQ(a.share_within_tolerance, 1.0);

  TriangleMesh ramp;  // z - ground rises linearly from 0 to 0.1 over x in [0, 1]
  ramp.vertices = {{0, 0, -1.8}, {1, 0, -1.7}, {1, 1, -1.7}, {0, 1, -1.8}};
  ramp.faces = {Face{0, 1, 2}, Face{0, 2, 3}};
  p.sampling.radius = 0.0;
  p.sampling.samples = 100000;
  const auto r = surface_accuracy(ramp, scene, p);
  EXPECT_NEAR(r.p50, 0.05, 0.002);   // distances uniform in [0, 0.1]
  EXPECT_NEAR(r.p95, 0.095, 0.002);
  EXPECT_NEAR(r.mean, 0.05, 0.002);
  EXPECT_LE(r.max, 0.1 + 1e-12);
  EXPECT_NEAR(r.share_within_tolerance, 0.5, 0.01);
}

TEST(SurfaceAccuracy, NoSamplesGivesZeros) {
  TriangleMesh m;
  m.vertices = {{100, 0, 0}, {101, 0, 0}, {100, 1, 0}};
  m.faces = {Face{0, 1, 2}};
  SurfaceAccuracyParams p;
  p.sampling.radius = 10.0;  // the face is 100 m away
  const auto a = surface_accuracy(m, [](const Eigen::Vector3d&) { return 1.0; }, p);
  EXPECT_EQ(a.samples, 0u);
  EXPECT_EQ(a.p95, 0.0);
}

TEST(Quantile, NearestRank) {
  const std::vector<double> v = {10, 1, 9, 2, 8, 3, 7, 4, 6, 5};
  EXPECT_EQ(quantile(v, 0.5), 5.0);
  EXPECT_EQ(quantile(v, 0.95), 10.0);
  EXPECT_EQ(quantile(v, 0.9), 9.0);
  EXPECT_EQ(quantile(v, 0.0), 1.0);
  EXPECT_EQ(quantile(v, 1.0), 10.0);
  EXPECT_EQ(quantile(std::vector<double>{}, 0.5), 0.0);
  EXPECT_THROW((void)quantile(v, 1.5), InvalidArgument);
}

TEST(BinaryScores, ConfusionCounts) {
  const std::vector<std::uint8_t> pred = {1, 1, 0, 0, 1, 0, 1};
  const std::vector<std::uint8_t> truth = {1, 0, 1, 0, 1, 0, 0};
  const std::vector<std::uint8_t> ignore = {0, 0, 0, 0, 0, 0, 1};
  const auto s = binary_scores(pred, truth);
  EXPECT_EQ(s.true_positives, 2u);
  EXPECT_EQ(s.false_positives, 2u);
  EXPECT_EQ(s.false_negatives, 1u);
  EXPECT_EQ(s.true_negatives, 2u);
  EXPECT_DOUBLE_EQ(s.precision(), 0.5);
  EXPECT_DOUBLE_EQ(s.recall(), 2.0 / 3.0);
  const auto t = binary_scores(pred, truth, ignore);
  EXPECT_EQ(t.false_positives, 1u);
  EXPECT_EQ(t.ignored, 1u);
  EXPECT_DOUBLE_EQ(t.precision(), 2.0 / 3.0);
  const std::vector<std::uint8_t> none(3, 0);
  EXPECT_DOUBLE_EQ(binary_scores(none, none).precision(), 1.0);
  EXPECT_DOUBLE_EQ(binary_scores(none, none).recall(), 1.0);
  EXPECT_THROW((void)binary_scores(pred, none), InvalidArgument);
}

TEST(BinaryScores, ObstacleFlagsOfASyntheticFrame) {
  SynthSceneParams sp;
  sp.seed = 2;
  const auto f = synth_lidar_frame(sp);
  const auto truth = f.obstacle_flags();
  const auto perfect = binary_scores(truth, truth);
  EXPECT_DOUBLE_EQ(perfect.precision(), 1.0);
  EXPECT_DOUBLE_EQ(perfect.recall(), 1.0);
  EXPECT_GT(perfect.true_positives, 0u);
  const std::vector<std::uint8_t> all(truth.size(), 1);
  const auto s = binary_scores(all, truth);
  EXPECT_DOUBLE_EQ(s.recall(), 1.0);
  EXPECT_NEAR(s.precision(), double(perfect.true_positives) / double(truth.size()), 1e-15);
}

}  // namespace
}  // namespace svkit
