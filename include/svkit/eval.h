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
#include <string_view>
#include <utility>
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

// --------------------------------------------------------------------------
// Ground / obstacle classes (svkit mesh --classes) against labelled scans.

/// Class codes as `svkit mesh --classes` writes them (GroundClass of ground.h).
inline constexpr std::uint8_t kClassUnknown = 0, kClassGround = 1, kClassObstacle = 2;

/// Ground-truth label id -> kClassGround, kClassObstacle, or ignored (ids not
/// listed are ignored too).
struct ClassMapping {
  std::vector<std::pair<std::int32_t, std::uint8_t>> ids;  ///< ascending id, class kClassGround / kClassObstacle
  std::vector<std::int32_t> ignored;                      ///< ascending
  /// kClassGround, kClassObstacle, or kClassUnknown for an ignored id.
  [[nodiscard]] std::uint8_t class_of(std::int32_t id) const;
};

/// Parses a mapping text: one `ID CLASS` pair per line, CLASS one of ground,
/// obstacle, ignore; `#` starts a comment; blank lines are skipped. Throws
/// FormatError naming the line for anything else or a repeated id.
[[nodiscard]] ClassMapping parse_class_mapping(std::string_view text);

/// Precision, recall and IoU of one class over a set of points.
struct ClassFigures {
  std::size_t true_positives = 0, false_positives = 0, false_negatives = 0;
  [[nodiscard]] double precision() const;  ///< 0 without predictions
  [[nodiscard]] double recall() const;     ///< 0 without truth
  [[nodiscard]] double iou() const;
};

struct ClassBandScore {
  double range_min = 0.0, range_max = 0.0;  ///< [range_min, range_max) from the sensor [m]
  std::size_t points = 0;                   ///< scored: truth ground or obstacle
  std::size_t unknown = 0;                  ///< of them predicted unknown (a miss for their class)
  ClassFigures ground, obstacle;
};

struct GroundClassScore {
  std::vector<ClassBandScore> bands;  ///< one per band
  ClassBandScore all;                 ///< over [first edge, last edge)
  std::size_t ignored = 0;            ///< points whose truth id is ignored (in range)
  std::size_t out_of_range = 0;
};

/// Scores per-point predicted classes (kClass*) against per-point truth ids
/// mapped by `mapping`, in the bands between consecutive `band_edges`
/// (ascending, >= 2 values) of `range` (one distance from the sensor per
/// point). A point predicted unknown is a false negative of its true class
/// and no false positive. Throws InvalidArgument when the lengths differ, the
/// edges are not ascending or a predicted class is not 0, 1 or 2.
[[nodiscard]] GroundClassScore score_ground_classes(std::span<const std::uint8_t> predicted,
                                                    std::span<const std::int32_t> truth,
                                                    const ClassMapping& mapping, std::span<const double> range,
                                                    std::span<const double> band_edges);

}  // namespace svkit
