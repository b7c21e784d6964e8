// svkit mesh INPUT... -o OUT: sparse LiDAR frame(s) -> variable-scale
// supervoxels -> dual Delaunay surface mesh with sharp supervoxels
// (reconstruct_lidar_frame, lidar_mesh.h). One input file: OUT is the mesh
// file. Several inputs or a folder: OUT is a folder with one mesh per input
// (named after the input's stem). A Velodyne capture (.pcap/.pcapng): OUT is
// a folder with one mesh per frame, named by frame index, frames streamed
// from the capture. Several frames are meshed in parallel and written in
// input order with a bounded number in flight (ordered_pipeline, parallel.h).
// --manifest FILE --shard I/N: every N-th frame the manifest lists, from the
// I-th, each frame's outputs committed on its own, frames already meshed
// skipped (job arrays of batch schedulers).
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cctype>
#include <exception>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <memory>
#include <mutex>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include "cli_common.h"
#include "commands.h"
#include "svkit/error.h"
#include "svkit/io.h"
#include "svkit/lidar_mesh.h"
#include "svkit/metrics.h"
#include "svkit/parallel.h"
#include "svkit/pcap.h"
#include "svkit/velodyne.h"

namespace svkit::cli {
namespace {

namespace fs = std::filesystem;
using Json = nlohmann::ordered_json;

struct MeshOptions {
  CommonOptions common;
  std::vector<std::string> inputs;
  std::string output;
  std::string report;
  std::string supervoxels;
  std::string classes;
  ViewpointOption sensor;  ///< --sensor; left out: each input's sensor origin, else 0,0,0
  std::string projection = "spherical";
  LidarMeshParams params;
  // Captures (.pcap / .pcapng).
  CaptureOptions capture;
  // Job arrays.
  std::string manifest;
  std::string shard = "0/1";
};

// "x.pcd.bin" -> "x", "x.pcd" -> "x".
std::string frame_stem(const fs::path& p) {
  std::string name = p.filename().string();
  for (const char* ext : {".pcd.bin"})
    if (name.size() > std::string(ext).size() && name.ends_with(ext)) return name.substr(0, name.size() - std::string(ext).size());
  return p.stem().string();
}

bool is_cloud_file(const fs::path& p) {
  try {
    const FileFormat f = format_from_path(p);
    return f != FileFormat::Off && f != FileFormat::Obj;
  } catch (const InvalidArgument&) {
    return false;
  }
}

// Whether `p` ends like a mesh file (.ply, .off, .obj).
bool is_mesh_file_name(const fs::path& p) {
  try {
    const FileFormat f = format_from_path(p);
    return f == FileFormat::Ply || f == FileFormat::Off || f == FileFormat::Obj;
  } catch (const InvalidArgument&) {
    return false;
  }
}

// Inputs expanded: folders give their point-cloud files (sorted by name).
std::vector<fs::path> expand_inputs(const std::vector<std::string>& inputs, bool& batch) {
  std::vector<fs::path> out;
  batch = inputs.size() > 1;
  for (const auto& in : inputs) {
    const fs::path p(in);
    std::error_code ec;
    if (fs::is_directory(p, ec)) {
      batch = true;
      std::vector<fs::path> found;
      for (const auto& e : fs::directory_iterator(p))
        if (e.is_regular_file() && is_cloud_file(e.path())) found.push_back(e.path());
      std::sort(found.begin(), found.end());
      if (found.empty()) throw IoError("mesh: folder " + in + " holds no point-cloud file");
      out.insert(out.end(), found.begin(), found.end());
    } else {
      if (!fs::exists(p, ec)) throw IoError("mesh: input " + in + " does not exist");
      out.push_back(p);
    }
  }
  return out;
}

Json frame_report(const LidarMeshResult& r, const MeshQuality& quality) {
  Json j;
  j["points"] = r.points;
  j["invalid_points"] = r.invalid_points;
  j["voxels"] = r.voxels;
  j["seeds"] = r.seeds;
  const Supervoxels& sv = r.supervoxels;
  const std::size_t isolated = sv.adjacency.isolated();
  j["supervoxels"] = sv.size();
  j["sharp_supervoxels"] = r.sharp.sharp_count;
  j["isolated_supervoxels"] = isolated;
  j["isolated_share"] = sv.size() ? double(isolated) / double(sv.size()) : 0.0;
  j["unassigned_voxels"] = sv.unassigned_voxels;
  const MeshTopology& topo = r.topology;
  j["vertices"] = topo.vertices;
  j["referenced_vertices"] = topo.referenced_vertices;
  j["edges"] = topo.edges;
  j["faces"] = topo.faces;
  j["boundary_edges"] = topo.boundary_edges;
  j["nonmanifold_edges"] = topo.nonmanifold_edges;
  j["split_nonmanifold_vertices"] = r.triangulation.nonmanifold_vertices;
  j["max_edge"] = topo.edge_length_max;
  j["faces_per_vertex"] = topo.faces_per_vertex();
  j["expansions"] = r.supervoxels.expansions;
  j["adjacency"] = Json{{"touching_pairs", r.supervoxels.adjacency.touching_pairs},
                        {"reliable_pairs", r.supervoxels.adjacency.reliable_pairs}};
  j["triangulation"] = Json::parse(r.triangulation.counts_json());
  j["coverage"] = Json::parse(quality.to_json());
  const LidarMeshTiming& tm = r.timing_ms;
  j["timing_ms"] = Json{{"voxel", tm.voxel},
                        {"normals", tm.normals},
                        {"seeds", tm.seeds},
                        {"clustering", tm.clustering},
                        {"adjacency", tm.adjacency},
                        {"triangulation", tm.triangulation},
                        {"sharp", tm.sharp},
                        {"classes", tm.classes},
                        {"total", tm.total}};
  const GroundResult& g = r.ground;
  j["classes"] = Json{{"ground_points", g.ground_points},
                      {"obstacle_points", g.obstacle_points},
                      {"unknown_points", g.unknown_points},
                      {"ground_supervoxels", g.ground_supervoxels},
                      {"obstacle_supervoxels", g.obstacle_supervoxels},
                      {"ground_plane", Json::array({g.plane.x(), g.plane.y(), g.plane.z(), g.plane.w()})},
                      {"slope_deg", g.slope_deg},
                      {"ground_height", g.ground_height},
                      {"height_estimated", g.height_estimated}};
  return j;
}

// Every LidarMeshParams field. `p.sensor` is reported only when --sensor
// gave it (each frame reports the one it used).
Json params_report(const LidarMeshParams& p, bool sensor_given) {
  Json j = Json::parse(p.to_json());
  if (!sensor_given) j.erase("sensor");
  return j;
}

// The thread count --threads asks for (0: all hardware threads).
int thread_count(const CommonOptions& c) { return c.threads > 0 ? c.threads : hardware_threads(); }

// Extension of the meshes written into a folder (several inputs, a capture).
std::string folder_mesh_extension(const CommonOptions& c) {
  if (c.output_format == "auto") return ".ply";
  const FileFormat f = parse_file_format(c.output_format);
  if (f != FileFormat::Ply && f != FileFormat::Off && f != FileFormat::Obj)
    throw InvalidArgument("mesh: --output-format must be ply, off or obj, got " + c.output_format);
  return "." + std::string(to_string(f));
}

// A frame's input and output paths (labels: --supervoxels, classes:
// --classes; empty when not asked for).
struct FrameJob {
  fs::path input, mesh, labels, classes;
  Json report;
};

// What one frame gives: the mesh, the per-point texts and the report.
struct FrameOutput {
  TriangleMesh mesh;
  std::string labels;   // empty unless asked for
  std::string classes;  // empty unless asked for
  Json report;
};

// One line per point of the file: its GroundClass (0 unknown, 1 ground,
// 2 obstacle; 0 for invalid points).
std::string class_lines(const PointCloud& cloud, const GroundResult& ground) {
  std::vector<std::uint8_t> per_point(ground.point_class.size());
  for (std::size_t i = 0; i < per_point.size(); ++i) per_point[i] = static_cast<std::uint8_t>(ground.point_class[i]);
  const std::vector<std::uint8_t> ordered =
      to_file_order<std::uint8_t>(cloud, std::span<const std::uint8_t>(per_point), 0);
  std::string buf;
  buf.reserve(ordered.size() * 2);
  for (const std::uint8_t c : ordered) {
    buf += static_cast<char>('0' + c);
    buf += '\n';
  }
  return buf;
}

// Reconstructs one loaded frame; nothing is written.
FrameOutput compute_frame(const PointCloud& cloud, const MeshOptions& o, const FrameJob& job, bool want_report,
                          const ProgressCallback& progress) {
  const bool want_labels = !job.labels.empty();
  FrameOutput out;
  LidarMeshParams params = o.params;
  params.sensor = o.sensor.resolve(cloud);
  LidarMeshResult r = reconstruct_lidar_frame(cloud, params, progress);
  if (want_labels) {
    // One line per point of the file: "supervoxel_id sharp" (-1 0 for
    // invalid points and points in no supervoxel).
    const std::vector<std::int32_t> ids =
        to_file_order<std::int32_t>(cloud, std::span<const std::int32_t>(r.point_supervoxel), -1);
    const std::vector<std::uint8_t> sharp =
        to_file_order<std::uint8_t>(cloud, std::span<const std::uint8_t>(r.point_sharp), 0);
    std::string& buf = out.labels;
    buf.reserve(ids.size() * 8);
    for (std::size_t i = 0; i < ids.size(); ++i) {
      buf += std::to_string(ids[i]);
      buf += ids[i] >= 0 && sharp[i] ? " 1\n" : " 0\n";
    }
  }
  if (want_report) {
    // The figures `svkit stats MESH --points CLOUD` gives, by the same code:
    // coverage 2.5-15 m per 5 m band, aspect ratios, vertex distances.
    MeshQualityParams qp;
    qp.coverage.sensor = params.sensor;
    const MeshQuality quality = mesh_quality(r.mesh, cloud.positions, qp);
    out.report = frame_report(r, quality);
    out.report["sensor"] = to_json(params.sensor);
    out.report["sensor_from"] = o.sensor.source(cloud);
  }
  if (!job.classes.empty()) out.classes = class_lines(cloud, r.ground);
  out.mesh = std::move(r.mesh);
  return out;
}

// Staged in `outputs`, renamed into place when the whole run has succeeded.
void write_frame(const FrameJob& job, const FrameOutput& out, const WriteOptions& wopt, OutputSet& outputs) {
  write_mesh(outputs.stage(job.mesh), out.mesh, wopt);
  if (!job.labels.empty()) write_atomically(outputs.stage(job.labels), [&](std::ostream& os) { os << out.labels; });
  if (!job.classes.empty())
    write_atomically(outputs.stage(job.classes), [&](std::ostream& os) { os << out.classes; });
}

// A frame file's outputs written and its report filled in.
void finish_frame(FrameJob& job, FrameOutput& out, const WriteOptions& wopt, bool want_report, OutputSet& outputs) {
  write_frame(job, out, wopt, outputs);
  if (want_report) {
    job.report = std::move(out.report);
    job.report["input"] = job.input.string();
    job.report["output"] = job.mesh.string();
  }
}

// One frame file: read, reconstruct, write.
void run_frame(FrameJob& job, const MeshOptions& o, const ReadOptions& ropt, const WriteOptions& wopt,
               bool want_report, const ProgressCallback& progress, OutputSet& outputs) {
  const PointCloud cloud = read_point_cloud(job.input, ropt);
  FrameOutput out = compute_frame(cloud, o, job, want_report, progress);
  finish_frame(job, out, wopt, want_report, outputs);
}

// What run_frames does when a frame fails.
enum class OnFailure {
  StopRun,    ///< the run fails: no further frame is started, nothing of the run is committed
  NextFrame,  ///< the frame is reported in `errors`; each other frame's outputs are committed on their own
};

// Several frame files: read and meshed in parallel, written in input order
// (at most 2 x threads meshes held). StopRun: the first failing input in
// input order fails the run and is reported (rethrown). NextFrame: `outputs`
// is not used, errors[i] receives the failure of jobs[i].
void run_frames(std::vector<FrameJob>& jobs, const MeshOptions& o, const ReadOptions& ropt, const WriteOptions& wopt,
                bool want_report, ProgressBar& bar, OutputSet& outputs, OnFailure on_failure = OnFailure::StopRun,
                std::vector<std::exception_ptr>* errors = nullptr) {
  struct Meshed {
    std::size_t job;
    FrameOutput out;
    std::exception_ptr error;
  };
  std::size_t next = 0, done = 0;
  std::exception_ptr first_error;
  std::atomic<bool> failed{false};
  const int threads = thread_count(o.common);
  ordered_pipeline(
      [&]() -> std::optional<std::size_t> {
        if (next == jobs.size() || failed) return std::nullopt;
        return next++;
      },
      [&](std::size_t i) {
        Meshed m{i, {}, {}};
        try {
          const PointCloud cloud = read_point_cloud(jobs[i].input, ropt);
          m.out = compute_frame(cloud, o, jobs[i], want_report, {});
        } catch (...) {
          m.error = std::current_exception();
        }
        return m;
      },
      [&](Meshed&& m) {
        if (first_error) return;
        if (!m.error) {
          try {
            if (on_failure == OnFailure::StopRun) {
              finish_frame(jobs[m.job], m.out, wopt, want_report, outputs);
            } else {
              OutputSet own;
              finish_frame(jobs[m.job], m.out, wopt, want_report, own);
              own.commit();
            }
          } catch (...) {
            m.error = std::current_exception();
          }
        }
        if (m.error && on_failure == OnFailure::NextFrame) {
          (*errors)[m.job] = m.error;
        } else if (m.error) {
          first_error = m.error;
          failed = true;
        }
        bar.update(double(++done) / double(jobs.size()));
      },
      {.max_in_flight = 2 * static_cast<std::size_t>(threads), .threads = threads});
  if (first_error) std::rethrow_exception(first_error);
}

Json capture_report(const VelodyneFrameReader& reader) {
  const VelodyneCaptureStats& s = reader.stats();
  const PcapStats& p = reader.pcap().stats();
  return Json{{"file", reader.pcap().name()},
              {"format", std::string(to_string(reader.pcap().format()))},
              {"sensor", std::string(to_string(s.model))},
              {"packets", p.packets},
              {"data_packets", s.data_packets},
              {"position_packets", s.position_packets},
              {"other_udp", s.other_udp},
              {"bad_packets", s.bad_packets},
              {"bad_blocks", s.bad_blocks},
              {"skipped_not_udp", p.not_ipv4 + p.not_udp + p.unsupported_link},
              {"skipped_fragments", p.fragments},
              {"skipped_truncated_or_malformed", p.truncated + p.malformed},
              {"truncated_records", p.truncated_records},
              {"stop_reason", p.stop_reason},
              {"frames_read", s.frames}};
}

// svkit mesh CAPTURE -o FOLDER: frames are decoded one at a time (the
// pipeline's source), meshed in parallel and written in frame order (its
// sink), at most 2 x threads frames in flight. Phases: the constructor opens
// the capture and makes the folders, run() meshes, finish() reports.
class CaptureMesher {
 public:
  CaptureMesher(const MeshOptions& o, const fs::path& input, const WriteOptions& wopt, OutputSet& outputs)
      : o_(o),
        input_(input),
        wopt_(wopt),
        sel_(parse_frame_selection(o.capture.frames, o.capture.every)),
        reader_(input, capture_params(o.capture)),
        threads_(thread_count(o.common)),
        bar_("mesh", o.common.quiet),
        outputs_(outputs) {
    outputs_.make_folder(o.output);
    if (!o.supervoxels.empty()) outputs_.make_folder(o.supervoxels);
    if (!o.classes.empty()) outputs_.make_folder(o.classes);
    ext_ = folder_mesh_extension(o.common);
    start_ = std::chrono::steady_clock::now();
  }

