#include "cli_common.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <fstream>
#include <ostream>
#include <stdexcept>
#include <string_view>
#include <system_error>
#include <vector>

#include <unistd.h>

#include <Eigen/LU>

#include "svkit/error.h"
#include "svkit/registration.h"
#include "svkit/render.h"

namespace svkit::cli {
namespace {

std::string_view trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t')) s.remove_suffix(1);
  return s;
}

std::vector<std::string_view> split_commas(std::string_view text) {
  std::vector<std::string_view> parts;
  std::size_t start = 0;
  while (true) {
    const std::size_t comma = text.find(',', start);
    parts.push_back(trim(text.substr(start, comma == std::string_view::npos ? std::string_view::npos : comma - start)));
    if (comma == std::string_view::npos) break;
    start = comma + 1;
  }
  return parts;
}

// Whole `s` as a finite number, else nothing.
bool parse_double(std::string_view s, double& value) {
  if (s.empty()) return false;
  if (s.front() == '+') s.remove_prefix(1);
  const auto [end, ec] = std::from_chars(s.data(), s.data() + s.size(), value);
  return ec == std::errc() && end == s.data() + s.size() && std::isfinite(value);
}

bool parse_integer(std::string_view s, long long& value) {
  if (s.empty()) return false;
  if (s.front() == '+') s.remove_prefix(1);
  const auto [end, ec] = std::from_chars(s.data(), s.data() + s.size(), value);
  return ec == std::errc() && end == s.data() + s.size();
}

[[noreturn]] void bad_value(const std::string& option, const std::string& text, const char* expected) {
  throw InvalidArgument(option + ": expected " + expected + ", got '" + text + "'");
}

std::string format_seconds(double s) {
  char buf[32];
  if (s < 60.0) {
    std::snprintf(buf, sizeof buf, "%.1f s", s);
  } else {
    const long total = std::lround(s);
    std::snprintf(buf, sizeof buf, "%ld:%02ld min", total / 60, total % 60);
  }
  return buf;
}

}  // namespace

Eigen::Vector3d parse_vector3(const std::string& text, const std::string& option) {
  const auto parts = split_commas(text);
  Eigen::Vector3d v;
  if (parts.size() != 3) bad_value(option, text, "X,Y,Z (three numbers separated by commas)");
  for (int i = 0; i < 3; ++i) {
    if (!parse_double(parts[static_cast<std::size_t>(i)], v[i]))
      bad_value(option, text, "X,Y,Z (three finite numbers separated by commas)");
  }
  return v;
}

void ViewpointOption::check(const std::string& option) const {
  if (!text.empty()) (void)parse_vector3(text, option);
}

Eigen::Vector3d ViewpointOption::resolve(const PointCloud& cloud) const {
  if (!text.empty()) return parse_vector3(text, "viewpoint");
  return cloud.sensor_origin.value_or(Eigen::Vector3d::Zero());
}

const char* ViewpointOption::source(const PointCloud& cloud) const {
  return !text.empty() ? "option" : cloud.sensor_origin ? "file" : "default";
}

void add_viewpoint_option(CLI::App& cmd, ViewpointOption& o, const std::string& name, const std::string& what) {
  cmd.add_option(name, o.text, what + "; default: the input's sensor origin (PCD VIEWPOINT), else 0,0,0")
      ->type_name("X,Y,Z");
}

std::pair<long long, double> parse_int_number(const std::string& text, const std::string& option) {
  const auto parts = split_commas(text);
  std::pair<long long, double> r{};
  if (parts.size() != 2 || !parse_integer(parts[0], r.first) || !parse_double(parts[1], r.second))
    bad_value(option, text, "INTEGER,NUMBER (e.g. 6,1.0)");
  return r;
}

std::pair<double, long long> parse_number_int(const std::string& text, const std::string& option) {
  const auto parts = split_commas(text);
  std::pair<double, long long> r{};
  if (parts.size() != 2 || !parse_double(parts[0], r.first) || !parse_integer(parts[1], r.second))
    bad_value(option, text, "NUMBER,INTEGER (e.g. 0.05,4)");
  return r;
}

