// Format dispatch, atomic writes, label files and the helpers shared by the
// readers and writers (see io_internal.h).
#include "svkit/io.h"

#include <algorithm>
#include <atomic>
#include <cctype>
#include <charconv>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <sstream>

#include <fcntl.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>

#include "io/io_internal.h"

namespace svkit {
namespace detail {

namespace {
std::string quoted(const std::filesystem::path& p) { return "'" + p.string() + "'"; }
}  // namespace

MappedFile::MappedFile(const std::filesystem::path& path) : path_(path) {
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) throw IoError("cannot open " + quoted(path) + ": " + std::strerror(errno));
  struct stat st{};
  if (::fstat(fd, &st) != 0 || !S_ISREG(st.st_mode)) {
    ::close(fd);
    throw IoError("cannot read " + quoted(path) + ": not a regular file");
  }
  size_ = static_cast<std::size_t>(st.st_size);
  if (size_ > 0) {
    void* p = ::mmap(nullptr, size_, PROT_READ, MAP_PRIVATE, fd, 0);
    if (p == MAP_FAILED) {
      const int err = errno;
      ::close(fd);
      throw IoError("cannot map " + quoted(path) + ": " + std::strerror(err));
    }
    data_ = static_cast<const char*>(p);
    mapped_ = true;
  } else {
    data_ = "";
  }
  ::close(fd);
}

MappedFile::~MappedFile() {
  if (mapped_) ::munmap(const_cast<char*>(data_), size_);
}

void throw_format(const std::filesystem::path& path, const std::string& what) {
  throw FormatError(quoted(path) + ": " + what);
}

void fill_cloud(const PointColumns& c, std::size_t n, PointCloud& cloud) {
  cloud = PointCloud{};
  cloud.positions.reserve(n);
  cloud.file_index.reserve(n);
  const bool normals = c.has_normals();
  if (normals) cloud.normals.reserve(n);
  if (c.intensity) cloud.intensity.reserve(n);
  if (c.ring) cloud.ring.reserve(n);
  if (c.label) cloud.labels.reserve(n);
  const bool packed = c.rgb_packed.has_value();
  const bool channels = !packed && c.red && c.green && c.blue;
  if (packed || channels) cloud.colors.reserve(n);
  for (std::size_t i = 0; i < n; ++i) {
    const double x = c.x.get(i), y = c.y.get(i), z = c.z.get(i);
    if (!std::isfinite(x) || !std::isfinite(y) || !std::isfinite(z)) continue;
    cloud.positions.emplace_back(x, y, z);
    cloud.file_index.push_back(static_cast<std::uint32_t>(i));
    if (normals)
      cloud.normals.emplace_back(static_cast<float>(c.nx->get(i)), static_cast<float>(c.ny->get(i)),
                                 static_cast<float>(c.nz->get(i)));
    if (c.intensity) cloud.intensity.push_back(static_cast<float>(c.intensity->get(i)));
    if (c.ring) {
      // Float rings (nuScenes) may hold anything: NaN -> 0, clamped to uint16.
      const double r = c.ring->get(i);
      cloud.ring.push_back(std::isnan(r) ? std::uint16_t{0} : static_cast<std::uint16_t>(std::clamp(r, 0.0, 65535.0)));
    }
    if (c.label) {
      double v = c.label->get(i);
      // Labels are int32; uint32 values above INT32_MAX wrap as two's
      // complement. Float labels: NaN -> 0, others truncated and clamped to
      // the int64 range first (a cast of an out-of-range double is UB).
      v = std::isnan(v) ? 0.0 : std::clamp(v, -9223372036854775808.0, 9223372036854774784.0);
      cloud.labels.push_back(static_cast<std::int32_t>(static_cast<std::uint32_t>(static_cast<std::int64_t>(v))));
    }
    if (packed) {
      const std::uint32_t v = c.rgb_packed->bits32(i);
      cloud.colors.push_back(Rgb{static_cast<std::uint8_t>((v >> 16) & 0xff), static_cast<std::uint8_t>((v >> 8) & 0xff),
                                 static_cast<std::uint8_t>(v & 0xff)});
    } else if (channels) {
      cloud.colors.push_back(Rgb{to_color8(c.red->get(i), c.red->type), to_color8(c.green->get(i), c.green->type),
                                 to_color8(c.blue->get(i), c.blue->type)});
    }
  }
  cloud.file_point_count = n;
  if (cloud.positions.size() == n) {
    cloud.file_index.clear();
    cloud.file_index.shrink_to_fit();
  }
}

std::uint8_t to_color8(double v, Scalar t) {
  if (std::isnan(v)) return 0;
  if (scalar_is_float(t)) v *= 255.0;
  return static_cast<std::uint8_t>(std::lround(std::clamp(v, 0.0, 255.0)));
}


void append_number(std::string& out, double v) {
  char buf[64];
  const auto r = std::to_chars(buf, buf + sizeof buf, v);
  out.append(buf, r.ptr);
}
void append_number(std::string& out, float v) {
  char buf[64];
  const auto r = std::to_chars(buf, buf + sizeof buf, v);
  out.append(buf, r.ptr);
}
void append_number(std::string& out, std::int64_t v) {
  char buf[32];
  const auto r = std::to_chars(buf, buf + sizeof buf, v);
  out.append(buf, r.ptr);
}

void append_scalar(std::string& out, const char* src, Scalar t) {
  switch (t) {
    case Scalar::F32: {
      float v;
      std::memcpy(&v, src, 4);
      append_number(out, v);
      return;
    }
    case Scalar::F64: {
      double v;
      std::memcpy(&v, src, 8);
      append_number(out, v);
      return;
    }
    default: append_number(out, static_cast<std::int64_t>(load_scalar(src, t, false))); return;
  }
}

void flush(std::ostream& out, std::string& buf) {
  out.write(buf.data(), static_cast<std::streamsize>(buf.size()));
  buf.clear();
}

void flush_when_full(std::ostream& out, std::string& buf) {
  if (buf.size() > (1u << 20)) flush(out, buf);
}

PlyWriteData ply_write_data(const PointCloud& cloud) {
  PlyWriteData d;
  d.positions = cloud.positions;
  d.normals = cloud.normals;
  d.intensity = cloud.intensity;
  d.ring = cloud.ring;
  d.colors = cloud.colors;
  d.labels = cloud.labels;
  return d;
}

PlyWriteData ply_write_data(const TriangleMesh& mesh) {
  PlyWriteData d;
  d.positions = mesh.vertices;
  d.normals = mesh.vertex_normals;
  d.colors = mesh.vertex_colors;
  d.extra = mesh.vertex_properties;
  d.faces = mesh.faces;
  return d;
}

namespace {
template <class T>
bool parse_int(std::string_view s, char* dst) {
  if (!s.empty() && s.front() == '+') s.remove_prefix(1);
  T v{};
  const auto r = std::from_chars(s.data(), s.data() + s.size(), v);
  if (r.ec != std::errc{} || r.ptr != s.data() + s.size()) return false;
  std::memcpy(dst, &v, sizeof v);
  return true;
}
template <class T>
bool parse_float(std::string_view s, char* dst) {
  if (!s.empty() && s.front() == '+') s.remove_prefix(1);
  T v{};
  const auto r = std::from_chars(s.data(), s.data() + s.size(), v);
  // Out-of-range values (e.g. 1e400 for a float) are errors, not infinities.
  if (r.ec != std::errc{} || r.ptr != s.data() + s.size()) return false;
  std::memcpy(dst, &v, sizeof v);
  return true;
}
}  // namespace

bool parse_scalar(std::string_view token, Scalar t, char* dst) {
  switch (t) {
    case Scalar::I8: return parse_int<std::int8_t>(token, dst);
    case Scalar::U8: return parse_int<std::uint8_t>(token, dst);
    case Scalar::I16: return parse_int<std::int16_t>(token, dst);
    case Scalar::U16: return parse_int<std::uint16_t>(token, dst);
    case Scalar::I32: return parse_int<std::int32_t>(token, dst);
    case Scalar::U32: return parse_int<std::uint32_t>(token, dst);
    case Scalar::I64: return parse_int<std::int64_t>(token, dst);
    case Scalar::U64: return parse_int<std::uint64_t>(token, dst);
    case Scalar::F32: return parse_float<float>(token, dst);
    case Scalar::F64: return parse_float<double>(token, dst);
  }
  return false;
}

void split_tokens(std::string_view line, std::vector<std::string_view>& out, bool commas) {
  std::size_t i = 0;
  const std::size_t n = line.size();
  auto sep = [commas](char ch) {
    return ch == ' ' || ch == '\t' || ch == '\r' || ch == '\v' || ch == '\f' || (commas && (ch == ',' || ch == ';'));
  };
  while (i < n) {
    while (i < n && sep(line[i])) ++i;
    const std::size_t start = i;
    while (i < n && !sep(line[i])) ++i;
    if (i > start) out.push_back(line.substr(start, i - start));
  }
}

std::string lower(std::string_view s) {
  std::string r(s);
  for (char& ch : r) ch = static_cast<char>(std::tolower(static_cast<unsigned char>(ch)));
  return r;
}

}  // namespace detail

