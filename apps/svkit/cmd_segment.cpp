// svkit segment INPUT -o OUT.ply: stacked objects -> plane removal ->
// supervoxels -> MLS refinement -> convexity-aware merging -> instances
// (segment_instances, segment.h). OUT.ply is the cloud coloured by instance
// with an int `label` vertex property; --labels writes one label per point of
// the input file (invalid points included, 0 = background).
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <iostream>
#include <memory>
#include <string>
#include <vector>

#include "cli_common.h"
#include "commands.h"
#include "svkit/error.h"
#include "svkit/io.h"
#include "svkit/parallel.h"
#include "svkit/render.h"
#include "svkit/segment.h"

namespace svkit::cli {
namespace {

using Json = nlohmann::ordered_json;

struct SegmentOptions {
  CommonOptions common;
  std::string input;
  std::string output;
  std::string labels;
  std::string report;
  std::string refine = "mls";
  std::string merge = "fused";
  bool no_rejoin = false;
  bool no_bridge = false;
  bool no_junction = false;
  ViewpointOption viewpoint;
  SegmentParams params;
};

// A distinct colour per instance (id_color), grey background.
Rgb instance_colour(std::int32_t label) { return label <= 0 ? Rgb{128, 128, 128} : id_color(label); }

// Every SegmentParams field as given (vccs, mls, merge and bridge as objects:
// --merge is merge.method, or method "euclidean"; --no-bridge bridge.enabled), plus the voxel and seed
// sizes used and whether they were derived from the data, --refine, and
// top-level copies of the nested fields a reader compares first.
Json params_report(const SegmentOptions& o, const SegmentResult& r) {
  const SegmentParams& p = o.params;
  Json j = Json::parse(p.to_json());
  j["voxel"] = r.voxel_size;
  j["seed"] = r.seed_size;
  j["voxel_derived"] = p.voxel_size == 0.0;
  j["seed_derived"] = p.seed_size == 0.0;
  j["spatial_weight"] = p.vccs.spatial_weight;
  j["normal_weight"] = p.vccs.normal_weight;
  j["refine"] = o.refine;
  j["junctions"] = p.bridge.junctions;
  j["merge_threshold"] = p.merge.threshold;
  j["concavity_tolerance_deg"] = p.merge.concavity_tolerance_deg;
  return j;
}

void run_segment(SegmentOptions& o) {
  if (o.refine == "mls")
    o.params.mls.enabled = true;
  else if (o.refine == "none")
    o.params.mls.enabled = false;
  else
    throw InvalidArgument("segment: --refine must be mls or none, got " + o.refine);
  // --merge names the merging of the supervoxel method, or the Euclidean
  // baseline, which has no supervoxels to merge.
  if (o.merge == "euclidean")
    o.params.method = SegmentMethod::Euclidean;
  else
    o.params.merge.method = parse_merge_method(o.merge);
  o.params.rejoin = !o.no_rejoin;
  o.params.bridge.enabled = !o.no_bridge;
  o.params.bridge.junctions = !o.no_junction;
  o.params.validate();
  o.viewpoint.check("--viewpoint");
  const ThreadLimit threads(o.common.threads);
  const auto start = std::chrono::steady_clock::now();

  FileInfo info;
  PointCloud cloud = read_point_cloud(o.input, read_options(o.common), &info);
  o.params.viewpoint = o.viewpoint.resolve(cloud);
  const double read_ms = ms_since(start);
  ProgressBar bar("segment", o.common.quiet);
  const SegmentResult r = segment_instances(cloud, o.params, bar.callback());
  bar.finish();

  auto t = std::chrono::steady_clock::now();
  PointCloud out;
  out.positions = cloud.positions;
  out.labels = r.labels;
  out.colors.resize(out.labels.size());
  for (std::size_t i = 0; i < out.labels.size(); ++i) out.colors[i] = instance_colour(out.labels[i]);
  WriteOptions wopt;
  wopt.format = FileFormat::Ply;
  wopt.precision = parse_precision(o.common.precision);
  OutputSet outputs;
  write_point_cloud(outputs.stage(o.output), out, wopt);
  if (!o.labels.empty()) {
    const std::vector<std::int32_t> per_file = to_file_order<std::int32_t>(cloud, std::span<const std::int32_t>(r.labels), 0);
    write_labels(outputs.stage(o.labels), per_file);
  }
  const double write_ms = ms_since(t);

  if (!o.report.empty()) {
    const SegmentTiming& tm = r.timing_ms;
    Json j;
    j["input"] = o.input;
    j["output"] = o.output;
    j["points"] = r.points;
    j["viewpoint"] = to_json(o.params.viewpoint);
    j["viewpoint_from"] = o.viewpoint.source(cloud);
    j["file_points"] = cloud.file_points();
    j["voxels"] = r.voxels;
    j["plane_found"] = r.plane_found;
    j["plane"] = Json::array({r.plane(0), r.plane(1), r.plane(2), r.plane(3)});
    j["plane_voxels"] = r.plane_voxels;
    j["outlier_voxels"] = r.outlier_voxels;
    j["foreground_voxels"] = r.foreground_voxels;
    j["seeds"] = r.seeds;
    j["supervoxels"] = r.supervoxels;
    j["supervoxel_points"] = r.supervoxel_points;
    j["kept_points"] = r.kept_points;
    j["kept_fraction"] = r.kept_fraction();
    j["adjacent_pairs"] = r.merge.pairs;
    j["convex_pairs"] = r.merge.convex_pairs;
    j["merged_pairs"] = r.merge.merged_pairs;
    j["bridged_pairs"] = r.bridged_pairs;
    j["junction_pairs"] = r.junction_pairs;
    j["lambda"] = r.merge.lambda;
    j["instances"] = r.instances;
    j["labelled_points"] = r.labelled_points;
    j["params"] = params_report(o, r);
    j["timing_ms"] = Json{{"read", read_ms},       {"voxel", tm.voxel},     {"plane", tm.plane},
                          {"outliers", tm.outliers}, {"normals", tm.normals}, {"supervoxels", tm.supervoxels},
                          {"refine", tm.refine},   {"merge", tm.merge},     {"labels", tm.labels},
                          {"segment", tm.total},   {"write", write_ms},     {"wall", ms_since(start)}};
    j["threads"] = o.common.threads > 0 ? o.common.threads : hardware_threads();
    write_json(outputs.stage(o.report), j);
  }
  outputs.commit();
  if (!o.common.quiet)
    std::cout << "segment: " << r.instances << " instances, " << r.supervoxels << " supervoxels, kept "
              << r.kept_fraction() * 100.0 << " % after refinement, " << r.timing_ms.total << " ms; wrote "
              << o.output << "\n";
}

}  // namespace

void add_segment_command(CLI::App& app) {
  auto o = std::make_shared<SegmentOptions>();
  CLI::App* cmd = app.add_subcommand(
      "segment",
      "Instances of stacked objects on a plane (S2): voxel grid, RANSAC plane removal, statistical outliers, "
      "supervoxels (Eq. 4-9), MLS refinement (Eq. 10-12), convexity-aware fused merging (Eq. 13-20). See "
      "doc/segment.md");
  cmd->add_option("INPUT", o->input, "Point cloud file (PCD, PLY, ...)")->required();
  cmd->add_option("-o,--output", o->output, "Output PLY: the cloud coloured by instance, int `label` per vertex")
      ->required();
  cmd->add_option("--labels", o->labels,
                  "Label file: one integer per point of the input file, in file order (invalid points included); "
                  "0 = background, 1..n = instances by first point");
  cmd->add_option("--voxel", o->params.voxel_size,
                  "Voxel edge R_voxel [input units], >= 0; 0 = 5 x the median point spacing")
      ->capture_default_str();
  cmd->add_option("--seed", o->params.seed_size, "Seed size R_seed [input units], >= voxel; 0 = 4 x voxel")
      ->capture_default_str();
  cmd->add_option("--plane-threshold", o->params.plane_threshold, "RANSAC plane inlier distance [x voxel], > 0")
      ->capture_default_str();
  cmd->add_option("--merge-threshold", o->params.merge.threshold,
                  "Fused merging: merge adjacent patches with delta below this, > 0 (S2: 0.25-0.35)")
      ->capture_default_str();
  cmd->add_option("--border-vote", o->params.merge.border_vote,
                  "Fused merging: two regions join only when at least this share of the patch pairs between them "
                  "pass, [0, 1]; 0 = any passing pair joins (S2)")
      ->capture_default_str();
  cmd->add_flag("--convex-pass", o->params.merge.convex_passes,
               "Fused merging: every convex connection (LCCP) passes too, whatever its delta; by default only a "
               "delta below the threshold does (S2)");
  cmd->add_option("--refine", o->refine, "Supervoxel refinement: mls (S2) or none (VCCS-style patches)")
      ->capture_default_str();
  cmd->add_option("--merge", o->merge,
                  "Merging: fused (S2), lccp (convex-connected patches) or euclidean (connected plane-free voxels)")
      ->capture_default_str();
  cmd->add_flag("--no-rejoin", o->no_rejoin,
               "Keep every point the refinement dropped as background (S2); by default dropped points near their "
               "patch's surface rejoin its instance when the kept points around them agree");
  cmd->add_flag("--no-bridge", o->no_bridge,
               "Do not join instances that are pieces of one cylinder hidden in between behind a nearer object "
               "(not in S2; on by default with --merge fused)");
  cmd->add_flag("--no-junction", o->no_junction,
               "Bridge straight cylinders only: do not join the run and the branch of a tee whose junction is hidden "
               "behind a nearer object");
  add_viewpoint_option(*cmd, o->viewpoint, "--viewpoint",
                       "Camera position X,Y,Z: normals face it (at the origin in the plane of the table: a point high "
                       "above the table instead)");
  cmd->add_option("--report", o->report, "JSON report: counts and milliseconds per stage");
  add_input_format_option(*cmd, o->common);
  add_precision_option(*cmd, o->common);
  add_threads_option(*cmd, o->common);
  add_quiet_flag(*cmd, o->common);
  cmd->callback([o] { run_segment(*o); });
}

}  // namespace svkit::cli
