// Synthetic HDL-32E frames: determinism, exact ground truth, sensor geometry.
#include "svkit/synth.h"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <random>
#include <set>

#include <gtest/gtest.h>

#include "svkit/error.h"
#include "svkit/io.h"
#include "svkit/parallel.h"
#include "test_support.h"

namespace svkit {
namespace {

// With noise 0 a point is computed as sensor + t * dir from the exact hit t:
// only rounding separates it from the surface.
constexpr double kOnSurfaceRelTol = 1e-9;

SynthLidarParams noiseless() {
  SynthLidarParams p;
  p.noise_sigma = 0.0;
  return p;
}

TEST(SynthScene, PrimitiveDistancesAreAnalytic) {
  SynthPrimitive box;
  box.kind = SynthPrimitive::Kind::Box;
  box.center = {1, 2, 3};
  box.half_size = {2, 1, 0.5};
  box.yaw_deg = 90.0;  // local x along world y
  EXPECT_NEAR(box.distance_to_surface({1, 2, 3}), 0.5, 1e-12);        // centre: nearest face is z
  EXPECT_NEAR(box.distance_to_surface({1, 2 + 2 + 3, 3}), 3.0, 1e-12);  // beyond the long face
  EXPECT_NEAR(box.distance_to_surface({1 + 1 + 3, 2 + 2 + 4, 3}), 5.0, 1e-12);  // corner edge: 3-4-5

  SynthPrimitive cyl;
  cyl.kind = SynthPrimitive::Kind::Cylinder;
  cyl.center = {0, 0, 1};
  cyl.half_size = {0.5, 0.5, 1};
  cyl.radius = 0.5;
  EXPECT_NEAR(cyl.distance_to_surface({2, 0, 1}), 1.5, 1e-12);   // side
  EXPECT_NEAR(cyl.distance_to_surface({0, 0, 4}), 2.0, 1e-12);   // above the top cap
  EXPECT_NEAR(cyl.distance_to_surface({0.4, 0, 1}), 0.1, 1e-12);  // inside, near the side
  EXPECT_NEAR(cyl.distance_to_surface({3.5, 0, 6}), 5.0, 1e-12);  // off the rim: 3-4-5

  SynthPrimitive sph;
  sph.kind = SynthPrimitive::Kind::Sphere;
  sph.center = {0, 0, 0};
  sph.radius = 1;
  EXPECT_NEAR(sph.distance_to_surface({0, 3, 0}), 2.0, 1e-12);
  EXPECT_NEAR(sph.distance_to_surface({0, 0.25, 0}), 0.75, 1e-12);
}

// Test-only solid membership, to check that a hit is the first crossing.
bool inside_solid(const SynthPrimitive& p, const Eigen::Vector3d& x) {
  switch (p.kind) {
    case SynthPrimitive::Kind::Box: {
      const double a = p.yaw_deg * std::numbers::pi / 180.0;
      const Eigen::Vector3d v = x - p.center;
      const Eigen::Vector3d q(std::cos(a) * v.x() + std::sin(a) * v.y(), -std::sin(a) * v.x() + std::cos(a) * v.y(), v.z());
      return (q.cwiseAbs() - p.half_size).maxCoeff() < 0.0;
    }
    case SynthPrimitive::Kind::Cylinder:
      return (x - p.center).head<2>().norm() < p.radius && std::abs(x.z() - p.center.z()) < p.half_size.z();
    case SynthPrimitive::Kind::Sphere: return (x - p.center).norm() < p.radius;
    case SynthPrimitive::Kind::Plane: return x.z() < p.center.z();
  }
  return false;
}

TEST(SynthScene, RayHitsAreOnTheSurfaceAndFirst) {
  // Rays from outside aimed near each primitive: the hit is on the surface
  // and the ray does not pass through the solid before it.
  std::mt19937_64 eng(7);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::vector<SynthPrimitive> prims(3);
  prims[0].kind = SynthPrimitive::Kind::Box;
  prims[0].center = {0.2, -0.1, 0.3};
  prims[0].half_size = {1.0, 0.5, 0.7};
  prims[0].yaw_deg = 30;
  prims[1].kind = SynthPrimitive::Kind::Cylinder;
  prims[1].center = {0.1, 0.2, 0};
  prims[1].half_size = {0, 0, 1.2};
  prims[1].radius = 0.6;
  prims[2].kind = SynthPrimitive::Kind::Sphere;
  prims[2].center = {0, 0, 0.1};
  prims[2].radius = 0.9;
  for (const auto& prim : prims) {
    int hits = 0;
    for (int i = 0; i < 2000; ++i) {
      const Eigen::Vector3d o = 4.0 * Eigen::Vector3d(u(eng), u(eng), u(eng)).normalized();
      if (inside_solid(prim, o)) continue;
      const Eigen::Vector3d target = prim.center + Eigen::Vector3d(u(eng), u(eng), u(eng));
      const Eigen::Vector3d d = (target - o).normalized();
      const auto t = prim.intersect(o, d, 0.0, 100.0);
      if (!t) continue;
      ++hits;
      EXPECT_LT(prim.distance_to_surface(o + *t * d), 1e-9) << int(prim.kind);
      EXPECT_NEAR(prim.normal_at(o + *t * d).norm(), 1.0, 1e-12);
      for (int k = 0; k < 200; ++k) ASSERT_FALSE(inside_solid(prim, o + (*t - 1e-7) * (k / 200.0) * d)) << int(prim.kind);
      // From just past the entry the ray is inside and hits the exit surface.
      const auto t2 = prim.intersect(o, d, *t + 1e-6, 100.0);
      if (t2) {
        EXPECT_LT(prim.distance_to_surface(o + *t2 * d), 1e-9);
      }
    }
    EXPECT_GT(hits, 500) << int(prim.kind);
  }
}

TEST(SynthScene, RandomSceneIsSeededAndValid) {
  SynthSceneParams sp;
  sp.seed = 11;
  const SynthScene a = random_scene(sp), b = random_scene(sp);
  ASSERT_EQ(a.primitives.size(), b.primitives.size());
  for (std::size_t i = 0; i < a.primitives.size(); ++i) EXPECT_EQ(a.primitives[i].center, b.primitives[i].center);
  EXPECT_NO_THROW(a.validate());
  ASSERT_FALSE(a.objects.empty());
  EXPECT_EQ(a.objects[0].cls, SynthClass::Ground);
  std::set<SynthClass> classes;
  for (const auto& o : a.objects) classes.insert(o.cls);
  EXPECT_EQ(classes.size(), 5u);  // all five classes in a default scene
  sp.seed = 12;
  const SynthScene c = random_scene(sp);
  EXPECT_NE(a.primitives[1].center, c.primitives[1].center);
  // Objects stand clear of the sensor.
  for (const auto& p : a.primitives) {
    if (p.kind != SynthPrimitive::Kind::Plane) {
      EXPECT_GT(p.center.head<2>().norm(), sp.clear_radius);
    }
  }
}

TEST(SynthLidar, SameSeedSameFrameDifferentSeedDifferentFrame) {
  SynthSceneParams sp;
  sp.seed = 5;
  SynthLidarParams lp;
  lp.seed = 9;
  const auto a = synth_lidar_frame(sp, lp);
  const auto b = synth_lidar_frame(sp, lp);
  ASSERT_EQ(a.cloud.size(), b.cloud.size());
  EXPECT_EQ(a.cloud.positions, b.cloud.positions);
  EXPECT_EQ(a.cloud.labels, b.cloud.labels);
  EXPECT_EQ(a.cloud.intensity, b.cloud.intensity);

  lp.seed = 10;  // same scene, other noise
  const auto c = synth_lidar_frame(sp, lp);
  EXPECT_NE(a.cloud.positions, c.cloud.positions);
  sp.seed = 6;  // other scene
  const auto d = synth_lidar_frame(sp, lp);
  EXPECT_NE(c.cloud.labels, d.cloud.labels);
}

TEST(SynthLidar, SameFrameForOneAndManyThreads) {
  SynthSceneParams sp;
  sp.seed = 21;
  SynthLidarFrame one;
  {
    ThreadLimit limit(1);
    one = synth_lidar_frame(sp);
  }
  const auto many = synth_lidar_frame(sp);
  EXPECT_EQ(one.cloud.positions, many.cloud.positions);
  EXPECT_EQ(one.cloud.ring, many.cloud.ring);
}

TEST(SynthLidar, NoiselessPointsLieOnTheirLabelledObject) {
  for (std::uint64_t seed : {1u, 2u, 3u}) {
    SynthSceneParams sp;
    sp.seed = seed;
    const auto f = synth_lidar_frame(sp, noiseless());
    ASSERT_GT(f.cloud.size(), 30000u);
    ASSERT_EQ(f.cloud.labels.size(), f.cloud.size());
    std::set<SynthClass> seen;
    for (std::size_t i = 0; i < f.cloud.size(); ++i) {
      const auto& p = f.cloud.positions[i];
      const double range = (p - f.sensor_position).norm();
      const double d = f.scene.distance_to_object(p, f.cloud.labels[i]);
      ASSERT_LE(d, kOnSurfaceRelTol * range) << "point " << i << " seed " << seed;
      EXPECT_NEAR(range, f.true_range[i], 1e-9 * range);
      seen.insert(f.point_class(i));
    }
    EXPECT_TRUE(seen.count(SynthClass::Ground));
    EXPECT_TRUE(seen.count(SynthClass::Wall) || seen.count(SynthClass::Box));
  }
}

TEST(SynthLidar, NoisyPointsStayWithinNoiseOfTheirObject) {
  SynthSceneParams sp;
  sp.seed = 4;
  SynthLidarParams lp;
  lp.noise_sigma = 0.02;
  const auto f = synth_lidar_frame(sp, lp);
  // The noise is along the ray, so the distance to the surface is at most |noise|;
  // 6 sigma is never exceeded in 70k Gaussian draws in practice (p ~ 1e-9 each).
  std::size_t beyond_sigma = 0;
  for (std::size_t i = 0; i < f.cloud.size(); ++i) {
    const double d = f.scene.distance_to_object(f.cloud.positions[i], f.cloud.labels[i]);
    ASSERT_LE(d, 6 * lp.noise_sigma + 1e-9);
    beyond_sigma += d > lp.noise_sigma ? 1 : 0;
  }
  // At most ~32% of |N(0, s)| exceed s; the distance to the surface is <= |noise|.
  EXPECT_LT(double(beyond_sigma) / double(f.cloud.size()), 0.36);
  EXPECT_GT(beyond_sigma, 0u);
}

TEST(SynthLidar, RangesStayWithinTheSensorLimits) {
  SynthSceneParams sp;
  sp.seed = 8;
  SynthLidarParams lp;
  lp.noise_sigma = 0.05;
  lp.max_range = 30.0;
  lp.min_range = 2.0;
  const auto f = synth_lidar_frame(sp, lp);
  ASSERT_FALSE(f.cloud.empty());
  for (const auto& p : f.cloud.positions) {
    const double r = p.norm();
    EXPECT_LE(r, lp.max_range);
    EXPECT_GE(r, lp.min_range);
  }
  EXPECT_EQ(f.rays, 32u * 2170u);
  EXPECT_EQ(f.rays_without_return + f.cloud.size(), f.rays);
}

TEST(SynthLidar, RoomScanHas32FullRings) {
  // Sensor inside a closed box room: every ray returns, 32 rings of 2170 points.
  SynthScene room;
  const auto id = room.add_object(SynthClass::Wall, 0.5);
  SynthPrimitive box;
  box.kind = SynthPrimitive::Kind::Box;
  box.center = {1, -2, 1};
  box.half_size = {10, 8, 4};
  box.yaw_deg = 17;
  box.object = id;
  room.primitives.push_back(box);
  const auto f = synth_lidar_frame(room, noiseless());
  ASSERT_EQ(f.cloud.size(), 32u * 2170u);
  std::vector<std::size_t> per_ring(32, 0);
  for (auto r : f.cloud.ring) {
    ASSERT_LT(r, 32);
    ++per_ring[r];
  }
  for (auto n : per_ring) EXPECT_EQ(n, 2170u);
  for (std::size_t i = 0; i < f.cloud.size(); ++i) {
    EXPECT_LE(room.distance_to_surface(f.cloud.positions[i]), 1e-9 * f.true_range[i]);
    EXPECT_GE(f.cloud.intensity[i], 0.0f);
    EXPECT_LE(f.cloud.intensity[i], 255.0f);
  }
  // Elevation of each point matches its ring's laser.
  const auto elev = hdl32e_elevations_deg();
  for (std::size_t i = 0; i < f.cloud.size(); i += 97) {
    const auto& p = f.cloud.positions[i];
    const double e = std::atan2(p.z(), p.head<2>().norm()) * 180.0 / std::numbers::pi;
    EXPECT_NEAR(e, elev[f.cloud.ring[i]], 1e-9);
  }
}

TEST(SynthLidar, FlatGroundPointCountIsTheRingsThatReachTheGround) {
  SynthSceneParams sp;
  sp.flat = true;
  sp.sensor_height = 1.84;
  const SynthLidarParams lp = noiseless();
  const auto f = synth_lidar_frame(sp, lp);
  // A laser at elevation e < 0 reaches the ground at range h / sin(-e).
  std::size_t rings = 0;
  for (double e : hdl32e_elevations_deg()) {
    if (e >= 0) continue;
    const double r = sp.sensor_height / std::sin(-e * std::numbers::pi / 180.0);
    rings += (r >= lp.min_range && r <= lp.max_range) ? 1 : 0;
  }
  EXPECT_EQ(rings, 23u);  // -30.67 ... -1.33 deg at 80 m (the -1.33 deg ring lands at 79.3 m)
  EXPECT_EQ(f.cloud.size(), rings * 2170u);
  EXPECT_EQ(f.object_class.size(), 1u);
  for (const auto& p : f.cloud.positions) EXPECT_NEAR(p.z(), -1.84, 1e-12);
  // Points per ring plausible for a real HDL-32E frame (~2,150 per ring).
  EXPECT_GT(f.cloud.size(), 20u * 2100u);
  EXPECT_LT(f.cloud.size(), 32u * 2200u);
}

TEST(SynthLidar, RigidTranslationOfSceneAndSensorTranslatesThePoints) {
  SynthSceneParams sp;
  sp.seed = 3;
  SynthScene scene = random_scene(sp);
  const auto a = synth_lidar_frame(scene, noiseless());
  const Eigen::Vector3d shift(1000.0, -2000.0, 50.0);
  for (auto& p : scene.primitives) p.center += shift;
  SynthLidarParams lp = noiseless();
  lp.sensor_position = shift;
  const auto b = synth_lidar_frame(scene, lp);
  // Rays graze edges differently after rounding at the shifted coordinates: allow a handful of changed hits.
  ASSERT_NEAR(double(a.cloud.size()), double(b.cloud.size()), 20.0);
  std::size_t same = 0;
  for (std::size_t i = 0, j = 0; i < a.cloud.size() && j < b.cloud.size(); ++i, ++j) {
    if ((a.cloud.positions[i] + shift - b.cloud.positions[j]).norm() < 1e-6) ++same;
  }
  EXPECT_GT(double(same), 0.99 * double(a.cloud.size()));
}

TEST(SynthLidar, DropoutRemovesAboutThatShare) {
  SynthSceneParams sp;
  sp.flat = true;
  SynthLidarParams lp = noiseless();
  const auto full = synth_lidar_frame(sp, lp);
  lp.dropout = 0.25;
  const auto some = synth_lidar_frame(sp, lp);
  const double kept = double(some.cloud.size()) / double(full.cloud.size());
  EXPECT_NEAR(kept, 0.75, 0.02);
}

TEST(SynthLidar, BadParametersThrow) {
  SynthLidarParams lp;
  lp.max_range = 0.5;
  EXPECT_THROW(synth_lidar_frame(SynthSceneParams{}, lp), InvalidArgument);
  lp = {};
  lp.noise_sigma = -1;
  EXPECT_THROW(lp.validate(), InvalidArgument);
  lp = {};
  lp.elevations_deg = {5, 1};
  EXPECT_THROW(lp.validate(), InvalidArgument);
  lp = {};
  lp.azimuth_steps = 0;
  EXPECT_THROW(lp.validate(), InvalidArgument);
  SynthSceneParams sp;
  sp.sensor_height = 0;
  EXPECT_THROW(random_scene(sp), InvalidArgument);
  sp = {};
  sp.boxes = -1;
  EXPECT_THROW(random_scene(sp), InvalidArgument);
  EXPECT_THROW((void)parse_synth_class("tree"), InvalidArgument);
  EXPECT_EQ(parse_synth_class("pole"), SynthClass::Pole);
}

TEST(SynthLidar, ObstacleFlagsFollowTheClasses) {
  SynthSceneParams sp;
  sp.seed = 2;
  const auto f = synth_lidar_frame(sp);
  const auto flags = f.obstacle_flags();
  ASSERT_EQ(flags.size(), f.cloud.size());
  std::size_t obstacles = 0;
  for (std::size_t i = 0; i < flags.size(); ++i) {
    EXPECT_EQ(flags[i] != 0, is_obstacle(f.point_class(i)));
    obstacles += flags[i];
  }
  EXPECT_GT(obstacles, 100u);
}

TEST(SynthLabels, FileRoundTrip) {
  test::TempDir tmp;
  SynthSceneParams sp;
  sp.seed = 3;
  const auto f = synth_lidar_frame(sp);
  write_synth_labels(tmp / "gt.txt", f);
  const auto back = read_synth_labels(tmp / "gt.txt");
  ASSERT_EQ(back.object.size(), f.cloud.size());
  EXPECT_EQ(back.object, f.cloud.labels);
  for (std::size_t i = 0; i < back.cls.size(); ++i) ASSERT_EQ(back.cls[i], f.point_class(i));
  const std::string text = test::read_file(tmp / "gt.txt");
  const std::string first = std::to_string(f.cloud.labels[0]) + " " + std::string(to_string(f.point_class(0))) + "\n";
  EXPECT_EQ(text.substr(0, first.size()), first);
}

TEST(SynthLabels, MalformedLineNamesTheLine) {
  test::TempDir tmp;
  {
    std::FILE* fp = std::fopen((tmp / "bad.txt").c_str(), "w");
    std::fputs("0 ground\n1 tree\n", fp);
    std::fclose(fp);
  }
  try {
    (void)read_synth_labels(tmp / "bad.txt");
    FAIL() << "no exception";
  } catch (const FormatError& e) {
    EXPECT_NE(std::string(e.what()).find(":2:"), std::string::npos) << e.what();
  }
}

TEST(SynthCli, WritesTheCloudAndOneLabelPerPoint) {
  test::TempDir tmp;
  const auto r = test::run_svkit("synth lidar --seed 4 -o '" + (tmp / "scan.bin").string() + "' --labels '" +
                                 (tmp / "gt.txt").string() + "' --report '" + (tmp / "r.json").string() + "'");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const PointCloud bin = read_point_cloud(tmp / "scan.bin");
  const SynthLabels labels = read_synth_labels(tmp / "gt.txt");
  SynthSceneParams sp;
  sp.seed = 4;
  SynthLidarParams lp;
  lp.seed = 4;
  const auto f = synth_lidar_frame(sp, lp);
  ASSERT_EQ(bin.size(), f.cloud.size());
  ASSERT_EQ(labels.object, f.cloud.labels);
  for (std::size_t i = 0; i < bin.size(); i += 101) {
    // KITTI stores float32 coordinates.
    EXPECT_NEAR((bin.positions[i] - f.cloud.positions[i]).norm(), 0.0, 1e-5 * f.cloud.positions[i].norm());
  }
  EXPECT_NE(test::read_file(tmp / "r.json").find("\"points\": " + std::to_string(f.cloud.size())), std::string::npos);

  // PCD keeps ring and label; the same seed gives the same bytes.
  ASSERT_EQ(test::run_svkit("synth lidar --seed 4 --quiet -o '" + (tmp / "a.pcd").string() + "'").exit_code, 0);
  ASSERT_EQ(test::run_svkit("synth lidar --seed 4 --quiet --threads 1 -o '" + (tmp / "b.pcd").string() + "'").exit_code, 0);
  EXPECT_EQ(test::read_file(tmp / "a.pcd"), test::read_file(tmp / "b.pcd"));
  const PointCloud pcd = read_point_cloud(tmp / "a.pcd");
  ASSERT_TRUE(pcd.has_ring());
  EXPECT_EQ(pcd.ring, f.cloud.ring);
}

// The cloud, the labels and the report are committed together.
TEST(SynthCli, AFailingReportLeavesNoCloudAndNoLabels) {
  test::TempDir tmp;
  test::expect_failed_run_changes_nothing(tmp.path(),
                                          "synth lidar -q --seed 4 -o " + test::q(tmp / "s.pcd") + " --labels " +
                                              test::q(tmp / "l.txt") + " --report " + test::q(tmp / "nodir" / "r.json"),
                                          2, {tmp / "s.pcd", tmp / "l.txt"});
}

TEST(SynthCli, FlatSceneAndBadOptions) {
  test::TempDir tmp;
  const auto r = test::run_svkit("synth lidar --scene flat --noise 0 --quiet -o '" + (tmp / "flat.pcd").string() +
                                 "' --labels '" + (tmp / "gt.txt").string() + "'");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto labels = read_synth_labels(tmp / "gt.txt");
  EXPECT_EQ(labels.object.size(), 23u * 2170u);
  for (auto c : labels.cls) ASSERT_EQ(c, SynthClass::Ground);
  EXPECT_EQ(test::run_svkit("synth lidar --scene forest -o '" + (tmp / "x.bin").string() + "'").exit_code, 1);
  EXPECT_EQ(test::run_svkit("synth lidar --noise -1 -o '" + (tmp / "x.bin").string() + "'").exit_code, 1);
  EXPECT_EQ(test::run_svkit("synth lidar -o '" + (tmp / "x.unknown").string() + "'").exit_code, 1);
  EXPECT_FALSE(std::filesystem::exists(tmp / "x.bin"));
}

}  // namespace
}  // namespace svkit
