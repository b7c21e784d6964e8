// svkit normals IN -o OUT: estimate unit normals oriented towards a viewpoint
// and write the cloud with them (all other attributes kept).
#include <chrono>
#include <iostream>
#include <memory>
#include <string>

#include "cli_common.h"
#include "commands.h"
#include "svkit/error.h"
#include "svkit/io.h"
#include "svkit/normals.h"
#include "svkit/parallel.h"
#include "svkit/point_cloud.h"

namespace svkit::cli {
namespace {

struct NormalsOptions {
  CommonOptions common;
  std::string input;
  std::string output;
  int k = NormalParams{}.k;
  double radius = NormalParams{}.radius;
  std::string method = "pca";
  ViewpointOption viewpoint;
};

void run_normals(const NormalsOptions& o) {
  const auto start = std::chrono::steady_clock::now();
  NormalParams params;
  params.k = o.k;
  params.radius = o.radius;
  params.method = o.method == "jet" ? NormalMethod::Jet : NormalMethod::Pca;
  o.viewpoint.check("--viewpoint");
  params.validate();
  const ReadOptions ropt = read_options(o.common);
  const WriteOptions wopt = write_options(o.common);
  const FileFormat out_format = resolve_format(o.common.output_format, o.output);
  if (out_format == FileFormat::KittiBin || out_format == FileFormat::NuscenesBin || out_format == FileFormat::Off ||
      out_format == FileFormat::Obj) {
    throw InvalidArgument(std::string("output format ") + std::string(to_string(out_format)) +
                          " cannot store normals; write .pcd or .ply");
  }
  const ThreadLimit threads(o.common.threads);

  ProgressBar bar("normals", o.common.quiet);
  PointCloud cloud = read_point_cloud(o.input, ropt);
  params.viewpoint = o.viewpoint.resolve(cloud);
  bar.update(0.2);
  cloud.normals = estimate_normals(cloud.positions, params);
  bar.update(0.9);
  OutputSet outputs;
  write_point_cloud(outputs.stage(o.output), cloud, wopt);
  outputs.commit();
  bar.finish();
  if (!o.common.quiet) {
    std::cout << "wrote " << cloud.size() << " points with " << o.method << " normals (k " << params.k
              << ", radius " << params.radius << ") to " << o.output << " in " << static_cast<long>(ms_since(start))
              << " ms\n";
  }
}

}  // namespace

void add_normals_command(CLI::App& app) {
  auto o = std::make_shared<NormalsOptions>();
  CLI::App* cmd = app.add_subcommand(
      "normals", "Estimate unit normals (PCA or jet fitting over the k nearest neighbours), oriented towards a "
                 "viewpoint, and write the cloud with them (.pcd or .ply)");
  cmd->add_option("IN", o->input, "Input point cloud")->required();
  cmd->add_option("-o,--output", o->output, "Output point cloud with normals (written to a temporary name, then "
                                            "renamed)")
      ->required();
  cmd->add_option("-k,--k", o->k, "Neighbours per point [count], the point included, >= 3")->capture_default_str();
  cmd->add_option("--radius", o->radius, "Maximum neighbour distance [input units, e.g. m], >= 0; 0 = unbounded")
      ->capture_default_str();
  cmd->add_option("--method", o->method, "pca (covariance eigenvector) or jet (CGAL jet fitting, slower)")
      ->check(CLI::IsMember({"pca", "jet"}))
      ->capture_default_str();
  add_viewpoint_option(*cmd, o->viewpoint, "--viewpoint", "X,Y,Z [input units]: normals face this point (the sensor)");
  add_input_format_option(*cmd, o->common);
  add_output_options(*cmd, o->common);
  add_threads_option(*cmd, o->common);
  add_quiet_flag(*cmd, o->common);
  cmd->callback([o] { run_normals(*o); });
}

}  // namespace svkit::cli