void add_quiet_flag(CLI::App& cmd, CommonOptions& o) {
  cmd.add_flag("-q,--quiet", o.quiet, "No progress bar and no summary on the terminal");
}

void add_threads_option(CLI::App& cmd, CommonOptions& o) {
  cmd.add_option("--threads", o.threads,
                 "Worker threads [count], >= 0; 0 = all hardware threads. Results do not depend on it")
      ->capture_default_str();
}

void add_input_format_option(CLI::App& cmd, CommonOptions& o) {
  cmd.add_option("--input-format", o.input_format,
                 "Input format: auto (from the extension), pcd, ply, xyz, txt, kitti, bin, nuscenes, off, obj")
      ->type_name("FORMAT")
      ->capture_default_str();
}

void add_output_options(CLI::App& cmd, CommonOptions& o) {
  cmd.add_option("--output-format", o.output_format,
                 "Output format: auto (from the extension), pcd, ply, xyz, txt, kitti, bin, nuscenes, off, obj")
      ->type_name("FORMAT")
      ->capture_default_str();
  cmd.add_option("--encoding", o.encoding,
                 "Output encoding: binary (PCD binary, PLY binary_little_endian), ascii, or compressed "
                 "(PCD binary_compressed; same as binary for other formats)")
      ->check(CLI::IsMember({"binary", "ascii", "compressed"}))
      ->capture_default_str();
  add_precision_option(cmd, o);
}

void add_precision_option(CLI::App& cmd, CommonOptions& o) {
  cmd.add_option("--precision", o.precision,
                 "Positions in PLY and PCD: auto (float32 unless that moves a coordinate by more than 1e-4 input "
                 "units, then double), float or double")
      ->check(CLI::IsMember({"auto", "float", "double"}))
      ->capture_default_str();
}

svkit::ReadOptions read_options(const CommonOptions& o) {
  svkit::ReadOptions r;
  r.format = svkit::parse_file_format(o.input_format);
  return r;
}

svkit::WriteOptions write_options(const CommonOptions& o) {
  svkit::WriteOptions w;
  w.format = svkit::parse_file_format(o.output_format);
  if (o.encoding == "binary") {
    w.encoding = svkit::Encoding::Binary;
  } else if (o.encoding == "ascii") {
    w.encoding = svkit::Encoding::Ascii;
  } else if (o.encoding == "compressed") {
    w.encoding = svkit::Encoding::BinaryCompressed;
  } else {
    throw InvalidArgument("--encoding: expected binary, ascii or compressed, got '" + o.encoding + "'");
  }
  w.precision = svkit::parse_precision(o.precision);
  return w;
}

svkit::FileFormat resolve_format(const std::string& name, const std::filesystem::path& path) {
  const svkit::FileFormat f = svkit::parse_file_format(name);
  return f == svkit::FileFormat::Auto ? svkit::format_from_path(path) : f;
}

ProgressBar::ProgressBar(std::string label, bool quiet)
    : label_(std::move(label)),
      enabled_(!quiet && ::isatty(::fileno(stderr)) == 1),
      start_(std::chrono::steady_clock::now()),
      last_draw_(start_) {}

ProgressBar::~ProgressBar() {
  // A stage that threw leaves the bar unfinished: end its line so the error
  // message starts on a fresh one.
  std::lock_guard lock(mutex_);
  if (enabled_ && drawn_ && !finished_) std::fputc('\n', stderr);
}

ProgressCallback ProgressBar::callback() {
  return [this](double fraction) {
    update(fraction);
    return true;
  };
}

void ProgressBar::update(double fraction) {
  if (!enabled_) return;
  std::lock_guard lock(mutex_);
  redraw(fraction);
}

void ProgressBar::update(double fraction, std::string status) {
  if (!enabled_) return;
  std::lock_guard lock(mutex_);
  status_ = std::move(status);
  redraw(fraction);
}

