#pragma once
// Private helpers shared by the svkit readers and writers (src/io/*.cpp).
#include <bit>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <iosfwd>
#include <array>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "svkit/error.h"
#include "svkit/io.h"
#include "svkit/mesh.h"
#include "svkit/point_cloud.h"

namespace svkit::detail {

static_assert(std::endian::native == std::endian::little, "svkit's binary readers assume a little-endian host");

/// A whole file mapped read-only into memory. Throws IoError when it cannot be
/// opened (missing, a folder, no permission).
class MappedFile {
 public:
  explicit MappedFile(const std::filesystem::path& path);
  /// In-memory input named `name` (for messages): `bytes` is not copied and
  /// must outlive the object. The fuzz targets read through this, so that
  /// AddressSanitizer sees a read past the end of the input (a mapped file is
  /// padded to a whole page).
  MappedFile(std::filesystem::path name, std::string_view bytes)
      : path_(std::move(name)), data_(bytes.data()), size_(bytes.size()) {}
  ~MappedFile();
  MappedFile(const MappedFile&) = delete;
  MappedFile& operator=(const MappedFile&) = delete;
  [[nodiscard]] std::string_view bytes() const { return {data_, size_}; }
  [[nodiscard]] const std::filesystem::path& path() const { return path_; }

 private:
  std::filesystem::path path_;
  const char* data_ = nullptr;
  std::size_t size_ = 0;
  bool mapped_ = false;
};

/// "'<path>': <what>" as a FormatError.
[[noreturn]] void throw_format(const std::filesystem::path& path, const std::string& what);

/// Scalar types of PLY and PCD fields.
enum class Scalar : std::uint8_t { I8, U8, I16, U16, I32, U32, I64, U64, F32, F64 };
[[nodiscard]] constexpr std::size_t scalar_size(Scalar t) {
  switch (t) {
    case Scalar::I8:
    case Scalar::U8: return 1;
    case Scalar::I16:
    case Scalar::U16: return 2;
    case Scalar::I32:
    case Scalar::U32:
    case Scalar::F32: return 4;
    default: return 8;
  }
}
[[nodiscard]] constexpr bool scalar_is_float(Scalar t) { return t == Scalar::F32 || t == Scalar::F64; }

/// Reads one scalar at `p` (unaligned), byte-swapped when `swap`.
[[nodiscard]] inline double load_scalar(const char* p, Scalar t, bool swap) {
  unsigned char b[8];
  const std::size_t n = scalar_size(t);
  std::memcpy(b, p, n);
  if (swap)
    for (std::size_t i = 0; i < n / 2; ++i) std::swap(b[i], b[n - 1 - i]);
  switch (t) {
    case Scalar::I8: { std::int8_t v; std::memcpy(&v, b, 1); return v; }
    case Scalar::U8: return b[0];
    case Scalar::I16: { std::int16_t v; std::memcpy(&v, b, 2); return v; }
    case Scalar::U16: { std::uint16_t v; std::memcpy(&v, b, 2); return v; }
    case Scalar::I32: { std::int32_t v; std::memcpy(&v, b, 4); return v; }
    case Scalar::U32: { std::uint32_t v; std::memcpy(&v, b, 4); return v; }
    case Scalar::I64: { std::int64_t v; std::memcpy(&v, b, 8); return static_cast<double>(v); }
    case Scalar::U64: { std::uint64_t v; std::memcpy(&v, b, 8); return static_cast<double>(v); }
    case Scalar::F32: { float v; std::memcpy(&v, b, 4); return v; }
    case Scalar::F64: { double v; std::memcpy(&v, b, 8); return v; }
  }
  return 0.0;
}

/// `base + offset` for a column over `n` records; null when there is no
/// record (an empty buffer may have a null base, and null + offset is UB).
[[nodiscard]] inline const char* column_base(const char* base, std::size_t offset, std::size_t n) {
  return n > 0 ? base + offset : nullptr;
}

/// `v` as an int64 when it is an integer in range; nullopt for NaN,
/// infinities, fractions and values beyond +-2^63 (a plain cast is UB).
[[nodiscard]] inline std::optional<std::int64_t> exact_int64(double v) {
  if (!(v >= -9223372036854775808.0 && v < 9223372036854775808.0)) return std::nullopt;
  const auto i = static_cast<std::int64_t>(v);
  if (static_cast<double>(i) != v) return std::nullopt;
  return i;
}

/// One scalar per point at base + i * stride.
struct Column {
  const char* base = nullptr;
  std::size_t stride = 0;
  Scalar type = Scalar::F32;
  bool swap = false;
  [[nodiscard]] double get(std::size_t i) const { return load_scalar(base + i * stride, type, swap); }
  /// The 4 raw bytes of point i as a uint32 (packed PCD rgb/rgba).
  [[nodiscard]] std::uint32_t bits32(std::size_t i) const {
    std::uint32_t v;
    std::memcpy(&v, base + i * stride, 4);
    return swap ? __builtin_bswap32(v) : v;
  }
};

/// Where a reader found each attribute; absent attributes are std::nullopt.
struct PointColumns {
  Column x, y, z;
  std::optional<Column> nx, ny, nz;
  std::optional<Column> intensity;
  std::optional<Column> ring;
  std::optional<Column> label;
  std::optional<Column> rgb_packed;  ///< 0x00RRGGBB (PCD rgb/rgba)
  std::optional<Column> red, green, blue;  ///< separate channels: integers 0..255 or floats 0..1
  [[nodiscard]] bool has_normals() const { return nx && ny && nz; }
  [[nodiscard]] bool has_rgb() const { return rgb_packed || (red && green && blue); }
  /// Forgets normals and colour channels that are not all three present.
  void drop_incomplete() {
    if (!has_normals()) nx = ny = nz = std::nullopt;
    if (!(red && green && blue)) red = green = blue = std::nullopt;
  }
};

/// Builds a cloud of the points of `c` whose position is finite, keeping the
/// file order in file_index (left empty when no point was skipped).
void fill_cloud(const PointColumns& c, std::size_t n, PointCloud& cloud);

/// Channel value (integer 0..255 or float 0..1) to 8 bits.
[[nodiscard]] std::uint8_t to_color8(double v, Scalar t);

/// True when every coordinate is exactly a float32, so float32 is lossless.

/// Shortest text that reads back to the same value (std::to_chars).
void append_number(std::string& out, double v);
void append_number(std::string& out, float v);
void append_number(std::string& out, std::int64_t v);

/// Appends the scalar of type `t` at `src` (native byte order) as text: floats
/// as their shortest exact text, integers as integers.
void append_scalar(std::string& out, const char* src, Scalar t);

/// Stores `v` at `dst` (unaligned, native byte order).
template <class T>
void store(char* dst, T v) {
  std::memcpy(dst, &v, sizeof v);
}

/// Appends the bytes of `v` (native byte order).
template <class T>
void append_bytes(std::string& out, T v) {
  char b[sizeof v];
  std::memcpy(b, &v, sizeof v);
  out.append(b, sizeof v);
}

/// The writers build their output in a string and hand it to the stream in
/// pieces of about 1 MiB, so that memory stays bounded on large files:
/// flush writes all of `buf` to `out` and empties it, flush_when_full does so
/// once `buf` holds more than 1 MiB (called after each record).
void flush(std::ostream& out, std::string& buf);
void flush_when_full(std::ostream& out, std::string& buf);

/// The lines of a text one at a time, without their '\n' (a '\r' before it
/// stays: the tokenizers take it for a space), counting lines from `line`;
/// the last line needs no '\n'.
class LineReader {
 public:
  explicit LineReader(std::string_view s, std::size_t line = 0) : s_(s), line_(line) {}
  /// The next line, or nullopt after the last.
  [[nodiscard]] std::optional<std::string_view> next() {
    if (pos_ >= s_.size()) return std::nullopt;
    std::size_t end = s_.find('\n', pos_);
    if (end == std::string_view::npos) end = s_.size();
    const std::string_view l = s_.substr(pos_, end - pos_);
    pos_ = end == s_.size() ? end : end + 1;
    ++line_;
    return l;
  }
  /// The number of the line last returned: the starting count plus the
  /// lines read.
  [[nodiscard]] std::size_t line() const { return line_; }
  /// Offset of the first byte after the line last returned.
  [[nodiscard]] std::size_t pos() const { return pos_; }
  [[nodiscard]] std::size_t remaining() const { return s_.size() - pos_; }

