// svkit convert IN OUT: rewrite a point cloud (all attributes) or a triangle
// mesh in another format or encoding.
#include <iostream>
#include <memory>
#include <string>

#include "cli_common.h"
#include "commands.h"
#include "svkit/io.h"

namespace svkit::cli {
namespace {

struct ConvertOptions {
  CommonOptions common;
  std::string input;
  std::string output;
};

bool is_mesh_format(FileFormat f) { return f == FileFormat::Ply || f == FileFormat::Off || f == FileFormat::Obj; }

void run_convert(const ConvertOptions& o) {
  const ReadOptions ropt = read_options(o.common);
  const WriteOptions wopt = write_options(o.common);
  const FileFormat out_format = resolve_format(o.common.output_format, o.output);

  FileInfo info;
  PointCloud cloud = read_point_cloud(o.input, ropt, &info);
  if (info.faces > 0 && is_mesh_format(info.format) && is_mesh_format(out_format)) {
    // Mesh to mesh: keep the faces. Mesh to a point format writes the vertices.
    const TriangleMesh mesh = read_mesh(o.input, ropt);
    write_mesh(o.output, mesh, wopt);
    if (!o.common.quiet) {
      std::cout << "wrote " << mesh.num_vertices() << " vertices and " << mesh.num_faces() << " faces to "
                << o.output << " (" << to_string(out_format) << ")\n";
    }
    return;
  }
  write_point_cloud(o.output, cloud, wopt);
  if (!o.common.quiet) {
    // The encoding only means something for PCD and PLY.
    const bool encoded = out_format == FileFormat::Pcd || out_format == FileFormat::Ply;
    std::cout << "wrote " << cloud.size() << " points to " << o.output << " (" << to_string(out_format)
              << (encoded ? ", " + o.common.encoding : std::string()) << ")\n";
  }
}

}  // namespace

void add_convert_command(CLI::App& app) {
  auto o = std::make_shared<ConvertOptions>();
  CLI::App* cmd = app.add_subcommand(
      "convert",
      "Convert a point cloud with all its attributes (or a mesh, when both files are mesh formats) to another "
      "format or encoding. Invalid (NaN) points are dropped, except that an organised cloud written to PCD keeps "
      "its layout");
  cmd->add_option("IN", o->input, "Input point cloud or mesh")->required();
  cmd->add_option("OUT", o->output, "Output file (written to a temporary name, then renamed)")->required();
  add_input_format_option(*cmd, o->common);
  add_output_options(*cmd, o->common);
  add_quiet_flag(*cmd, o->common);
  cmd->callback([o] { run_convert(*o); });
}

}  // namespace svkit::cli