void ProgressBar::redraw(double fraction) {
  if (finished_) return;
  if (!(fraction >= 0.0)) fraction = 0.0;  // NaN too
  fraction = std::min(fraction, 1.0);
  const int permille = static_cast<int>(fraction * 1000.0);
  const auto now = std::chrono::steady_clock::now();
  // Redraw at most 10 times a second, and only when a figure changed.
  if (permille == last_permille_ && status_ == drawn_status_) return;
  if (drawn_ && now - last_draw_ < std::chrono::milliseconds(100) && permille < 1000) return;
  last_permille_ = permille;
  last_draw_ = now;
  draw(fraction);
}

void ProgressBar::finish() {
  if (!enabled_) return;
  std::lock_guard lock(mutex_);
  if (finished_) return;
  draw(1.0);
  std::fputc('\n', stderr);
  std::fflush(stderr);
  finished_ = true;
}

void ProgressBar::draw(double fraction) {
  constexpr int kWidth = 30;
  const int filled = static_cast<int>(fraction * kWidth);
  std::string bar(static_cast<std::size_t>(filled), '#');
  bar.resize(kWidth, '.');
  const double elapsed = ms_since(start_) / 1000.0;
  std::string eta = "ETA --";
  if (fraction >= 1.0) {
    eta = "done";
  } else if (fraction > 0.01) {
    eta = "ETA " + format_seconds(elapsed * (1.0 - fraction) / fraction);
  }
  if (!status_.empty()) eta += ", " + status_;
  // \r back to the start of the line, \x1b[K clears what a longer line left.
  std::fprintf(stderr, "\r%s [%s] %3d%%  %s elapsed, %s\x1b[K", label_.c_str(), bar.c_str(),
               static_cast<int>(fraction * 100.0), format_seconds(elapsed).c_str(), eta.c_str());
  std::fflush(stderr);
  drawn_ = true;
  drawn_status_ = status_;
}

OutputSet::~OutputSet() {
  if (committed_) return;
  std::error_code ec;
  for (const Staged& s : staged_) std::filesystem::remove(s.temporary, ec);
  // Innermost first; a folder that holds anything else stays.
  for (auto it = made_folders_.rbegin(); it != made_folders_.rend(); ++it) std::filesystem::remove(*it, ec);
}

std::filesystem::path OutputSet::stage(const std::filesystem::path& target) {
  namespace fs = std::filesystem;
  const fs::path folder = target.has_parent_path() ? target.parent_path() : fs::path(".");
  std::error_code ec;
  if (!fs::is_directory(folder, ec))
    throw IoError("cannot write '" + target.string() + "': folder '" + folder.string() + "' does not exist");
  if (fs::is_directory(target, ec)) throw IoError("cannot write '" + target.string() + "': it is a folder");
  const fs::path canonical = fs::weakly_canonical(target);
  const std::lock_guard lock(mutex_);
  if (!targets_.insert(canonical).second)
    throw InvalidArgument("'" + target.string() + "' is named by two outputs of the same run");
  const std::string name = ".svkit" + std::to_string(::getpid()) + "_" + std::to_string(staged_.size()) + "_" +
                           target.filename().string();
  staged_.push_back({target, folder / name});
  return staged_.back().temporary;
}

void OutputSet::make_folder(const std::filesystem::path& folder) {
  namespace fs = std::filesystem;
  std::vector<fs::path> missing;  // innermost first
  std::error_code ec;
  for (fs::path p = folder; !p.empty() && !fs::exists(p, ec); p = p.parent_path()) {
    missing.push_back(p);
    if (p == p.parent_path()) break;
  }
  fs::create_directories(folder);
  const std::lock_guard lock(mutex_);
  made_folders_.insert(made_folders_.end(), missing.rbegin(), missing.rend());
}

void OutputSet::commit() {
  namespace fs = std::filesystem;
  const std::lock_guard lock(mutex_);
  for (const Staged& s : staged_) {
    std::error_code ec;
    if (!fs::exists(s.temporary, ec)) throw std::logic_error("output '" + s.target.string() + "' was staged, never written");
  }
  for (std::size_t i = 0; i < staged_.size(); ++i) {
    std::error_code ec;
    fs::rename(staged_[i].temporary, staged_[i].target, ec);
    if (ec)
      throw IoError("cannot write '" + staged_[i].target.string() + "': rename failed: " + ec.message() + " (" +
                    std::to_string(i) + " of the run's " + std::to_string(staged_.size()) +
                    " outputs were already in place)");
  }
  committed_ = true;
}

