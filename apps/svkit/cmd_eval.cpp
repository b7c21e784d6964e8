// svkit eval --gt GT --pred PRED: scores a per-point instance segmentation
// against ground truth (precision, recall, recognition rates, IoU,
// under-segmentation error). GT and PRED are label files (one integer per
// line, file order) or point-cloud files with a label field. The library side
// is svkit/eval.h.
#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <limits>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include "cli_common.h"
#include "commands.h"
#include "svkit/error.h"
#include "svkit/eval.h"
#include "svkit/io.h"
#include "svkit/point_cloud.h"

namespace svkit::cli {
namespace {

namespace fs = std::filesystem;

struct EvalOptions {
  CommonOptions common;
  std::string gt;
  std::string pred;
  // Ground / obstacle classes: --classes instead of --pred.
  std::string classes;
  std::string mapping;
  std::string cloud;
  ViewpointOption sensor;
  std::vector<double> bands = {2.5, 10.0, 20.0, 30.0};
  std::string gt_field = "label";
  std::string pred_field = "label";
  bool json = false;
  std::string report;  // the --json object written to a file, whatever -q says
  SegmentationScoreParams params;
};

/// Point-cloud formats that can carry a per-point label.
bool is_cloud_path(const fs::path& path) {
  FileFormat f = FileFormat::Auto;
  try {
    f = format_from_path(path);
  } catch (const InvalidArgument&) {
    return false;  // unknown extension: a label file
  }
  return f == FileFormat::Ply || f == FileFormat::Pcd || f == FileFormat::Xyz;
}

std::string join(const std::vector<std::string>& names) {
  std::string s;
  for (const auto& n : names) {
    if (!s.empty()) s += ' ';
    s += n;
  }
  return s;
}

/// The labels of `path` in file order. Label files (.txt, .labels, any
/// extension that is not a point-cloud format) hold one integer per line; a
/// .txt file whose lines are not single integers is read as an XYZ cloud.
/// Points missing from a cloud (NaN) get `missing`.
std::vector<std::int32_t> load_labels(const std::string& path, const std::string& field, std::int32_t missing,
                                      const char* what) {
  if (!fs::exists(path)) throw IoError(std::string(what) + " file '" + path + "' does not exist");
  const fs::path p(path);
  const std::string ext = p.extension().string();
  if (!is_cloud_path(p) || ext == ".txt") {
    try {
      return read_labels(p);
    } catch (const FormatError&) {
      if (ext != ".txt") throw;  // .txt may still be an XYZ cloud with a label column
    }
  }
  FileInfo info;
  const PointCloud cloud = read_point_cloud(p, {}, &info);
  if (field == "label") {
    if (!cloud.has_labels())
      throw FormatError(std::string(what) + " file '" + path + "' has no label field (fields: " + join(info.fields) +
                        ")");
    return to_file_order<std::int32_t>(cloud, cloud.labels, missing);
  }
  if (field == "ring") {
    if (!cloud.has_ring()) throw FormatError(std::string(what) + " file '" + path + "' has no ring field");
    std::vector<std::int32_t> v(cloud.ring.begin(), cloud.ring.end());
    return to_file_order<std::int32_t>(cloud, v, missing);
  }
  throw InvalidArgument("label field '" + field + "' is not supported (use 'label', which also reads PLY " +
                        "'scalar_label', or 'ring')");
}

/// The whole file as bytes; IoError when it cannot be read.
std::string read_file_bytes(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw IoError("cannot open '" + path.string() + "'");
  std::ostringstream buf;
  buf << in.rdbuf();
  if (in.bad()) throw IoError("cannot read '" + path.string() + "'");
  return buf.str();
}

/// SemanticKITTI .label files: one little-endian uint32 per point, the
/// semantic id in its lower 16 bits (the upper 16 are the instance).
std::vector<std::int32_t> read_semantic_kitti_labels(const fs::path& path) {
  const std::string bytes = read_file_bytes(path);
  if (bytes.size() % 4 != 0)
    throw FormatError("'" + path.string() + "': " + std::to_string(bytes.size()) +
                      " bytes is no whole number of uint32 labels");
  std::vector<std::int32_t> out(bytes.size() / 4);
  for (std::size_t i = 0; i < out.size(); ++i) {
    const auto* b = reinterpret_cast<const unsigned char*>(bytes.data() + 4 * i);
    out[i] = static_cast<std::int32_t>(b[0] | (b[1] << 8));
  }
  return out;
}

std::string fmt(double v, int digits = 4) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*f", digits, v);
  return buf;
}

// Writes the result object to --report (whatever -q says) and prints it with
// --json; true when the text summary is not wanted.
bool emit_json(const EvalOptions& o, const nlohmann::ordered_json& j) {
  if (!o.report.empty()) {
    OutputSet outputs;
    write_json(outputs.stage(o.report), j);
    outputs.commit();
  }
  if (o.json) std::cout << j.dump(2) << "\n";
  return o.json;
}

void print_band(const ClassBandScore& b) {
  std::printf("  %5.1f-%5.1f m %9zu %9zu   %.4f %.4f %.4f   %.4f %.4f %.4f\n", b.range_min, b.range_max, b.points,
              b.unknown, b.ground.precision(), b.ground.recall(), b.ground.iou(), b.obstacle.precision(),
              b.obstacle.recall(), b.obstacle.iou());
}

nlohmann::ordered_json band_json(const ClassBandScore& b) {
  const auto figures = [](const ClassFigures& f) {
    return nlohmann::ordered_json{{"true_positives", f.true_positives}, {"false_positives", f.false_positives},
                                  {"false_negatives", f.false_negatives}, {"precision", f.precision()},
                                  {"recall", f.recall()}, {"iou", f.iou()}};
  };
  return {{"range_min", b.range_min}, {"range_max", b.range_max}, {"points", b.points}, {"unknown", b.unknown},
          {"ground", figures(b.ground)}, {"obstacle", figures(b.obstacle)}};
}

// svkit eval --classes C --gt LABELS --mapping M --cloud F: ground and
// obstacle per range band.
void run_class_eval(const EvalOptions& o) {
  if (o.mapping.empty() || o.cloud.empty())
    throw InvalidArgument("eval: --classes needs --mapping (truth id -> ground/obstacle/ignore) and --cloud (the "
                          "scan, for the ranges)");
  const ClassMapping mapping = parse_class_mapping(read_file_bytes(o.mapping));
  const fs::path gt_path(o.gt);
  if (!fs::exists(gt_path)) throw IoError("ground-truth file '" + o.gt + "' does not exist");
  const std::vector<std::int32_t> truth = gt_path.extension() == ".label"
                                              ? read_semantic_kitti_labels(gt_path)
                                              : load_labels(o.gt, o.gt_field, -1, "ground-truth");
  const std::vector<std::int32_t> pred_ids = load_labels(o.classes, "label", 0, "class");
  const PointCloud cloud = read_point_cloud(o.cloud, read_options(o.common));
  const Eigen::Vector3d sensor = o.sensor.resolve(cloud);
  // Ranges in file order; points the file marks invalid are out of every band.
  std::vector<double> range(cloud.size());
  for (std::size_t i = 0; i < cloud.size(); ++i)
    range[i] = cloud.positions[i].allFinite() ? (cloud.positions[i] - sensor).norm() : -1.0;
  const std::vector<double> ordered = to_file_order<double>(cloud, range, -1.0);
  std::vector<std::uint8_t> pred(pred_ids.size());
  for (std::size_t i = 0; i < pred.size(); ++i) {
    if (pred_ids[i] < 0 || pred_ids[i] > 2)
      throw FormatError("'" + o.classes + "' line " + std::to_string(i + 1) + ": class " +
                        std::to_string(pred_ids[i]) + " (0 unknown, 1 ground, 2 obstacle)");
    pred[i] = static_cast<std::uint8_t>(pred_ids[i]);
  }
  if (truth.size() != pred.size() || ordered.size() != pred.size())
    throw InvalidArgument("eval: '" + o.gt + "' holds " + std::to_string(truth.size()) + " labels, '" + o.classes +
                          "' " + std::to_string(pred.size()) + " classes and '" + o.cloud + "' " +
                          std::to_string(ordered.size()) + " points; one each per point of the scan");
  const GroundClassScore s = score_ground_classes(pred, truth, mapping, ordered, o.bands);
  if (o.json || !o.report.empty()) {
    nlohmann::ordered_json j;
    j["gt"] = o.gt;
    j["classes"] = o.classes;
    j["cloud"] = o.cloud;
    j["sensor"] = {sensor.x(), sensor.y(), sensor.z()};
    j["ignored"] = s.ignored;
    j["out_of_range"] = s.out_of_range;
    j["all"] = band_json(s.all);
    nlohmann::ordered_json bands = nlohmann::ordered_json::array();
    for (const ClassBandScore& b : s.bands) bands.push_back(band_json(b));
    j["bands"] = bands;
    if (emit_json(o, j)) return;
  }
  if (o.common.quiet) return;
  std::cout << s.all.points << " points scored, " << s.ignored << " ignored by the mapping, " << s.out_of_range
            << " outside " << s.all.range_min << "-" << s.all.range_max << " m\n";
  std::printf("  %13s %9s %9s   %-20s   %-20s\n", "range", "points", "unknown", "ground P / R / IoU",
              "obstacle P / R / IoU");
  for (const ClassBandScore& b : s.bands) print_band(b);
  print_band(s.all);
}

void run_eval(const EvalOptions& o) {
  if (!o.classes.empty()) {
    run_class_eval(o);
    return;
  }
  if (o.pred.empty()) throw InvalidArgument("eval: --pred (a segmentation) or --classes (ground/obstacle) is needed");
  o.params.validate();
  // Points a cloud file does not store (NaN) are background on both sides.
  const std::int32_t gt_missing = o.params.background_below == std::numeric_limits<std::int32_t>::min()
                                      ? std::numeric_limits<std::int32_t>::min()
                                      : std::min<std::int32_t>(0, o.params.background_below - 1);
  const auto gt = load_labels(o.gt, o.gt_field, gt_missing, "ground-truth");
  const auto pred = load_labels(o.pred, o.pred_field, 0, "prediction");
  if (gt.size() != pred.size())
    throw InvalidArgument("'" + o.gt + "' holds " + std::to_string(gt.size()) + " labels but '" + o.pred +
                          "' holds " + std::to_string(pred.size()) +
                          "; both must have one label per point of the scene file, invalid points included");
  const SegmentationScore s = score_segmentation(gt, pred, o.params);

  if (o.json || !o.report.empty()) {
    nlohmann::ordered_json j;
    j["gt"] = o.gt;
    j["pred"] = o.pred;
    j["background_below"] = o.params.background_below;
    j["precision_threshold"] = o.params.precision_threshold;
    j["recall_threshold"] = o.params.recall_threshold;
    j["points"] = s.points;
    j["gt_instances"] = s.gt_instances;
    j["pred_segments"] = s.pred_segments;
    j["mean_precision"] = s.mean_precision;
    j["mean_recall"] = s.mean_recall;
    j["mean_iou"] = s.mean_iou;
    j["recognition_rate"] = s.recognition_rate;
    j["recognition_rate_with_recall"] = s.recognition_rate_with_recall;
    j["undersegmentation_error"] = s.undersegmentation_error;
    j["undersegmentation_error_min"] = s.undersegmentation_error_min;
    nlohmann::ordered_json rows = nlohmann::ordered_json::array();
    for (const InstanceScore& i : s.instances) {
      rows.push_back({{"gt_label", i.gt_label},
                      {"gt_points", i.gt_points},
                      {"pred_label", i.pred_label},
                      {"pred_points", i.pred_points},
                      {"true_positives", i.true_positives},
                      {"precision", i.precision},
                      {"recall", i.recall},
                      {"iou", i.iou},
                      {"recognised", i.precision > o.params.precision_threshold},
                      {"recognised_with_recall",
                       i.precision > o.params.precision_threshold && i.recall > o.params.recall_threshold}});
    }
    j["instances"] = rows;
    if (emit_json(o, j)) return;
  }
  if (o.common.quiet) return;
  std::cout << s.points << " points, " << s.gt_instances << " ground-truth instances (labels >= "
            << o.params.background_below << "), " << s.pred_segments << " predicted segments\n"
            << "  mean precision " << fmt(s.mean_precision) << "   mean recall " << fmt(s.mean_recall)
            << "   mean IoU " << fmt(s.mean_iou) << "\n"
            << "  recognition rate (precision > " << o.params.precision_threshold << ", S2) "
            << fmt(s.recognition_rate) << "\n"
            << "  recognition rate (and recall > " << o.params.recall_threshold << ")   "
            << fmt(s.recognition_rate_with_recall) << "\n"
            << "  under-segmentation error " << fmt(s.undersegmentation_error) << " (corrected "
            << fmt(s.undersegmentation_error_min) << ")\n";
  std::printf("  %8s %9s %8s %9s %9s %9s %9s %7s\n", "gt", "points", "pred", "points", "precision", "recall", "IoU",
              "recog");
  for (const InstanceScore& i : s.instances) {
    const bool ok = i.precision > o.params.precision_threshold;
    const bool strict = ok && i.recall > o.params.recall_threshold;
    std::printf("  %8d %9zu %8d %9zu %9.4f %9.4f %9.4f %7s\n", i.gt_label, i.gt_points, i.pred_label, i.pred_points,
                i.precision, i.recall, i.iou, strict ? "yes" : ok ? "S2 only" : "no");
  }
}

}  // namespace

