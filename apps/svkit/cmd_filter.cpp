// svkit filter IN -o OUT: clean a point cloud. The steps given run in this
// fixed order, whatever the order on the command line:
//   1. --remove-plane DIST      RANSAC plane; its inliers are removed
//   2. --sor K,STD              statistical outlier removal
//   3. --radius-outliers R,N    radius outlier removal
//   4. --voxel S                voxel-grid downsampling (one point per voxel)
// Each step reports how many points it kept and removed (--report R.json).
#include <chrono>
#include <climits>
#include <cstdio>
#include <iostream>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "cli_common.h"
#include "commands.h"
#include "svkit/error.h"
#include "svkit/io.h"
#include "svkit/outliers.h"
#include "svkit/parallel.h"
#include "svkit/plane.h"
#include "svkit/point_cloud.h"
#include "svkit/voxel_grid.h"

namespace svkit::cli {
namespace {

struct FilterOptions {
  CommonOptions common;
  std::string input;
  std::string output;
  std::string report;
  double voxel = 0.0;
  std::string sor;
  std::string radius_outliers;
  double plane_distance = 0.0;
  std::uint64_t plane_seed = PlaneParams{}.seed;
  int plane_iterations = PlaneParams{}.max_iterations;
  CLI::Option* voxel_opt = nullptr;
  CLI::Option* sor_opt = nullptr;
  CLI::Option* radius_opt = nullptr;
  CLI::Option* plane_opt = nullptr;
};

int to_int(long long v, const std::string& option) {
  if (v < INT_MIN || v > INT_MAX) throw InvalidArgument(option + ": " + std::to_string(v) + " is out of range");
  return static_cast<int>(v);
}

// All parameters parsed and validated before any file is read, so a usage
// error is reported as one (exit 1) even when the input is missing.
struct FilterPlan {
  std::optional<PlaneParams> plane;
  std::optional<StatisticalOutlierParams> sor;
  std::optional<RadiusOutlierParams> radius;
  std::optional<VoxelGridParams> voxel;
  [[nodiscard]] int steps() const {
    return int(plane.has_value()) + int(sor.has_value()) + int(radius.has_value()) + int(voxel.has_value());
  }
};

FilterPlan make_plan(const FilterOptions& o) {
  FilterPlan plan;
  if (o.plane_opt->count() > 0) {
    PlaneParams p;
    p.distance_threshold = o.plane_distance;
    p.seed = o.plane_seed;
    p.max_iterations = o.plane_iterations;
    p.validate();
    plan.plane = p;
  }
  if (o.sor_opt->count() > 0) {
    const auto [k, std_mul] = parse_int_number(o.sor, "--sor");
    StatisticalOutlierParams p;
    p.k = to_int(k, "--sor");
    p.std_mul = std_mul;
    p.validate();
    plan.sor = p;
  }
  if (o.radius_opt->count() > 0) {
    const auto [r, n] = parse_number_int(o.radius_outliers, "--radius-outliers");
    RadiusOutlierParams p;
    p.radius = r;
    p.min_neighbors = to_int(n, "--radius-outliers");
    p.validate();
    plan.radius = p;
  }
  if (o.voxel_opt->count() > 0) {
    VoxelGridParams p;
    p.voxel_size = o.voxel;
    p.validate();
    plan.voxel = p;
  }
  if (plan.steps() == 0)
    throw InvalidArgument("nothing to do: give at least one of --remove-plane, --sor, --radius-outliers, --voxel");
  return plan;
}

nlohmann::ordered_json step_record(const char* name, std::size_t in, std::size_t kept, double ms) {
  return {{"step", name}, {"input_points", in}, {"kept", kept}, {"removed", in - kept}, {"ms", ms}};
}

void run_filter(const FilterOptions& o) {
  const auto start = std::chrono::steady_clock::now();
  const FilterPlan plan = make_plan(o);
  const ReadOptions ropt = read_options(o.common);
  const WriteOptions wopt = write_options(o.common);
  (void)resolve_format(o.common.output_format, o.output);  // unknown extension: usage error before reading
  const ThreadLimit threads(o.common.threads);

  ProgressBar bar("filter", o.common.quiet);
  const double total_steps = plan.steps() + 2.0;  // + read + write
  double done = 0.0;
  auto advance = [&] { bar.update(++done / total_steps); };

  PointCloud cloud = read_point_cloud(o.input, ropt);
  advance();
  nlohmann::ordered_json steps = nlohmann::ordered_json::array();
  std::vector<std::string> lines;
  const std::size_t input_points = cloud.size();

  if (plan.plane) {
    const auto t = std::chrono::steady_clock::now();
    const std::size_t in = cloud.size();
    const PlaneResult plane = fit_plane_ransac(cloud.positions, *plan.plane);
    if (plane.success) {
      // Keep the complement of the (ascending) inliers.
      std::vector<std::uint32_t> keep;
      keep.reserve(in - plane.inliers.size());
      std::size_t next = 0;
      for (std::uint32_t i = 0; i < in; ++i) {
        if (next < plane.inliers.size() && plane.inliers[next] == i) {
          ++next;
        } else {
          keep.push_back(i);
        }
      }
      cloud = select(cloud, keep);
    }
    auto rec = step_record("remove_plane", in, cloud.size(), ms_since(t));
    rec["distance_threshold"] = plan.plane->distance_threshold;
    rec["seed"] = plan.plane->seed;
    rec["plane_found"] = plane.success;
    rec["iterations"] = plane.iterations;
    if (plane.success) {
      rec["coefficients"] = {plane.coefficients[0], plane.coefficients[1], plane.coefficients[2],
                             plane.coefficients[3]};
      rec["rms"] = plane.rms;
    }
    steps.push_back(rec);
    lines.push_back(plane.success ? "remove-plane     kept " + std::to_string(cloud.size()) + ", removed " +
                                        std::to_string(in - cloud.size()) + " plane inliers"
                                  : "remove-plane     no plane with enough support found; nothing removed");
    advance();
  }
  if (plan.sor) {
    const auto t = std::chrono::steady_clock::now();
    const std::size_t in = cloud.size();
    const FilterResult r = remove_statistical_outliers(cloud.positions, *plan.sor);
    cloud = select(cloud, r.kept);
    auto rec = step_record("statistical_outliers", in, cloud.size(), ms_since(t));
    rec["k"] = plan.sor->k;
    rec["std_mul"] = plan.sor->std_mul;
    steps.push_back(rec);
    lines.push_back("sor              kept " + std::to_string(cloud.size()) + ", removed " +
                    std::to_string(in - cloud.size()));
    advance();
  }
  if (plan.radius) {
    const auto t = std::chrono::steady_clock::now();
    const std::size_t in = cloud.size();
    const FilterResult r = remove_radius_outliers(cloud.positions, *plan.radius);
    cloud = select(cloud, r.kept);
    auto rec = step_record("radius_outliers", in, cloud.size(), ms_since(t));
    rec["radius"] = plan.radius->radius;
    rec["min_neighbors"] = plan.radius->min_neighbors;
    steps.push_back(rec);
    lines.push_back("radius-outliers  kept " + std::to_string(cloud.size()) + ", removed " +
                    std::to_string(in - cloud.size()));
    advance();
  }
  if (plan.voxel) {
    const auto t = std::chrono::steady_clock::now();
    const std::size_t in = cloud.size();
    const Voxels voxels = voxel_grid(cloud.positions, *plan.voxel);
    cloud = downsample(cloud, voxels);
    auto rec = step_record("voxel_grid", in, cloud.size(), ms_since(t));
    rec["voxel_size"] = plan.voxel->voxel_size;
    steps.push_back(rec);
    lines.push_back("voxel            " + std::to_string(cloud.size()) + " voxels from " + std::to_string(in) +
                    " points");
    advance();
  }

  OutputSet outputs;
  write_point_cloud(outputs.stage(o.output), cloud, wopt);
  bar.finish();
  if (!o.report.empty()) {
    nlohmann::ordered_json report = {{"command", "filter"},
                             {"input", o.input},
                             {"output", o.output},
                             {"input_points", input_points},
                             {"output_points", cloud.size()},
                             {"order", {"remove_plane", "statistical_outliers", "radius_outliers", "voxel_grid"}},
                             {"steps", steps},
                             {"threads", o.common.threads > 0 ? o.common.threads : hardware_threads()},
                             {"ms", ms_since(start)}};
    write_json(outputs.stage(o.report), report);
  }
  outputs.commit();
  if (!o.common.quiet) {
    for (const auto& l : lines) std::cout << l << "\n";
    std::cout << "wrote " << cloud.size() << " of " << input_points << " points to " << o.output << "\n";
  }
}

}  // namespace

void add_filter_command(CLI::App& app) {
  auto o = std::make_shared<FilterOptions>();
  CLI::App* cmd = app.add_subcommand(
      "filter",
      "Clean a point cloud. Steps run in this fixed order, whatever the order on the command line: "
      "--remove-plane, --sor, --radius-outliers, --voxel");
  cmd->add_option("IN", o->input, "Input point cloud")->required();
  cmd->add_option("-o,--output", o->output, "Output point cloud (written to a temporary name, then renamed)")
      ->required();
  o->plane_opt = cmd->add_option("--remove-plane", o->plane_distance,
                                 "Step 1: remove the largest plane (RANSAC): inlier distance [input units, e.g. m], "
                                 "> 0. Off unless given")
                     ->type_name("DIST");
  cmd->add_option("--plane-seed", o->plane_seed, "Random seed of --remove-plane")->capture_default_str();
  cmd->add_option("--plane-iterations", o->plane_iterations, "RANSAC iterations of --remove-plane [count], >= 1")
      ->capture_default_str();
  o->sor_opt = cmd->add_option("--sor", o->sor,
                               "Step 2: statistical outlier removal K,STD: K neighbours [count] >= 1, threshold = "
                               "mean + STD * stddev of the mean neighbour distance, STD >= 0 (e.g. 6,1.0). Off "
                               "unless given")
                   ->type_name("K,STD");
  o->radius_opt = cmd->add_option("--radius-outliers", o->radius_outliers,
                                  "Step 3: radius outlier removal R,N: remove points with fewer than N [count] >= 1 "
                                  "other points within R [input units] > 0 (e.g. 0.05,4). Off unless given")
                      ->type_name("R,N");
  o->voxel_opt = cmd->add_option("--voxel", o->voxel,
                                 "Step 4: voxel-grid downsampling, voxel edge length [input units, e.g. m], > 0. "
                                 "Off unless given")
                    ->type_name("S");
  cmd->add_option("--report", o->report, "Write a JSON report: per step the points kept and removed, timings")
      ->type_name("R.json");
  add_input_format_option(*cmd, o->common);
  add_output_options(*cmd, o->common);
  add_threads_option(*cmd, o->common);
  add_quiet_flag(*cmd, o->common);
  cmd->callback([o] { run_filter(*o); });
}

}  // namespace svkit::cli
