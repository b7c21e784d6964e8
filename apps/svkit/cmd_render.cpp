// svkit render MESH -o out.png: a picture of a mesh (and optionally a point
// cloud on top) from svkit's own software renderer (svkit/render.h).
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
  std::string eye, target, up;
  std::string point_color;
  RenderParams params;
};

Rgb parse_rgb(const std::string& text, const std::string& option) {
  const Eigen::Vector3d v = parse_vector3(text, option);
  for (int i = 0; i < 3; ++i)
    if (v[i] < 0 || v[i] > 255 || v[i] != std::floor(v[i]))
      throw InvalidArgument(option + ": expected R,G,B integers in 0..255, got '" + text + "'");
  return Rgb{std::uint8_t(v.x()), std::uint8_t(v.y()), std::uint8_t(v.z())};
}

void run_render(RenderOptions o) {
  if (!o.eye.empty()) o.params.eye = parse_vector3(o.eye, "--eye");
  if (!o.target.empty()) o.params.target = parse_vector3(o.target, "--target");
  if (!o.up.empty()) o.params.up = parse_vector3(o.up, "--up");
  if (!o.point_color.empty()) o.params.point_color = parse_rgb(o.point_color, "--point-color");
  o.params.validate();
  const TriangleMesh mesh = read_mesh(o.input, read_options(o.common));
  PointCloud cloud;
  if (!o.points.empty()) cloud = read_point_cloud(o.points);
  RenderCamera cam;
  const Image img = render_mesh(mesh, o.params, cloud.positions, {}, &cam);
  OutputSet outputs;
  write_png(outputs.stage(o.output), img);
  outputs.commit();
  if (!o.common.quiet) {
    std::cout << "wrote " << img.width << " x " << img.height << " px to " << o.output << " (" << mesh.num_faces()
              << " faces";
    if (!o.points.empty()) std::cout << ", " << cloud.size() << " points";
    std::cout << "); camera --eye " << cam.eye.x() << "," << cam.eye.y() << "," << cam.eye.z() << " --target "
              << cam.target.x() << "," << cam.target.y() << "," << cam.target.z() << "\n";
  }
}

}  // namespace

void add_render_command(CLI::App& app) {
  auto o = std::make_shared<RenderOptions>();
  CLI::App* cmd = app.add_subcommand(
      "render",
      "Render a triangle mesh (PLY, OFF, OBJ) to PNG with svkit's software renderer: z-buffer, Lambert shading with "
      "the vertex colours, optional wireframe and point overlay. Default camera: a bird's-eye oblique view of the "
      "mesh's bounding box");
  cmd->add_option("MESH", o->input, "Input mesh")->required();
  cmd->add_option("-o,--output", o->output, "Output PNG")->required();
  cmd->add_option("--width", o->params.width, "Image width [px]")->capture_default_str();
  cmd->add_option("--height", o->params.height, "Image height [px]")->capture_default_str();
  cmd->add_option("--eye", o->eye, "Camera position X,Y,Z (default: above the box, from the south-west)");
  cmd->add_option("--target", o->target, "Point the camera looks at X,Y,Z (default: the box centre)");
  cmd->add_option("--up", o->up, "World direction that is up in the picture X,Y,Z (default 0,0,1)");
  cmd->add_option("--fov", o->params.fov_deg, "Vertical field of view [deg]")->capture_default_str();
  cmd->add_flag("--ortho", o->params.orthographic, "Parallel projection");
  cmd->add_option("--ortho-height", o->params.ortho_height, "Orthographic view height [input units], 0 = fit");
  cmd->add_option("--points", o->points, "Point cloud to draw on top of the mesh");
  cmd->add_option("--point-size", o->params.point_size_px, "Point square side [px]")->capture_default_str();
  cmd->add_option("--point-color", o->point_color, "Point colour R,G,B (0..255)");
  cmd->add_flag("--wireframe", o->params.wireframe, "Darken triangle edges");
  cmd->add_option("--supersample", o->params.supersample, "Samples per pixel side, 1..4 (anti-aliasing)")
      ->capture_default_str();
  cmd->add_option("--ambient", o->params.ambient, "Ambient light share, 0..1")->capture_default_str();
  add_input_format_option(*cmd, o->common);
  add_quiet_flag(*cmd, o->common);
  cmd->callback([o] { run_render(*o); });
}

}  // namespace svkit::cli