void add_eval_command(CLI::App& app) {
  auto o = std::make_shared<EvalOptions>();
  CLI::App* cmd = app.add_subcommand(
      "eval",
      "Scores a segmentation against ground truth. GT and PRED are label files (one integer per line, one line per "
      "point of the scene file, invalid points included) or point-cloud files (.pcd, .ply, .xyz) with a label field, "
      "spread to file order (points the file marks invalid count as background). For each ground-truth instance, "
      "the predicted segment of largest overlap (lowest label on ties) gives precision TP/|S| and recall TP/|G|; "
      "recognition rate = share with precision > 0.95 (S2 Eq. 23), and the stricter rate adds recall > 0.5. "
      "Prediction labels <= 0 are background.");
  cmd->add_option("--gt", o->gt, "Ground truth: label file or point cloud with a label field")->required();
  cmd->add_option("--pred", o->pred, "Prediction: label file or point cloud with a label field");
  cmd->add_option("--classes", o->classes,
                  "Instead of --pred: ground/obstacle classes per point (svkit mesh --classes), scored against --gt "
                  "(a label file or a SemanticKITTI .label) through --mapping, per range band of --cloud");
  cmd->add_option("--mapping", o->mapping,
                  "With --classes: lines 'ID ground|obstacle|ignore' (data/eval/semantic_kitti_classes.txt)");
  cmd->add_option("--cloud", o->cloud, "With --classes: the scan the classes belong to (for the ranges)");
  add_viewpoint_option(*cmd, o->sensor, "--sensor", "With --classes: sensor position X,Y,Z [m] for the ranges");
  cmd->add_option("--bands", o->bands, "With --classes: range band edges [m], ascending")
      ->delimiter(',')
      ->capture_default_str();
  cmd->add_option("--gt-field", o->gt_field, "Label field of a ground-truth cloud: label or ring")
      ->capture_default_str();
  cmd->add_option("--background-below", o->params.background_below,
                  "Ground-truth labels below this are background; every other value is one instance (mOSD: 10)")
      ->capture_default_str();
  cmd->add_option("--precision-threshold", o->params.precision_threshold,
                  "An instance is recognised when its precision exceeds this, (0, 1]")
      ->capture_default_str();
  cmd->add_option("--recall-threshold", o->params.recall_threshold,
                  "The stricter rate also needs recall above this, [0, 1)")
      ->capture_default_str();
  cmd->add_flag("--json", o->json, "Print a JSON object with all figures and one row per instance");
  cmd->add_option("--report", o->report, "Write that JSON object to this file (also with -q)");
  add_quiet_flag(*cmd, o->common);
  cmd->callback([o] { run_eval(*o); });
}

}  // namespace svkit::cli
