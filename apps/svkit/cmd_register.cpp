// svkit register SOURCE TARGET -o T.txt: the rigid pose mapping SOURCE into
// TARGET's frame (register_clouds, registration.h: voxel grid, normals, FPFH,
// SAC-IA, ICP), written as a 4x4 row-major matrix on 4 lines. A mesh input
// (OFF, OBJ, PLY with faces) is sampled with face normals.
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <memory>
#include <sstream>
#include <string>

#include <Eigen/Geometry>
#include <Eigen/LU>

#include "cli_common.h"
#include "commands.h"
#include "svkit/error.h"
#include "svkit/io.h"
#include "svkit/parallel.h"
#include "svkit/registration.h"

namespace svkit::cli {
namespace {

namespace fs = std::filesystem;
using Json = nlohmann::ordered_json;

struct RegisterOptions {
  CommonOptions common;
  std::string source, target, output, report, initial;
  ViewpointOption source_viewpoint;
  ViewpointOption target_viewpoint;
  std::string method = "plane";
  std::string loss = "truncated";
  std::string kernel = "tukey";
  std::size_t mesh_samples = 50000;
  RegistrationParams params;
};

}  // namespace

/// A point cloud, or a mesh sampled with its face normals (shared with cmd_localize.cpp).
PointCloud read_cloud_or_mesh(const fs::path& path, const ReadOptions& ropt, std::size_t mesh_samples) {
  FileInfo info;
  PointCloud cloud = read_point_cloud(path, ropt, &info);
  if (info.faces > 0) return sample_mesh_points(read_mesh(path, ropt), mesh_samples);
  return cloud;
}

namespace {

void write_pose(const fs::path& path, const Eigen::Matrix4d& m) {
  write_atomically(path, [&](std::ostream& os) {
    char buf[64];
    for (int r = 0; r < 4; ++r) {
      for (int c = 0; c < 4; ++c) {
        std::snprintf(buf, sizeof buf, "%.17g", m(r, c));
        os << (c ? " " : "") << buf;
      }
      os << "\n";
    }
  });
}

// RegistrationParams as run: the sizes derived from the data (0 in the
// parameters) and the correspondence distance the pipeline gives SAC-IA and
// ICP are the values used. Plus keys named after the options --voxel,
// --icp-voxel, --seed, --iterations, --loss and --similarity (same values), so
// a reader finds them without knowing the nesting.
Json params_report(const RegisterOptions& o, const RegistrationResult& r) {
  RegistrationParams used = o.params;
  used.voxel_size = r.voxel_size;
  used.normal_radius = r.normal_radius;
  used.feature_radius = r.feature_radius;
  used.keypoint_spacing = r.keypoint_spacing;
  used.max_correspondence_distance = r.max_correspondence_distance;
  used.icp_voxel_size = r.icp_voxel_size;
  used.fine_voxel_size = r.fine_voxel_size;
  Json j = Json::parse(used.to_json());
  j["voxel"] = r.voxel_size;
  j["icp_voxel"] = r.icp_voxel_size;
  j["fine_voxel"] = r.fine_voxel_size;
  j["seed"] = o.params.sac_ia.seed;
  j["iterations"] = o.params.sac_ia.max_iterations;
  j["loss"] = o.loss;
  j["similarity"] = o.params.sac_ia.edge_similarity;
  return j;
}

void run_register(RegisterOptions& o) {
  o.source_viewpoint.check("--source-viewpoint");
  o.target_viewpoint.check("--target-viewpoint");
  if (o.method == "plane") o.params.icp.method = IcpMethod::PointToPlane;
  else if (o.method == "point") o.params.icp.method = IcpMethod::PointToPoint;
  else throw InvalidArgument("register: --icp must be 'plane' or 'point', got '" + o.method + "'");
  if (o.loss == "huber") o.params.sac_ia.loss = RobustLoss::Huber;
  else if (o.loss == "truncated") o.params.sac_ia.loss = RobustLoss::Truncated;
  else throw InvalidArgument("register: --loss must be 'huber' or 'truncated', got '" + o.loss + "'");
  if (o.kernel == "tukey") o.params.fine_kernel = RobustKernel::Tukey;
  else if (o.kernel == "huber") o.params.fine_kernel = RobustKernel::Huber;
  else if (o.kernel == "geman-mcclure") o.params.fine_kernel = RobustKernel::GemanMcClure;
  else if (o.kernel == "none") o.params.fine_kernel = RobustKernel::None;
  else
    throw InvalidArgument("register: --fine-kernel must be 'tukey', 'huber', 'geman-mcclure' or 'none', got '" +
                          o.kernel + "'");
  if (o.mesh_samples < 1 || o.mesh_samples > 10'000'000)
    throw InvalidArgument("register: --mesh-samples must be in [1, 10000000], got " + std::to_string(o.mesh_samples));
  if (!o.initial.empty()) o.params.initial = read_pose(o.initial, "initial pose");
  o.params.validate();
  const ThreadLimit threads(o.common.threads);
  const ReadOptions ropt = read_options(o.common);
  const auto start = std::chrono::steady_clock::now();
  const PointCloud source = read_cloud_or_mesh(o.source, ropt, o.mesh_samples);
  const PointCloud target = read_cloud_or_mesh(o.target, ropt, o.mesh_samples);
  o.params.source_viewpoint = o.source_viewpoint.resolve(source);
  o.params.target_viewpoint = o.target_viewpoint.resolve(target);
  if (source.size() < 3 || target.size() < 3)
    throw InvalidArgument("register: " + o.source + " has " + std::to_string(source.size()) + " and " + o.target +
                          " " + std::to_string(target.size()) + " valid points; at least 3 each are needed");
  ProgressBar bar("register", o.common.quiet);
  const RegistrationResult r = register_clouds(source, target, o.params, bar.callback());
  bar.finish();
  for (const auto& w : r.warnings) std::cerr << "warning: " << w << "\n";
  // The pose and the report are committed together; when no pose is found,
  // the report (which says why) is still written, the pose file is not.
  OutputSet outputs;
  if (r.success) write_pose(outputs.stage(o.output), r.pose);
  if (!o.report.empty()) {
    Json rep;
    rep["source"] = o.source;
    rep["target"] = o.target;
    rep["success"] = r.success;
    rep["pose"] = pose_json(r.pose);
    rep["fitness_mse"] = r.fitness_mse;
    rep["inlier_rmse"] = r.fine.inlier_rmse;
    rep["inlier_fraction"] = r.inlier_fraction;
    rep["fitness"] = r.inlier_fraction;
    rep["overlap"] = r.overlap;
    rep["converged"] = r.fine.converged;
    if (!r.message.empty()) rep["message"] = r.message;
    rep["source_points"] = source.size();
    rep["target_points"] = target.size();
    rep["source_viewpoint"] = to_json(o.params.source_viewpoint);
    rep["target_viewpoint"] = to_json(o.params.target_viewpoint);
    rep["dropped_near_points"] = r.dropped_near_points;
    rep["source_voxels"] = r.source_points;
    rep["target_voxels"] = r.target_points;
    rep["source_keypoints"] = r.source_keypoints;
    rep["target_keypoints"] = r.target_keypoints;
    if (!o.params.icp_only)
      rep["sac_ia"] = Json{{"success", r.coarse.success},
                           {"pose", pose_json(r.coarse.pose)},
                           {"error", r.coarse.error},
                           {"fitness_mse", r.coarse.fitness_mse},
                           {"inliers", r.coarse.inliers},
                           {"scored_points", r.coarse.scored_points},
                           {"inlier_fraction", r.coarse.inlier_fraction()},
                           {"iterations", r.coarse.iterations},
                           {"hypotheses", r.coarse.hypotheses}};
    rep["icp"] = Json{{"iterations", r.fine.iterations},
                      {"converged", r.fine.converged},
                      {"fitness_mse", r.fine.fitness_mse},
                      {"inliers", r.fine.inliers},
                      {"inlier_fraction", r.fine.inlier_fraction}};
    rep["params"] = params_report(o, r);
    rep["warnings"] = r.warnings;
    rep["timing_ms"] = Json{{"prepare", r.timing_ms.prepare},
                            {"sac_ia", r.timing_ms.sac_ia},
                            {"icp", r.timing_ms.icp},
                            {"fine", r.timing_ms.fine},
                            {"registration", r.timing_ms.total}};
    rep["threads"] = o.common.threads > 0 ? o.common.threads : hardware_threads();
    rep["wall_ms"] = ms_since(start);
    write_json(outputs.stage(o.report), rep);
  }
  outputs.commit();
  if (!r.success) throw AlgorithmError("register: no pose found: " + r.message);
  if (!o.common.quiet)
    std::cout << "wrote " << o.output << " (fitness_mse " << r.fitness_mse << ", inlier fraction "
              << r.inlier_fraction << ", overlap " << r.overlap << ")\n";
}

}  // namespace

void add_register_command(CLI::App& app) {
  auto o = std::make_shared<RegisterOptions>();
  CLI::App* cmd = app.add_subcommand(
      "register",
      "Rigid pose mapping SOURCE into TARGET's frame: voxel grid, normals, FPFH, SAC-IA coarse alignment, ICP "
      "refinement. Writes the 4x4 pose, row-major, 4 lines. Mesh inputs are sampled");
  cmd->add_option("SOURCE", o->source, "Cloud (or mesh) to move")->required();
  cmd->add_option("TARGET", o->target, "Cloud (or mesh) that stays")->required();
  cmd->add_option("-o,--output", o->output, "Pose file: 4 lines of 4 numbers")->required();
  cmd->add_option("--voxel", o->params.voxel_size,
                  "Voxel edge [input units]; 0 = automatic (at most --auto-voxel-points source voxels)")
      ->capture_default_str();
  cmd->add_option("--auto-voxel-points", o->params.auto_voxel_points, "Source voxels of the automatic voxel, >= 100")
      ->capture_default_str();
  cmd->add_option("--normal-radius", o->params.normal_radius, "Normals radius [units]; 0 = 3 x voxel")
      ->capture_default_str();
  cmd->add_option("--feature-radius", o->params.feature_radius, "FPFH radius [units]; 0 = 6 x voxel")
      ->capture_default_str();
  cmd->add_option("--max-distance", o->params.max_correspondence_distance,
                  "SAC-IA inlier / ICP pair distance [units]; 0 = 2 x voxel")
      ->capture_default_str();
  cmd->add_option("--icp-voxel", o->params.icp_voxel_size, "ICP on clouds at this voxel [units]; 0 = the voxel")
      ->capture_default_str();
  cmd->add_option("--fine-scales", o->params.fine_scales,
                  "Robust point-to-plane ICP stages after the ICP at the voxel, down to --fine-voxel, 0..8; 0 = none")
      ->capture_default_str();
  cmd->add_option("--fine-voxel", o->params.fine_voxel_size,
                  "Voxel of the last fine stage [units]; 0 = automatic (at most --fine-voxel-points source voxels)")
      ->capture_default_str();
  cmd->add_option("--fine-voxel-points", o->params.fine_voxel_points, "Source voxels of the automatic fine voxel, >= 100")
      ->capture_default_str();
  cmd->add_option("--fine-kernel", o->kernel, "Fine-stage pair weights: tukey, huber, geman-mcclure or none")
      ->capture_default_str();
  cmd->add_option("--fine-kernel-scale", o->params.fine_kernel_scale, "Fine kernel scale as a share of the stage's voxel")
      ->capture_default_str();
  cmd->add_option("--min-range", o->params.min_range,
                  "Drop points within this distance of each cloud's viewpoint (the sensor's own vehicle) [units]; 0 = none")
      ->capture_default_str();
  cmd->add_option("--seed", o->params.sac_ia.seed, "SAC-IA seed")->capture_default_str();
  cmd->add_option("--iterations", o->params.sac_ia.max_iterations, "SAC-IA samples drawn, >= 1")->capture_default_str();
  cmd->add_option("--loss", o->loss, "SAC-IA error: truncated (min(d, max-distance)^2) or huber")->capture_default_str();
  cmd->add_option("--similarity", o->params.sac_ia.edge_similarity,
                  "SAC-IA pre-rejection: sample edge lengths agree within this ratio, [0, 1); 0 = off")
      ->capture_default_str();
  cmd->add_option("--icp-iterations", o->params.icp.max_iterations, "ICP iterations, >= 1")->capture_default_str();
  cmd->add_option("--icp", o->method, "ICP error: plane (point-to-plane) or point")->capture_default_str();
  cmd->add_flag("--icp-only", o->params.icp_only, "Skip FPFH and SAC-IA: ICP from --initial (or the identity)");
  cmd->add_option("--initial", o->initial, "Initial pose file (4x4 row-major) for --icp-only");
  add_viewpoint_option(*cmd, o->source_viewpoint, "--source-viewpoint", "Computed source normals face X,Y,Z");
  add_viewpoint_option(*cmd, o->target_viewpoint, "--target-viewpoint", "Computed target normals face X,Y,Z");
  cmd->add_option("--mesh-samples", o->mesh_samples, "Points sampled on a mesh input, 1..10000000")
      ->capture_default_str();
  cmd->add_option("--report", o->report, "JSON report: pose, fitness, SAC-IA and ICP figures, settings, timing_ms");
  add_input_format_option(*cmd, o->common);
  add_threads_option(*cmd, o->common);
  add_quiet_flag(*cmd, o->common);
  cmd->callback([o] { run_register(*o); });
}

}  // namespace svkit::cli
