// Sharp supervoxels (S1 Eq. 3) on hand-made supervoxels with known normals,
// and on synthetic frames with ground truth (flat ground: nothing sharp;
// obstacles: sharp supervoxels on them, precision/recall printed).
#include "svkit/sharp.h"

#include <cmath>
#include <iostream>

#include <gtest/gtest.h>

#include "svkit/error.h"
#include "svkit/lidar_mesh.h"
#include "svkit/metrics.h"
#include "svkit/synth.h"

namespace svkit {
namespace {

// Supervoxel 0: 6 voxels with one normal (flat). 1: 6 voxels, normals of a
// box corner (three faces). 2: 2 voxels, opposite-ish normals (too small).
// Voxel 14 is unassigned.
struct Case {
  Supervoxels sv;
  std::vector<Eigen::Vector3f> normals;
};

Case make_case() {
  Case c;
  c.sv.centres.resize(3, Eigen::Vector3d::Zero());
  c.sv.normals.resize(3, Eigen::Vector3f::UnitZ());
  c.sv.widths.resize(3, 0.2f);
  c.sv.voxel_counts = {6, 6, 2};
  c.sv.point_counts = {6, 6, 2};
  c.sv.seed_voxels = {0, 6, 12};
  c.sv.voxel_labels = {0, 0, 0, 0, 0, 0, 1, 1, 1, 1, 1, 1, 2, 2, Supervoxels::kUnassigned};
  const Eigen::Vector3f up = Eigen::Vector3f::UnitZ();
  c.normals = {up, up, up, up, up, up,
               Eigen::Vector3f::UnitX(), Eigen::Vector3f::UnitX(), Eigen::Vector3f::UnitY(), Eigen::Vector3f::UnitY(),
               up, up,
               Eigen::Vector3f(1, 0, 1).normalized(), Eigen::Vector3f(-1, 0, 1).normalized(), up};
  return c;
}

TEST(Sharp, FlatIsNotSharpCornerIsTooSmallIsNotJudged) {
  const Case c = make_case();
  SharpParams p;
  p.threshold = 0.9;
  p.min_voxels = 4;
  const SharpResult r = detect_sharp(c.sv, c.normals, p);
  ASSERT_EQ(r.sharp.size(), 3u);
  EXPECT_EQ(r.sharp[0], 0);
  EXPECT_FLOAT_EQ(r.alignment[0], 1.0f);
  EXPECT_EQ(r.sharp[1], 1);  // |(2, 2, 2)| / 6 = 0.577
  EXPECT_NEAR(r.alignment[1], std::sqrt(12.0) / 6.0, 1e-6);
  EXPECT_EQ(r.judged[2], 0);
  EXPECT_EQ(r.sharp[2], 0);
  EXPECT_EQ(r.sharp_count, 1u);
  EXPECT_EQ(r.judged_count, 2u);
}

TEST(Sharp, ThresholdEndsMarkNothingOrEverySpread) {
  const Case c = make_case();
  SharpParams p;
  p.min_voxels = 1;
  p.threshold = 0.0;
  EXPECT_EQ(detect_sharp(c.sv, c.normals, p).sharp_count, 0u);
  p.threshold = 1.0;
  const SharpResult all = detect_sharp(c.sv, c.normals, p);
  EXPECT_EQ(all.sharp[0], 0) << "perfectly aligned normals are never sharp";
  EXPECT_EQ(all.sharp[1], 1);
  EXPECT_EQ(all.sharp[2], 1);
}

TEST(Sharp, InvalidNormalsDoNotCount) {
  const Case c = make_case();
  std::vector<std::uint8_t> valid(c.normals.size(), 1);
  valid[6] = valid[7] = valid[8] = valid[9] = 0;  // only the two "up" voxels of sv 1 count
  SharpParams p;
  p.min_voxels = 2;
  const SharpResult r = detect_sharp(c.sv, c.normals, p, valid);
  EXPECT_EQ(r.sharp[1], 0);
  EXPECT_EQ(r.judged[1], 1);
  p.min_voxels = 3;
  EXPECT_EQ(detect_sharp(c.sv, c.normals, p, valid).judged[1], 0);
}

TEST(Sharp, BadInputThrows) {
  const Case c = make_case();
  SharpParams p;
  p.threshold = 1.5;
  EXPECT_THROW(p.validate(), InvalidArgument);
  p = {};
  p.min_voxels = 0;
  EXPECT_THROW(p.validate(), InvalidArgument);
  const std::vector<Eigen::Vector3f> short_normals(3, Eigen::Vector3f::UnitZ());
  EXPECT_THROW((void)detect_sharp(c.sv, short_normals), InvalidArgument);
  const std::vector<std::uint8_t> short_valid(2, 1);
  EXPECT_THROW((void)detect_sharp(c.sv, c.normals, {}, short_valid), InvalidArgument);
}

TEST(SharpSynthetic, FlatGroundHasNoSharpSupervoxel) {
  for (const std::uint64_t seed : {1u, 2u}) {
    SynthSceneParams sp;
    sp.seed = seed;
    sp.flat = true;
    SynthLidarParams lp;
    lp.seed = seed;
    const SynthLidarFrame f = synth_lidar_frame(sp, lp);
    const LidarMeshResult r = reconstruct_lidar_frame(f.cloud);
    EXPECT_EQ(r.sharp.sharp_count, 0u) << "seed " << seed;
  }
}

TEST(SharpSynthetic, ObstaclesGiveSharpSupervoxels) {
  // Boxes, poles and people: the sharp flag lands on them more often than on
  // the background; precision/recall are printed for doc/mesh.md.
  BinaryScores total;
  std::size_t obstacle_points = 0, points = 0;
  for (const std::uint64_t seed : {1u, 2u, 3u}) {
    SynthSceneParams sp;
    sp.seed = seed;
    SynthLidarParams lp;
    lp.seed = seed;
    const SynthLidarFrame f = synth_lidar_frame(sp, lp);
    const LidarMeshResult r = reconstruct_lidar_frame(f.cloud);
    EXPECT_GT(r.sharp.sharp_count, 0u);
    const std::vector<std::uint8_t> truth = f.obstacle_flags();
    const BinaryScores b = binary_scores(r.point_sharp, truth);
    total.true_positives += b.true_positives;
    total.false_positives += b.false_positives;
    total.false_negatives += b.false_negatives;
    total.true_negatives += b.true_negatives;
    for (const auto t : truth) obstacle_points += t;
    points += truth.size();
  }
  const double base_rate = double(obstacle_points) / double(points);
  std::cout << "sharp flag vs obstacles (3 synthetic frames): precision " << total.precision() << ", recall "
            << total.recall() << ", obstacle share of points " << base_rate << "\n";
  EXPECT_GT(total.true_positives, 0u);
  // Informative: a flag on obstacles is several times likelier than chance.
  EXPECT_GT(total.precision(), 2.0 * base_rate);
}

}  // namespace
}  // namespace svkit
