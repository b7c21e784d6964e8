// svkit convert IN OUT: rewrite a point cloud (all attributes) or a triangle
// mesh in another format or encoding. svkit convert CAPTURE -o FOLDER: each
// frame of a Velodyne capture as its own file, NNNNNN.<format> by frame index.
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <memory>
#include <string>

#include <chrono>

#include "cli_common.h"
#include "commands.h"
#include "svkit/error.h"
#include "svkit/io.h"
#include "svkit/pcap.h"
#include "svkit/velodyne.h"

namespace svkit::cli {
namespace {

struct ConvertOptions {
  CommonOptions common;
  std::string input;
  std::string output;       // positional OUT
  std::string output_flag;  // -o
  // Captures.
  std::string format;
  CaptureOptions capture;
  std::string report;
};

bool is_mesh_format(FileFormat f) { return f == FileFormat::Ply || f == FileFormat::Off || f == FileFormat::Obj; }

namespace fs = std::filesystem;

void run_file_convert(const ConvertOptions& o);

// Frames stream from the capture and are written one by one: one frame in memory.
void run_capture_convert(const ConvertOptions& o, const std::string& out_dir) {
  std::string format = o.format.empty() ? (o.common.output_format == "auto" ? "pcd" : o.common.output_format) : o.format;
  const FileFormat f = parse_file_format(format);
  if (f == FileFormat::Auto || f == FileFormat::Off || f == FileFormat::Obj)
    throw InvalidArgument("convert: frames are point clouds; --format must be pcd, ply, xyz, txt, kitti, bin or nuscenes, got " + format);
  WriteOptions wopt = write_options(o.common);
  wopt.format = f;
  const std::string ext = f == FileFormat::NuscenesBin ? ".pcd.bin" : f == FileFormat::KittiBin ? ".bin" : "." + std::string(to_string(f));
  const FrameSelection sel = parse_frame_selection(o.capture.frames, o.capture.every);
  const VelodyneFrameParams p = capture_params(o.capture);
  VelodyneFrameReader reader(o.input, p);
  OutputSet outputs;
  outputs.make_folder(out_dir);
  const fs::path report = o.report.empty() ? fs::path() : outputs.stage(o.report);
  const auto start = std::chrono::steady_clock::now();
  ProgressBar bar("convert", o.common.quiet);
  const double size = static_cast<double>(reader.pcap().size());
  nlohmann::ordered_json frames = nlohmann::ordered_json::array();
  std::size_t written = 0, points = 0;
  VelodyneFrame frame;
  while (reader.next(frame)) {
    if (frame.index >= sel.end) break;
    if (!sel.contains(frame.index) || (o.capture.complete_only && !frame.complete)) continue;
    char name[32];
    std::snprintf(name, sizeof name, "%06zu", frame.index);
    const fs::path path = fs::path(out_dir) / (std::string(name) + ext);
    write_point_cloud(outputs.stage(path), frame.cloud, wopt);
    ++written;
    points += frame.cloud.size();
    if (!o.report.empty())
      frames.push_back({{"index", frame.index},
                        {"timestamp", frame.timestamp},
                        {"points", frame.cloud.size()},
                        {"packets", frame.packets},
                        {"complete", frame.complete},
                        {"file", path.string()}});
    if (size > 0) bar.update(double(reader.pcap().stats().bytes) / size);
  }
  bar.finish();
  const VelodyneCaptureStats& st = reader.stats();
  const PcapStats& ps = reader.pcap().stats();
  const std::string summary = capture_summary(st, ps, o.capture.port);
  if (st.data_packets == 0) throw FormatError(o.input + ": " + summary);
  if (!o.report.empty()) {
    nlohmann::ordered_json j;
    j["file"] = o.input;
    j["sensor"] = std::string(to_string(st.model));
    j["summary"] = summary;
    j["frames"] = std::move(frames);
    j["wall_ms"] = ms_since(start);
    write_json(report, j);
  }
  outputs.commit();
  const bool trouble = st.bad_packets || st.bad_blocks || ps.truncated_records || !ps.stop_reason.empty() || ps.truncated || ps.malformed;
  if (trouble) std::cerr << "warning: " << o.input << ": " << summary << "\n";
  if (!o.common.quiet) {
    std::cout << "wrote " << written << " frames (" << points << " points) to " << out_dir << " (" << to_string(f)
              << ")\n";
    if (!trouble) std::cout << summary << "\n";
  }
}

void run_convert(const ConvertOptions& o) {
  if (!o.output.empty() && !o.output_flag.empty())
    throw InvalidArgument("convert: give the output once, as OUT or with -o");
  const std::string out = o.output.empty() ? o.output_flag : o.output;
  if (out.empty()) throw InvalidArgument("convert: the output (OUT or -o) is required");
  if (o.common.input_format == "auto" && looks_like_capture(o.input)) {
    run_capture_convert(o, out);
    return;
  }
  if (!o.format.empty() || !o.capture.frames.empty() || o.capture.every != 1 || !o.capture.calibration.empty() || o.capture.complete_only ||
      !o.report.empty())
    throw InvalidArgument("convert: --format, --frames, --every, --calibration, --complete-only and --report apply "
                          "to .pcap/.pcapng inputs (use --output-format for files)");
  ConvertOptions plain = o;
  plain.output = out;
  run_file_convert(plain);
}

void run_file_convert(const ConvertOptions& o) {
  const ReadOptions ropt = read_options(o.common);
  const WriteOptions wopt = write_options(o.common);
  const FileFormat out_format = resolve_format(o.common.output_format, o.output);

  FileInfo info;
  PointCloud cloud = read_point_cloud(o.input, ropt, &info);
  if (info.faces > 0 && is_mesh_format(info.format) && is_mesh_format(out_format)) {
    // Mesh to mesh: keep the faces. Mesh to a point format writes the vertices.
    const TriangleMesh mesh = read_mesh(o.input, ropt);
    OutputSet outputs;
    write_mesh(outputs.stage(o.output), mesh, wopt);
    outputs.commit();
    if (!o.common.quiet) {
      std::cout << "wrote " << mesh.num_vertices() << " vertices and " << mesh.num_faces() << " faces to "
                << o.output << " (" << to_string(out_format) << ")\n";
    }
    return;
  }
  OutputSet outputs;
  write_point_cloud(outputs.stage(o.output), cloud, wopt);
  outputs.commit();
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
      "its layout. A Velodyne capture (.pcap/.pcapng): OUT is a folder with one file per frame, NNNNNN.pcd by "
      "frame index (positions, intensity, ring)");
  cmd->add_option("IN", o->input, "Input point cloud, mesh, or Velodyne capture (.pcap/.pcapng)")->required();
  cmd->add_option("OUT", o->output, "Output file (written to a temporary name, then renamed); for a capture, a folder");
  cmd->add_option("-o,--output", o->output_flag, "The output, as OUT");
  cmd->add_option("--format", o->format, "Capture: format of the frame files, pcd (default), ply, xyz, kitti, ...");
  add_capture_options(*cmd, o->capture, true);
  cmd->add_option("--report", o->report, "Capture: JSON list of the frames written (index, timestamp, points, file)");
  add_input_format_option(*cmd, o->common);
  add_output_options(*cmd, o->common);
  add_quiet_flag(*cmd, o->common);
  cmd->callback([o] { run_convert(*o); });
}

}  // namespace svkit::cli