  // The first frame that fails to mesh or write stops the stream, as does a
  // capture that cannot be read further; the read error is reported, else
  // the failing frame's, and nothing of the run is committed.
  void run() {
    std::exception_ptr read_error;
    try {
      ordered_pipeline([this] { return next_frame(); }, [this](Taken&& t) { return mesh(std::move(t)); },
                       [this](Meshed&& m) { write(std::move(m)); },
                       {.max_in_flight = 2 * static_cast<std::size_t>(threads_), .threads = threads_});
    } catch (...) {
      read_error = std::current_exception();
    }
    if (read_error) std::rethrow_exception(read_error);
    if (first_error_) std::rethrow_exception(first_error_);
    bar_.finish();
  }

  void finish();

 private:
  // A selected frame as read, and as meshed.
  struct Taken {
    VelodyneFrame frame;
    FrameJob job;
  };
  struct Meshed {
    std::size_t index;
    double timestamp;
    bool complete;
    FrameJob job;
    FrameOutput out;
    std::exception_ptr error;
  };

  std::optional<Taken> next_frame();
  Meshed mesh(Taken&& t) const;
  void write(Meshed&& m);

  const MeshOptions& o_;
  const fs::path input_;
  const WriteOptions& wopt_;
  const FrameSelection sel_;
  VelodyneFrameReader reader_;
  const int threads_;
  ProgressBar bar_;
  OutputSet& outputs_;
  std::chrono::steady_clock::time_point start_;  // once the capture is open and the folders made
  std::string ext_;
  const bool want_report_ = !o_.report.empty();
  Json frames_ = Json::array();  // report entries, sink side
  std::size_t points_ = 0;       // source side
  std::size_t written_ = 0;      // sink side
  std::exception_ptr first_error_;  // sink side: of the first failing frame
  std::atomic<bool> failed_{false};  // set by the sink, read by the source
  // Frames taken and the share of the capture's bytes read then: the source
  // sets them, the sink's progress line reads them.
  std::mutex read_mutex_;
  std::size_t taken_ = 0;
  double read_share_ = 0.0;
};

// The next selected frame, with the paths of its outputs.
std::optional<CaptureMesher::Taken> CaptureMesher::next_frame() {
  const double capture_size = static_cast<double>(reader_.pcap().size());
  Taken t;
  while (!failed_ && reader_.next(t.frame)) {
    if (t.frame.index >= sel_.end) break;
    if (!sel_.contains(t.frame.index) || (o_.capture.complete_only && !t.frame.complete)) continue;
    char name[32];
    std::snprintf(name, sizeof name, "%06zu", t.frame.index);
    t.job.mesh = fs::path(o_.output) / (std::string(name) + ext_);
    if (!o_.supervoxels.empty()) t.job.labels = fs::path(o_.supervoxels) / (std::string(name) + ".txt");
    if (!o_.classes.empty()) t.job.classes = fs::path(o_.classes) / (std::string(name) + ".txt");
    points_ += t.frame.cloud.size();
    const std::lock_guard lock(read_mutex_);
    ++taken_;
    read_share_ = capture_size > 0 ? double(reader_.pcap().stats().bytes) / capture_size : 0.0;
    return t;
  }
  const std::lock_guard lock(read_mutex_);
  read_share_ = 1.0;
  return std::nullopt;
}

// The frame's points are freed when this returns.
CaptureMesher::Meshed CaptureMesher::mesh(Taken&& t) const {
  Meshed m{t.frame.index, t.frame.timestamp, t.frame.complete, std::move(t.job), {}, {}};
  try {
    m.out = compute_frame(t.frame.cloud, o_, m.job, want_report_, {});
  } catch (...) {
    m.error = std::current_exception();
  }
  return m;
}

// Called in frame order.
void CaptureMesher::write(Meshed&& m) {
  if (first_error_) return;
  if (!m.error) {
    try {
      write_frame(m.job, m.out, wopt_, outputs_);
    } catch (...) {
      m.error = std::current_exception();
    }
  }
  if (m.error) {
    first_error_ = m.error;
    failed_ = true;
  }
  if (!m.error && want_report_) {
    Json& r = m.out.report;
    r["frame"] = m.index;
    r["timestamp"] = m.timestamp;
    r["complete"] = m.complete;
    r["output"] = m.job.mesh.string();
    frames_.push_back(std::move(r));
  }
  ++written_;
  if (!bar_.enabled()) return;
  // Frames expected: those taken so far, scaled by the share of the
  // capture's bytes read (capped by a bounded selection).
  double expected = 0.0;
  {
    const std::lock_guard lock(read_mutex_);
    if (read_share_ > 0) expected = double(taken_) / read_share_;
  }
  const std::size_t selected = sel_.count();
  if (selected != SIZE_MAX) expected = expected > 0 ? std::min(expected, double(selected)) : double(selected);
  const double s = ms_since(start_) / 1000.0;
  char status[64];
  std::snprintf(status, sizeof status, "%zu frames, %.1f frames/s", written_, s > 0 ? double(written_) / s : 0.0);
  bar_.update(expected > 0 ? double(written_) / expected : 0.0, status);
}

// The capture's checks, the report and the summary lines.
void CaptureMesher::finish() {
  const VelodyneCaptureStats& st = reader_.stats();
  const PcapStats& ps = reader_.pcap().stats();
  if (st.data_packets == 0) throw FormatError(input_.string() + ": " + capture_summary(st, ps, o_.capture.port));
  const double wall = ms_since(start_);
  if (want_report_) {
    Json report;
    report["capture"] = capture_report(reader_);
    report["frames"] = std::move(frames_);
    report["params"] = params_report(o_.params, !o_.sensor.text.empty());
    report["threads"] = threads_;
    report["wall_ms"] = wall;
    report["frames_per_second"] = wall > 0 ? 1000.0 * double(written_) / wall : 0.0;
    write_json(outputs_.stage(o_.report), report);
  }
  outputs_.commit();
  const bool trouble = st.bad_packets || st.bad_blocks || ps.truncated_records || !ps.stop_reason.empty() || ps.truncated || ps.malformed;
  if (trouble) std::cerr << "warning: " << input_.string() << ": " << capture_summary(st, ps, o_.capture.port) << "\n";
  if (!o_.common.quiet) {
    char buf[160];
    std::snprintf(buf, sizeof buf, "wrote %zu meshes (%zu points) to %s in %.1f s, %.1f frames/s\n", written_, points_,
                  o_.output.c_str(), wall / 1000.0, wall > 0 ? 1000.0 * double(written_) / wall : 0.0);
    std::cout << buf;
    if (!trouble) std::cout << capture_summary(st, ps, o_.capture.port) << "\n";
  }
}

void run_capture(const MeshOptions& o, const fs::path& input, const WriteOptions& wopt) {
  OutputSet outputs;
  CaptureMesher capture(o, input, wopt, outputs);
  capture.run();
  capture.finish();
}

// The jobs of plain frame files: one input gives OUT itself; several inputs
// or a folder give OUT/<stem>.<ext> (and --supervoxels/<stem>.txt).
std::vector<FrameJob> frame_jobs(const MeshOptions& o, bool& batch, OutputSet& outputs) {
  const std::vector<fs::path> inputs = expand_inputs(o.inputs, batch);
  std::vector<FrameJob> jobs(inputs.size());
  if (!batch) {
    jobs[0].input = inputs[0];
    jobs[0].mesh = o.output;
    jobs[0].labels = o.supervoxels;
    jobs[0].classes = o.classes;
    return jobs;
  }
  const std::string ext = folder_mesh_extension(o.common);
  std::error_code ec;
  if (is_mesh_file_name(o.output) && !fs::is_directory(o.output, ec))
    throw InvalidArgument("mesh: " + std::to_string(inputs.size()) + " inputs give one mesh each, so -o names a " +
                          "folder, not a mesh file like '" + o.output + "'");
  std::set<std::string> stems;
  for (std::size_t i = 0; i < inputs.size(); ++i) {
    const std::string stem = frame_stem(inputs[i]);
    if (!stems.insert(stem).second)
      throw InvalidArgument("mesh: two inputs have the stem '" + stem + "' (" + inputs[i].string() +
                            "); their meshes would overwrite each other");
    jobs[i].input = inputs[i];
    jobs[i].mesh = fs::path(o.output) / (stem + ext);
    if (!o.supervoxels.empty()) jobs[i].labels = fs::path(o.supervoxels) / (stem + ".txt");
    if (!o.classes.empty()) jobs[i].classes = fs::path(o.classes) / (stem + ".txt");
  }
  outputs.make_folder(o.output);
  if (!o.supervoxels.empty()) outputs.make_folder(o.supervoxels);
  if (!o.classes.empty()) outputs.make_folder(o.classes);
  return jobs;
}

// --shard I/N -> (I, N), 0 <= I < N.
std::pair<std::size_t, std::size_t> parse_shard(const std::string& text) {
  const auto bad = [&]() { return InvalidArgument("mesh: --shard must be I/N with 0 <= I < N, got '" + text + "'"); };
  const std::size_t slash = text.find('/');
  if (slash == std::string::npos) throw bad();
  const auto number = [&](const std::string& part) {
    if (part.empty() || part.size() > 9 ||
        !std::all_of(part.begin(), part.end(), [](unsigned char c) { return std::isdigit(c) != 0; }))
      throw bad();
    return static_cast<std::size_t>(std::stoul(part));
  };
  const std::size_t index = number(text.substr(0, slash)), count = number(text.substr(slash + 1));
  if (count == 0 || index >= count) throw bad();
  return {index, count};
}

// The frames a manifest lists: one path per line (surrounding blanks
// trimmed; blank lines and lines starting with # skipped), relative paths
// from the manifest's folder.
std::vector<fs::path> read_manifest(const fs::path& manifest) {
  std::ifstream in(manifest);
  if (!in) throw IoError("mesh: cannot open the manifest " + manifest.string());
  std::vector<fs::path> frames;
  std::string line;
  while (std::getline(in, line)) {
    const std::size_t first = line.find_first_not_of(" \t\r");
    if (first == std::string::npos || line[first] == '#') continue;
    const fs::path p(line.substr(first, line.find_last_not_of(" \t\r") + 1 - first));
    frames.push_back(p.is_relative() ? manifest.parent_path() / p : p);
  }
  if (frames.empty()) throw FormatError("mesh: the manifest " + manifest.string() + " lists no frame");
  return frames;
}

// Whether a frame's outputs are all there (each is renamed into place whole).
bool frame_done(const FrameJob& job) {
  std::error_code ec;
  return fs::exists(job.mesh, ec) && (job.labels.empty() || fs::exists(job.labels, ec)) &&
         (job.classes.empty() || fs::exists(job.classes, ec));
}

// --manifest: the frames k of the manifest with k % N == I into OUT/<stem>.<ext>.
// Frames already meshed are skipped; a failing frame is reported and the
// others go on; the run then fails with the first failure's error.
void run_manifest(const MeshOptions& o, const ReadOptions& ropt, const WriteOptions& wopt) {
  if (!o.report.empty())
    throw InvalidArgument("mesh: --report does not apply to --manifest (each shard writes its own frames)");
  const auto [shard, shards] = parse_shard(o.shard);
  const std::vector<fs::path> frames = read_manifest(o.manifest);
  const std::string ext = folder_mesh_extension(o.common);
  // Stems are checked over the whole manifest, so that no two shards write one file.
  std::set<std::string> stems;
  for (const auto& f : frames)
    if (!stems.insert(frame_stem(f)).second)
      throw InvalidArgument("mesh: the manifest lists two frames with the stem '" + frame_stem(f) + "' (" +
                            f.string() + "); their meshes would overwrite each other");
  for (const std::string& folder : {o.output, o.supervoxels, o.classes})
    if (!folder.empty()) fs::create_directories(folder);
  std::vector<FrameJob> jobs;
  std::size_t skipped = 0;
  for (std::size_t k = shard; k < frames.size(); k += shards) {
    FrameJob job;
    const std::string stem = frame_stem(frames[k]);
    job.input = frames[k];
    job.mesh = fs::path(o.output) / (stem + ext);
    if (!o.supervoxels.empty()) job.labels = fs::path(o.supervoxels) / (stem + ".txt");
    if (!o.classes.empty()) job.classes = fs::path(o.classes) / (stem + ".txt");
    if (frame_done(job)) {
      ++skipped;
    } else {
      jobs.push_back(std::move(job));
    }
  }
  std::vector<std::exception_ptr> errors(jobs.size());
  ProgressBar bar("mesh shard " + o.shard + ", " + std::to_string(jobs.size()) + " frames", o.common.quiet);
  OutputSet unused;
  if (!jobs.empty()) run_frames(jobs, o, ropt, wopt, false, bar, unused, OnFailure::NextFrame, &errors);
  bar.finish();
  std::exception_ptr first;
  std::size_t failed = 0;
  for (std::size_t i = 0; i < jobs.size(); ++i) {
    if (!errors[i]) continue;
    ++failed;
    if (!first) {
      first = errors[i];
      continue;
    }
    try {
      std::rethrow_exception(errors[i]);
    } catch (const std::exception& e) {
      std::cerr << "error: " << jobs[i].input.string() << ": " << e.what() << "\n";
    }
  }
  if (!o.common.quiet)
    std::cout << "shard " << o.shard << ": meshed " << jobs.size() - failed << ", skipped " << skipped
              << " (done before), failed " << failed << " of the manifest's " << frames.size() << " frames\n";
  if (first) std::rethrow_exception(first);
}

void run_mesh(MeshOptions& o) {
  if (!o.sensor.text.empty()) o.params.sensor = parse_vector3(o.sensor.text, "--sensor");
  o.params.surface.projection = parse_projection(o.projection);
  o.params.validate();
  const ThreadLimit threads(o.common.threads);
  const ReadOptions ropt = read_options(o.common);
  WriteOptions wopt = write_options(o.common);

  if (!o.manifest.empty()) {
    if (!o.inputs.empty()) throw InvalidArgument("mesh: give INPUT files or --manifest, not both");
    run_manifest(o, ropt, wopt);
    return;
  }
  if (o.inputs.empty()) throw InvalidArgument("mesh: INPUT is required (or --manifest FILE)");
  if (o.shard != "0/1") throw InvalidArgument("mesh: --shard applies to --manifest");

  for (const auto& in : o.inputs) {
    if (!looks_like_capture(in)) continue;
    if (o.inputs.size() != 1)
      throw InvalidArgument("mesh: a capture (" + in + ") must be the only input; its frames are the batch");
    if (!fs::exists(in)) throw IoError("mesh: input " + in + " does not exist");
    run_capture(o, in, wopt);
    return;
  }
  if (!o.capture.frames.empty() || o.capture.every != 1 || !o.capture.calibration.empty() || o.capture.complete_only)
    throw InvalidArgument("mesh: --frames, --every, --calibration and --complete-only apply to .pcap/.pcapng inputs");

  bool batch = false;
  OutputSet outputs;
  std::vector<FrameJob> jobs = frame_jobs(o, batch, outputs);
  const bool want_report = !o.report.empty();
  const auto start = std::chrono::steady_clock::now();
  ProgressBar bar(batch ? "mesh " + std::to_string(jobs.size()) + " frames" : "mesh", o.common.quiet);
  if (!batch) {
    run_frame(jobs[0], o, ropt, wopt, want_report, bar.callback(), outputs);
  } else {
    run_frames(jobs, o, ropt, wopt, want_report, bar, outputs);
  }
  bar.finish();

  if (want_report) {
    Json report;
    if (!batch) {
      report = jobs[0].report;
    } else {
      Json frames = Json::array();
      for (auto& j : jobs) frames.push_back(std::move(j.report));
      report["frames"] = std::move(frames);
    }
    report["params"] = params_report(o.params, !o.sensor.text.empty());
    report["threads"] = thread_count(o.common);
    report["wall_ms"] = ms_since(start);
    write_json(outputs.stage(o.report), report);
  }
  outputs.commit();
  if (!o.common.quiet) {
    if (!batch) {
      std::cout << "wrote " << jobs[0].mesh.string() << "\n";
    } else {
      std::cout << "wrote " << jobs.size() << " meshes to " << o.output << "\n";
    }
  }
}

}  // namespace

void add_mesh_command(CLI::App& app) {
  auto o = std::make_shared<MeshOptions>();
  CLI::App* cmd = app.add_subcommand(
      "mesh",
      "Sparse LiDAR frame(s) -> variable-scale supervoxels -> dual Delaunay surface mesh with sharp (obstacle) "
      "supervoxels (Zhang & Nakamura 2015). One input: OUT is the mesh (.ply binary, .off, .obj by extension). "
      "Several inputs or a folder: OUT is a folder with one mesh per input, named after its stem. A Velodyne "
      "capture (.pcap/.pcapng, HDL-32E or VLP-16): OUT is a folder with one mesh per frame, NNNNNN.ply by frame "
      "index");
  cmd->add_option("INPUT", o->inputs, "Point cloud file(s), folder(s) of them, or one .pcap/.pcapng capture");
  cmd->add_option("--manifest", o->manifest,
                  "Instead of INPUT: a text file with one frame path per line (relative to its folder; # comments); "
                  "OUT is a folder, frames already meshed there are skipped, each frame is committed on its own");
  cmd->add_option("--shard", o->shard, "With --manifest: mesh the frames k with k % N == I, as I/N")
      ->capture_default_str();
  cmd->add_option("-o,--output", o->output, "Mesh file (one input) or folder (several, or a capture)")->required();
  cmd->add_option("--voxel", o->params.voxel_size, "Voxel edge [m], > 0")->capture_default_str();
  cmd->add_option("--seed", o->params.seeds.seed_size, "Seed cube edge [m], >= voxel")->capture_default_str();
  cmd->add_option("--max-edge", o->params.surface.max_edge, "Longest mesh edge [m], > 0")->capture_default_str();
  cmd->add_option("--sharp-threshold", o->params.sharp.threshold,
                  "Sharp when |sum of member normals| < T x members, in [0, 1]")
      ->capture_default_str();
  add_viewpoint_option(*cmd, o->sensor, "--sensor", "Sensor position X,Y,Z [m] (normals and faces face it)");
  cmd->add_option("--projection", o->projection,
                  "Triangulation domain: spherical (directions from the sensor, meshes walls too) or xy (ground "
                  "plane, S1)")
      ->capture_default_str();
  cmd->add_option("--normal-k", o->params.normal_k, "Voxel centres per normal, >= 3")->capture_default_str();
  cmd->add_option("--reliable-factor", o->params.adjacency.reliable_factor,
                  "Discontinuous neighbours within this x mean width, >= 0")
      ->capture_default_str();
  cmd->add_option("--min-range", o->params.min_range, "Points closer to the sensor are no-returns [m], >= 0")
      ->capture_default_str();
  cmd->add_option("--report", o->report, "JSON report: counts, coverage per 5 m band, timing_ms per stage");
  cmd->add_option("--supervoxels", o->supervoxels,
                  "Per point of the input file: 'supervoxel_id sharp' (-1 0 for points in no supervoxel); a "
                  "folder of <stem>.txt for several inputs");
  cmd->add_option("--classes", o->classes,
                  "Per point of the input file: 0 unknown, 1 ground, 2 obstacle; a folder of <stem>.txt for several "
                  "inputs");
  cmd->add_option("--max-slope", o->params.ground.max_slope_deg, "Steepest ground [deg], in [0, 90)")
      ->capture_default_str();
  cmd->add_option("--max-step", o->params.ground.max_step, "Largest step within the ground [m], >= 0")
      ->capture_default_str();
  cmd->add_option("--sensor-height", o->params.ground.sensor_height,
                  "Sensor above the ground at its foot [m], >= 0; 0 = estimated")
      ->capture_default_str();
  add_capture_options(*cmd, o->capture, true);
  add_input_format_option(*cmd, o->common);
  add_output_options(*cmd, o->common);
  add_threads_option(*cmd, o->common);
  add_quiet_flag(*cmd, o->common);
  cmd->callback([o] { run_mesh(*o); });
}

}  // namespace svkit::cli