// ---- format names ------------------------------------------------------------

FileFormat parse_file_format(std::string_view name) {
  const std::string n = detail::lower(name);
  if (n == "auto") return FileFormat::Auto;
  if (n == "ply") return FileFormat::Ply;
  if (n == "pcd") return FileFormat::Pcd;
  if (n == "xyz" || n == "txt") return FileFormat::Xyz;
  if (n == "kitti" || n == "bin") return FileFormat::KittiBin;
  if (n == "nuscenes") return FileFormat::NuscenesBin;
  if (n == "off") return FileFormat::Off;
  if (n == "obj") return FileFormat::Obj;
  throw InvalidArgument("unknown file format '" + std::string(name) +
                        "'; known: auto, ply, pcd, xyz, txt, kitti, bin, nuscenes, off, obj");
}

std::string_view to_string(FileFormat format) {
  switch (format) {
    case FileFormat::Auto: return "auto";
    case FileFormat::Ply: return "ply";
    case FileFormat::Pcd: return "pcd";
    case FileFormat::Xyz: return "xyz";
    case FileFormat::KittiBin: return "kitti";
    case FileFormat::NuscenesBin: return "nuscenes";
    case FileFormat::Off: return "off";
    case FileFormat::Obj: return "obj";
  }
  return "auto";
}

