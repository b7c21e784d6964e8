// svkit localize SCENE --labels L.txt --template PART -o poses.json: the pose
// of every labelled segment of SCENE against the template PART
// (localize_instances, registration.h). L.txt holds one label per point of
// the scene file (as `svkit segment` writes it; <= 0 = background). A mesh
// template is sampled with its face normals; a template cloud without
// normals gets outward PCA normals.
#include <chrono>
#include <filesystem>
#include <iostream>
#include <memory>
#include <string>

#include "cli_common.h"
#include "commands.h"
#include "svkit/error.h"
#include "svkit/io.h"
#include "svkit/parallel.h"
#include "svkit/registration.h"
#include "svkit/segment.h"

namespace svkit::cli {

// Defined in cmd_register.cpp.
PointCloud read_cloud_or_mesh(const std::filesystem::path& path, const ReadOptions& ropt, std::size_t mesh_samples);

namespace {

namespace fs = std::filesystem;
using Json = nlohmann::ordered_json;

struct LocalizeOptions {
  CommonOptions common;
  std::string scene, labels, part, output;
  ViewpointOption viewpoint;
  std::size_t mesh_samples = 50000;
  std::string normals = "auto";  ///< --normals: viewpoint, outward or auto
  LocalizeParams params;
  bool segment = false;        ///< --segment: labels from segment_instances instead of --labels
  SegmentParams segment_params;
};

void run_localize(LocalizeOptions& o) {
  if (!o.segment && o.labels.empty())
    throw InvalidArgument("localize: give --labels L.txt (per-point instance labels) or --segment");
  if (o.segment) o.segment_params.validate();
  o.viewpoint.check("--viewpoint");
  if (o.normals != "auto" && o.normals != "viewpoint" && o.normals != "outward")
    throw InvalidArgument("localize: --normals must be 'auto', 'viewpoint' or 'outward', got '" + o.normals + "'");
  if (o.mesh_samples < 1 || o.mesh_samples > 10'000'000)
    throw InvalidArgument("localize: --mesh-samples must be in [1, 10000000], got " + std::to_string(o.mesh_samples));
  o.params.validate();
  const ThreadLimit threads(o.common.threads);
  const ReadOptions ropt = read_options(o.common);
  const auto start = std::chrono::steady_clock::now();
  const PointCloud scene = read_point_cloud(o.scene, ropt);
  o.params.viewpoint = o.viewpoint.resolve(scene);
  // auto: towards the sensor when one is known (--viewpoint, or stored in
  // the file), else away from each segment's centroid.
  const bool known = std::string(o.viewpoint.source(scene)) != "default";
  o.params.segment_normals = o.normals == "outward" || (o.normals == "auto" && !known) ? SegmentNormals::Outward
                                                                                         : SegmentNormals::Viewpoint;
  o.segment_params.viewpoint = o.params.viewpoint;  // --segment looks from the same camera
  // One label per stored point (invalid points of the file are not stored).
  std::vector<std::int32_t> labels(scene.size());
  double segment_ms = 0.0;
  std::size_t segment_instances_found = 0;
  if (o.segment) {
    const auto seg_start = std::chrono::steady_clock::now();
    SegmentResult seg = segment_instances(scene, o.segment_params);
    segment_ms = ms_since(seg_start);
    segment_instances_found = seg.instances;
    labels = std::move(seg.labels);
  } else {
    const std::vector<std::int32_t> file_labels = read_labels(o.labels);
    if (file_labels.size() != scene.file_points() && file_labels.size() != scene.size())
      throw InvalidArgument("localize: " + o.labels + " has " + std::to_string(file_labels.size()) + " labels but " +
                            o.scene + " has " + std::to_string(scene.file_points()) +
                            " points (one label per point of the file is needed)");
    const bool per_file_point = file_labels.size() == scene.file_points();
    for (std::size_t i = 0; i < scene.size(); ++i) labels[i] = file_labels[per_file_point ? scene.index_in_file(i) : i];
  }
  const PointCloud part = read_cloud_or_mesh(o.part, ropt, o.mesh_samples);
  if (part.size() < 3)
    throw InvalidArgument("localize: the template " + o.part + " has " + std::to_string(part.size()) +
                          " valid points; at least 3 are needed");
  if (!part.has_normals() && !o.common.quiet)
    std::cerr << "note: the template " << o.part << " has no normals; computing outward PCA normals\n";

  ProgressBar bar("localize", o.common.quiet);
  const LocalizeResult r = localize_instances(scene, labels, part, o.params, bar.callback());
  bar.finish();
  for (const auto& w : r.warnings) std::cerr << "warning: " << w << "\n";
  if (!o.common.quiet)
    for (const auto& in : r.instances)
      if (!in.message.empty() && !in.success) std::cerr << "warning: " << in.message << "\n";

  Json instances = Json::array();
  for (const auto& in : r.instances) {
    Json j;
    j["label"] = in.label;
    j["pose"] = pose_json(in.pose);
    j["fitness_mse"] = in.fitness_mse;
    j["inlier_fraction"] = in.inlier_fraction;
    j["high_match"] = in.high_match;
    j["converged"] = in.converged;
    j["ms"] = in.ms;
    j["points"] = in.points;
    j["success"] = in.success;
    if (!in.success) j["message"] = in.message;
    if (!in.rejection.empty()) j["rejection"] = in.rejection;
    instances.push_back(std::move(j));
  }
  Json rep;
  rep["instances"] = std::move(instances);
  rep["high_registration_rate"] = r.high_registration_rate;
  rep["total_ms"] = ms_since(start);
  rep["voxel"] = r.voxel_size;
  rep["viewpoint"] = to_json(o.params.viewpoint);
  rep["viewpoint_from"] = o.viewpoint.source(scene);
  rep["segment_normals"] = o.params.segment_normals == SegmentNormals::Outward ? "outward" : "viewpoint";
  if (o.segment) {
    rep["segment_ms"] = segment_ms;
    rep["segment_instances"] = segment_instances_found;
  }
  if (!r.warnings.empty()) rep["warnings"] = r.warnings;
  OutputSet outputs;
  write_json(outputs.stage(o.output), rep);
  outputs.commit();
  if (!o.common.quiet) {
    std::size_t ok = 0, high = 0;
    for (const auto& in : r.instances) {
      ok += in.success ? 1 : 0;
      high += in.high_match ? 1 : 0;
    }
    std::cout << "wrote " << o.output << ": " << r.instances.size() << " instances, " << ok << " registered, " << high
              << " high matches (rate " << r.high_registration_rate << ")\n";
  }
}

}  // namespace

void add_localize_command(CLI::App& app) {
  auto o = std::make_shared<LocalizeOptions>();
  RegistrationParams& rp = o->params.registration;
  CLI::App* cmd = app.add_subcommand(
      "localize",
      "Pose of every labelled segment of SCENE against a template (FPFH, SAC-IA, ICP per instance, in parallel). "
      "Writes poses.json: per instance the 4x4 template -> scene pose, fitness_mse, inlier_fraction, high_match");
  cmd->add_option("SCENE", o->scene, "Scene point cloud")->required();
  auto* labels_opt =
      cmd->add_option("--labels", o->labels, "One integer label per point of SCENE (<= 0 = background)");
  auto* segment_flag = cmd->add_flag(
      "--segment", o->segment,
      "Segment SCENE first with svkit segment's method (segment_instances) instead of reading --labels");
  labels_opt->excludes(segment_flag);
  cmd->add_option("--segment-voxel", o->segment_params.voxel_size,
                  "With --segment: R_voxel [units]; 0 = 5 x the median spacing")
      ->capture_default_str();
  cmd->add_option("--segment-seed", o->segment_params.seed_size,
                  "With --segment: R_seed [units]; 0 = 4 x the voxel")
      ->capture_default_str();
  cmd->add_option("--template", o->part, "Template cloud or mesh (a mesh is sampled)")->required();
  cmd->add_option("-o,--output", o->output, "poses.json")->required();
  cmd->add_option("--voxel", rp.voxel_size, "Voxel edge [units]; 0 = automatic from the template")
      ->capture_default_str();
  cmd->add_option("--normal-radius", rp.normal_radius, "Normals radius [units]; 0 = 3 x voxel")->capture_default_str();
  cmd->add_option("--feature-radius", rp.feature_radius, "FPFH radius [units]; 0 = 6 x voxel")->capture_default_str();
  cmd->add_option("--max-distance", rp.max_correspondence_distance,
                  "SAC-IA inlier / ICP pair / fitness distance [units]; 0 = 2 x voxel")
      ->capture_default_str();
  cmd->add_option("--seed", rp.sac_ia.seed, "SAC-IA seed")->capture_default_str();
  cmd->add_option("--iterations", rp.sac_ia.max_iterations, "SAC-IA samples drawn per instance, >= 1")
      ->capture_default_str();
  cmd->add_option("--icp-iterations", rp.icp.max_iterations, "ICP iterations, >= 1")->capture_default_str();
  add_viewpoint_option(*cmd, o->viewpoint, "--viewpoint", "Sensor position X,Y,Z: segment normals face it");
  cmd->add_option("--normals", o->normals,
                  "Segment normals: viewpoint (face the sensor), outward (away from the segment's centroid) or auto "
                  "(viewpoint when --viewpoint is given or the file stores one, else outward)")
      ->capture_default_str();
  cmd->add_option("--high-match-mse", o->params.high_match_mse,
                  "fitness_mse below this is a high match [units^2] (S2: 1.2 mm^2)")
      ->capture_default_str();
  cmd->add_option("--min-points", o->params.min_points, "Segments with fewer points are not registered, >= 3")
      ->capture_default_str();
  cmd->add_option("--mesh-samples", o->mesh_samples, "Points sampled on a mesh template, 1..10000000")
      ->capture_default_str();
  add_input_format_option(*cmd, o->common);
  add_threads_option(*cmd, o->common);
  add_quiet_flag(*cmd, o->common);
  cmd->callback([o] { run_localize(*o); });
}

}  // namespace svkit::cli
