// The registration pipeline (register_clouds) and localize_instances:
// seeded random rigid motions of a real object (rotations up to 180
// degrees, translations up to its size, noise, 50 % cropping) recovered
// within 1 % of its size and 2 degrees in >= 95 % of the trials; identity
// for identical clouds; same pose for the same seed and any thread count;
// far from the origin and at 1e-3 scale; bad input reported as data; the
// unit-mismatch warning; localisation of moved copies in a labelled scene.
#include <algorithm>
#include <cmath>
#include <numbers>
#include <random>
#include <vector>

#include <Eigen/Geometry>
#include <gtest/gtest.h>

#include "svkit/error.h"
#include "svkit/io.h"
#include "svkit/parallel.h"
#include "svkit/registration.h"
#include "svkit/synth_bin.h"
#include "test_support.h"

namespace svkit {
namespace {

constexpr double kSizeShare = 0.01;  // target: within 1 % of the object's size
constexpr double kMaxDeg = 2.0;      // ... and 2 degrees
constexpr int kTrials = 20;          // modest: each trial is one full registration

PointCloud chef() { return read_point_cloud(test::data_path("registration/chef.pcd")); }

double diag(const std::vector<Eigen::Vector3d>& p) {
  const BoundingBox b = bounding_box(p);
  return (b.max - b.min).norm();
}

Eigen::Vector3d centroid(const std::vector<Eigen::Vector3d>& p) {
  Eigen::Vector3d c = Eigen::Vector3d::Zero();
  for (const auto& x : p) c += x - p[0];
  return p[0] + c / static_cast<double>(p.size());
}

PointCloud moved(const PointCloud& c, const Eigen::Matrix4d& m) {
  PointCloud out;
  out.positions = transform_points(c.positions, m);
  for (const auto& n : c.normals) out.normals.push_back((m.topLeftCorner<3, 3>() * n.cast<double>()).cast<float>());
  return out;
}

Eigen::Matrix4d random_motion(std::mt19937_64& rng, double size, const Eigen::Vector3d& centre) {
  std::normal_distribution<double> g(0.0, 1.0);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  const Eigen::Vector3d axis = Eigen::Vector3d(g(rng), g(rng), g(rng)).normalized();
  const Eigen::Matrix3d r = Eigen::AngleAxisd(u(rng) * std::numbers::pi, axis).toRotationMatrix();
  const Eigen::Vector3d t = Eigen::Vector3d(g(rng), g(rng), g(rng)).normalized() * u(rng) * size;
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  m.topLeftCorner<3, 3>() = r;
  m.topRightCorner<3, 1>() = centre - r * centre + t;  // about the object's centre, then shifted
  return m;
}

// Error of `est` (source -> target) against the true source -> target motion:
// rotation angle and the displacement of the object's centre.
PoseDifference object_error(const Eigen::Matrix4d& est, const Eigen::Matrix4d& truth, const Eigen::Vector3d& centre) {
  PoseDifference d = pose_difference(est, truth);
  const Eigen::Vector3d a = est.topLeftCorner<3, 3>() * centre + est.topRightCorner<3, 1>();
  const Eigen::Vector3d b = truth.topLeftCorner<3, 3>() * centre + truth.topRightCorner<3, 1>();
  d.translation = (a - b).norm();
  return d;
}

TEST(Registration, RandomMotionsWithNoiseAndCroppingAreRecovered) {
  const PointCloud target = chef();
  const double size = diag(target.positions);
  const Eigen::Vector3d centre = centroid(target.positions);
  std::mt19937_64 rng(2026);
  std::normal_distribution<double> g(0.0, 1.0);
  int good = 0;
  std::string failures;
  for (int trial = 0; trial < kTrials; ++trial) {
    const Eigen::Matrix4d m = random_motion(rng, size, centre);
    // Crop: the half on one side of a random plane through the centre.
    const Eigen::Vector3d cut = Eigen::Vector3d(g(rng), g(rng), g(rng)).normalized();
    std::vector<std::uint32_t> keep;
    for (std::size_t i = 0; i < target.size(); ++i)
      if ((target.positions[i] - centre).dot(cut) > 0.0) keep.push_back(static_cast<std::uint32_t>(i));
    PointCloud src = moved(select(target, keep), m);
    for (auto& p : src.positions) p += 0.001 * size * Eigen::Vector3d(g(rng), g(rng), g(rng));  // noise 0.1 % of the size
    RegistrationParams p;
    p.sac_ia.seed = static_cast<std::uint64_t>(trial + 1);
    const RegistrationResult r = register_clouds(src, target, p);
    // The source -> target motion is m^-1; measure at the moved centre.
    const Eigen::Matrix4d truth = m.inverse();
    const Eigen::Vector3d moved_centre = m.topLeftCorner<3, 3>() * centre + m.topRightCorner<3, 1>();
    const PoseDifference d = object_error(r.pose, truth, moved_centre);
    const bool ok = r.success && d.rotation_deg <= kMaxDeg && d.translation <= kSizeShare * size;
    good += ok ? 1 : 0;
    if (!ok)
      failures += "trial " + std::to_string(trial) + ": " + std::to_string(d.rotation_deg) + " deg, " +
                  std::to_string(d.translation / size) + " of the size; " + r.message + "\n";
  }
  EXPECT_GE(good, static_cast<int>(std::ceil(0.95 * kTrials))) << failures;
}

TEST(Registration, IdenticalCloudsGiveTheIdentity) {
  const PointCloud c = chef();
  const RegistrationResult r = register_clouds(c, c, RegistrationParams{});
  ASSERT_TRUE(r.success) << r.message;
  const PoseDifference d = pose_difference(r.pose, Eigen::Matrix4d::Identity());
  EXPECT_LT(d.rotation_deg, 1e-6);
  EXPECT_LT(d.translation, 1e-8);
  EXPECT_GT(r.inlier_fraction, 0.999);
}

TEST(Registration, ProgressReportsAndCancels) {
  const PointCloud c = chef();
  std::vector<double> seen;
  const RegistrationResult r = register_clouds(c, c, RegistrationParams{}, [&](double x) {
    seen.push_back(x);
    return true;
  });
  ASSERT_TRUE(r.success) << r.message;
  ASSERT_FALSE(seen.empty());
  EXPECT_TRUE(std::is_sorted(seen.begin(), seen.end()));
  EXPECT_DOUBLE_EQ(seen.back(), 1.0);
  EXPECT_EQ(r.pose, register_clouds(c, c, RegistrationParams{}).pose);  // reporting changes nothing
  EXPECT_THROW((void)register_clouds(c, c, RegistrationParams{}, [](double x) { return x < 0.5; }), Cancelled);
}

TEST(Registration, SameSeedSamePoseForAnyThreadCount) {
  const PointCloud c = chef();
  const Eigen::Vector3d centre = centroid(c.positions);
  std::mt19937_64 rng(5);
  const PointCloud src = moved(c, random_motion(rng, diag(c.positions), centre));
  const RegistrationResult a = register_clouds(src, c, RegistrationParams{});
  RegistrationResult b;
  {
    const ThreadLimit one(1);
    b = register_clouds(src, c, RegistrationParams{});
  }
  EXPECT_EQ(a.pose, b.pose);
  EXPECT_EQ(a.coarse.iterations, b.coarse.iterations);
  EXPECT_EQ(a.coarse.hypotheses, b.coarse.hypotheses);
}

// The same motion far from the origin and at 1e-3 scale: recovered alike.
void shifted_and_scaled(double scale, const Eigen::Vector3d& offset) {
  PointCloud c = chef();
  for (auto& p : c.positions) p = p * scale + offset;
  const double size = diag(c.positions);
  const Eigen::Vector3d centre = centroid(c.positions);
  std::mt19937_64 rng(11);
  const Eigen::Matrix4d m = random_motion(rng, size, centre);
  const RegistrationResult r = register_clouds(moved(c, m), c, RegistrationParams{});
  ASSERT_TRUE(r.success) << r.message;
  const Eigen::Vector3d moved_centre = m.topLeftCorner<3, 3>() * centre + m.topRightCorner<3, 1>();
  const PoseDifference d = object_error(r.pose, m.inverse(), moved_centre);
  EXPECT_LT(d.rotation_deg, kMaxDeg);
  EXPECT_LT(d.translation, kSizeShare * size);
  EXPECT_NEAR(r.voxel_size / size, 0.0, 0.1);  // the automatic voxel follows the size
  EXPECT_TRUE(r.warnings.empty());
}
TEST(Registration, FarFromTheOrigin) { shifted_and_scaled(1.0, {4.5e5, 5.4e6, 300.0}); }
TEST(Registration, MillimetreScale) { shifted_and_scaled(1e-3, {0, 0, 0}); }

TEST(Registration, BadInputIsReportedNotCrashed) {
  const PointCloud c = chef();
  const RegistrationResult empty = register_clouds(PointCloud{}, c, RegistrationParams{});
  EXPECT_FALSE(empty.success);
  EXPECT_NE(empty.message.find("at least 3"), std::string::npos) << empty.message;
  PointCloud three;
  three.positions = {c.positions[0], c.positions[100], c.positions[200]};
  const RegistrationResult r3 = register_clouds(three, c, RegistrationParams{});
  EXPECT_FALSE(r3.success);
  EXPECT_FALSE(r3.message.empty());
  // Units: the target in mm, the source in m.
  PointCloud mm = c;
  for (auto& p : mm.positions) p *= 1000.0;
  const RegistrationResult ru = register_clouds(c, mm, RegistrationParams{});
  ASSERT_EQ(ru.warnings.size(), 1u);
  EXPECT_NE(ru.warnings[0].find("mismatched units"), std::string::npos) << ru.warnings[0];
  RegistrationParams bad;
  bad.voxel_size = -1.0;
  EXPECT_THROW((void)register_clouds(c, c, bad), InvalidArgument);
  bad = RegistrationParams{};
  bad.sac_ia.samples = 2;
  EXPECT_THROW((void)register_clouds(c, c, bad), InvalidArgument);
}

TEST(Registration, IcpOnlyFromTheInitialPose) {
  const PointCloud c = chef();
  const Eigen::Vector3d centre = centroid(c.positions);
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  m.topLeftCorner<3, 3>() = Eigen::AngleAxisd(0.05, Eigen::Vector3d::UnitY()).toRotationMatrix();
  m.topRightCorner<3, 1>() = centre - m.topLeftCorner<3, 3>() * centre + Eigen::Vector3d(0.005, 0, 0);
  RegistrationParams p;
  p.icp_only = true;
  p.max_correspondence_distance = 0.03;
  const RegistrationResult r = register_clouds(moved(c, m), c, p);
  ASSERT_TRUE(r.success) << r.message;
  EXPECT_EQ(r.coarse.iterations, 0);  // no SAC-IA
  const PoseDifference d = object_error(r.pose, m.inverse(), m.topLeftCorner<3, 3>() * centre + m.topRightCorner<3, 1>());
  EXPECT_LT(d.rotation_deg, 0.2);
  EXPECT_LT(d.translation, 1e-3);
}

// The full chef moved into a target holding only half of it: the fine
// stage runs at a voxel finer than the feature voxel; about half of the
// source points find a target point (inlier_fraction) while nearly every
// target point is covered by the moved source (overlap). Without the fine
// stage the same figures come from the ICP at the voxel.
TEST(Registration, FitnessAndOverlapOfAPartialTarget) {
  const PointCloud c = chef();
  const Eigen::Vector3d centre = centroid(c.positions);
  std::vector<std::uint32_t> half;
  for (std::size_t i = 0; i < c.size(); ++i)
    if (c.positions[i].x() < centre.x()) half.push_back(static_cast<std::uint32_t>(i));
  const PointCloud target = select(c, half);
  std::mt19937_64 rng(11);
  const Eigen::Matrix4d m = random_motion(rng, diag(c.positions), centre);
  const PointCloud src = moved(c, m);
  const double size = diag(c.positions);
  for (const int stages : {1, 0}) {
    RegistrationParams p;
    p.fine_scales = stages;
    const RegistrationResult r = register_clouds(src, target, p);
    ASSERT_TRUE(r.success) << r.message;
    const Eigen::Vector3d moved_centre = m.topLeftCorner<3, 3>() * centre + m.topRightCorner<3, 1>();
    const PoseDifference d = object_error(r.pose, m.inverse(), moved_centre);
    EXPECT_LT(d.rotation_deg, kMaxDeg) << stages;
    EXPECT_LT(d.translation, kSizeShare * size) << stages;
    if (stages > 0) {
      EXPECT_GT(r.fine_voxel_size, 0.0);
      EXPECT_LT(r.fine_voxel_size, r.voxel_size);
      EXPECT_GT(r.timing_ms.fine, 0.0);
    } else {
      EXPECT_EQ(r.fine_voxel_size, 0.0);
    }
    EXPECT_GT(r.inlier_fraction, 0.3) << stages;
    EXPECT_LT(r.inlier_fraction, 0.7) << stages;
    EXPECT_GT(r.overlap, 0.9) << stages;
  }
}

// Points within min_range of each cloud's viewpoint (a cluster that moves
// with the sensor) are dropped before anything else and counted.
TEST(Registration, MinRangeDropsThePointsNearTheSensor) {
  const PointCloud c = chef();
  const Eigen::Vector3d centre = centroid(c.positions);
  const double size = diag(c.positions);
  std::mt19937_64 rng(12);
  const Eigen::Matrix4d m = random_motion(rng, 0.5 * size, centre);
  PointCloud src = moved(c, m);
  PointCloud tgt = c;
  const Eigen::Vector3d sv = centre + Eigen::Vector3d(2.0 * size, 0, 0);
  const Eigen::Vector3d tv = centre + Eigen::Vector3d(0, 2.0 * size, 0);
  std::normal_distribution<double> g(0.0, 0.05 * size);
  for (int i = 0; i < 300; ++i) {
    src.positions.push_back(sv + Eigen::Vector3d(g(rng), g(rng), g(rng)));
    tgt.positions.push_back(tv + Eigen::Vector3d(g(rng), g(rng), g(rng)));
  }
  src.normals.clear();
  tgt.normals.clear();
  RegistrationParams p;
  p.min_range = 0.3 * size;
  p.source_viewpoint = sv;
  p.target_viewpoint = tv;
  std::size_t near = 0;
  for (const auto& q : src.positions) near += (q - sv).norm() < p.min_range ? 1 : 0;
  for (const auto& q : tgt.positions) near += (q - tv).norm() < p.min_range ? 1 : 0;
  ASSERT_GT(near, 500u);
  const RegistrationResult r = register_clouds(src, tgt, p);
  ASSERT_TRUE(r.success) << r.message;
  EXPECT_EQ(r.dropped_near_points, near);
  const PoseDifference d =
      object_error(r.pose, m.inverse(), m.topLeftCorner<3, 3>() * centre + m.topRightCorner<3, 1>());
  EXPECT_LT(d.rotation_deg, kMaxDeg);
  EXPECT_LT(d.translation, kSizeShare * size);
  EXPECT_EQ(register_clouds(src, tgt, RegistrationParams{}).dropped_near_points, 0u);
  p.min_range = -1.0;
  EXPECT_THROW((void)register_clouds(src, tgt, p), InvalidArgument);
}

// A scene of two moved copies of the chef (labels 1 and 2, one cropped), a
// 3-point segment (3), background (0): poses recovered, the small segment
// reported, the template's normals not needed.
TEST(Localize, MovedCopiesInALabelledScene) {
  const PointCloud part = chef();
  const double size = diag(part.positions);
  const Eigen::Vector3d centre = centroid(part.positions);
  std::mt19937_64 rng(8);
  const Eigen::Matrix4d m1 = random_motion(rng, size, centre);
  Eigen::Matrix4d m2 = random_motion(rng, size, centre);
  m2.topRightCorner<3, 1>() += Eigen::Vector3d(2.0 * size, 0.0, 0.0);  // apart from the first
  PointCloud scene;  // with the copies' normals (the segments' own, moved)
  std::vector<std::int32_t> labels;
  const auto add = [&](const Eigen::Matrix4d& m, std::int32_t label, bool crop) {
    for (std::size_t i = 0; i < part.size(); ++i) {
      if (crop && part.positions[i].x() > centre.x()) continue;
      scene.positions.push_back(m.topLeftCorner<3, 3>() * part.positions[i] + m.topRightCorner<3, 1>());
      scene.normals.push_back((m.topLeftCorner<3, 3>() * part.normals[i].cast<double>()).cast<float>());
      labels.push_back(label);
    }
  };
  add(m1, 1, false);
  add(m2, 2, true);
  for (int i = 0; i < 3; ++i) {
    scene.positions.push_back(Eigen::Vector3d(-5.0 * size, 0.01 * i, 0.0));
    scene.normals.push_back(Eigen::Vector3f::UnitZ());
    labels.push_back(3);
  }
  scene.positions.push_back(Eigen::Vector3d(9.0 * size, 0.0, 0.0));
  scene.normals.push_back(Eigen::Vector3f::UnitZ());
  labels.push_back(0);
  PointCloud bare = part;
  bare.normals.clear();  // template without normals: outward PCA normals
  const LocalizeParams p;
  for (const PointCloud* tmpl : std::vector<const PointCloud*>{&part, &bare}) {
    const LocalizeResult r = localize_instances(scene, labels, *tmpl, p);
    ASSERT_EQ(r.instances.size(), 3u);
    EXPECT_EQ(r.instances[0].label, 1);
    EXPECT_EQ(r.instances[2].label, 3);
    EXPECT_FALSE(r.instances[2].success);
    EXPECT_NE(r.instances[2].message.find("3 points"), std::string::npos) << r.instances[2].message;
    for (int k = 0; k < 2; ++k) {
      const InstancePose& in = r.instances[static_cast<std::size_t>(k)];
      ASSERT_TRUE(in.success) << in.message;
      const Eigen::Matrix4d& truth = k == 0 ? m1 : m2;
      const PoseDifference d = object_error(in.pose, truth, centre);
      EXPECT_LT(d.rotation_deg, kMaxDeg) << "label " << in.label;
      EXPECT_LT(d.translation, kSizeShare * size) << "label " << in.label;
      EXPECT_GT(in.inlier_fraction, 0.95);
      EXPECT_TRUE(in.high_match);  // fitness in m^2, far below 1.2
    }
    EXPECT_NEAR(r.high_registration_rate, 2.0 / 3.0, 1e-12);
    EXPECT_TRUE(r.warnings.empty());
  }
  // One label per point is required.
  EXPECT_THROW((void)localize_instances(scene, std::span<const std::int32_t>(labels).first(3), part, p),
               InvalidArgument);
}

TEST(Localize, UnitMismatchIsWarned) {
  const PointCloud part = chef();
  PointCloud scene = part;
  for (auto& p : scene.positions) p *= 1000.0;  // scene in mm, template in m
  const std::vector<std::int32_t> labels(scene.size(), 1);
  LocalizeParams p;
  p.registration.sac_ia.max_iterations = 50;
  const LocalizeResult r = localize_instances(scene, labels, part, p);
  ASSERT_EQ(r.warnings.size(), 1u);
  EXPECT_NE(r.warnings[0].find("mismatched units"), std::string::npos);
  ASSERT_EQ(r.instances.size(), 1u);  // and no crash
}

// Synthetic piles of 10 tees with ground-truth labels as input: within 2 mm
// and 5 degrees modulo the part's symmetry for >= 90 % of the parts with more
// than 30 % of their surface seen. Settings: voxel 2 mm, normals over 6 mm,
// FPFH over 12 mm; the camera is the viewpoint of the segment normals.
TEST(Localize, SyntheticPilesWithGroundTruthLabels) {
  std::size_t seen = 0, good = 0;
  std::string failures;
  for (std::uint64_t seed = 1; seed <= 3; ++seed) {
    SynthBinParams sp;
    sp.seed = seed;
    sp.parts = 10;
    const SynthBinScene s = synth_bin(sp);
    LocalizeParams p;
    p.viewpoint = Eigen::Vector3d(0.0, 0.0, sp.camera_height);
    p.registration.voxel_size = 2.0;
    p.registration.normal_radius = 6.0;
    p.registration.feature_radius = 12.0;
    const LocalizeResult r = localize_instances(s.cloud, s.cloud.labels, s.part_template.cloud, p);
    for (const auto& in : r.instances) {
      ASSERT_GE(in.label, 1);
      ASSERT_LE(static_cast<std::size_t>(in.label), s.poses.size());
      const auto k = static_cast<std::size_t>(in.label - 1);
      if (s.visible_fraction[k] <= 0.3) continue;
      ++seen;
      const PoseError e = pose_error(in.pose, s.poses[k], s.part_template.symmetries);
      const bool ok = in.success && e.translation <= 2.0 && e.rotation_deg <= 5.0;
      good += ok ? 1 : 0;
      if (!ok)
        failures += "seed " + std::to_string(seed) + " part " + std::to_string(in.label) + ": " +
                    std::to_string(e.translation) + " mm, " + std::to_string(e.rotation_deg) + " deg\n";
    }
  }
  ASSERT_GT(seen, 5u);
  EXPECT_GE(static_cast<double>(good), 0.9 * static_cast<double>(seen)) << failures;
}

// A pile seen from below: synth_bin's scene (camera above) turned upside
// down about the x axis, so every part shows the camera the side that faces
// away from the default viewpoint and the origin. No viewpoint is given:
// outward segment normals (away from each segment's centroid) still
// localise the parts with more than 30 % seen, and the poses are the same
// for 1, 2 and 8 threads.
TEST(Localize, PileSeenFromBehindWithoutAViewpoint) {
  SynthBinParams sp;
  sp.seed = 1;
  sp.parts = 10;
  const SynthBinScene s = synth_bin(sp);
  Eigen::Matrix4d flip = Eigen::Matrix4d::Identity();
  flip.topLeftCorner<3, 3>() = Eigen::AngleAxisd(std::numbers::pi, Eigen::Vector3d::UnitX()).toRotationMatrix();
  PointCloud scene = s.cloud;
  scene.positions = transform_points(s.cloud.positions, flip);
  scene.normals.clear();
  LocalizeParams p;
  p.segment_normals = SegmentNormals::Outward;
  p.registration.voxel_size = 2.0;
  p.registration.normal_radius = 6.0;
  p.registration.feature_radius = 12.0;
  LocalizeResult runs[3];
  const int threads[3] = {1, 2, 8};
  for (int t = 0; t < 3; ++t) {
    const ThreadLimit limit(threads[t]);
    runs[t] = localize_instances(scene, scene.labels, s.part_template.cloud, p);
  }
  std::size_t seen = 0, good = 0;
  std::string failures;
  for (const auto& in : runs[0].instances) {
    const auto k = static_cast<std::size_t>(in.label - 1);
    if (s.visible_fraction[k] <= 0.3) continue;
    ++seen;
    const PoseError e = pose_error(in.pose, flip * s.poses[k], s.part_template.symmetries);
    const bool ok = in.success && in.high_match && e.translation <= 2.0 && e.rotation_deg <= 5.0;
    good += ok ? 1 : 0;
    if (!ok)
      failures += "part " + std::to_string(in.label) + ": " + std::to_string(e.translation) + " mm, " +
                  std::to_string(e.rotation_deg) + " deg, mse " + std::to_string(in.fitness_mse) + "\n";
  }
  ASSERT_GE(seen, 3u);
  EXPECT_EQ(good, seen) << failures;
  for (int t = 1; t < 3; ++t) {
    ASSERT_EQ(runs[t].instances.size(), runs[0].instances.size());
    for (std::size_t i = 0; i < runs[0].instances.size(); ++i) {
      EXPECT_EQ(runs[t].instances[i].pose, runs[0].instances[i].pose) << threads[t] << " threads, instance " << i;
      EXPECT_EQ(runs[t].instances[i].fitness_mse, runs[0].instances[i].fitness_mse);
    }
  }
  LocalizeParams bad = p;
  bad.segment_normals = static_cast<SegmentNormals>(7);
  EXPECT_THROW(bad.validate(), InvalidArgument);
}

// The verification of localize_instances on the best-seen part of a pile:
// the true pose is a high match; the template turned half a turn about its
// x axis (no symmetry of the tee: that is the half turn about y) leaves the
// segment's points off the template and is rejected with the reason; the
// same for the half turn about z; the symmetric pose (about y) is accepted.
TEST(Localize, VerificationRejectsAFlippedPose) {
  SynthBinParams sp;
  sp.seed = 1;
  sp.parts = 10;
  const SynthBinScene s = synth_bin(sp);
  std::size_t k = 0;
  for (std::size_t i = 1; i < s.poses.size(); ++i)
    if (s.visible_fraction[i] > s.visible_fraction[k]) k = i;
  ASSERT_GT(s.visible_fraction[k], 0.3);
  std::vector<Eigen::Vector3d> segment;
  for (std::size_t i = 0; i < s.cloud.size(); ++i)
    if (s.cloud.labels[i] == static_cast<std::int32_t>(k + 1)) segment.push_back(s.cloud.positions[i]);
  const NeighborIndex part(s.part_template.cloud.positions);
  const LocalizeParams p;
  const double corr = 4.0;  // 2 x the 2 mm voxel, as the pipeline uses
  const PoseVerification right = verify_instance_pose(segment, part, s.poses[k], corr, p);
  EXPECT_TRUE(right.high_match) << right.reason;
  EXPECT_TRUE(right.reason.empty());
  EXPECT_GT(right.inlier_fraction, 0.9);
  const auto half_turn = [&](const Eigen::Vector3d& axis) {
    Eigen::Matrix4d r = Eigen::Matrix4d::Identity();
    r.topLeftCorner<3, 3>() = Eigen::AngleAxisd(std::numbers::pi, axis).toRotationMatrix();
    return Eigen::Matrix4d(s.poses[k] * r);
  };
  for (const Eigen::Vector3d axis : {Eigen::Vector3d::UnitX(), Eigen::Vector3d::UnitZ()}) {
    const Eigen::Matrix4d wrong = half_turn(axis);
    ASSERT_GT(pose_error(wrong, s.poses[k], s.part_template.symmetries).rotation_deg, 90.0);
    const PoseVerification v = verify_instance_pose(segment, part, wrong, corr, p);
    EXPECT_FALSE(v.high_match) << axis.transpose();
    EXPECT_NE(v.reason.find("fitness_mse"), std::string::npos) << v.reason;
    EXPECT_GT(v.fitness_mse, p.high_match_mse);
  }
  const PoseVerification sym = verify_instance_pose(segment, part, half_turn(Eigen::Vector3d::UnitY()), corr, p);
  EXPECT_TRUE(sym.high_match) << sym.reason;
}

}  // namespace
}  // namespace svkit