FileFormat format_from_path(const std::filesystem::path& path) {
  const std::string name = detail::lower(path.filename().string());
  auto ends_with = [&name](std::string_view suffix) { return name.size() > suffix.size() && name.ends_with(suffix); };
  if (ends_with(".pcd.bin")) return FileFormat::NuscenesBin;
  if (ends_with(".ply")) return FileFormat::Ply;
  if (ends_with(".pcd")) return FileFormat::Pcd;
  if (ends_with(".xyz") || ends_with(".txt") || ends_with(".asc") || ends_with(".pts") || ends_with(".csv"))
    return FileFormat::Xyz;
  if (ends_with(".bin")) return FileFormat::KittiBin;
  if (ends_with(".off")) return FileFormat::Off;
  if (ends_with(".obj")) return FileFormat::Obj;
  throw InvalidArgument("cannot tell the format of '" + path.string() +
                        "' from its extension; known: .ply .pcd .xyz .txt .asc .pts .csv .bin .pcd.bin .off .obj "
                        "(or give the format explicitly)");
}

namespace {
FileFormat resolve(const std::filesystem::path& path, FileFormat f) {
  return f == FileFormat::Auto ? format_from_path(path) : f;
}
}  // namespace

// ---- reading -------------------------------------------------------------------

namespace detail {

PointCloud read_point_cloud(const MappedFile& file, FileFormat format, FileInfo* info) {
  if (info) *info = FileInfo{};
  PointCloud cloud;
  switch (format) {
    case FileFormat::Pcd: cloud = read_pcd(file, info); break;
    case FileFormat::Ply: cloud = read_ply_cloud(file, info); break;
    case FileFormat::Xyz: cloud = read_xyz(file, info); break;
    case FileFormat::KittiBin: cloud = read_bin(file, false, info); break;
    case FileFormat::NuscenesBin: cloud = read_bin(file, true, info); break;
    case FileFormat::Off:
    case FileFormat::Obj: {
      TriangleMesh mesh = read_text_mesh(file, format, info);
      // Vertices as points: invalid ones skipped like in every reader.
      const std::size_t n = mesh.vertices.size();
      for (std::size_t i = 0; i < n; ++i) {
        const auto& v = mesh.vertices[i];
        if (!v.allFinite()) continue;
        cloud.positions.push_back(v);
        cloud.file_index.push_back(static_cast<std::uint32_t>(i));
        if (mesh.vertex_normals.size() == n) cloud.normals.push_back(mesh.vertex_normals[i]);
        if (mesh.vertex_colors.size() == n) cloud.colors.push_back(mesh.vertex_colors[i]);
      }
      cloud.file_point_count = n;
      if (cloud.size() == n) cloud.file_index.clear();
      break;
    }
    case FileFormat::Auto: throw InvalidArgument("'" + file.path().string() + "': no file format given");
  }
  if (info) info->format = format;
  return cloud;
}

TriangleMesh read_mesh(const MappedFile& file, FileFormat format, FileInfo* info) {
  if (info) *info = FileInfo{};
  TriangleMesh mesh;
  switch (format) {
    case FileFormat::Ply: mesh = read_ply_mesh(file, info); break;
    case FileFormat::Off:
    case FileFormat::Obj: mesh = read_text_mesh(file, format, info); break;
    default:
      throw InvalidArgument("'" + file.path().string() + "': read_mesh reads PLY, OFF and OBJ, not " +
                            std::string(to_string(format)));
  }
  if (info) info->format = format;
  return mesh;
}

}  // namespace detail

