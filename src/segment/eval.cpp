// Segmentation scores (S2 Eq. 21-23 plus recall, IoU and under-segmentation
// error): one pass counts ground-truth sizes, segment sizes and the overlap of
// every (instance, segment) pair in hash maps, which are then sorted, so the
// result does not depend on hash order. See include/svkit/eval.h.
#include "svkit/eval.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <sstream>
#include <string>
#include <unordered_map>
#include <utility>

#include "core/json_internal.h"
#include "svkit/error.h"

namespace svkit {
namespace {

std::uint64_t pair_key(std::int32_t gt, std::int32_t pred) {
  return (static_cast<std::uint64_t>(static_cast<std::uint32_t>(gt)) << 32) | static_cast<std::uint32_t>(pred);
}

template <class Map>
std::vector<std::pair<typename Map::key_type, std::size_t>> sorted(const Map& m) {
  std::vector<std::pair<typename Map::key_type, std::size_t>> v(m.begin(), m.end());
  std::sort(v.begin(), v.end());
  return v;
}

}  // namespace

void SegmentationScoreParams::validate() const {
  if (!(precision_threshold > 0.0 && precision_threshold <= 1.0))
    throw InvalidArgument("precision threshold must be in (0, 1], got " + std::to_string(precision_threshold));
  if (!(recall_threshold >= 0.0 && recall_threshold < 1.0))
    throw InvalidArgument("recall threshold must be in [0, 1), got " + std::to_string(recall_threshold));
}

std::string SegmentationScoreParams::to_json() const {
  return detail::json_text({
      {"background_below", background_below}, {"precision_threshold", precision_threshold},
      {"recall_threshold", recall_threshold}});
}

SegmentationScore score_segmentation(std::span<const std::int32_t> ground_truth, std::span<const std::int32_t> predicted,
                                     const SegmentationScoreParams& params) {
  params.validate();
  if (ground_truth.size() != predicted.size())
    throw InvalidArgument("ground truth has " + std::to_string(ground_truth.size()) + " labels but the prediction has " +
                          std::to_string(predicted.size()) + "; both must hold one label per point, in the same order");

  std::unordered_map<std::int32_t, std::size_t> gt_size, pred_size;
  std::unordered_map<std::uint64_t, std::size_t> overlap;  // (gt, pred) foreground pairs
  std::size_t foreground = 0;
  for (std::size_t i = 0; i < ground_truth.size(); ++i) {
    const std::int32_t g = ground_truth[i], p = predicted[i];
    const bool g_fg = g >= params.background_below, p_fg = p >= 1;
    if (g_fg) {
      ++gt_size[g];
      ++foreground;
    }
    if (p_fg) ++pred_size[p];
    if (g_fg && p_fg) ++overlap[pair_key(g, p)];
  }

  SegmentationScore s;
  s.points = ground_truth.size();
  s.gt_instances = gt_size.size();
  s.pred_segments = pred_size.size();

  // Pairs sorted by (gt, pred): each instance's segments are one run, in
  // ascending segment label, so the first maximum is the lowest label.
  std::vector<std::pair<std::uint64_t, std::size_t>> pairs(overlap.begin(), overlap.end());
  std::sort(pairs.begin(), pairs.end(), [](const auto& a, const auto& b) {
    const auto ga = static_cast<std::int32_t>(a.first >> 32), gb = static_cast<std::int32_t>(b.first >> 32);
    const auto pa = static_cast<std::int32_t>(a.first & 0xffffffffu), pb = static_cast<std::int32_t>(b.first & 0xffffffffu);
    return ga != gb ? ga < gb : pa < pb;
  });

  double leak = 0.0, leak_min = 0.0;
  std::size_t k = 0;
  for (const auto& [g, g_points] : sorted(gt_size)) {
    InstanceScore inst;
    inst.gt_label = g;
    inst.gt_points = g_points;
    for (; k < pairs.size() && static_cast<std::int32_t>(pairs[k].first >> 32) == g; ++k) {
      const auto p = static_cast<std::int32_t>(pairs[k].first & 0xffffffffu);
      const std::size_t tp = pairs[k].second, seg = pred_size.at(p);
      if (tp > inst.true_positives) {
        inst.true_positives = tp;
        inst.pred_label = p;
        inst.pred_points = seg;
      }
      leak += static_cast<double>(seg - tp);
      leak_min += static_cast<double>(std::min(tp, seg - tp));
    }
    if (inst.pred_label != 0) {
      inst.precision = static_cast<double>(inst.true_positives) / static_cast<double>(inst.pred_points);
      inst.recall = static_cast<double>(inst.true_positives) / static_cast<double>(inst.gt_points);
      inst.iou = static_cast<double>(inst.true_positives) /
                 static_cast<double>(inst.gt_points + inst.pred_points - inst.true_positives);
    }
    s.instances.push_back(inst);
  }

  if (!s.instances.empty()) {
    std::size_t recognised = 0, recognised_strict = 0;
    for (const InstanceScore& inst : s.instances) {
      s.mean_precision += inst.precision;
      s.mean_recall += inst.recall;
      s.mean_iou += inst.iou;
      const bool ok = inst.precision > params.precision_threshold;
      recognised += ok;
      recognised_strict += ok && inst.recall > params.recall_threshold;
    }
    const auto n = static_cast<double>(s.instances.size());
    s.mean_precision /= n;
    s.mean_recall /= n;
    s.mean_iou /= n;
    s.recognition_rate = static_cast<double>(recognised) / n;
    s.recognition_rate_with_recall = static_cast<double>(recognised_strict) / n;
    s.undersegmentation_error = leak / static_cast<double>(foreground);
    s.undersegmentation_error_min = leak_min / static_cast<double>(foreground);
  }
  return s;
}

std::uint8_t ClassMapping::class_of(std::int32_t id) const {
  const auto it = std::lower_bound(ids.begin(), ids.end(), id,
                                   [](const std::pair<std::int32_t, std::uint8_t>& e, std::int32_t v) { return e.first < v; });
  return it != ids.end() && it->first == id ? it->second : kClassUnknown;
}

ClassMapping parse_class_mapping(std::string_view text) {
  ClassMapping m;
  std::istringstream in{std::string(text)};
  std::string line;
  for (std::size_t n = 1; std::getline(in, line); ++n) {
    if (const auto hash = line.find('#'); hash != std::string::npos) line.resize(hash);
    std::istringstream fields(line);
    long long id = 0;
    std::string cls, extra;
    if (!(fields >> id)) {
      if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
      throw FormatError("class mapping line " + std::to_string(n) + ": expected 'ID CLASS', got '" + line + "'");
    }
    if (!(fields >> cls) || (fields >> extra) || id < INT32_MIN || id > INT32_MAX)
      throw FormatError("class mapping line " + std::to_string(n) + ": expected 'ID CLASS', got '" + line + "'");
    const auto i32 = static_cast<std::int32_t>(id);
    if (cls == "ground" || cls == "obstacle")
      m.ids.emplace_back(i32, cls == "ground" ? kClassGround : kClassObstacle);
    else if (cls == "ignore")
      m.ignored.push_back(i32);
    else
      throw FormatError("class mapping line " + std::to_string(n) + ": class '" + cls +
                        "' is not ground, obstacle or ignore");
  }
  std::sort(m.ids.begin(), m.ids.end());
  std::sort(m.ignored.begin(), m.ignored.end());
  std::vector<std::int32_t> all;
  for (const auto& [id, c] : m.ids) all.push_back(id);
  all.insert(all.end(), m.ignored.begin(), m.ignored.end());
  std::sort(all.begin(), all.end());
  if (const auto d = std::adjacent_find(all.begin(), all.end()); d != all.end())
    throw FormatError("class mapping: id " + std::to_string(*d) + " is listed twice");
  return m;
}

double ClassFigures::precision() const {
  const std::size_t d = true_positives + false_positives;
  return d ? double(true_positives) / double(d) : 0.0;
}
double ClassFigures::recall() const {
  const std::size_t d = true_positives + false_negatives;
  return d ? double(true_positives) / double(d) : 0.0;
}
double ClassFigures::iou() const {
  const std::size_t d = true_positives + false_positives + false_negatives;
  return d ? double(true_positives) / double(d) : 0.0;
}

namespace {

void add_point(ClassBandScore& b, std::uint8_t truth, std::uint8_t pred) {
  ++b.points;
  if (pred == kClassUnknown) ++b.unknown;
  for (const std::uint8_t c : {kClassGround, kClassObstacle}) {
    ClassFigures& f = c == kClassGround ? b.ground : b.obstacle;
    if (truth == c && pred == c) ++f.true_positives;
    else if (truth == c) ++f.false_negatives;
    else if (pred == c) ++f.false_positives;
  }
}

}  // namespace

GroundClassScore score_ground_classes(std::span<const std::uint8_t> predicted, std::span<const std::int32_t> truth,
                                      const ClassMapping& mapping, std::span<const double> range,
                                      std::span<const double> band_edges) {
  if (predicted.size() != truth.size() || range.size() != truth.size())
    throw InvalidArgument("score_ground_classes: " + std::to_string(predicted.size()) + " predicted classes, " +
                          std::to_string(truth.size()) + " truth labels and " + std::to_string(range.size()) +
                          " ranges; one each per point");
  if (band_edges.size() < 2 || !std::is_sorted(band_edges.begin(), band_edges.end()) ||
      std::adjacent_find(band_edges.begin(), band_edges.end()) != band_edges.end())
    throw InvalidArgument("score_ground_classes: the band edges must be at least two ascending values");
  GroundClassScore out;
  for (std::size_t b = 0; b + 1 < band_edges.size(); ++b) {
    out.bands.emplace_back();
    out.bands.back().range_min = band_edges[b];
    out.bands.back().range_max = band_edges[b + 1];
  }
  out.all.range_min = band_edges.front();
  out.all.range_max = band_edges.back();
  for (std::size_t i = 0; i < truth.size(); ++i) {
    const std::uint8_t pred = predicted[i];
    if (pred > kClassObstacle)
      throw InvalidArgument("score_ground_classes: predicted class " + std::to_string(pred) + " at point " +
                            std::to_string(i) + " (0 unknown, 1 ground, 2 obstacle)");
    const double r = range[i];
    if (!(r >= band_edges.front() && r < band_edges.back())) {
      ++out.out_of_range;
      continue;
    }
    const std::uint8_t t = mapping.class_of(truth[i]);
    if (t == kClassUnknown) {
      ++out.ignored;
      continue;
    }
    const auto band = static_cast<std::size_t>(std::upper_bound(band_edges.begin(), band_edges.end(), r) -
                                               band_edges.begin()) - 1;
    add_point(out.bands[band], t, pred);
    add_point(out.all, t, pred);
  }
  return out;
}

}  // namespace svkit
