#pragma once
/// \file eval.h
/// Scores a per-point instance segmentation against per-point ground truth
/// (S2 Eq. 21-23, plus recall, IoU and under-segmentation error), as
/// `svkit eval` reports it.
///
/// Conventions
/// - Both inputs hold one integer label per point, same length, same order
///   (normally the file order of the scene, invalid points included).
/// - Ground truth: labels < `background_below` are background; every other
///   label value is one instance. Prediction: label 0 (and any negative
///   label) is background, every label >= 1 is one segment.
/// - For each ground-truth instance G_i the predicted segment S_i with the
///   largest overlap TP_i (lowest label on ties; none when no point of G_i is
///   predicted as foreground) gives precision TP_i / |S_i| (|S_i| counts all
///   points of the segment, background ones included) and recall
///   TP_i / |G_i|.
/// - Recognition rate (S2): share of instances with precision > 0.95. The
///   stricter rate adds recall > 0.5 (the paper's alone rewards
///   over-segmentation).
/// - Under-segmentation error: see SegmentationScore. Background points of a
///   segment count as leakage too.
/// - With no ground-truth instance every mean, rate and error is 0.
/// - Deterministic (no hash order reaches the result), O(N + P log P) for P
///   overlapping (instance, segment) pairs.
#include <cstddef>
#include <cstdint>
#include <span>
#include <string>
#include <vector>

namespace svkit {

struct SegmentationScoreParams {
  std::int32_t background_below = 1;  ///< GT labels < this are background (mOSD: 10)
  double precision_threshold = 0.95;  ///< recognised when precision > this, in (0, 1]
  double recall_threshold = 0.5;      ///< and (stricter rate) recall > this, in [0, 1)
  void validate() const;              ///< throws svkit::InvalidArgument
  /// Every field as a JSON object (field name -> value; nested params as
  /// objects, enums by name, vectors as arrays), as the reports print it.
  [[nodiscard]] std::string to_json() const;
};

struct InstanceScore {
  std::int32_t gt_label = 0;       ///< the ground-truth label value
  std::size_t gt_points = 0;       ///< |G_i|
  std::int32_t pred_label = 0;     ///< best-overlap predicted segment, 0 = none
  std::size_t pred_points = 0;     ///< |S_i|
  std::size_t true_positives = 0;  ///< |G_i ∩ S_i|
  double precision = 0.0;          ///< TP / |S_i|, 0 when none
  double recall = 0.0;             ///< TP / |G_i|
  double iou = 0.0;                ///< TP / |G_i ∪ S_i|
};

struct SegmentationScore {
  std::vector<InstanceScore> instances;  ///< by ascending gt_label
  std::size_t points = 0;                ///< labels scored
  std::size_t gt_instances = 0;
  std::size_t pred_segments = 0;         ///< distinct predicted labels >= 1
  double mean_precision = 0.0;           ///< mean of precision over instances (S2 Eq. 22)
  double mean_recall = 0.0;
  double mean_iou = 0.0;
  double recognition_rate = 0.0;             ///< S2 Eq. 23: share with precision > threshold
  double recognition_rate_with_recall = 0.0; ///< and recall > recall_threshold
  /// Under-segmentation error: for each GT instance, the points of the
  /// predicted segments overlapping it that lie outside it, summed and
  /// divided by the foreground GT points (0 = no leakage).
  double undersegmentation_error = 0.0;
  /// The corrected variant (Neubert & Protzel 2012): each overlapping
  /// segment S adds min(|S ∩ G_i|, |S \ G_i|) instead of |S \ G_i|, so a
  /// segment that grazes an instance with a few points is not charged in full.
  double undersegmentation_error_min = 0.0;
};

/// Throws InvalidArgument when the lengths differ.
[[nodiscard]] SegmentationScore score_segmentation(std::span<const std::int32_t> ground_truth,
                                                   std::span<const std::int32_t> predicted,
                                                   const SegmentationScoreParams& params = {});

}  // namespace svkit
