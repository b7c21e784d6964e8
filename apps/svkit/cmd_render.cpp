// svkit render INPUT -o out.png|.jpg: a picture of a mesh or a point cloud
// (and optionally a point cloud on top of a mesh, or a template at the poses
// svkit localize found), coloured by an attribute, from svkit's own software
// renderer (svkit/render.h).
#include <cmath>
#include <iostream>
#include <memory>
#include <string>

#include "cli_common.h"
#include "commands.h"
#include "svkit/error.h"
#include "svkit/io.h"
#include "svkit/render.h"

namespace svkit::cli {
namespace {

struct RenderOptions {
  CommonOptions common;
  std::string input;
  std::string output;
  std::string points;
  std::string labels;
  std::string poses, template_path;
  std::string color_by = "auto";
  ViewpointOption sensor;
  std::string eye, target, up;
  std::string point_color;
  bool no_legend = false;
  int jpeg_quality = 90;
  RenderParams params;
  ColorParams color;
};

Rgb parse_rgb(const std::string& text, const std::string& option) {
  const Eigen::Vector3d v = parse_vector3(text, option);
  for (int i = 0; i < 3; ++i)
    if (v[i] < 0 || v[i] > 255 || v[i] != std::floor(v[i]))
      throw InvalidArgument(option + ": expected R,G,B integers in 0..255, got '" + text + "'");
  return Rgb{std::uint8_t(v.x()), std::uint8_t(v.y()), std::uint8_t(v.z())};
}

using Layer = InputLayer;

/// --labels: the file's ids (column 0; for sharp the flag in column 1, as
/// svkit mesh --supervoxels writes "supervoxel_id sharp") as the vertex
/// property that `by` reads.
void attach_labels(Layer& layer, const std::string& path, ColorBy by) {
  const char* name = by == ColorBy::Supervoxel ? "supervoxel_id" : by == ColorBy::Sharp ? "sharp" : "label";
  if (by != ColorBy::Label && by != ColorBy::Instance && by != ColorBy::Supervoxel && by != ColorBy::Sharp)
    throw InvalidArgument("--labels goes with --color-by label, instance, supervoxel or sharp, not " +
                          std::string(to_string(by)));
  const std::vector<std::int32_t> ids = read_labels(path, by == ColorBy::Sharp ? 1 : 0);
  if (ids.size() != layer.file_points())
    throw InvalidArgument("--labels '" + path + "': " + std::to_string(ids.size()) + " labels for " +
                          std::to_string(layer.file_points()) + " points in the file (one per line, in file order)");
  VertexProperty prop{name, VertexProperty::Type::Int32, std::vector<double>(layer.mesh.num_vertices())};
  for (std::size_t i = 0; i < prop.values.size(); ++i)
    prop.values[i] = ids[layer.cloud.empty() ? i : layer.cloud.index_in_file(i)];
  std::erase_if(layer.mesh.vertex_properties, [&](const VertexProperty& p) { return p.name == name; });
  layer.mesh.vertex_properties.push_back(std::move(prop));
}

/// The template at each pose, in the pose's id colour: faces join `mesh`, a
/// template without faces joins the points. Returns the legend lines.
std::vector<LegendEntry> add_posed_templates(const RenderOptions& o, TriangleMesh& mesh,
                                             std::vector<Eigen::Vector3d>& points, std::vector<Rgb>& point_colors) {
  const std::vector<LabelledPose> poses = read_poses(o.poses);
  const TriangleMesh tpl = read_layer(o.template_path, ReadOptions{}).mesh;
  const bool faces = !tpl.faces.empty();
  if (faces) {  // one colour per vertex from here on; the rest of the mesh keeps its own
    if (mesh.vertex_colors.empty()) mesh.vertex_colors.assign(mesh.num_vertices(), o.params.mesh_color);
    mesh.vertex_normals.clear();
    mesh.vertex_properties.clear();
  } else if (point_colors.empty()) {
    point_colors.assign(points.size(), o.params.point_color);
  }
  std::vector<LegendEntry> legend;
  for (std::size_t k = 0; k < poses.size(); ++k) {
    const std::int64_t id = poses[k].label != 0 ? poses[k].label : static_cast<std::int64_t>(k + 1);
    const Rgb color = id_color(id);
    const Eigen::Matrix3d r = poses[k].pose.topLeftCorner<3, 3>();
    const Eigen::Vector3d t = poses[k].pose.topRightCorner<3, 1>();
    const auto base = static_cast<std::uint32_t>(mesh.num_vertices());
    for (const auto& v : tpl.vertices) {
      const Eigen::Vector3d p = r * v + t;
      if (faces) {
        mesh.vertices.push_back(p);
        mesh.vertex_colors.push_back(color);
      } else {
        points.push_back(p);
        point_colors.push_back(color);
      }
    }
    if (faces)
      for (const auto& f : tpl.faces) mesh.faces.push_back({f[0] + base, f[1] + base, f[2] + base});
    if (legend.size() < static_cast<std::size_t>(o.color.legend_entries))
      legend.push_back({color, "pose " + std::to_string(id)});
  }
  if (poses.size() > legend.size())
    legend.push_back({std::nullopt, "+ " + std::to_string(poses.size() - legend.size()) + " more"});
  return legend;
}

void run_render(RenderOptions o) {
  if (!o.eye.empty()) o.params.eye = parse_vector3(o.eye, "--eye");
  if (!o.target.empty()) o.params.target = parse_vector3(o.target, "--target");
  if (!o.up.empty()) o.params.up = parse_vector3(o.up, "--up");
  if (!o.point_color.empty()) o.params.point_color = parse_rgb(o.point_color, "--point-color");
  else if (!o.poses.empty()) o.params.point_color = Rgb{170, 170, 170};  // grey scene under coloured poses
  if (!o.poses.empty()) o.params.point_depth_bias = -o.params.point_depth_bias;  // templates over the points they fit
  o.sensor.check("--sensor");
  o.color.by = parse_color_by(o.color_by);
  o.params.validate();
  o.color.validate();
  (void)image_format(o.output);  // the extension is checked before anything is read
  if (o.jpeg_quality < 1 || o.jpeg_quality > 100)
    throw InvalidArgument("--quality must be 1..100, got " + std::to_string(o.jpeg_quality));
  if (o.poses.empty() != o.template_path.empty()) throw InvalidArgument("--poses and --template go together");

  const ReadOptions ropt = read_options(o.common);
  Layer input = read_layer(o.input, ropt);
  Layer overlay;
  if (!o.points.empty()) overlay = read_layer(o.points, ReadOptions{});
  // The points drawn: --points, else the input's vertices when it has no faces.
  const bool input_is_points = input.mesh.faces.empty();
  Layer* colored = !o.points.empty() ? &overlay : &input;
  if (!o.labels.empty()) attach_labels(*colored, o.labels, o.color.by);
  // --sensor, else the input's recorded sensor (PCD VIEWPOINT), else the overlay's, else the origin.
  o.params.sensor = o.sensor.resolve(input.cloud.sensor_origin ? input.cloud : overlay.cloud);
  Coloring coloring = color_vertices(colored->mesh, o.color);
  const ColorBy by = o.color.by;
  o.params.nearest_vertex_color =
      by == ColorBy::Label || by == ColorBy::Instance || by == ColorBy::Supervoxel || by == ColorBy::Sharp;

  TriangleMesh mesh;
  std::vector<Rgb> point_colors;
  std::vector<Eigen::Vector3d> points;
  if (!o.points.empty() || input_is_points) {
    points = colored->mesh.vertices;
    point_colors = std::move(coloring.colors);
    if (!input_is_points) mesh = std::move(input.mesh);
  } else {
    mesh = std::move(input.mesh);
    if (!coloring.colors.empty()) mesh.vertex_colors = std::move(coloring.colors);
  }
  if (!o.poses.empty()) {
    const std::vector<LegendEntry> lines = add_posed_templates(o, mesh, points, point_colors);
    Legend& legend = coloring.legend;
    if (legend.title.empty()) legend.title = "poses";
    legend.entries.insert(legend.entries.end(), lines.begin(), lines.end());
  }
  RenderCamera cam;
  Image img = render_mesh(mesh, o.params, points, point_colors, &cam);
  if (!o.no_legend) draw_legend(img, coloring.legend);
  OutputSet outputs;
  write_image(outputs.stage(o.output), img, o.jpeg_quality);
  outputs.commit();
  if (!o.common.quiet) {
    std::cout << "wrote " << img.width << " x " << img.height << " px to " << o.output << " (" << mesh.num_faces()
              << " faces, " << points.size() << " points, colour by " << to_string(o.color.by)
              << "); camera " << (cam.lidar_frame ? "(LiDAR frame view) " : "") << "--eye " << cam.eye.x() << ","
              << cam.eye.y() << "," << cam.eye.z() << " --target " << cam.target.x() << "," << cam.target.y() << ","
              << cam.target.z() << "\n";
  }
}

}  // namespace

void add_render_command(CLI::App& app) {
  auto o = std::make_shared<RenderOptions>();
  CLI::App* cmd = app.add_subcommand(
      "render",
      "Render a triangle mesh (PLY, OFF, OBJ) or a point cloud (any readable format; a PLY without faces is drawn as "
      "points) to PNG or JPEG with svkit's software renderer: z-buffer, Lambert shading, optional wireframe, points "
      "coloured by an attribute with a legend. Default camera: a bird's-eye oblique view of the bounding box; for a "
      "LiDAR frame (sensor inside the box, box at least --lidar-min-extent wide) the --lidar-view disc around the "
      "sensor");
  cmd->add_option("INPUT", o->input, "Input mesh or point cloud")->required();
  cmd->add_option("-o,--output", o->output, "Output picture: .png, or .jpg / .jpeg")->required();
  cmd->add_option("--color-by", o->color_by,
                  "Colour points (or, without points, the mesh vertices) by: auto (own colours if any), label, "
                  "instance, supervoxel, rgb, intensity, height, sharp, normal")
      ->capture_default_str();
  cmd->add_option("--labels", o->labels,
                  "Label file for --color-by label|instance|supervoxel|sharp: one line per point of the coloured file, "
                  "in file order (svkit segment --labels, svkit mesh --supervoxels: 'supervoxel_id sharp')");
  cmd->add_flag("--no-legend", o->no_legend, "Draw no legend or colour bar");
  cmd->add_option("--legend-entries", o->color.legend_entries, "Ids listed in the legend, 0..256")->capture_default_str();
  add_lidar_camera_options(*cmd, o->sensor, o->params);
  cmd->add_option("--width", o->params.width, "Image width [px], 1..16384")->capture_default_str();
  cmd->add_option("--height", o->params.height, "Image height [px], 1..16384")->capture_default_str();
  cmd->add_option("--eye", o->eye, "Camera position X,Y,Z (default: above the box, from the south-west)");
  cmd->add_option("--target", o->target, "Point the camera looks at X,Y,Z (default: the box centre)");
  cmd->add_option("--up", o->up, "World direction that is up in the picture X,Y,Z (default 0,0,1)");
  cmd->add_option("--fov", o->params.fov_deg, "Vertical field of view [deg], (0, 170)")->capture_default_str();
  cmd->add_flag("--ortho", o->params.orthographic, "Parallel projection");
  cmd->add_option("--ortho-height", o->params.ortho_height, "Orthographic view height [input units], 0 = fit");
  cmd->add_option("--points", o->points, "Point cloud to draw on top of the mesh");
  cmd->add_option("--poses", o->poses,
                  "Poses to draw --template at, one colour each: svkit localize's poses.json (failed instances left "
                  "out), svkit synth bin --poses, svkit register's --report or its 4x4 text output");
  cmd->add_option("--template", o->template_path, "Part (mesh or cloud) drawn at each of --poses, template -> scene");
  cmd->add_option("--point-size", o->params.point_size_px, "Point square side [px], 1..64")->capture_default_str();
  cmd->add_option("--point-color", o->point_color, "Colour of points without a colouring, R,G,B (0..255); default 20,90,200, with --poses 170,170,170");
  cmd->add_flag("--wireframe", o->params.wireframe, "Darken triangle edges");
  cmd->add_option("--supersample", o->params.supersample, "Samples per pixel side, 1..4 (anti-aliasing)")
      ->capture_default_str();
  cmd->add_option("--ambient", o->params.ambient, "Ambient light share, 0..1")->capture_default_str();
  cmd->add_option("--quality", o->jpeg_quality, "JPEG quality, 1..100")->capture_default_str();
  add_input_format_option(*cmd, o->common);
  add_quiet_flag(*cmd, o->common);
  cmd->callback([o] { run_render(*o); });
}

}  // namespace svkit::cli
