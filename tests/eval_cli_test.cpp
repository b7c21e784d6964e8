// `svkit eval` end to end: the mOSD ground truth of data/tabletop/test16.pcd
// scored against itself and against a merged prediction whose figures are
// computed here independently; label files vs clouds; JSON keys; errors.
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "svkit/io.h"
#include "svkit/point_cloud.h"
#include "test_support.h"

namespace svkit {
namespace {

namespace fs = std::filesystem;
using test::run_svkit;

using svkit::test::q;

const fs::path kTest16 = test::data_path("tabletop/test16.pcd");

/// test16's ground truth in file order (NaN points: label 0, as mOSD stores them).
std::vector<std::int32_t> test16_labels() {
  const PointCloud c = read_point_cloud(kTest16);
  return to_file_order<std::int32_t>(c, c.labels, 0);
}

TEST(EvalCli, Test16GroundTruthAgainstItselfIsPerfect) {
  const auto r = run_svkit("eval --gt " + q(kTest16) + " --pred " + q(kTest16) + " --background-below 10 --json");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const nlohmann::json j = nlohmann::json::parse(r.out);
  const auto labels = test16_labels();
  std::map<std::int32_t, std::size_t> objects;
  std::set<std::int32_t> segments;  // as a prediction, every label >= 1 (the table too) is a segment
  for (auto l : labels) {
    if (l >= 10) ++objects[l];
    if (l >= 1) segments.insert(l);
  }
  ASSERT_GE(objects.size(), 2u);  // stacked boxes: several objects
  EXPECT_EQ(j["points"].get<std::size_t>(), 640u * 480u);
  EXPECT_EQ(j["gt_instances"].get<std::size_t>(), objects.size());
  EXPECT_EQ(j["pred_segments"].get<std::size_t>(), segments.size());
  for (const char* key : {"mean_precision", "mean_recall", "mean_iou", "recognition_rate",
                          "recognition_rate_with_recall"})
    EXPECT_DOUBLE_EQ(j[key].get<double>(), 1.0) << key;
  EXPECT_DOUBLE_EQ(j["undersegmentation_error"].get<double>(), 0.0);
  ASSERT_EQ(j["instances"].size(), objects.size());
  std::size_t k = 0;
  for (const auto& [label, n] : objects) {
    const auto& row = j["instances"][k++];
    EXPECT_EQ(row["gt_label"].get<int>(), label);
    EXPECT_EQ(row["pred_label"].get<int>(), label);
    EXPECT_EQ(row["gt_points"].get<std::size_t>(), n);
    EXPECT_TRUE(row["recognised_with_recall"].get<bool>());
  }
}

TEST(EvalCli, MergedPredictionLabelFileMatchesIndependentFigures) {
  const test::TempDir dir;
  const auto labels = test16_labels();
  // Every object merged into segment 1, the table (and NaN) background.
  std::vector<std::int32_t> merged(labels.size(), 0);
  std::map<std::int32_t, std::size_t> objects;
  std::size_t fg = 0;
  for (std::size_t i = 0; i < labels.size(); ++i)
    if (labels[i] >= 10) {
      merged[i] = 1;
      ++objects[labels[i]];
      ++fg;
    }
  write_labels(dir / "merged.txt", merged);
  const auto r = run_svkit("eval --gt " + q(kTest16) + " --pred " + q(dir / "merged.txt") +
                           " --background-below 10 --json");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const nlohmann::json j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["pred_segments"].get<int>(), 1);
  double mean_precision = 0, leak = 0;
  for (const auto& [label, n] : objects) {
    mean_precision += double(n) / double(fg) / double(objects.size());
    leak += double(fg - n);
  }
  EXPECT_NEAR(j["mean_precision"].get<double>(), mean_precision, 1e-9);
  EXPECT_DOUBLE_EQ(j["mean_recall"].get<double>(), 1.0);
  EXPECT_NEAR(j["undersegmentation_error"].get<double>(), leak / double(fg), 1e-9);
  EXPECT_LT(j["recognition_rate"].get<double>(), 1.0);
}

TEST(EvalCli, LabelFileAndCloudGiveTheSameScores) {
  const test::TempDir dir;
  write_labels(dir / "gt.txt", test16_labels());
  const auto a = run_svkit("eval --gt " + q(dir / "gt.txt") + " --pred " + q(kTest16) + " --background-below 10 --json");
  const auto b = run_svkit("eval --gt " + q(kTest16) + " --pred " + q(dir / "gt.txt") + " --background-below 10 --json");
  ASSERT_EQ(a.exit_code, 0) << a.err;
  ASSERT_EQ(b.exit_code, 0) << b.err;
  const nlohmann::json ja = nlohmann::json::parse(a.out), jb = nlohmann::json::parse(b.out);
  EXPECT_EQ(ja["instances"], jb["instances"]);
  EXPECT_DOUBLE_EQ(ja["recognition_rate_with_recall"].get<double>(), 1.0);
}

TEST(EvalCli, ReportIsWrittenEvenWhenQuiet) {
  const test::TempDir dir;
  const auto r = run_svkit("eval --gt " + q(kTest16) + " --pred " + q(kTest16) + " --background-below 10 -q --report " +
                           q(dir / "r.json"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_TRUE(r.out.empty()) << r.out;
  nlohmann::json rep = nlohmann::json::parse(test::read_file(dir / "r.json"));
  EXPECT_TRUE(rep.contains("svkit_version"));
  rep.erase("svkit_version");
  const auto printed = run_svkit("eval --gt " + q(kTest16) + " --pred " + q(kTest16) + " --background-below 10 --json");
  ASSERT_EQ(printed.exit_code, 0);
  EXPECT_EQ(rep, nlohmann::json::parse(printed.out)) << "the report is the --json object";
  EXPECT_DOUBLE_EQ(rep["mean_precision"].get<double>(), 1.0);
  // A report into a missing folder fails the run.
  EXPECT_EQ(run_svkit("eval --gt " + q(kTest16) + " --pred " + q(kTest16) + " -q --report " + q(dir / "no" / "r.json"))
                .exit_code,
            2);
}

TEST(EvalCli, ReadableSummary) {
  const auto r = run_svkit("eval --gt " + q(kTest16) + " --pred " + q(kTest16) + " --background-below 10");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  for (const char* s : {"ground-truth instances", "mean precision", "recognition rate", "under-segmentation"})
    EXPECT_NE(r.out.find(s), std::string::npos) << s;
}

TEST(EvalCli, Errors) {
  const test::TempDir dir;
  write_labels(dir / "short.txt", std::vector<std::int32_t>(10, 1));
  const auto mismatch = run_svkit("eval --gt " + q(kTest16) + " --pred " + q(dir / "short.txt"));
  EXPECT_EQ(mismatch.exit_code, 1);
  EXPECT_NE(mismatch.err.find("holds 10"), std::string::npos) << mismatch.err;

  const auto missing = run_svkit("eval --gt " + q(dir / "nope.txt") + " --pred " + q(dir / "short.txt"));
  EXPECT_EQ(missing.exit_code, 2);

  {
    std::ofstream bad(dir / "bad.labels");
    bad << "1\nx\n";
  }
  EXPECT_EQ(run_svkit("eval --gt " + q(dir / "bad.labels") + " --pred " + q(dir / "short.txt")).exit_code, 2);

  const auto threshold =
      run_svkit("eval --gt " + q(dir / "short.txt") + " --pred " + q(dir / "short.txt") + " --precision-threshold 2");
  EXPECT_EQ(threshold.exit_code, 1);

  // A cloud without a label field.
  const auto nolabel = run_svkit("eval --gt " + q(test::data_path("registration/bun0.pcd")) + " --pred " +
                                 q(dir / "short.txt"));
  EXPECT_EQ(nolabel.exit_code, 2);
  EXPECT_NE(nolabel.err.find("no label field"), std::string::npos) << nolabel.err;

  EXPECT_EQ(run_svkit("eval --gt " + q(dir / "short.txt")).exit_code, 1);  // --pred required
}

}  // namespace
// A synthetic frame meshed with --classes, its truth as SemanticKITTI ids in
// a .label file (road 40, everything else car 10, the first 100 points
// unlabeled 0): svkit eval's figures match a count made here.
TEST(EvalCli, GroundClassesAgainstSemanticKittiLabels) {
  const test::TempDir dir;
  ASSERT_EQ(run_svkit("synth lidar -o " + q(dir / "f.pcd") + " --labels " + q(dir / "truth.txt") + " --seed 3 -q")
                .exit_code,
            0);
  ASSERT_EQ(run_svkit("mesh " + q(dir / "f.pcd") + " -o " + q(dir / "m.ply") + " --classes " + q(dir / "c.txt") +
                      " -q")
                .exit_code,
            0);
  std::vector<std::int32_t> truth;
  {
    std::istringstream in(test::read_file(dir / "truth.txt"));
    std::string cls;
    int id = 0;
    while (in >> id >> cls) truth.push_back(truth.size() < 100 ? 0 : cls == "ground" ? 40 : 10);
  }
  {
    std::ofstream out(dir / "truth.label", std::ios::binary);
    for (const std::int32_t t : truth) {
      const std::uint32_t v = static_cast<std::uint32_t>(t) | (7u << 16);  // an instance id above the semantic one
      out.write(reinterpret_cast<const char*>(&v), 4);
    }
  }
  const auto r = run_svkit("eval --classes " + q(dir / "c.txt") + " --gt " + q(dir / "truth.label") + " --mapping " +
                           q(test::data_path("eval/semantic_kitti_classes.txt")) + " --cloud " + q(dir / "f.pcd") +
                           " --bands 2.5,15,30 --json");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const nlohmann::json j = nlohmann::json::parse(r.out);
  // The same count here.
  const PointCloud cloud = read_point_cloud(dir / "f.pcd");
  std::istringstream cin_(test::read_file(dir / "c.txt"));
  std::size_t tp = 0, fp = 0, fn = 0, scored = 0, ignored = 0;
  int c = 0;
  for (std::size_t i = 0; i < truth.size() && cin_ >> c; ++i) {
    const double d = cloud.positions[i].norm();
    if (!(d >= 2.5 && d < 30.0)) continue;
    if (truth[i] == 0) {
      ++ignored;
      continue;
    }
    ++scored;
    const bool obstacle = truth[i] == 10;
    tp += obstacle && c == 2;
    fp += !obstacle && c == 2;
    fn += obstacle && c != 2;
  }
  EXPECT_EQ(j["all"]["points"].get<std::size_t>(), scored);
  EXPECT_EQ(j["ignored"].get<std::size_t>(), ignored);
  EXPECT_EQ(j["all"]["obstacle"]["true_positives"].get<std::size_t>(), tp);
  EXPECT_EQ(j["all"]["obstacle"]["false_positives"].get<std::size_t>(), fp);
  EXPECT_EQ(j["all"]["obstacle"]["false_negatives"].get<std::size_t>(), fn);
  ASSERT_EQ(j["bands"].size(), 2u);
  EXPECT_EQ(j["bands"][0]["points"].get<std::size_t>() + j["bands"][1]["points"].get<std::size_t>(), scored);
  EXPECT_GT(j["all"]["obstacle"]["precision"].get<double>(), 0.95);
  EXPECT_GT(j["all"]["ground"]["iou"].get<double>(), 0.9);
  // Errors: no mapping; a class file of another length.
  EXPECT_EQ(run_svkit("eval --classes " + q(dir / "c.txt") + " --gt " + q(dir / "truth.label") + " --cloud " +
                      q(dir / "f.pcd"))
                .exit_code,
            1);
  {
    std::ofstream out(dir / "short.txt");
    out << "1\n2\n";
  }
  EXPECT_NE(run_svkit("eval --classes " + q(dir / "short.txt") + " --gt " + q(dir / "truth.label") + " --mapping " +
                      q(test::data_path("eval/semantic_kitti_classes.txt")) + " --cloud " + q(dir / "f.pcd"))
                .exit_code,
            0);
}

}  // namespace svkit