void write_json(const std::filesystem::path& path, const nlohmann::json& report) {
  write_json(path, nlohmann::ordered_json(report));
}

void write_json(const std::filesystem::path& path, const nlohmann::ordered_json& report) {
  nlohmann::ordered_json j = report;
  if (j.is_object()) j["svkit_version"] = SVKIT_VERSION;
  const std::string text = j.dump(2) + "\n";
  svkit::write_atomically(path, [&](std::ostream& os) { os << text; });
}

double ms_since(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
}

nlohmann::ordered_json to_json(const Eigen::Vector3d& v) {
  return nlohmann::ordered_json::array({v.x(), v.y(), v.z()});
}

nlohmann::ordered_json pose_json(const Eigen::Matrix4d& m) {
  nlohmann::ordered_json rows = nlohmann::ordered_json::array();
  for (int r = 0; r < 4; ++r) rows.push_back(nlohmann::ordered_json{m(r, 0), m(r, 1), m(r, 2), m(r, 3)});
  return rows;
}

namespace {

Eigen::Matrix4d checked_rigid(const Eigen::Matrix4d& m, const std::string& where) {
  if (!m.allFinite()) throw FormatError(where + " holds a non-finite number");
  const Eigen::Matrix3d r = m.topLeftCorner<3, 3>();
  if ((r.transpose() * r - Eigen::Matrix3d::Identity()).norm() > 1e-3 || r.determinant() < 0.0)
    throw FormatError(where + " is not a rigid transform (rotation part not orthonormal with det +1)");
  return orthonormalize(m);
}

}  // namespace

Eigen::Matrix4d read_pose(const std::filesystem::path& path, const std::string& what) {
  std::ifstream in(path);
  if (!in) throw IoError("cannot open the " + what + " " + path.string());
  Eigen::Matrix4d m;
  for (int i = 0; i < 16; ++i)
    if (!(in >> m(i / 4, i % 4)))
      throw FormatError("the " + what + " " + path.string() + " must hold 16 numbers (4x4 row-major), number " +
                        std::to_string(i + 1) + " is missing or not a number");
  return checked_rigid(m, "the " + what + " in " + path.string());
}

std::vector<LabelledPose> read_poses(const std::filesystem::path& path) {
  std::ifstream in(path);
  if (!in) throw IoError("cannot open the poses file " + path.string());
  if (in.peek() != '{') return {LabelledPose{0, read_pose(path, "pose")}};
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(in);
  } catch (const nlohmann::json::exception& e) {
    throw FormatError("poses file " + path.string() + ": " + e.what());
  }
  const auto pose_of = [&](const nlohmann::json& a, const std::string& where) {
    Eigen::Matrix4d m;
    if (!a.is_array() || a.size() != 4) throw FormatError(where + ": \"pose\" must be 4 rows of 4 numbers");
    for (int r = 0; r < 4; ++r) {
      if (!a[r].is_array() || a[r].size() != 4) throw FormatError(where + ": \"pose\" must be 4 rows of 4 numbers");
      for (int c = 0; c < 4; ++c) {
        if (!a[r][c].is_number()) throw FormatError(where + ": \"pose\" must be 4 rows of 4 numbers");
        m(r, c) = a[r][c].get<double>();
      }
    }
    return checked_rigid(m, where);
  };
  std::vector<LabelledPose> out;
  if (j.contains("pose")) out.push_back({0, pose_of(j["pose"], path.string())});
  for (const char* key : {"instances", "parts"}) {
    if (!j.contains(key)) continue;
    const nlohmann::json& list = j[key];
    if (!list.is_array()) throw FormatError(path.string() + ": \"" + key + "\" must be an array");
    for (std::size_t k = 0; k < list.size(); ++k) {
      const nlohmann::json& e = list[k];
      const std::string where = path.string() + ": " + key + "[" + std::to_string(k) + "]";
      if (!e.is_object() || !e.contains("pose")) throw FormatError(where + " has no \"pose\"");
      if (e.contains("success") && e["success"] == false) continue;
      out.push_back({e.value("label", std::int64_t{0}), pose_of(e["pose"], where)});
    }
  }
  if (out.empty() && !j.contains("instances") && !j.contains("parts"))
    throw FormatError(path.string() + ": no \"pose\", \"instances\" or \"parts\" (svkit register, localize or synth bin)");
  return out;
}

