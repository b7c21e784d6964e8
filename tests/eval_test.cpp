// score_segmentation on hand-made labelings with known answers (perfect,
// over- and under-segmentation, background, ties) and against a brute-force
// evaluation of the definitions on random labelings.
#include <cstdint>
#include <map>
#include <random>
#include <set>
#include <vector>

#include <gtest/gtest.h>

#include "svkit/error.h"
#include "svkit/eval.h"

namespace svkit {
namespace {

using Labels = std::vector<std::int32_t>;

// Ratios of small integers, computed the same way: exact up to rounding.
constexpr double kEps = 1e-12;

/// n copies of each value in `values`, in order.
Labels runs(std::initializer_list<std::pair<std::int32_t, int>> values) {
  Labels l;
  for (const auto& [v, n] : values) l.insert(l.end(), static_cast<std::size_t>(n), v);
  return l;
}

TEST(Eval, PerfectSegmentationScoresOne) {
  const Labels gt = runs({{0, 5}, {1, 10}, {2, 7}, {0, 3}, {3, 4}});
  const SegmentationScore s = score_segmentation(gt, gt);
  EXPECT_EQ(s.points, gt.size());
  EXPECT_EQ(s.gt_instances, 3u);
  EXPECT_EQ(s.pred_segments, 3u);
  ASSERT_EQ(s.instances.size(), 3u);
  for (const InstanceScore& i : s.instances) {
    EXPECT_EQ(i.pred_label, i.gt_label);
    EXPECT_EQ(i.true_positives, i.gt_points);
    EXPECT_DOUBLE_EQ(i.precision, 1.0);
    EXPECT_DOUBLE_EQ(i.recall, 1.0);
    EXPECT_DOUBLE_EQ(i.iou, 1.0);
  }
  EXPECT_DOUBLE_EQ(s.mean_precision, 1.0);
  EXPECT_DOUBLE_EQ(s.mean_recall, 1.0);
  EXPECT_DOUBLE_EQ(s.mean_iou, 1.0);
  EXPECT_DOUBLE_EQ(s.recognition_rate, 1.0);
  EXPECT_DOUBLE_EQ(s.recognition_rate_with_recall, 1.0);
  EXPECT_DOUBLE_EQ(s.undersegmentation_error, 0.0);
  EXPECT_DOUBLE_EQ(s.undersegmentation_error_min, 0.0);
}

TEST(Eval, RenumberedPredictionIsStillPerfect) {
  const Labels gt = runs({{1, 6}, {2, 6}, {3, 6}});
  const Labels pred = runs({{40, 6}, {7, 6}, {12, 6}});
  const SegmentationScore s = score_segmentation(gt, pred);
  ASSERT_EQ(s.instances.size(), 3u);
  EXPECT_EQ(s.instances[0].pred_label, 40);
  EXPECT_EQ(s.instances[1].pred_label, 7);
  EXPECT_EQ(s.instances[2].pred_label, 12);
  EXPECT_DOUBLE_EQ(s.recognition_rate_with_recall, 1.0);
}

TEST(Eval, OverSegmentationHasFullPrecisionButLowRecall) {
  // Each of two instances of 9 points split into three segments of 3: the
  // paper's rate calls this perfect, the stricter one rejects it.
  const Labels gt = runs({{0, 4}, {1, 9}, {2, 9}});
  const Labels pred = runs({{0, 4}, {1, 3}, {2, 3}, {3, 3}, {4, 3}, {5, 3}, {6, 3}});
  const SegmentationScore s = score_segmentation(gt, pred);
  EXPECT_EQ(s.pred_segments, 6u);
  for (const InstanceScore& i : s.instances) {
    EXPECT_DOUBLE_EQ(i.precision, 1.0);
    EXPECT_NEAR(i.recall, 1.0 / 3.0, kEps);
    EXPECT_NEAR(i.iou, 1.0 / 3.0, kEps);
  }
  EXPECT_EQ(s.instances[0].pred_label, 1);  // three-way tie: lowest label
  EXPECT_EQ(s.instances[1].pred_label, 4);
  EXPECT_DOUBLE_EQ(s.recognition_rate, 1.0);
  EXPECT_DOUBLE_EQ(s.recognition_rate_with_recall, 0.0);
  EXPECT_DOUBLE_EQ(s.undersegmentation_error, 0.0);  // no segment leaks
}

TEST(Eval, UnderSegmentationHasFullRecallButLowPrecision) {
  // Two instances of 10 and 30 points merged into one segment.
  const Labels gt = runs({{0, 5}, {1, 10}, {2, 30}});
  const Labels pred = runs({{0, 5}, {1, 40}});
  const SegmentationScore s = score_segmentation(gt, pred);
  ASSERT_EQ(s.instances.size(), 2u);
  EXPECT_NEAR(s.instances[0].precision, 10.0 / 40.0, kEps);
  EXPECT_NEAR(s.instances[1].precision, 30.0 / 40.0, kEps);
  EXPECT_DOUBLE_EQ(s.instances[0].recall, 1.0);
  EXPECT_DOUBLE_EQ(s.instances[1].recall, 1.0);
  EXPECT_NEAR(s.instances[1].iou, 30.0 / 40.0, kEps);
  EXPECT_DOUBLE_EQ(s.recognition_rate, 0.0);
  EXPECT_DOUBLE_EQ(s.recognition_rate_with_recall, 0.0);
  // Instance 1 leaks the 30 points of instance 2 and vice versa: 40 / 40.
  EXPECT_NEAR(s.undersegmentation_error, 1.0, kEps);
  // Corrected: min(10, 30) + min(30, 10) = 20 of 40.
  EXPECT_NEAR(s.undersegmentation_error_min, 0.5, kEps);
}

TEST(Eval, BackgroundInASegmentLowersPrecisionAndMissedPointsLowerRecall) {
  // Instance 1: 20 points, its segment takes 18 of them plus 2 table points
  // -> precision 18/20 = 0.9, recall 0.9. Instance 2: never predicted.
  const Labels gt = runs({{0, 2}, {0, 10}, {1, 18}, {1, 2}, {2, 6}});
  const Labels pred = runs({{5, 2}, {0, 10}, {5, 18}, {0, 2}, {0, 6}});
  const SegmentationScore s = score_segmentation(gt, pred);
  ASSERT_EQ(s.instances.size(), 2u);
  const InstanceScore& a = s.instances[0];
  EXPECT_EQ(a.pred_label, 5);
  EXPECT_EQ(a.pred_points, 20u);
  EXPECT_NEAR(a.precision, 0.9, kEps);
  EXPECT_NEAR(a.recall, 0.9, kEps);
  EXPECT_NEAR(a.iou, 18.0 / 22.0, kEps);
  const InstanceScore& b = s.instances[1];
  EXPECT_EQ(b.pred_label, 0);
  EXPECT_EQ(b.true_positives, 0u);
  EXPECT_DOUBLE_EQ(b.precision, 0.0);
  EXPECT_DOUBLE_EQ(b.recall, 0.0);
  EXPECT_NEAR(s.mean_precision, 0.45, kEps);
  // The 2 background points of segment 5 leak out of instance 1: 2 / 26.
  EXPECT_NEAR(s.undersegmentation_error, 2.0 / 26.0, kEps);
}

TEST(Eval, NegativePredictionsAreBackground) {
  const Labels gt = runs({{1, 4}, {2, 4}});
  const Labels pred = runs({{-1, 4}, {2, 4}});
  const SegmentationScore s = score_segmentation(gt, pred);
  EXPECT_EQ(s.pred_segments, 1u);
  EXPECT_EQ(s.instances[0].pred_label, 0);
  EXPECT_DOUBLE_EQ(s.instances[1].precision, 1.0);
  EXPECT_DOUBLE_EQ(s.recognition_rate, 0.5);
}

TEST(Eval, BackgroundBelowMakesMosdTableLabelsBackground) {
  // mOSD: 0 NaN, 1-9 table, 10 k + j part j of object k, each value an instance.
  const Labels gt = runs({{0, 3}, {1, 10}, {2, 5}, {20, 8}, {21, 4}, {30, 6}});
  const Labels pred = runs({{0, 3}, {0, 15}, {1, 8}, {2, 4}, {3, 6}});
  SegmentationScoreParams p;
  p.background_below = 10;
  const SegmentationScore s = score_segmentation(gt, pred, p);
  ASSERT_EQ(s.gt_instances, 3u);
  EXPECT_EQ(s.instances[0].gt_label, 20);
  EXPECT_EQ(s.instances[1].gt_label, 21);
  EXPECT_EQ(s.instances[2].gt_label, 30);
  EXPECT_DOUBLE_EQ(s.recognition_rate_with_recall, 1.0);
  // With the default (labels >= 1 are instances) the table is an instance
  // nobody predicted.
  const SegmentationScore d = score_segmentation(gt, pred);
  EXPECT_EQ(d.gt_instances, 5u);
  EXPECT_NEAR(d.recognition_rate, 3.0 / 5.0, kEps);
}

TEST(Eval, TiesGoToTheLowestLabel) {
  const Labels gt = runs({{1, 8}});
  const Labels pred = runs({{9, 4}, {3, 4}});
  const SegmentationScore s = score_segmentation(gt, pred);
  EXPECT_EQ(s.instances[0].pred_label, 3);
  EXPECT_EQ(s.instances[0].true_positives, 4u);
  EXPECT_DOUBLE_EQ(s.instances[0].recall, 0.5);
  // recall 0.5 is not > 0.5
  EXPECT_DOUBLE_EQ(s.recognition_rate, 1.0);
  EXPECT_DOUBLE_EQ(s.recognition_rate_with_recall, 0.0);
}

TEST(Eval, ThresholdsAreStrict) {
  // precision exactly 0.95 is not recognised.
  Labels gt = runs({{1, 19}, {0, 1}});
  Labels pred = runs({{1, 20}});
  EXPECT_DOUBLE_EQ(score_segmentation(gt, pred).recognition_rate, 0.0);
  SegmentationScoreParams p;
  p.precision_threshold = 0.9;
  EXPECT_DOUBLE_EQ(score_segmentation(gt, pred, p).recognition_rate, 1.0);
}

TEST(Eval, MismatchedLengthsThrow) {
  const Labels gt = runs({{1, 5}});
  const Labels pred = runs({{1, 4}});
  EXPECT_THROW((void)score_segmentation(gt, pred), InvalidArgument);
}

TEST(Eval, BadParametersThrow) {
  const Labels l = runs({{1, 3}});
  for (double t : {0.0, -0.1, 1.5}) {
    SegmentationScoreParams p;
    p.precision_threshold = t;
    EXPECT_THROW((void)score_segmentation(l, l, p), InvalidArgument) << t;
  }
  for (double t : {-0.1, 1.0}) {
    SegmentationScoreParams p;
    p.recall_threshold = t;
    EXPECT_THROW((void)score_segmentation(l, l, p), InvalidArgument) << t;
  }
}

TEST(Eval, EmptyAndBackgroundOnlyInputsScoreZero) {
  const SegmentationScore e = score_segmentation(Labels{}, Labels{});
  EXPECT_EQ(e.points, 0u);
  EXPECT_TRUE(e.instances.empty());
  EXPECT_DOUBLE_EQ(e.recognition_rate, 0.0);
  const Labels bg = runs({{0, 5}});
  const SegmentationScore b = score_segmentation(bg, runs({{1, 5}}));
  EXPECT_EQ(b.gt_instances, 0u);
  EXPECT_EQ(b.pred_segments, 1u);
  EXPECT_DOUBLE_EQ(b.undersegmentation_error, 0.0);
}

// The definitions of eval.h evaluated literally, O(N x instances x segments).
SegmentationScore brute_force(const Labels& gt, const Labels& pred, std::int32_t background_below) {
  std::set<std::int32_t> gts, preds;
  for (auto g : gt)
    if (g >= background_below) gts.insert(g);
  for (auto p : pred)
    if (p >= 1) preds.insert(p);
  SegmentationScore s;
  s.points = gt.size();
  s.gt_instances = gts.size();
  s.pred_segments = preds.size();
  double leak = 0, leak_min = 0, fg = 0;
  for (auto g : gts) {
    InstanceScore inst;
    inst.gt_label = g;
    for (auto v : gt) inst.gt_points += v == g;
    fg += static_cast<double>(inst.gt_points);
    for (auto p : preds) {
      std::size_t tp = 0, size = 0;
      for (std::size_t i = 0; i < gt.size(); ++i) {
        size += pred[i] == p;
        tp += pred[i] == p && gt[i] == g;
      }
      if (tp > 0) {
        leak += static_cast<double>(size - tp);
        leak_min += static_cast<double>(std::min(tp, size - tp));
      }
      if (tp > inst.true_positives) {  // ascending p: ties keep the lowest
        inst.true_positives = tp;
        inst.pred_label = p;
        inst.pred_points = size;
      }
    }
    if (inst.pred_label) {
      inst.precision = double(inst.true_positives) / double(inst.pred_points);
      inst.recall = double(inst.true_positives) / double(inst.gt_points);
      inst.iou = double(inst.true_positives) / double(inst.gt_points + inst.pred_points - inst.true_positives);
    }
    s.instances.push_back(inst);
    s.mean_precision += inst.precision / double(gts.size());
    s.mean_recall += inst.recall / double(gts.size());
    s.recognition_rate += (inst.precision > 0.95) / double(gts.size());
    s.recognition_rate_with_recall += (inst.precision > 0.95 && inst.recall > 0.5) / double(gts.size());
  }
  if (fg > 0) {
    s.undersegmentation_error = leak / fg;
    s.undersegmentation_error_min = leak_min / fg;
  }
  return s;
}

TEST(Eval, MatchesBruteForceOnRandomLabelings) {
  std::mt19937_64 rng(7);
  for (int trial = 0; trial < 40; ++trial) {
    const std::size_t n = 50 + rng() % 300;
    const int n_gt = 1 + static_cast<int>(rng() % 8), n_pred = 1 + static_cast<int>(rng() % 10);
    Labels gt(n), pred(n);
    for (std::size_t i = 0; i < n; ++i) {
      gt[i] = static_cast<std::int32_t>(rng() % static_cast<unsigned>(n_gt + 1));  // 0 = background
      // Mostly follow the ground truth so precisions near 0.95 occur.
      pred[i] = rng() % 10 < 8 ? gt[i] * 3 : static_cast<std::int32_t>(rng() % static_cast<unsigned>(n_pred + 2)) - 1;
    }
    const std::int32_t bb = 1 + static_cast<std::int32_t>(trial % 2);
    SegmentationScoreParams p;
    p.background_below = bb;
    const SegmentationScore s = score_segmentation(gt, pred, p);
    const SegmentationScore b = brute_force(gt, pred, bb);
    ASSERT_EQ(s.gt_instances, b.gt_instances);
    ASSERT_EQ(s.pred_segments, b.pred_segments);
    ASSERT_EQ(s.instances.size(), b.instances.size());
    for (std::size_t k = 0; k < s.instances.size(); ++k) {
      EXPECT_EQ(s.instances[k].gt_label, b.instances[k].gt_label);
      EXPECT_EQ(s.instances[k].pred_label, b.instances[k].pred_label);
      EXPECT_EQ(s.instances[k].true_positives, b.instances[k].true_positives);
      EXPECT_EQ(s.instances[k].pred_points, b.instances[k].pred_points);
      EXPECT_NEAR(s.instances[k].iou, b.instances[k].iou, kEps);
    }
    EXPECT_NEAR(s.mean_precision, b.mean_precision, 1e-9);
    EXPECT_NEAR(s.mean_recall, b.mean_recall, 1e-9);
    EXPECT_NEAR(s.recognition_rate, b.recognition_rate, 1e-9);
    EXPECT_NEAR(s.recognition_rate_with_recall, b.recognition_rate_with_recall, 1e-9);
    EXPECT_NEAR(s.undersegmentation_error, b.undersegmentation_error, 1e-9);
    EXPECT_NEAR(s.undersegmentation_error_min, b.undersegmentation_error_min, 1e-9);
  }
}

}  // namespace
TEST(GroundClasses, MappingParsesCommentsAndRejectsBadLines) {
  const ClassMapping m = parse_class_mapping("# comment\n40 ground  # road\n\n10 obstacle\n0 ignore\n");
  EXPECT_EQ(m.class_of(40), kClassGround);
  EXPECT_EQ(m.class_of(10), kClassObstacle);
  EXPECT_EQ(m.class_of(0), kClassUnknown);
  EXPECT_EQ(m.class_of(7), kClassUnknown) << "not listed: ignored";
  EXPECT_THROW((void)parse_class_mapping("40 road\n"), FormatError);
  EXPECT_THROW((void)parse_class_mapping("40\n"), FormatError);
  EXPECT_THROW((void)parse_class_mapping("40 ground extra\n"), FormatError);
  EXPECT_THROW((void)parse_class_mapping("ground 40\n"), FormatError);
  EXPECT_THROW((void)parse_class_mapping("40 ground\n40 ignore\n"), FormatError) << "repeated id";
}

TEST(GroundClasses, FiguresPerBandCountedByHand) {
  const ClassMapping m = parse_class_mapping("1 ground\n2 obstacle\n3 ignore\n");
  // Truth, prediction, range: band [0, 10): G->G, G->O, O->O, O->unknown;
  // band [10, 20): O->G, G->G, ignored; out of range: one.
  const std::vector<std::int32_t> truth = {1, 1, 2, 2, 2, 1, 3, 1};
  const std::vector<std::uint8_t> pred = {1, 2, 2, 0, 1, 1, 2, 1};
  const std::vector<double> range = {1, 2, 3, 4, 11, 12, 13, 25};
  const std::vector<double> edges = {0, 10, 20};
  const GroundClassScore s = score_ground_classes(pred, truth, m, range, edges);
  ASSERT_EQ(s.bands.size(), 2u);
  EXPECT_EQ(s.ignored, 1u);
  EXPECT_EQ(s.out_of_range, 1u);
  const ClassBandScore& a = s.bands[0];
  EXPECT_EQ(a.points, 4u);
  EXPECT_EQ(a.unknown, 1u);
  EXPECT_EQ(a.ground.true_positives, 1u);
  EXPECT_EQ(a.ground.false_negatives, 1u);
  EXPECT_EQ(a.ground.false_positives, 0u);
  EXPECT_EQ(a.obstacle.true_positives, 1u);
  EXPECT_EQ(a.obstacle.false_positives, 1u);
  EXPECT_EQ(a.obstacle.false_negatives, 1u) << "unknown is a miss of its class";
  EXPECT_DOUBLE_EQ(a.obstacle.precision(), 0.5);
  EXPECT_DOUBLE_EQ(a.obstacle.recall(), 0.5);
  EXPECT_DOUBLE_EQ(a.obstacle.iou(), 1.0 / 3.0);
  const ClassBandScore& b = s.bands[1];
  EXPECT_EQ(b.points, 2u);
  EXPECT_DOUBLE_EQ(b.ground.precision(), 0.5);
  EXPECT_DOUBLE_EQ(b.ground.recall(), 1.0);
  EXPECT_EQ(s.all.points, 6u);
  EXPECT_EQ(s.all.ground.true_positives, 2u);
  EXPECT_THROW((void)score_ground_classes(pred, truth, m, range, std::vector<double>{10, 0}), InvalidArgument);
  EXPECT_THROW((void)score_ground_classes(pred, truth, m, std::vector<double>{1}, edges), InvalidArgument);
  std::vector<std::uint8_t> bad = pred;
  bad[0] = 3;
  EXPECT_THROW((void)score_ground_classes(bad, truth, m, range, edges), InvalidArgument);
}

}  // namespace svkit