 private:
  std::string_view s_;
  std::size_t pos_ = 0, line_;
};

/// Parses one token of type `t` into `dst` (native byte order); false on a
/// malformed or out-of-range token.
[[nodiscard]] bool parse_scalar(std::string_view token, Scalar t, char* dst);

/// Splits `line` at spaces/tabs (and commas when `commas`), appending views.
void split_tokens(std::string_view line, std::vector<std::string_view>& out, bool commas = false);

/// Lower-cased copy.
[[nodiscard]] std::string lower(std::string_view s);

// ---- formats ---------------------------------------------------------------
/// read_point_cloud, read_mesh and read_labels of io.h on bytes already in
/// memory (`format` must not be Auto). The public functions map the file and
/// call these; the fuzz targets (fuzz/) and their regression test call them
/// directly.
PointCloud read_point_cloud(const MappedFile& file, FileFormat format, FileInfo* info);
TriangleMesh read_mesh(const MappedFile& file, FileFormat format, FileInfo* info);
std::vector<std::int32_t> read_labels(const MappedFile& file, std::size_t column = 0);

PointCloud read_pcd(const MappedFile& file, FileInfo* info);
void write_pcd(std::ostream& out, const PointCloud& cloud, Encoding encoding, Precision precision);

/// PLY: vertices (and, for meshes, the triangulated faces).
PointCloud read_ply_cloud(const MappedFile& file, FileInfo* info);
TriangleMesh read_ply_mesh(const MappedFile& file, FileInfo* info);

/// What svkit writes into a PLY file (point cloud or mesh).
struct PlyWriteData {
  std::span<const Eigen::Vector3d> positions;
  std::span<const Eigen::Vector3f> normals;
  std::span<const float> intensity;
  std::span<const std::uint16_t> ring;
  std::span<const Rgb> colors;
  std::span<const std::int32_t> labels;
  std::span<const VertexProperty> extra;
  std::span<const std::array<std::uint32_t, 3>> faces;
};
/// What write_ply writes of a cloud (its attributes) or a mesh (its vertex
/// attributes and faces); views into `cloud` or `mesh`.
[[nodiscard]] PlyWriteData ply_write_data(const PointCloud& cloud);
[[nodiscard]] PlyWriteData ply_write_data(const TriangleMesh& mesh);
void write_ply(std::ostream& out, const PlyWriteData& data, bool ascii, Precision precision);

PointCloud read_xyz(const MappedFile& file, FileInfo* info);
void write_xyz(std::ostream& out, const PointCloud& cloud);

PointCloud read_bin(const MappedFile& file, bool nuscenes, FileInfo* info);
void write_bin(std::ostream& out, const PointCloud& cloud, bool nuscenes);

/// OFF or OBJ (svkit's own text code; see io_mesh.cpp for why not OpenMesh).
TriangleMesh read_text_mesh(const MappedFile& file, FileFormat format, FileInfo* info);
void write_text_mesh(std::ostream& out, const TriangleMesh& mesh, FileFormat format);

}  // namespace svkit::detail
