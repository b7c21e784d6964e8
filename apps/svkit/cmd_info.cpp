// svkit info FILE: what a point-cloud or mesh file holds: format, encoding,
// fields, stored and finite points, organised size, bounding box, median
// point spacing, faces.
#include <cstdio>
#include <iostream>
#include <memory>
#include <sstream>
#include <string>

#include "cli_common.h"
#include "commands.h"
#include "svkit/io.h"
#include "svkit/neighbors.h"
#include "svkit/point_cloud.h"

namespace svkit::cli {
namespace {

struct InfoOptions {
  CommonOptions common;
  std::string input;
  bool json = false;
};

bool is_mesh_format(FileFormat f) { return f == FileFormat::Ply || f == FileFormat::Off || f == FileFormat::Obj; }

std::string attributes_of(const PointCloud& c) {
  std::string s;
  auto add = [&](bool has, const char* name) {
    if (!has) return;
    if (!s.empty()) s += ' ';
    s += name;
  };
  add(c.has_normals(), "normals");
  add(c.has_intensity(), "intensity");
  add(c.has_ring(), "ring");
  add(c.has_colors(), "colors");
  add(c.has_labels(), "labels");
  return s.empty() ? "none" : s;
}

std::string vec3(const Eigen::Vector3d& v) {
  char buf[128];
  std::snprintf(buf, sizeof buf, "%.6g %.6g %.6g", v.x(), v.y(), v.z());
  return buf;
}

void run_info(const InfoOptions& o) {
  FileInfo info;
  const PointCloud cloud = read_point_cloud(o.input, read_options(o.common), &info);
  const BoundingBox box = bounding_box(cloud.positions);
  const NeighborIndex index(cloud.positions);
  const double spacing = median_spacing(index);
  const bool mesh_file = is_mesh_format(info.format);
  // The organised size is taken from the cloud (0 x 0 when unorganised): a PCD
  // header says WIDTH N HEIGHT 1 for an unorganised cloud.

  if (o.json) {
    nlohmann::ordered_json j;
    j["file"] = o.input;
    j["format"] = std::string(to_string(info.format));
    j["encoding"] = info.encoding;
    j["fields"] = info.fields;
    j["stored_points"] = info.stored_points;
    j["finite_points"] = cloud.size();
    j["organised"] = cloud.is_organised();
    j["width"] = cloud.width;
    j["height"] = cloud.height;
    j["attributes"] = attributes_of(cloud);
    if (box.empty) {
      j["bounding_box"] = nullptr;
    } else {
      j["bounding_box"] = {{"min", to_json(box.min)}, {"max", to_json(box.max)}, {"size", to_json(box.max - box.min)}};
    }
    j["median_spacing"] = spacing;
    if (mesh_file) j["faces"] = info.faces;
    std::cout << j.dump(2) << "\n";
    return;
  }

  std::ostringstream out;
  std::string fields;
  for (const auto& f : info.fields) fields += (fields.empty() ? "" : " ") + f;
  out << "file            " << o.input << "\n"
      << "format          " << to_string(info.format) << "\n"
      << "encoding        " << info.encoding << "\n"
      << "fields          " << fields << "\n"
      << "attributes      " << attributes_of(cloud) << "\n"
      << "stored points   " << info.stored_points << "\n"
      << "finite points   " << cloud.size() << "\n"
      << "organised       ";
  if (cloud.is_organised()) {
    out << cloud.width << " x " << cloud.height << "\n";
  } else {
    out << "no\n";
  }
  if (box.empty) {
    out << "bounding box    empty\n";
  } else {
    out << "bounding box    min " << vec3(box.min) << "\n"
        << "                max " << vec3(box.max) << "\n"
        << "                size " << vec3(box.max - box.min) << "\n";
  }
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.6g", spacing);
  out << "median spacing  " << buf << " (nearest-neighbour distance, input units)\n";
  if (mesh_file) out << "faces           " << info.faces << "\n";
  std::cout << out.str();
}

}  // namespace

void add_info_command(CLI::App& app) {
  auto o = std::make_shared<InfoOptions>();
  CLI::App* cmd = app.add_subcommand("info", "Describe a point-cloud or mesh file: format, fields, point counts, "
                                             "organised size, bounding box, median spacing, faces");
  cmd->add_option("FILE", o->input, "Input point cloud or mesh")->required();
  add_input_format_option(*cmd, o->common);
  cmd->add_flag("--json", o->json, "Print the description as JSON on stdout");
  cmd->callback([o] { run_info(*o); });
}

}  // namespace svkit::cli
