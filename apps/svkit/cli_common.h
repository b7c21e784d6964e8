#pragma once
// Helpers shared by the subcommands: exit codes, the options every command
// spells the same way, option parsing of vectors, the progress bar, and JSON
// report writing.
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <mutex>
#include <set>
#include <string>
#include <utility>
#include <vector>

#include <CLI/CLI.hpp>
#include <Eigen/Core>
#include <nlohmann/json.hpp>

#include "svkit/io.h"
#include "svkit/mesh.h"
#include "svkit/point_cloud.h"
#include "svkit/render.h"
#include "svkit/progress.h"
#include "svkit/velodyne.h"

namespace svkit::cli {

inline constexpr int kExitOk = 0;
inline constexpr int kExitUsage = 1;
inline constexpr int kExitIo = 2;
inline constexpr int kExitAlgorithm = 3;

/// "X,Y,Z" -> vector of three finite numbers; throws svkit::InvalidArgument
/// naming `option` and the offending text.
Eigen::Vector3d parse_vector3(const std::string& text, const std::string& option);

/// A viewpoint / sensor position option (--viewpoint, --sensor, ...). Left
/// out, it defaults to the sensor origin the input file records (a PCD
/// file's VIEWPOINT; svkit's synthetic scans write theirs), else the origin.
struct ViewpointOption {
  std::string text;  ///< as given; empty = left out
  /// Throws svkit::InvalidArgument (a usage error) when the text is not X,Y,Z;
  /// call it before reading any input.
  void check(const std::string& option) const;
  /// The position to use for `cloud`.
  [[nodiscard]] Eigen::Vector3d resolve(const PointCloud& cloud) const;
  /// Where resolve(cloud) comes from: "option", "file" or "default".
  [[nodiscard]] const char* source(const PointCloud& cloud) const;
};
/// Adds `name` (e.g. "--viewpoint") with `what` as its help text, followed by
/// the default rule above.
void add_viewpoint_option(CLI::App& cmd, ViewpointOption& o, const std::string& name, const std::string& what);

/// The options of the LiDAR-frame rule of svkit render's default camera
/// (render, view): --sensor, --lidar-min-extent, --lidar-view.
void add_lidar_camera_options(CLI::App& cmd, ViewpointOption& sensor, svkit::RenderParams& params);

/// "A,B" -> (integer, number), e.g. "--sor 6,1.0"; throws svkit::InvalidArgument
/// naming `option` and the offending text.
std::pair<long long, double> parse_int_number(const std::string& text, const std::string& option);

/// "A,B" -> (number, integer), e.g. "--radius-outliers 0.05,4".
std::pair<double, long long> parse_number_int(const std::string& text, const std::string& option);

/// The options every command spells the same way.
struct CommonOptions {
  bool quiet = false;                 ///< --quiet: no progress bar, no summary
  int threads = 0;                    ///< --threads: worker threads, 0 = all
  std::string input_format = "auto";  ///< --input-format
  std::string output_format = "auto"; ///< --output-format
  std::string encoding = "binary";    ///< --encoding
  std::string precision = "auto";     ///< --precision
};
void add_quiet_flag(CLI::App& cmd, CommonOptions& o);
void add_threads_option(CLI::App& cmd, CommonOptions& o);
void add_input_format_option(CLI::App& cmd, CommonOptions& o);
/// --output-format, --encoding and --precision.
void add_output_options(CLI::App& cmd, CommonOptions& o);
/// --precision alone (commands whose output format is fixed).
void add_precision_option(CLI::App& cmd, CommonOptions& o);

/// The options of a Velodyne capture input (info, convert, mesh).
struct CaptureOptions {
  std::uint16_t port = kVelodyneDataPort;  ///< --port
  std::string calibration;                 ///< --calibration, empty = built in
  std::string model = "auto";              ///< --model
  double cut_angle = 0.0;                  ///< --cut-angle [deg]
  // Frame selection (convert, mesh).
  std::string frames;                      ///< --frames A:B
  std::size_t every = 1;                   ///< --every
  bool complete_only = false;              ///< --complete-only
};
/// --port, --calibration, --model, --cut-angle; with `frame_selection` also
/// --frames, --every and --complete-only.
void add_capture_options(CLI::App& cmd, CaptureOptions& o, bool frame_selection);

/// Makes every unsigned integer option of `app` and of its subcommands (at any
/// depth) accept only a plain decimal number that fits 64 bits. CLI11 alone
/// reads "-1" as 2^64 - 1, saturates larger numbers and takes "010" as octal;
/// each of those is now a usage error naming the option. Call once, after every
/// command has been added.
void require_plain_unsigned(CLI::App& app);
/// The frame reader's parameters (calibration file read), validated.
[[nodiscard]] svkit::VelodyneFrameParams capture_params(const CaptureOptions& o);

/// ReadOptions / WriteOptions from the parsed strings (InvalidArgument on an
/// unknown format name).
[[nodiscard]] svkit::ReadOptions read_options(const CommonOptions& o);
[[nodiscard]] svkit::WriteOptions write_options(const CommonOptions& o);
/// The format a file will be read or written as: `name` unless it is "auto",
/// else from the extension.
[[nodiscard]] svkit::FileFormat resolve_format(const std::string& name, const std::filesystem::path& path);

/// A progress bar on stderr, drawn only when stderr is a terminal and not
/// quiet: label, bar, percent, elapsed time, the estimated time left and an
/// optional status (e.g. "12 frames, 3.1 frames/s"). update() may be called
/// from any thread.
class ProgressBar {
 public:
  ProgressBar(std::string label, bool quiet);
  ~ProgressBar();
  ProgressBar(const ProgressBar&) = delete;
  ProgressBar& operator=(const ProgressBar&) = delete;
  /// The callback to hand to a library stage (never cancels). The bar must
  /// outlive the stage.
  ProgressCallback callback();
  void update(double fraction);
  /// The same, with `status` shown after the times from now on; a new status
  /// is drawn even when the fraction has not moved.
  void update(double fraction, std::string status);
  /// Draws 100 % and ends the line (once).
  void finish();
  [[nodiscard]] bool enabled() const { return enabled_; }

