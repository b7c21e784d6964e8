// svkit synth lidar: a synthetic Velodyne HDL-32E revolution over a seeded
// random scene (ground, walls, boxes, poles, people) with exact per-point
// ground truth. The library side is svkit/synth.h.
// svkit synth bin: a pile of tee pipes or elbows on a table seen by a
// structured-light depth camera, with labels, poses and the part template.
// The library side is svkit/synth_bin.h.
#include <array>
#include <chrono>
#include <cstdio>
#include <iostream>
#include <memory>
#include <string>

#include "cli_common.h"
#include "commands.h"
#include "svkit/error.h"
#include "svkit/io.h"
#include "svkit/parallel.h"
#include "svkit/synth.h"
#include "svkit/synth_bin.h"

namespace svkit::cli {
namespace {

struct SynthLidarOptions {
  CommonOptions common;
  std::string output;
  std::string labels;
  std::string report;
  std::string scene = "random";
  std::string sensor;  // "X,Y,Z", empty = origin
  SynthSceneParams scene_params;
  SynthLidarParams lidar_params;
};

void run_synth_lidar(SynthLidarOptions o) {
  const auto start = std::chrono::steady_clock::now();
  if (o.scene == "flat") {
    o.scene_params.flat = true;
  } else if (o.scene != "random") {
    throw InvalidArgument("--scene must be 'random' or 'flat', got '" + o.scene + "'");
  }
  if (!o.sensor.empty()) o.lidar_params.sensor_position = parse_vector3(o.sensor, "--sensor");
  o.lidar_params.seed = o.scene_params.seed;
  // Resolve the output format before the work, so a bad extension fails fast.
  const FileFormat out_format = resolve_format(o.common.output_format, o.output);
  ThreadLimit threads(o.common.threads);

  const SynthLidarFrame frame = synth_lidar_frame(o.scene_params, o.lidar_params);
  OutputSet outputs;
  write_point_cloud(outputs.stage(o.output), frame.cloud, write_options(o.common));
  if (!o.labels.empty()) write_synth_labels(outputs.stage(o.labels), frame);

  std::array<std::size_t, 5> objects{}, points{};
  for (auto c : frame.object_class) ++objects[static_cast<std::size_t>(c)];
  for (std::size_t i = 0; i < frame.cloud.size(); ++i) ++points[static_cast<std::size_t>(frame.point_class(i))];
  constexpr std::array<SynthClass, 5> kClasses = {SynthClass::Ground, SynthClass::Wall, SynthClass::Box,
                                                  SynthClass::Pole, SynthClass::Person};
  if (!o.report.empty()) {
    nlohmann::ordered_json j;
    j["points"] = frame.cloud.size();
    j["rays"] = frame.rays;
    j["rays_without_return"] = frame.rays_without_return;
    j["seed"] = o.scene_params.seed;
    j["scene"] = o.scene;
    j["sensor"] = to_json(frame.sensor_position);
    j["sensor_height"] = o.scene_params.sensor_height;
    j["noise_sigma"] = o.lidar_params.noise_sigma;
    j["max_range"] = o.lidar_params.max_range;
    nlohmann::ordered_json per_class = nlohmann::ordered_json::object();
    for (auto c : kClasses) {
      const auto k = static_cast<std::size_t>(c);
      per_class[std::string(to_string(c))] = {{"objects", objects[k]}, {"points", points[k]}};
    }
    j["classes"] = per_class;
    j["timing_ms"] = ms_since(start);
    write_json(outputs.stage(o.report), j);
  }
  outputs.commit();
  if (!o.common.quiet) {
    std::cout << "wrote " << frame.cloud.size() << " points (" << frame.rays << " rays) to " << o.output << " ("
              << to_string(out_format) << ")";
    if (!o.labels.empty()) std::cout << ", labels to " << o.labels;
    std::cout << "\n";
    for (auto c : kClasses) {
      const auto k = static_cast<std::size_t>(c);
      std::cout << "  " << to_string(c) << ": " << objects[k] << " objects, " << points[k] << " points\n";
    }
  }
}

struct SynthBinOptions {
  CommonOptions common;
  std::string part = "tee";
  std::string output;
  std::string labels;
  std::string poses;
  std::string template_mesh;
  std::string template_cloud;
  SynthBinParams params;
};

void run_synth_bin(SynthBinOptions o) {
  const auto start = std::chrono::steady_clock::now();
  o.params.part = parse_bin_part(o.part);
  o.params.validate();
  const FileFormat out_format = resolve_format(o.common.output_format, o.output);
  ThreadLimit threads(o.common.threads);

  const SynthBinScene scene = synth_bin(o.params);
  OutputSet outputs;
  write_point_cloud(outputs.stage(o.output), scene.cloud, write_options(o.common));
  if (!o.labels.empty()) {
    // One label per point of the written file: PCD keeps the organised
    // layout (lost pixels are NaN points, label 0), other formats store the
    // returns only.
    if (out_format == FileFormat::Pcd)
      write_labels(outputs.stage(o.labels), to_file_order<std::int32_t>(scene.cloud, scene.cloud.labels, 0));
    else
      write_labels(outputs.stage(o.labels), scene.cloud.labels);
  }
  if (!o.poses.empty()) write_bin_poses(outputs.stage(o.poses), scene);
  if (!o.template_mesh.empty()) write_mesh(outputs.stage(o.template_mesh), scene.part_template.mesh);
  if (!o.template_cloud.empty()) write_point_cloud(outputs.stage(o.template_cloud), scene.part_template.cloud);
  outputs.commit();
  if (!o.common.quiet) {
    std::cout << "wrote " << scene.cloud.size() << " points (" << o.params.image_width << " x " << o.params.image_height
              << " depth image) of a pile of " << scene.poses.size() << " " << to_string(o.params.part) << "s to "
              << o.output << " (" << to_string(out_format) << ") in " << static_cast<long>(ms_since(start))
              << " ms (placement " << static_cast<long>(scene.placement_ms) << " ms, depth image "
              << static_cast<long>(scene.camera_ms) << " ms)\n";
    std::size_t on_parts = 0;
    for (auto n : scene.part_points) on_parts += n;
    std::cout << "  " << on_parts << " points on parts, " << scene.adhesion_points << " adhesion and "
              << scene.flying_points << " flying points (label 0)\n";
    for (std::size_t k = 0; k < scene.poses.size(); ++k) {
      char buf[128];
      std::snprintf(buf, sizeof buf, "  part %2zu: %6zu points, %4.1f%% of its surface visible, top at z = %.1f mm\n",
                    k + 1, scene.part_points[k], 100.0 * scene.visible_fraction[k], scene.poses[k](2, 3));
      std::cout << buf;
    }
  }
}

}  // namespace

void add_synth_command(CLI::App& app) {
  CLI::App* synth = app.add_subcommand("synth", "Synthetic data with exact ground truth");
  synth->require_subcommand(1);

  auto o = std::make_shared<SynthLidarOptions>();
  CLI::App* cmd = synth->add_subcommand(
      "lidar",
      "A Velodyne HDL-32E revolution (32 lasers, -30.67..+10.67 deg, ~2170 firings) ray-cast over a seeded random "
      "scene of ground, walls, boxes, poles and people. The sensor sits at the origin (or --sensor), the ground at "
      "z = -sensor-height. The cloud keeps intensity (0-255) and, in PCD/PLY/nuScenes files, the ring (0 = lowest "
      "laser) and the object id as label. --labels writes one line per point, in cloud order: '<object id> <class>', "
      "class in ground, wall, box, pole, person");
  cmd->add_option("-o,--output", o->output, "Output cloud; format by extension (.bin = KITTI float32 x y z intensity)")
      ->required();
  cmd->add_option("--labels", o->labels, "Ground-truth label file: '<object id> <class>' per point");
  cmd->add_option("--report", o->report, "JSON summary: points, rays, objects and points per class");
  cmd->add_option("--seed", o->scene_params.seed, "Seed of the scene layout and of the range noise")
      ->capture_default_str();
  cmd->add_option("--scene", o->scene, "random: ground + walls, boxes, poles, people; flat: ground plane only")
      ->capture_default_str();
  cmd->add_option("--sensor-height", o->scene_params.sensor_height, "Sensor height above the ground [m], > 0")
      ->capture_default_str();
  cmd->add_option("--noise", o->lidar_params.noise_sigma, "Gaussian range noise, standard deviation [m], >= 0")
      ->capture_default_str();
  cmd->add_option("--max-range", o->lidar_params.max_range, "Returns beyond this range are dropped [m]")
      ->capture_default_str();
  cmd->add_option("--min-range", o->lidar_params.min_range, "Returns closer than this are dropped [m]")
      ->capture_default_str();
  cmd->add_option("--azimuth-steps", o->lidar_params.azimuth_steps, "Firings per revolution, >= 1")
      ->capture_default_str();
  cmd->add_option("--dropout", o->lidar_params.dropout, "Probability that a return is lost, [0, 1)")
      ->capture_default_str();
  cmd->add_option("--sensor", o->sensor, "Sensor position X,Y,Z [m] (the scene stays around the origin)");
  cmd->add_option("--extent", o->scene_params.extent, "Objects within this distance of the sensor [m]")
      ->capture_default_str();
  cmd->add_option("--walls", o->scene_params.walls, "Number of walls, 0..1000")->capture_default_str();
  cmd->add_option("--boxes", o->scene_params.boxes, "Number of boxes, 0..1000")->capture_default_str();
  cmd->add_option("--poles", o->scene_params.poles, "Number of poles, 0..1000")->capture_default_str();
  cmd->add_option("--people", o->scene_params.people, "Number of people, 0..1000")->capture_default_str();
  add_output_options(*cmd, o->common);
  add_threads_option(*cmd, o->common);
  add_quiet_flag(*cmd, o->common);
  cmd->callback([o] { run_synth_lidar(*o); });

  auto b = std::make_shared<SynthBinOptions>();
  CLI::App* bin = synth->add_subcommand(
      "bin",
      "A pile of tee pipes (reducing tee 42.4 x 33.7 mm, 130 mm run) or 90 degree elbows (OD 33.7 mm, bend radius "
      "50 mm) dropped onto a table (z = 0, millimetres) and seen from above by a structured-light depth camera "
      "(organised image, depth noise growing with depth, lost pixels at grazing angles and in the projector's "
      "shadow), with adhesion points bridging touching parts. The cloud's label is the part (1..K, placement "
      "order), 0 for table, adhesion and flying pixels. --labels writes one label per point of the written file "
      "(PCD: organised, lost pixels 0), --poses the template-to-scene pose of every part, --template the part mesh "
      "(PLY with vertex normals, template frame).");
  bin->add_option("--part", b->part, "tee or elbow")->capture_default_str();
  bin->add_option("--seed", b->params.seed, "Seed of the pile and of the sensor noise")->capture_default_str();
  bin->add_option("--parts", b->params.parts, "Parts in the pile, >= 1 (S2: 8-14)")->capture_default_str();
  bin->add_option("-o,--output", b->output, "Output cloud; format by extension")->required();
  bin->add_option("--labels", b->labels, "Ground-truth label file: one integer per point of the written file");
  bin->add_option("--poses", b->poses, "Ground-truth poses (JSON)");
  bin->add_option("--template", b->template_mesh, "Template mesh of the part (.ply/.off/.obj)");
  bin->add_option("--template-cloud", b->template_cloud, "Dense template surface sample with normals");
  bin->add_option("--camera-height", b->params.camera_height, "Camera above the table [mm], > 0")
      ->capture_default_str();
  bin->add_option("--width", b->params.image_width, "Depth image width [pixels]")->capture_default_str();
  bin->add_option("--height", b->params.image_height, "Depth image height [pixels]")->capture_default_str();
  bin->add_option("--fov", b->params.fov_deg, "Horizontal field of view [deg]")->capture_default_str();
  bin->add_option("--noise", b->params.depth_noise, "Depth noise sigma at the table [mm], grows with depth squared")
      ->capture_default_str();
  bin->add_option("--adhesion", b->params.adhesion, "Adhesion scale, [0, 10]; 0 = none")->capture_default_str();
  bin->add_option("--flying-pixels", b->params.flying_pixels, "Flying-pixel probability at part edges, [0, 1]")
      ->capture_default_str();
  bin->add_option("--density", b->params.pile_density, "Pile density (higher = smaller area, more stacking)")
      ->capture_default_str();
  add_output_options(*bin, b->common);
  add_threads_option(*bin, b->common);
  add_quiet_flag(*bin, b->common);
  bin->callback([b] { run_synth_bin(*b); });
}

}  // namespace svkit::cli