PointCloud read_point_cloud(const std::filesystem::path& path, const ReadOptions& options, FileInfo* info) {
  const FileFormat format = resolve(path, options.format);
  if (info) *info = FileInfo{};
  const detail::MappedFile file(path);
  return detail::read_point_cloud(file, format, info);
}

TriangleMesh read_mesh(const std::filesystem::path& path, const ReadOptions& options, FileInfo* info) {
  const FileFormat format = resolve(path, options.format);
  if (info) *info = FileInfo{};
  // The format is checked before the file is opened.
  if (format != FileFormat::Ply && format != FileFormat::Off && format != FileFormat::Obj)
    throw InvalidArgument("'" + path.string() + "': read_mesh reads PLY, OFF and OBJ, not " +
                          std::string(to_string(format)));
  const detail::MappedFile file(path);
  return detail::read_mesh(file, format, info);
}

// ---- writing -------------------------------------------------------------------

void write_atomically(const std::filesystem::path& path, const std::function<void(std::ostream&)>& body) {
  static std::atomic<unsigned> counter{0};
  const auto folder = path.has_parent_path() ? path.parent_path() : std::filesystem::path(".");
  std::string name = ".";
  name += path.filename().string();
  name += ".tmp";
  name += std::to_string(::getpid());
  name += '_';
  name += std::to_string(counter++);
  const auto tmp = folder / name;
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out) throw IoError("cannot write '" + path.string() + "': cannot create '" + tmp.string() + "': " +
                            std::strerror(errno));
    try {
      body(out);
      out.flush();
      if (!out) throw IoError("cannot write '" + path.string() + "': write failed (disk full?)");
      out.close();
      if (out.fail()) throw IoError("cannot write '" + path.string() + "': close failed");
    } catch (...) {
      out.close();
      std::error_code ec;
      std::filesystem::remove(tmp, ec);
      throw;
    }
  }
  std::error_code ec;
  std::filesystem::rename(tmp, path, ec);
  if (ec) {
    std::error_code ignored;
    std::filesystem::remove(tmp, ignored);
    throw IoError("cannot write '" + path.string() + "': rename failed: " + ec.message());
  }
}

Precision parse_precision(std::string_view name) {
  if (name == "auto") return Precision::Auto;
  if (name == "float") return Precision::Float;
  if (name == "double") return Precision::Double;
  throw InvalidArgument("precision: expected auto, float or double, got '" + std::string(name) + "'");
}

bool positions_as_float(std::span<const Eigen::Vector3d> positions, Precision precision) {
  if (precision != Precision::Auto) return precision == Precision::Float;
  for (const auto& v : positions)
    for (int k = 0; k < 3; ++k)
      // NaN (invalid points) fits; a value beyond float's range does not.
      if (std::abs(static_cast<double>(static_cast<float>(v[k])) - v[k]) > kFloatPositionTolerance) return false;
  return true;
}