 private:
  void redraw(double fraction);  // mutex_ held
  void draw(double fraction);    // mutex_ held

  std::string label_;
  bool enabled_;
  bool finished_ = false;
  bool drawn_ = false;
  int last_permille_ = -1;
  std::string status_, drawn_status_;
  std::chrono::steady_clock::time_point start_;
  std::chrono::steady_clock::time_point last_draw_;
  std::mutex mutex_;
};

/// The files one run writes, committed together. Each output is first
/// written to a hidden temporary in its target's folder (the name ends with
/// the target's file name, so the format follows the same extension);
/// commit() renames them all into place once every one has been written. A
/// run that ends without commit() (an exception) removes the temporaries and
/// the folders the set made, so a failed run leaves no new output and every
/// old one as it was. stage() and make_folder() may be called from any
/// thread.
class OutputSet {
 public:
  OutputSet() = default;
  ~OutputSet();
  OutputSet(const OutputSet&) = delete;
  OutputSet& operator=(const OutputSet&) = delete;
  /// The path to write `target` to now. Throws IoError when the target's
  /// folder does not exist or the target is a folder, and InvalidArgument
  /// when two outputs of the run name the same file.
  [[nodiscard]] std::filesystem::path stage(const std::filesystem::path& target);
  /// Creates `folder` and its missing parents; those it creates are removed
  /// again, when still empty, if the run fails.
  void make_folder(const std::filesystem::path& folder);
  /// Renames every staged output onto its target, in staging order. A staged
  /// output that was never written is an internal error (std::logic_error).
  void commit();

 private:
  struct Staged {
    std::filesystem::path target, temporary;
  };
  std::mutex mutex_;
  std::vector<Staged> staged_;
  std::set<std::filesystem::path> targets_;  // weakly_canonical
  std::vector<std::filesystem::path> made_folders_;  // in creation order
  bool committed_ = false;
};

/// Writes `report` (pretty, 2 spaces) through write_atomically, with an
/// "svkit_version" key added last to an object. Reports are best built as
/// ordered_json, so keys stay in the order they were added.
void write_json(const std::filesystem::path& path, const nlohmann::json& report);
void write_json(const std::filesystem::path& path, const nlohmann::ordered_json& report);

/// One input of render or view as vertices with attributes (a point cloud is
/// a mesh without faces, see point_mesh), with the cloud read for a point file
/// (file_index, sensor origin) to map file points to vertices.
struct InputLayer {
  TriangleMesh mesh;
  PointCloud cloud;  ///< positions empty for mesh files (PLY, OFF, OBJ)
  [[nodiscard]] std::size_t file_points() const { return cloud.empty() ? mesh.num_vertices() : cloud.file_points(); }
};
/// PLY, OFF and OBJ files through read_mesh (a PLY without faces gives a mesh
/// without faces), every other format through read_point_cloud + point_mesh.
[[nodiscard]] InputLayer read_layer(const std::string& path, const ReadOptions& ropt);

/// Milliseconds since `start`.
double ms_since(std::chrono::steady_clock::time_point start);

/// [x, y, z] as a JSON array.
[[nodiscard]] nlohmann::ordered_json to_json(const Eigen::Vector3d& v);

/// A 4x4 pose as JSON, four rows of four numbers (svkit localize and register).
[[nodiscard]] nlohmann::ordered_json pose_json(const Eigen::Matrix4d& m);
/// A rigid 4x4 pose from 16 numbers (row-major) in a text file, as svkit
/// register -o writes it; re-orthonormalised. Throws FormatError naming
/// `what` and the file when a number is missing or the rotation part is not
/// orthonormal with det +1.
[[nodiscard]] Eigen::Matrix4d read_pose(const std::filesystem::path& path, const std::string& what);

/// A pose read from a poses file, with the label it belongs to (0 = none).
struct LabelledPose {
  std::int64_t label = 0;
  Eigen::Matrix4d pose = Eigen::Matrix4d::Identity();
};
/// The poses of svkit's pose files: a JSON object with "instances" (svkit
/// localize; entries with "success": false are left out) or "parts" (svkit
/// synth bin --poses), each entry with "label" and a 4x4 "pose", or a
/// top-level "pose" (svkit register --report); otherwise a text 4x4 pose
/// (svkit register -o). Throws FormatError naming the file.
[[nodiscard]] std::vector<LabelledPose> read_poses(const std::filesystem::path& path);

}  // namespace svkit::cli