void add_capture_options(CLI::App& cmd, CaptureOptions& o, bool frame_selection) {
  if (frame_selection) {
    cmd.add_option("--frames", o.frames, "Capture: frames A:B (A to B-1, from 0), A:, :B or A; default all");
    cmd.add_option("--every", o.every, "Capture: every Nth selected frame [count], >= 1")->capture_default_str();
  }
  cmd.add_option("--port", o.port, "Capture: UDP port of the data packets")->capture_default_str();
  cmd.add_option("--calibration", o.calibration,
                 "Capture: laser calibration, ROS YAML (32db.yaml) or Velodyne XML db; default built in");
  cmd.add_option("--model", o.model, "Capture: sensor model auto (from the packets), hdl32e or vlp16")
      ->capture_default_str();
  cmd.add_option("--cut-angle", o.cut_angle, "Capture: frames start at this azimuth [deg], [0, 360)")
      ->capture_default_str();
  if (frame_selection)
    cmd.add_flag("--complete-only", o.complete_only,
                 "Capture: skip partial frames (the first and last turn of a recording)");
}

void require_plain_unsigned(CLI::App& app) {
  static const CLI::Validator plain_unsigned(
      [](std::string& text) -> std::string {
        const std::string_view s = trim(text);
        std::uint64_t value = 0;
        const auto [end, ec] = std::from_chars(s.data(), s.data() + s.size(), value);
        if (s.empty() || ec != std::errc() || end != s.data() + s.size())
          return "expected a non-negative decimal integer below 2^64, got '" + text + "'";
        text = std::to_string(value);  // canonical: no sign, no leading zero CLI11 would read as octal
        return std::string();
      },
      "");
  for (CLI::Option* opt : app.get_options())
    if (opt->get_type_name() == "UINT") opt->transform(plain_unsigned);
  for (CLI::App* sub : app.get_subcommands([](CLI::App*) { return true; })) require_plain_unsigned(*sub);
}

svkit::VelodyneFrameParams capture_params(const CaptureOptions& o) {
  svkit::VelodyneFrameParams p;
  p.port = o.port;
  p.model = svkit::parse_velodyne_model(o.model);
  if (!o.calibration.empty()) p.calibration = svkit::read_calibration(o.calibration);
  p.cut_angle_deg = o.cut_angle;
  p.validate();
  return p;
}

void add_lidar_camera_options(CLI::App& cmd, ViewpointOption& sensor, svkit::RenderParams& params) {
  add_viewpoint_option(cmd, sensor, "--sensor", "Sensor position for the LiDAR-frame camera rule");
  cmd.add_option("--lidar-min-extent", params.lidar_min_extent,
                  "LiDAR-frame rule: minimum larger horizontal side of the box [input units], > 0")
      ->capture_default_str();
  cmd.add_option("--lidar-view", params.lidar_view,
                  "LiDAR frames: diameter of the disc around the sensor in view [input units], > 0")
      ->capture_default_str();
}

InputLayer read_layer(const std::string& path, const ReadOptions& ropt) {
  const FileFormat f = ropt.format == FileFormat::Auto ? format_from_path(path) : ropt.format;
  InputLayer layer;
  if (f == FileFormat::Ply || f == FileFormat::Off || f == FileFormat::Obj) {
    layer.mesh = read_mesh(path, ropt);
  } else {
    layer.cloud = read_point_cloud(path, ropt);
    layer.mesh = point_mesh(layer.cloud);
  }
  return layer;
}

}  // namespace svkit::cli
