// `svkit segment` end to end: the acceptance checks on the real
// mOSD scenes of data/tabletop (only --voxel 0.0075 --seed 0.03 given, scored
// with score_segmentation against the files' own ground-truth labels), the
// written files (PLY with labels, label file in file order, report), the
// baselines and the exit codes.
#include <filesystem>
#include <map>
#include <set>
#include <string>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "svkit/eval.h"
#include "svkit/io.h"
#include "svkit/segment.h"
#include "test_support.h"

namespace svkit {
namespace {

namespace fs = std::filesystem;
using test::run_svkit;

using svkit::test::q;

// Acceptance on mOSD: precision >= 0.97, recognition with the recall
// condition >= 0.90.
constexpr double kMinPrecision = 0.97;
constexpr double kMinRecognition = 0.90;

struct Scored {
  SegmentationScore score;
  std::vector<std::int32_t> labels;
  nlohmann::json report;
};

Scored segment_scene(const std::string& scene, const std::string& extra, const test::TempDir& dir) {
  const fs::path in = test::data_path("tabletop/" + scene + ".pcd");
  const auto r = run_svkit("segment " + q(in) + " -o " + q(dir / (scene + ".ply")) + " --labels " +
                           q(dir / (scene + ".txt")) + " --report " + q(dir / (scene + ".json")) +
                           " --voxel 0.0075 --seed 0.03 --quiet " + extra);
  EXPECT_EQ(r.exit_code, 0) << r.err;
  Scored s;
  s.labels = read_labels(dir / (scene + ".txt"));
  const PointCloud gt = read_point_cloud(in);
  const std::vector<std::int32_t> truth = to_file_order<std::int32_t>(gt, gt.labels, 0);
  EXPECT_EQ(s.labels.size(), truth.size());
  SegmentationScoreParams sp;
  sp.background_below = 10;
  if (s.labels.size() == truth.size()) s.score = score_segmentation(truth, s.labels, sp);
  s.report = nlohmann::json::parse(test::read_file(dir / (scene + ".json")));
  return s;
}

class SegmentMosd : public ::testing::TestWithParam<const char*> {};

TEST_P(SegmentMosd, MeetsTheAccuracyTargets) {
  const test::TempDir dir;
  const Scored s = segment_scene(GetParam(), "", dir);
  EXPECT_GE(s.score.mean_precision, kMinPrecision);
  EXPECT_GE(s.score.recognition_rate_with_recall, kMinRecognition);
  // Invalid points (NaN in the file) are background.
  const PointCloud in = read_point_cloud(test::data_path(std::string("tabletop/") + GetParam() + ".pcd"));
  std::vector<char> valid(in.file_points(), 0);
  for (std::size_t i = 0; i < in.size(); ++i) valid[in.index_in_file(i)] = 1;
  for (std::size_t i = 0; i < s.labels.size(); ++i)
    if (!valid[i]) {
      ASSERT_EQ(s.labels[i], 0) << "invalid point " << i;
    }
  // Labels 0..n, renumbered by first point.
  std::int32_t next = 1;
  std::set<std::int32_t> seen;
  for (const std::int32_t l : s.labels) {
    ASSERT_GE(l, 0);
    if (l > 0 && seen.insert(l).second) {
      ASSERT_EQ(l, next++);
    }
  }
  EXPECT_EQ(seen.size(), s.report["instances"].get<std::size_t>());
  // The PLY: the valid points in file order, with the same labels.
  const PointCloud ply = read_point_cloud(dir / (std::string(GetParam()) + ".ply"));
  ASSERT_EQ(ply.size(), in.size());
  ASSERT_TRUE(ply.has_labels());
  ASSERT_TRUE(ply.has_colors());
  for (std::size_t i = 0; i < ply.size(); ++i) {
    ASSERT_EQ(ply.labels[i], s.labels[in.index_in_file(i)]) << i;
    ASSERT_LT((ply.positions[i] - in.positions[i]).norm(), 1e-6);
  }
  // Report: counts and ms per stage.
  for (const char* key : {"points", "voxels", "plane_voxels", "foreground_voxels", "supervoxels", "supervoxel_points",
                          "kept_points", "kept_fraction", "instances", "timing_ms"})
    EXPECT_TRUE(s.report.contains(key)) << key;
  for (const char* key : {"voxel", "plane", "outliers", "normals", "supervoxels", "refine", "merge", "segment"})
    EXPECT_TRUE(s.report["timing_ms"].contains(key)) << key;
  EXPECT_EQ(s.report["points"].get<std::size_t>(), in.size());
  EXPECT_GT(s.report["kept_fraction"].get<double>(), 0.5);
  EXPECT_LE(s.report["kept_points"].get<std::size_t>(), s.report["supervoxel_points"].get<std::size_t>());
}

INSTANTIATE_TEST_SUITE_P(Scenes, SegmentMosd, ::testing::Values("test16", "test34", "test57"));

TEST(SegmentCli, EuclideanBaselineMergesTouchingObjects) {
  // test57's sixteen objects touch: Euclidean clustering of the plane-free
  // cloud cannot separate them, the full method does (the point of S2).
  const test::TempDir dir;
  const Scored e = segment_scene("test57", "--merge euclidean", dir);
  EXPECT_LT(e.score.recognition_rate_with_recall, 0.6);
  const Scored n = segment_scene("test57", "--refine none --merge lccp --threads 1", dir);
  EXPECT_EQ(n.report["kept_fraction"].get<double>(), 1.0);
}

TEST(SegmentCli, RejoinOnlyAddsPointsToExistingInstances) {
  // --no-rejoin keeps S2's dropping; the default gives near-surface dropped
  // points back to an instance. Same instances either way: every point
  // labelled without rejoin keeps its instance (up to renumbering), and
  // the rejoined points only grow instances.
  const test::TempDir dir;
  const Scored with = segment_scene("test16", "", dir);
  const Scored without = segment_scene("test16", "--no-rejoin", dir);
  EXPECT_TRUE(with.report["params"]["rejoin"].get<bool>());
  EXPECT_FALSE(without.report["params"]["rejoin"].get<bool>());
  const nlohmann::json fields = nlohmann::json::parse(SegmentParams{}.to_json());
  for (const auto& [key, value] : fields.items())
    EXPECT_TRUE(with.report["params"].contains(key)) << key;
  EXPECT_EQ(with.report["params"]["mls"]["enabled"], true);
  ASSERT_EQ(with.labels.size(), without.labels.size());
  EXPECT_EQ(with.report["instances"], without.report["instances"]);
  std::map<std::int32_t, std::int32_t> to_with;
  std::size_t labelled_with = 0, labelled_without = 0;
  for (std::size_t i = 0; i < with.labels.size(); ++i) {
    labelled_with += with.labels[i] > 0 ? 1 : 0;
    if (without.labels[i] <= 0) continue;
    ++labelled_without;
    EXPECT_GT(with.labels[i], 0) << i;
    const auto it = to_with.emplace(without.labels[i], with.labels[i]).first;
    EXPECT_EQ(it->second, with.labels[i]) << i;
  }
  EXPECT_GT(labelled_with, labelled_without);
  std::set<std::int32_t> images;
  for (const auto& [a, b] : to_with) images.insert(b);
  EXPECT_EQ(images.size(), to_with.size());  // one-to-one
}

TEST(SegmentCli, BridgeOnlyJoinsWholeInstancesOfAPile) {
  // A synthetic pile with occluded tees (tee seed 4: parts seen in pieces on
  // both sides of a crossing part). The bridge (default; --no-bridge off)
  // joins whole instances: the same points are labelled, every instance
  // without it lies in one instance with it, fewer instances, and precision
  // against the generator's labels does not drop (by more than 0.005) while
  // recognition with recall rises. Its tee junctions (--no-junction: the
  // straight bridge only) join whole instances of the straight bridge too.
  const test::TempDir dir;
  const auto g = run_svkit("synth bin --part tee --seed 4 --parts 13 -o " + q(dir / "pile.ply") + " --labels " +
                           q(dir / "gt.txt") + " --quiet");
  ASSERT_EQ(g.exit_code, 0) << g.err;
  auto segment = [&](const std::string& name, const std::string& extra) {
    const auto r = run_svkit("segment " + q(dir / "pile.ply") + " -o " + q(dir / (name + ".ply")) + " --labels " +
                             q(dir / (name + ".txt")) + " --report " + q(dir / (name + ".json")) +
                             " --voxel 2 --seed 8 --quiet " + extra);
    EXPECT_EQ(r.exit_code, 0) << r.err;
    return std::make_pair(read_labels(dir / (name + ".txt")),
                          nlohmann::json::parse(test::read_file(dir / (name + ".json"))));
  };
  // Every instance of `fine` lies in one instance of `coarse`, same points labelled.
  auto expect_nested = [](const std::vector<std::int32_t>& coarse, const std::vector<std::int32_t>& fine) {
    ASSERT_EQ(coarse.size(), fine.size());
    std::map<std::int32_t, std::int32_t> to_coarse;
    for (std::size_t i = 0; i < coarse.size(); ++i) {
      ASSERT_EQ(coarse[i] > 0, fine[i] > 0) << i;
      if (fine[i] <= 0) continue;
      const auto it = to_coarse.emplace(fine[i], coarse[i]).first;
      EXPECT_EQ(it->second, coarse[i]) << i;
    }
  };
  const auto [with, with_report] = segment("with", "");
  const auto [without, without_report] = segment("without", "--no-bridge");
  const auto [straight, straight_report] = segment("straight", "--no-junction");
  EXPECT_TRUE(with_report["params"]["bridge"]["enabled"].get<bool>());
  EXPECT_FALSE(without_report["params"]["bridge"]["enabled"].get<bool>());
  EXPECT_TRUE(with_report["params"]["junctions"].get<bool>());
  EXPECT_FALSE(straight_report["params"]["junctions"].get<bool>());
  EXPECT_FALSE(straight_report["params"]["bridge"]["junctions"].get<bool>());
  EXPECT_GT(with_report["bridged_pairs"].get<int>(), 0);
  EXPECT_EQ(without_report["bridged_pairs"].get<int>(), 0);
  EXPECT_GT(with_report["junction_pairs"].get<int>(), 0);
  EXPECT_EQ(straight_report["junction_pairs"].get<int>(), 0);
  EXPECT_GT(straight_report["bridged_pairs"].get<int>(), 0);
  expect_nested(with, without);
  expect_nested(with, straight);
  expect_nested(straight, without);
  EXPECT_LT(with_report["instances"].get<int>(), straight_report["instances"].get<int>());
  EXPECT_LT(straight_report["instances"].get<int>(), without_report["instances"].get<int>());
  const std::vector<std::int32_t> truth = read_labels(dir / "gt.txt");
  ASSERT_EQ(truth.size(), with.size());
  // A join adds the few points of other parts a piece holds to the joined
  // instance: precision may drop, by less than 0.005 (the limit svkit sets a join rule per pile)
  // (measured: 0.99905 without the bridge, 0.99882 with it, here).
  const SegmentationScore sw = score_segmentation(truth, with), so = score_segmentation(truth, without);
  const SegmentationScore ss = score_segmentation(truth, straight);
  EXPECT_GE(sw.mean_precision, so.mean_precision - 0.005);
  EXPECT_GE(sw.mean_precision, ss.mean_precision - 0.005);
  EXPECT_GT(sw.recognition_rate_with_recall, so.recognition_rate_with_recall);
  EXPECT_GE(sw.recognition_rate_with_recall, ss.recognition_rate_with_recall);
}

TEST(SegmentCli, ThreadCountDoesNotChangeTheLabels) {
  const test::TempDir dir;
  const fs::path in = test::data_path("tabletop/test34.pcd");
  for (const char* t : {"1", "2"}) {
    const auto r = run_svkit("segment " + q(in) + " -o " + q(dir / (std::string(t) + ".ply")) + " --labels " +
                             q(dir / (std::string(t) + ".txt")) + " --voxel 0.0075 --seed 0.03 --quiet --threads " + t);
    ASSERT_EQ(r.exit_code, 0) << r.err;
  }
  EXPECT_EQ(read_labels(dir / "1.txt"), read_labels(dir / "2.txt"));
}

TEST(SegmentCli, AMovedSceneWithItsSensorOriginGivesTheSameLabels) {
  // test16 moved by (1e6, -2e6, 5e5) with its PCD VIEWPOINT moved along: the
  // camera comes with the file, so the labels are those of the original
  // scene. Looking from the old origin (--viewpoint 0,0,0, the behaviour
  // before the sensor origin was read) orients the normals differently and
  // changes the instances.
  const test::TempDir dir;
  const fs::path in = test::data_path("tabletop/test16.pcd");
  PointCloud moved = read_point_cloud(in);
  const Eigen::Vector3d offset(1e6, -2e6, 5e5);
  for (Eigen::Vector3d& p : moved.positions) p += offset;
  moved.sensor_origin = offset;
  write_point_cloud(dir / "moved.pcd", moved);
  const auto segment = [&](const fs::path& cloud, const std::string& name, const std::string& extra) {
    const auto r = run_svkit("segment " + q(cloud) + " -o " + q(dir / (name + ".ply")) + " --labels " +
                             q(dir / (name + ".txt")) + " --report " + q(dir / (name + ".json")) +
                             " --voxel 0.0075 --seed 0.03 --quiet" + extra);
    EXPECT_EQ(r.exit_code, 0) << r.err;
    return std::make_pair(read_labels(dir / (name + ".txt")),
                          nlohmann::json::parse(test::read_file(dir / (name + ".json"))));
  };
  const auto [original, original_report] = segment(in, "original", "");
  const auto [same, same_report] = segment(dir / "moved.pcd", "moved", "");
  const auto [old_view, old_report] = segment(dir / "moved.pcd", "old", " --viewpoint 0,0,0");
  EXPECT_EQ(original_report["viewpoint_from"], "file");
  EXPECT_EQ(same_report["viewpoint_from"], "file");
  EXPECT_EQ(old_report["viewpoint_from"], "option");
  EXPECT_EQ(same_report["viewpoint"], nlohmann::json({1e6, -2e6, 5e5}));
  EXPECT_EQ(original, same);
  EXPECT_EQ(original_report["instances"], same_report["instances"]);
  EXPECT_NE(original, old_view);
}

// The cloud, the labels and the report are committed together.
TEST(SegmentCli, AFailingLabelsFileOrReportLeavesNoCloud) {
  const test::TempDir dir;
  const std::string run = "segment -q " + q(test::data_path("tabletop/test16.pcd")) + " -o " + q(dir / "o.ply");
  test::expect_failed_run_changes_nothing(dir.path(), run + " --labels " + q(dir / "nodir" / "l.txt"), 2, {dir / "o.ply"});
  test::expect_failed_run_changes_nothing(
      dir.path(), run + " --labels " + q(dir / "l.txt") + " --report " + q(dir / "nodir" / "r.json"), 2,
      {dir / "o.ply", dir / "l.txt"});
}

TEST(SegmentCli, BadArgumentsExitWithUsageOrIoErrors) {
  const test::TempDir dir;
  const std::string in = q(test::data_path("tabletop/test16.pcd"));
  const std::string out = " -o " + q(dir / "o.ply") + " --quiet";
  EXPECT_EQ(run_svkit("segment " + in + out + " --voxel -1").exit_code, 1);
  EXPECT_EQ(run_svkit("segment " + in + out + " --voxel 0.03 --seed 0.01").exit_code, 1);
  EXPECT_EQ(run_svkit("segment " + in + out + " --refine smooth").exit_code, 1);
  EXPECT_EQ(run_svkit("segment " + in + out + " --merge watershed").exit_code, 1);
  EXPECT_EQ(run_svkit("segment " + in + out + " --merge-threshold 0").exit_code, 1);
  EXPECT_EQ(run_svkit("segment " + in + out + " --plane-threshold -2").exit_code, 1);
  EXPECT_EQ(run_svkit("segment " + q(dir / "missing.pcd") + out).exit_code, 2);
  EXPECT_FALSE(fs::exists(dir / "o.ply"));
}

}  // namespace
}  // namespace svkit
