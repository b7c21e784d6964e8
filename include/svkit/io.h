#pragma once
/// \file io.h
/// Reading and writing point clouds and meshes. The format is chosen by the
/// file extension unless given explicitly. All readers validate sizes before
/// allocating and throw svkit::FormatError naming the file and the problem;
/// all writers write to a temporary file in the target folder and rename it,
/// so a failed write never leaves a truncated file in place of a good one.
/// See doc/formats.md for what each format keeps.
#include <cstdint>
#include <filesystem>
#include <functional>
#include <iosfwd>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "svkit/mesh.h"
#include "svkit/point_cloud.h"

namespace svkit {

enum class FileFormat {
  Auto,         ///< from the extension
  Ply,          ///< .ply
  Pcd,          ///< .pcd (PCD 0.7)
  Xyz,          ///< .xyz, .txt, .asc, .pts: whitespace-separated columns
  KittiBin,     ///< .bin: float32 x y z intensity
  NuscenesBin,  ///< .pcd.bin: float32 x y z intensity ring
  Off,          ///< .off (mesh)
  Obj,          ///< .obj (mesh)
};

/// "ply", "pcd", "xyz", "txt", "kitti", "bin", "nuscenes", "off", "obj", "auto".
/// Throws InvalidArgument for anything else.
[[nodiscard]] FileFormat parse_file_format(std::string_view name);
[[nodiscard]] std::string_view to_string(FileFormat format);
/// Format from the extension (".pcd.bin" is nuScenes); throws InvalidArgument
/// when the extension is unknown.
[[nodiscard]] FileFormat format_from_path(const std::filesystem::path& path);

/// How a file was stored, as found by a reader.
struct FileInfo {
  FileFormat format = FileFormat::Auto;
  std::string encoding;             ///< "ascii", "binary", "binary_little_endian", "binary_compressed", ...
  std::vector<std::string> fields;  ///< per-point fields/properties in file order
  std::size_t stored_points = 0;    ///< points in the file, invalid ones included
  std::size_t faces = 0;            ///< faces in the file (PLY/OFF/OBJ)
  std::uint32_t width = 0, height = 0;  ///< organised size, 0 if unorganised
};

struct ReadOptions {
  FileFormat format = FileFormat::Auto;  ///< Auto = from the extension
};

/// Reads a point cloud (for mesh files, the vertices). Points with a NaN or
/// infinite coordinate are skipped and the file order kept in
/// PointCloud::file_index. `info`, when given, receives the file description.
[[nodiscard]] PointCloud read_point_cloud(const std::filesystem::path& path, const ReadOptions& options = {},
                                          FileInfo* info = nullptr);

enum class Encoding {
  Binary,            ///< PLY binary_little_endian, PCD binary (default)
  Ascii,             ///< PLY/PCD ascii
  BinaryCompressed,  ///< PCD binary_compressed (LZF); PLY: same as Binary
};

/// How PLY and PCD store positions (binary and ascii alike). The text
/// formats (XYZ, OFF, OBJ) always write the shortest decimal that reads back
/// as the same double; KITTI / nuScenes .bin are float32 by definition.
enum class Precision {
  Auto,    ///< float32 unless that moves a coordinate by more than kFloatPositionTolerance, then double
  Float,   ///< float32 (the type PCL's tools and most viewers expect), whatever is lost
  Double,  ///< double
};

/// Largest rounding of a coordinate Precision::Auto accepts for float32
/// [input units]. float32 keeps it up to |coordinate| ~ 1677 (2^24 x 1e-4);
/// far-from-origin data such as UTM coordinates are written as double.
inline constexpr double kFloatPositionTolerance = 1e-4;

struct WriteOptions {
  FileFormat format = FileFormat::Auto;  ///< Auto = from the extension
  Encoding encoding = Encoding::Binary;
  Precision precision = Precision::Auto;  ///< positions in PLY and PCD
};

/// "auto", "float", "double"; throws InvalidArgument for anything else.
[[nodiscard]] Precision parse_precision(std::string_view name);
/// Whether `positions` are written as float32 under `precision`.
[[nodiscard]] bool positions_as_float(std::span<const Eigen::Vector3d> positions, Precision precision);

/// Writes a point cloud with all its attributes. An organised cloud written to
/// PCD gets back its width x height layout, with NaN at the invalid points.
void write_point_cloud(const std::filesystem::path& path, const PointCloud& cloud, const WriteOptions& options = {});

/// Reads a triangle mesh (PLY, OFF, OBJ). Faces with more than three corners
/// are fan-triangulated; an index out of range is a FormatError.
[[nodiscard]] TriangleMesh read_mesh(const std::filesystem::path& path, const ReadOptions& options = {},
                                     FileInfo* info = nullptr);

/// Writes a triangle mesh to PLY (binary unless Encoding::Ascii), OFF or OBJ,
/// with svkit's own writers (double positions where float32 would lose
/// precision; see doc/formats.md for why not OpenMesh 9.0); vertex normals,
/// colours and extra properties go to PLY, normals and colours to OBJ, and
/// colours only to OFF (plain `OFF`, or `COFF` when coloured).
void write_mesh(const std::filesystem::path& path, const TriangleMesh& mesh, const WriteOptions& options = {});

/// One integer per line. read_labels takes the integer in `column` (0 = the
/// first) of lines of whitespace-separated integers, as svkit mesh
/// --supervoxels writes "supervoxel_id sharp"; it throws FormatError on a
/// line without that column or with a non-integer in it.
void write_labels(const std::filesystem::path& path, std::span<const std::int32_t> labels);
[[nodiscard]] std::vector<std::int32_t> read_labels(const std::filesystem::path& path, std::size_t column = 0);

/// Runs `body` on a stream to a temporary file next to `path`, then renames it
/// to `path`. If `body` throws, the temporary file is removed and `path` is
/// left as it was. Throws IoError when the file cannot be written.
void write_atomically(const std::filesystem::path& path, const std::function<void(std::ostream&)>& body);

}  // namespace svkit
