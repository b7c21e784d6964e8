// svkit view INPUT... -o scene.html: one self-contained HTML page (three.js
// bundled in, geometry embedded) to look at meshes and point clouds in a
// browser, offline, with the colours and default camera of svkit render.
#include <algorithm>
#include <array>
#include <bit>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <memory>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "cli_common.h"
#include "commands.h"
#include "svkit/error.h"
#include "svkit/io.h"
#include "svkit/render.h"
#include "view_assets.h"

namespace svkit::cli {
namespace {

using ojson = nlohmann::ordered_json;

struct ViewOptions {
  CommonOptions common;
  std::vector<std::string> inputs;
  std::string output;
  std::string report;
  std::string color_by = "auto";
  std::string title;
  std::string eye, target, up;
  ViewpointOption sensor;
  std::size_t budget = 1'000'000;
  int point_size = 2;
  RenderParams params;
  ColorParams color;
  ViewOptions() { color.legend_entries = 256; }
};

/// The colour choices, in the order the page lists them.
constexpr std::array kChoices{ColorBy::Auto,      ColorBy::Rgb,       ColorBy::Label,  ColorBy::Instance,
                              ColorBy::Supervoxel, ColorBy::Intensity, ColorBy::Height, ColorBy::Sharp,
                              ColorBy::Normal};

std::string base64(const void* data, std::size_t size) {
  static constexpr char kDigits[] = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  const auto* b = static_cast<const std::uint8_t*>(data);
  std::string out;
  out.reserve((size + 2) / 3 * 4);
  for (std::size_t i = 0; i < size; i += 3) {
    const std::uint32_t n = std::uint32_t(b[i]) << 16 | (i + 1 < size ? std::uint32_t(b[i + 1]) << 8 : 0u) |
                            (i + 2 < size ? std::uint32_t(b[i + 2]) : 0u);
    out += kDigits[n >> 18 & 63];
    out += kDigits[n >> 12 & 63];
    out += i + 1 < size ? kDigits[n >> 6 & 63] : '=';
    out += i + 2 < size ? kDigits[n & 63] : '=';
  }
  return out;
}

/// Typed-array bytes are little-endian, as every browser's platform is.
template <class T>
std::string base64_array(const std::vector<T>& v) {
  static_assert(std::endian::native == std::endian::little, "the page reads little-endian arrays");
  return base64(v.data(), v.size() * sizeof(T));
}

ojson rgb_json(Rgb c) { return ojson::array({c.r, c.g, c.b}); }
ojson vec_json(const Eigen::Vector3d& v) { return ojson::array({v.x(), v.y(), v.z()}); }

ojson legend_json(const Legend& legend) {
  ojson j{{"title", legend.title}, {"entries", ojson::array()}, {"bar", legend.bar}};
  for (const LegendEntry& e : legend.entries)
    j["entries"].push_back({{"color", e.swatch ? rgb_json(*e.swatch) : ojson(nullptr)}, {"text", e.text}});
  if (legend.bar) {
    j["min"] = legend.min;
    j["max"] = legend.max;
    constexpr int kStops = 17;  // the scale as svkit colours it, for the page's colour bar
    ojson stops = ojson::array();
    for (int k = 0; k < kStops; ++k) stops.push_back(rgb_json(scalar_color(double(k) / (kStops - 1))));
    j["bar_colors"] = std::move(stops);
  }
  return j;
}

/// Indices of the vertices kept of a point layer of `n` when it may show `k`:
/// k evenly spaced in file order (all when k >= n).
std::vector<std::size_t> thin(std::size_t n, std::size_t k) {
  std::vector<std::size_t> keep;
  if (k >= n) {
    keep.resize(n);
    for (std::size_t i = 0; i < n; ++i) keep[i] = i;
    return keep;
  }
  keep.reserve(k);
  for (std::size_t j = 0; j < k; ++j) keep.push_back(static_cast<std::size_t>((unsigned __int128)j * n / k));
  return keep;
}

/// What a layer shows of each point layer under the budget: the budget split
/// in proportion to the layers' sizes (at least one point each).
std::vector<std::size_t> shares(const std::vector<InputLayer>& layers, std::size_t budget) {
  std::size_t total = 0;
  for (const auto& l : layers)
    if (l.mesh.faces.empty()) total += l.mesh.num_vertices();
  std::vector<std::size_t> k(layers.size());
  for (std::size_t i = 0; i < layers.size(); ++i) {
    const std::size_t n = layers[i].mesh.num_vertices();
    if (!layers[i].mesh.faces.empty() || total <= budget) k[i] = n;
    else k[i] = std::max<std::size_t>(n > 0, static_cast<std::size_t>((unsigned __int128)budget * n / total));
  }
  return k;
}

/// The JSON object the page reads: layers with geometry and every colouring
/// each supports, legends, camera, budget, report.
ojson scene_json(const ViewOptions& o, std::vector<InputLayer>& layers, const RenderCamera& cam,
                 const Eigen::Vector3d& origin, std::size_t& shown_out, std::size_t& total_out) {
  const std::vector<std::size_t> keep_count = shares(layers, o.budget);
  ojson j_layers = ojson::array();
  std::vector<std::string> choices;
  bool chosen_somewhere = false;
  std::string missing_message;
  std::size_t shown = 0, total = 0;
  for (std::size_t li = 0; li < layers.size(); ++li) {
    const TriangleMesh& mesh = layers[li].mesh;
    const bool points = mesh.faces.empty();
    const std::vector<std::size_t> keep = thin(mesh.num_vertices(), keep_count[li]);
    if (points) {
      shown += keep.size();
      total += mesh.num_vertices();
    }
    std::vector<float> pos;
    pos.reserve(3 * keep.size());
    for (std::size_t i : keep)
      for (int a = 0; a < 3; ++a) pos.push_back(static_cast<float>(mesh.vertices[i][a] - origin[a]));
    ojson layer{{"name", std::filesystem::path(o.inputs[li]).filename().string()},
                {"kind", points ? "points" : "mesh"},
                {"vertices_total", mesh.num_vertices()},
                {"vertices_shown", keep.size()},
                {"faces", mesh.num_faces()},
                {"positions", base64_array(pos)}};
    if (!points) {
      std::vector<std::uint32_t> idx;
      idx.reserve(3 * mesh.num_faces());
      for (const auto& f : mesh.faces) idx.insert(idx.end(), f.begin(), f.end());
      layer["indices"] = base64_array(idx);
    }
    ojson colorings = ojson::object();
    for (ColorBy by : kChoices) {
      ColorParams cp = o.color;
      cp.by = by;
      Coloring c;
      try {
        c = color_vertices(mesh, cp);  // over every vertex, so legends and scales are those of svkit render
      } catch (const InvalidArgument& e) {
        if (by == o.color.by && missing_message.empty())
          missing_message = "'" + o.inputs[li] + "': " + e.what();
        continue;
      }
      if (by == o.color.by) chosen_somewhere = true;
      ojson entry{{"colors", nullptr}, {"legend", legend_json(c.legend)}};
      if (!c.colors.empty()) {
        std::vector<std::uint8_t> rgb;
        rgb.reserve(3 * keep.size());
        for (std::size_t i : keep) rgb.insert(rgb.end(), {c.colors[i].r, c.colors[i].g, c.colors[i].b});
        entry["colors"] = base64_array(rgb);
      }
      colorings[std::string(to_string(by))] = std::move(entry);
      if (std::find(choices.begin(), choices.end(), to_string(by)) == choices.end())
        choices.emplace_back(to_string(by));
    }
    layer["colorings"] = std::move(colorings);
    j_layers.push_back(std::move(layer));
  }
  if (!chosen_somewhere) throw InvalidArgument("--color-by " + std::string(to_string(o.color.by)) + ": " + missing_message);
  // The page lists the choices in kChoices order.
  std::vector<std::string> ordered;
  for (ColorBy by : kChoices)
    if (std::find(choices.begin(), choices.end(), to_string(by)) != choices.end()) ordered.emplace_back(to_string(by));

  ojson scene{{"svkit_version", SVKIT_VERSION},
              {"title", o.title},
              {"origin", vec_json(origin)},
              {"camera",
               {{"eye", vec_json(cam.eye - origin)},
                {"target", vec_json(cam.target - origin)},
                {"eye_world", vec_json(cam.eye)},
                {"target_world", vec_json(cam.target)},
                {"up", vec_json(o.params.up)},
                {"fov_deg", o.params.fov_deg},
                {"lidar_frame", cam.lidar_frame},
                {"given", o.params.eye.has_value() || o.params.target.has_value()}}},
              {"background", rgb_json(o.params.background)},
              {"mesh_color", rgb_json(o.params.mesh_color)},
              {"point_color", rgb_json(o.params.point_color)},
              {"wire_color", rgb_json(o.params.wire_color)},
              {"ambient", o.params.ambient},
              {"point_size_px", o.point_size},
              {"budget", o.budget},
              {"points_total", total},
              {"points_shown", shown},
              {"color_by", to_string(o.color.by)},
              {"choices", ordered},
              {"layers", std::move(j_layers)},
              {"report", nullptr},
              {"report_name", std::filesystem::path(o.report).filename().string()}};
  shown_out = shown;
  total_out = total;
  return scene;
}

ojson read_report(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw IoError("--report '" + path + "': cannot open the file");
  try {
    return ojson::parse(in);
  } catch (const nlohmann::json::parse_error& e) {
    throw FormatError("--report '" + path + "': not JSON (" + e.what() + ")");
  }
}

/// `text` safe between <script> tags and in HTML text: '<' and '&' never appear raw.
std::string html_safe_json(const ojson& j) {
  const std::string s = j.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
  std::string out;
  out.reserve(s.size());
  for (char c : s) {
    if (c == '<') out += "\\u003c";  // only inside JSON strings, where the escape means the same
    else out += c;
  }
  return out;
}

std::string html_escape(const std::string& s) {
  std::string out;
  for (char c : s) {
    switch (c) {
      case '<': out += "&lt;"; break;
      case '>': out += "&gt;"; break;
      case '&': out += "&amp;"; break;
      case '"': out += "&quot;"; break;
      default: out += c;
    }
  }
  return out;
}

void run_view(ViewOptions o) {
  const ViewerAssets* assets = viewer_assets();
  if (!assets)
    throw Error("svkit was built without the viewer: three.js was not installed in viewer/node_modules when it was "
                "configured (run scripts/setup.sh, or npm ci --prefix viewer and re-run cmake)");
  if (!o.eye.empty()) o.params.eye = parse_vector3(o.eye, "--eye");
  if (!o.target.empty()) o.params.target = parse_vector3(o.target, "--target");
  if (!o.up.empty()) o.params.up = parse_vector3(o.up, "--up");
  o.sensor.check("--sensor");
  o.color.by = parse_color_by(o.color_by);
  o.params.validate();
  o.color.validate();
  if (o.budget < 1) throw InvalidArgument("--budget must be >= 1, got 0");
  if (o.point_size < 1 || o.point_size > 12) throw InvalidArgument("--point-size must be 1..12, got " + std::to_string(o.point_size));
  if (o.title.empty()) {
    for (const auto& in : o.inputs) o.title += (o.title.empty() ? "" : " + ") + std::filesystem::path(in).filename().string();
  }

  const ReadOptions ropt = read_options(o.common);
  std::vector<InputLayer> layers;
  for (const auto& in : o.inputs) layers.push_back(read_layer(in, ropt));
  ojson report;
  if (!o.report.empty()) report = read_report(o.report);

  // Camera as svkit render chooses it for everything drawn (face corners and points).
  const PointCloud* with_sensor = &layers.front().cloud;
  for (const auto& l : layers)
    if (l.cloud.sensor_origin) {
      with_sensor = &l.cloud;
      break;
    }
  o.params.sensor = o.sensor.resolve(*with_sensor);
  std::vector<Eigen::Vector3d> drawn;
  for (const auto& l : layers) {
    if (l.mesh.faces.empty()) drawn.insert(drawn.end(), l.mesh.vertices.begin(), l.mesh.vertices.end());
    for (const auto& f : l.mesh.faces)
      for (auto v : f) drawn.push_back(l.mesh.vertices[v]);
  }
  RenderCamera cam = default_camera(drawn, o.params);
  const RenderCamera fallback = cam;
  if (o.params.target) cam.target = *o.params.target;
  if (o.params.eye) cam.eye = *o.params.eye;
  if (o.params.target && !o.params.eye) cam.eye = *o.params.target + (fallback.eye - fallback.target);
  if (o.params.eye || o.params.target) cam.lidar_frame = false;
  // Positions go to the page as float32 relative to the box centre, so far-from-origin data keeps its precision.
  const BoundingBox box = bounding_box(drawn);
  const Eigen::Vector3d origin = box.empty ? Eigen::Vector3d::Zero() : Eigen::Vector3d(0.5 * (box.min + box.max));

  std::size_t shown = 0, total = 0;
  ojson scene = scene_json(o, layers, cam, origin, shown, total);
  if (!o.report.empty()) scene["report"] = std::move(report);

  OutputSet outputs;
  const std::filesystem::path staged = outputs.stage(o.output);
  {
    std::ofstream out(staged, std::ios::binary);
    out << assets->html[0] << html_escape(o.title) << assets->html[1] << html_safe_json(scene) << assets->html[2]
        << assets->script << assets->html[3];
    out.close();
    if (!out) throw IoError("cannot write '" + o.output + "'");
  }
  outputs.commit();
  if (!o.common.quiet) {
    std::size_t faces = 0;
    for (const auto& l : layers) faces += l.mesh.num_faces();
    std::cout << "wrote " << o.output << " (" << std::filesystem::file_size(o.output) << " bytes, three.js "
              << assets->three_version << "): " << layers.size() << (layers.size() == 1 ? " layer, " : " layers, ")
              << shown << " of " << total << " points shown (budget " << o.budget << "), " << faces
              << " faces, colour by " << to_string(o.color.by) << "; camera "
              << (cam.lidar_frame ? "(LiDAR frame view) " : "") << "--eye " << cam.eye.x() << "," << cam.eye.y() << ","
              << cam.eye.z() << " --target " << cam.target.x() << "," << cam.target.y() << "," << cam.target.z()
              << "\n";
  }
}

}  // namespace

void add_view_command(CLI::App& app) {
  auto o = std::make_shared<ViewOptions>();
  CLI::App* cmd = app.add_subcommand(
      "view",
      "Write one self-contained HTML page (three.js embedded, opens from disk offline in a current browser) showing "
      "meshes and point clouds: orbit / pan / zoom, one layer per input that can be hidden (meshes as surface or "
      "wireframe), every colour-by choice of svkit render the input supports (colours computed by svkit), point size, "
      "legend, the figures of a JSON report, and svkit render's default camera. Point clouds beyond --budget points "
      "are thinned evenly in file order and the page says how many are shown");
  cmd->add_option("INPUT", o->inputs, "Meshes (PLY, OFF, OBJ) and point clouds (any readable format), one layer each")
      ->required();
  cmd->add_option("-o,--output", o->output, "Output page (.html)")->required();
  cmd->add_option("--color-by", o->color_by,
                  "Colouring shown first (the page switches between all the inputs support): auto, label, instance, "
                  "supervoxel, rgb, intensity, height, sharp, normal")
      ->capture_default_str();
  cmd->add_option("--report", o->report, "JSON report of a run (svkit mesh / segment / ... --report) shown in the page");
  cmd->add_option("--budget", o->budget, "Most points of the point-cloud inputs put in the page, together, >= 1 (meshes are never thinned)")
      ->capture_default_str();
  cmd->add_option("--point-size", o->point_size, "Initial point size [px], 1..12")->capture_default_str();
  cmd->add_option("--legend-entries", o->color.legend_entries, "Ids listed in the legend, 0..256")->capture_default_str();
  cmd->add_option("--title", o->title, "Page title (default: the input file names)");
  add_lidar_camera_options(*cmd, o->sensor, o->params);
  cmd->add_option("--eye", o->eye, "Camera position X,Y,Z (default: svkit render's)");
  cmd->add_option("--target", o->target, "Point the camera looks at X,Y,Z (default: svkit render's)");
  cmd->add_option("--up", o->up, "World direction that is up X,Y,Z (default 0,0,1)");
  add_input_format_option(*cmd, o->common);
  add_quiet_flag(*cmd, o->common);
  cmd->callback([o] { run_view(*o); });
}

}  // namespace svkit::cli