void write_point_cloud(const std::filesystem::path& path, const PointCloud& cloud, const WriteOptions& options) {
  const FileFormat format = resolve(path, options.format);
  // Attribute lengths must match. Not the whole validate(): a cloud whose
  // file_index is not increasing (points selected in another order) can
  // still be written; write_pcd checks the indices it uses.
  const std::size_t n = cloud.size();
  auto check = [&](std::size_t size, const char* what) {
    if (size != 0 && size != n)
      throw InvalidArgument("cannot write '" + path.string() + "': " + what + " has " + std::to_string(size) +
                            " entries for " + std::to_string(n) + " points");
  };
  check(cloud.normals.size(), "normals");
  check(cloud.intensity.size(), "intensity");
  check(cloud.ring.size(), "ring");
  check(cloud.colors.size(), "colors");
  check(cloud.labels.size(), "labels");
  check(cloud.file_index.size(), "file_index");
  switch (format) {
    case FileFormat::Pcd:
      write_atomically(path, [&](std::ostream& out) { detail::write_pcd(out, cloud, options.encoding, options.precision); });
      break;
    case FileFormat::Ply: {
      const detail::PlyWriteData d = detail::ply_write_data(cloud);
      write_atomically(path, [&](std::ostream& out) {
        detail::write_ply(out, d, options.encoding == Encoding::Ascii, options.precision);
      });
      break;
    }
    case FileFormat::Xyz: write_atomically(path, [&](std::ostream& out) { detail::write_xyz(out, cloud); }); break;
    case FileFormat::KittiBin:
      write_atomically(path, [&](std::ostream& out) { detail::write_bin(out, cloud, false); });
      break;
    case FileFormat::NuscenesBin:
      write_atomically(path, [&](std::ostream& out) { detail::write_bin(out, cloud, true); });
      break;
    case FileFormat::Off:
    case FileFormat::Obj: {
      TriangleMesh mesh;
      mesh.vertices = cloud.positions;
      mesh.vertex_normals = cloud.normals;
      mesh.vertex_colors = cloud.colors;
      write_mesh(path, mesh, options);
      break;
    }
    case FileFormat::Auto: break;
  }
}

void write_mesh(const std::filesystem::path& path, const TriangleMesh& mesh, const WriteOptions& options) {
  const FileFormat format = resolve(path, options.format);
  try {
    mesh.validate();
  } catch (const InvalidArgument& e) {
    throw InvalidArgument("cannot write '" + path.string() + "': " + e.what());
  }
  switch (format) {
    case FileFormat::Ply: {
      // svkit's own PLY writer, not OpenMesh 9.0's: that one writes positions
      // as float32 and needs a manifold halfedge mesh (doc/formats.md).
      const detail::PlyWriteData d = detail::ply_write_data(mesh);
      write_atomically(path, [&](std::ostream& out) {
        detail::write_ply(out, d, options.encoding == Encoding::Ascii, options.precision);
      });
      break;
    }
    case FileFormat::Off:
    case FileFormat::Obj:
      write_atomically(path, [&](std::ostream& out) { detail::write_text_mesh(out, mesh, format); });
      break;
    default:
      throw InvalidArgument("cannot write a mesh to '" + path.string() + "': meshes go to PLY, OFF or OBJ, not " +
                            std::string(to_string(format)));
  }
}

// ---- labels ----------------------------------------------------------------------

void write_labels(const std::filesystem::path& path, std::span<const std::int32_t> labels) {
  write_atomically(path, [&](std::ostream& out) {
    std::string buf;
    for (const std::int32_t l : labels) {
      detail::append_number(buf, static_cast<std::int64_t>(l));
      buf.push_back('\n');
      detail::flush_when_full(out, buf);
    }
    detail::flush(out, buf);
  });
}

std::vector<std::int32_t> read_labels(const std::filesystem::path& path, std::size_t column) {
  const detail::MappedFile file(path);
  return detail::read_labels(file, column);
}

namespace detail {

std::vector<std::int32_t> read_labels(const MappedFile& file, std::size_t column) {
  const std::filesystem::path& path = file.path();
  const std::string_view s = file.bytes();
  std::vector<std::int32_t> labels;
  std::vector<std::string_view> tokens;
  LineReader lines(s);
  while (const std::optional<std::string_view> next = lines.next()) {
    std::string_view l = *next;
    const std::size_t line = lines.line();
    while (!l.empty() && (l.back() == '\r' || l.back() == ' ' || l.back() == '\t')) l.remove_suffix(1);
    while (!l.empty() && (l.front() == ' ' || l.front() == '\t')) l.remove_prefix(1);
    if (l.empty()) continue;
    tokens.clear();
    split_tokens(l, tokens);
    if (column >= tokens.size())
      throw_format(path, "line " + std::to_string(line) + ": '" + std::string(l.substr(0, 40)) + "' has no column " +
                             std::to_string(column + 1));
    std::int32_t v{};
    for (std::size_t k = 0; k < tokens.size(); ++k) {
      std::int32_t t{};
      if (!parse_scalar(tokens[k], Scalar::I32, reinterpret_cast<char*>(&t)))
        throw_format(path, "line " + std::to_string(line) + ": '" + std::string(l.substr(0, 40)) +
                               "' is not a line of 32-bit integer labels");
      if (k == column) v = t;
    }
    labels.push_back(v);
  }
  return labels;
}

}  // namespace detail

}  // namespace svkit
