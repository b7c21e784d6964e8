// PCD 0.7 reader and writer: DATA ascii, binary and binary_compressed (LZF).
#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstring>
#include <limits>
#include <memory>
#include <ostream>
#include <string>

#include <lzf.h>

#include "io/io_internal.h"
#include "core/text_internal.h"

namespace svkit::detail {

namespace {

struct PcdField {
  std::string name;
  std::size_t size = 4;
  char type = 'F';
  std::size_t count = 1;
  Scalar scalar = Scalar::F32;
  std::size_t offset = 0;  ///< bytes from the start of a point record
  [[nodiscard]] std::size_t bytes() const { return size * count; }
};

struct PcdHeader {
  std::vector<PcdField> fields;
  std::uint64_t width = 0, height = 1, points = 0;
  bool have_width = false, have_points = false;
  std::optional<Eigen::Vector3d> viewpoint;  ///< VIEWPOINT translation (its rotation is not used)
  std::string data;
  std::size_t stride = 0;          ///< bytes per point
  std::size_t data_offset = 0;     ///< first byte after the DATA line
};

std::optional<Scalar> pcd_scalar(char type, std::size_t size) {
  switch (type) {
    case 'I':
      if (size == 1) return Scalar::I8;
      if (size == 2) return Scalar::I16;
      if (size == 4) return Scalar::I32;
      if (size == 8) return Scalar::I64;
      break;
    case 'U':
      if (size == 1) return Scalar::U8;
      if (size == 2) return Scalar::U16;
      if (size == 4) return Scalar::U32;
      if (size == 8) return Scalar::U64;
      break;
    case 'F':
      if (size == 4) return Scalar::F32;
      if (size == 8) return Scalar::F64;
      break;
    default: break;
  }
  return std::nullopt;
}

std::uint64_t parse_u64(const std::filesystem::path& path, std::string_view tok, std::size_t line, const char* key) {
  std::uint64_t v = 0;
  const auto r = std::from_chars(tok.data(), tok.data() + tok.size(), v);
  if (r.ec != std::errc{} || r.ptr != tok.data() + tok.size())
    throw_format(path, "header line " + std::to_string(line) + ": " + key + " value '" + std::string(tok) +
                           "' is not a non-negative integer");
  return v;
}

PcdHeader parse_header(const std::filesystem::path& path, std::string_view s) {
  PcdHeader h;
  std::vector<std::string> types;
  std::vector<std::uint64_t> sizes, counts;
  bool have_sizes = false, have_types = false, have_counts = false;
  LineReader lines(s);
  std::vector<std::string_view> tok;
  while (true) {
    const std::optional<std::string_view> l = lines.next();
    if (!l)
      throw_format(path, s.empty() ? std::string("empty file")
                                   : "header has no DATA line (read " + std::to_string(lines.line()) + " lines)");
    const std::size_t line = lines.line();
    tok.clear();
    split_tokens(*l, tok);
    if (tok.empty() || tok[0].front() == '#') continue;
    const std::string key = lower(tok[0]);
    const std::size_t nv = tok.size() - 1;
    auto need = [&](std::size_t k) {
      if (nv != k)
        throw_format(path, "header line " + std::to_string(line) + ": " + std::string(tok[0]) + " needs " +
                               std::to_string(k) + " values, got " + std::to_string(nv));
    };
    if (key == "version") {
      // 0.7 and the older 0.5/0.6 layouts are read the same way.
    } else if (key == "fields" || key == "columns") {
      h.fields.clear();
      for (std::size_t i = 1; i < tok.size(); ++i) h.fields.push_back(PcdField{std::string(tok[i])});
    } else if (key == "size") {
      for (std::size_t i = 1; i < tok.size(); ++i) sizes.push_back(parse_u64(path, tok[i], line, "SIZE"));
      have_sizes = true;
    } else if (key == "type") {
      for (std::size_t i = 1; i < tok.size(); ++i) types.emplace_back(tok[i]);
      have_types = true;
    } else if (key == "count") {
      for (std::size_t i = 1; i < tok.size(); ++i) counts.push_back(parse_u64(path, tok[i], line, "COUNT"));
      have_counts = true;
    } else if (key == "width") {
      need(1);
      h.width = parse_u64(path, tok[1], line, "WIDTH");
      h.have_width = true;
    } else if (key == "height") {
      need(1);
      h.height = parse_u64(path, tok[1], line, "HEIGHT");
    } else if (key == "points") {
      need(1);
      h.points = parse_u64(path, tok[1], line, "POINTS");
      h.have_points = true;
    } else if (key == "viewpoint") {
      // tx ty tz qw qx qy qz: the translation is the sensor origin in the
      // points' frame; the pose is not applied to the points (doc/formats.md).
      need(7);
      Eigen::Vector3d origin = Eigen::Vector3d::Zero();
      for (std::size_t i = 1; i < tok.size(); ++i) {
        double v = 0;
        if (!parse_scalar(tok[i], Scalar::F64, reinterpret_cast<char*>(&v)))
          throw_format(path, "header line " + std::to_string(line) + ": VIEWPOINT value '" + std::string(tok[i]) +
                                 "' is not a number");
        if (!std::isfinite(v))
          throw_format(path, "header line " + std::to_string(line) + ": VIEWPOINT value '" + std::string(tok[i]) +
                                 "' is not finite");
        if (i <= 3) origin[static_cast<Eigen::Index>(i - 1)] = v;
      }
      h.viewpoint = origin;
    } else if (key == "data") {
      need(1);
      h.data = lower(tok[1]);
      h.data_offset = lines.pos();
      break;
    } else {
      throw_format(path, "header line " + std::to_string(line) + ": unknown keyword '" +
                             std::string(tok[0].substr(0, 40)) + "'" +
                             (line == 1 ? " (not a PCD file?)" : ""));
    }
  }
  const std::size_t nf = h.fields.size();
  if (nf == 0) throw_format(path, "header has no FIELDS");
  if (!have_sizes || sizes.size() != nf)
    throw_format(path, "header: SIZE has " + std::to_string(sizes.size()) + " values for " + std::to_string(nf) +
                           " FIELDS");
  if (!have_types || types.size() != nf)
    throw_format(path, "header: TYPE has " + std::to_string(types.size()) + " values for " + std::to_string(nf) +
                           " FIELDS");
  if (have_counts && counts.size() != nf)
    throw_format(path, "header: COUNT has " + std::to_string(counts.size()) + " values for " + std::to_string(nf) +
                           " FIELDS");
  std::size_t offset = 0;
  for (std::size_t i = 0; i < nf; ++i) {
    PcdField& f = h.fields[i];
    const std::string& t = types[i];
    if (t.size() != 1 || !pcd_scalar(static_cast<char>(std::toupper(static_cast<unsigned char>(t[0]))), sizes[i]))
      throw_format(path, "header: field '" + f.name + "' has unsupported TYPE '" + t + "' with SIZE " +
                             std::to_string(sizes[i]) + " (supported: I/U with SIZE 1, 2, 4, 8; F with SIZE 4, 8)");
    f.type = static_cast<char>(std::toupper(static_cast<unsigned char>(t[0])));
    f.size = static_cast<std::size_t>(sizes[i]);
    f.scalar = *pcd_scalar(f.type, f.size);
    f.count = have_counts ? static_cast<std::size_t>(counts[i]) : 1;
    if (f.count == 0 || f.count > (1u << 20))
      throw_format(path, "header: field '" + f.name + "' has COUNT " + std::to_string(f.count) +
                             " (must be 1 .. 1048576)");
    f.offset = offset;
    offset += f.bytes();
  }
  h.stride = offset;
  if (!h.have_width && !h.have_points) throw_format(path, "header has neither WIDTH nor POINTS");
  if (!h.have_width) {
    h.width = h.points;
    h.height = 1;
  }
  if (h.width > std::numeric_limits<std::uint32_t>::max() || h.height > std::numeric_limits<std::uint32_t>::max())
    throw_format(path, "header: WIDTH x HEIGHT " + std::to_string(h.width) + " x " + std::to_string(h.height) +
                           " is too large (at most 2^32 - 1 each)");
  const std::uint64_t wh = h.width * h.height;
  if (!h.have_points) h.points = wh;
  if (wh != h.points)
    throw_format(path, "header: WIDTH x HEIGHT = " + std::to_string(h.width) + " x " + std::to_string(h.height) +
                           " differs from POINTS " + std::to_string(h.points));
  if (h.points > std::numeric_limits<std::uint32_t>::max())
    throw_format(path, "header: POINTS " + std::to_string(h.points) + " is more than svkit supports (2^32 - 1)");
  return h;
}

const PcdField* find_field(const PcdHeader& h, std::initializer_list<std::string_view> names) {
  for (const std::string_view n : names)
    for (const PcdField& f : h.fields)
      if (f.name == n) return &f;
  return nullptr;
}

/// Columns over a point buffer: AoS (records of `stride` bytes) or SoA (all
/// values of a field together, as in binary_compressed).
PointColumns make_columns(const std::filesystem::path& path, const PcdHeader& h, const char* data, std::size_t n,
                          bool soa) {
  auto col = [&](const PcdField& f) {
    Column c;
    c.type = f.scalar;
    if (soa) {
      c.base = column_base(data, f.offset * n, n);
      c.stride = f.bytes();
    } else {
      c.base = column_base(data, f.offset, n);
      c.stride = h.stride;
    }
    return c;
  };
  auto opt = [&](std::initializer_list<std::string_view> names) -> std::optional<Column> {
    const PcdField* f = find_field(h, names);
    if (!f) return std::nullopt;
    return col(*f);
  };
  PointColumns c;
  const PcdField* x = find_field(h, {"x"});
  const PcdField* y = find_field(h, {"y"});
  const PcdField* z = find_field(h, {"z"});
  if (!x || !y || !z) throw_format(path, "header: FIELDS must include x, y and z");
  c.x = col(*x);
  c.y = col(*y);
  c.z = col(*z);
  c.nx = opt({"normal_x", "nx"});
  c.ny = opt({"normal_y", "ny"});
  c.nz = opt({"normal_z", "nz"});
  c.intensity = opt({"intensity"});
  c.ring = opt({"ring"});
  c.label = opt({"label"});
  if (const PcdField* f = find_field(h, {"rgb", "rgba"}); f && f->size == 4) {
    c.rgb_packed = col(*f);
  } else {
    c.red = opt({"r", "red"});
    c.green = opt({"g", "green"});
    c.blue = opt({"b", "blue"});
  }
  c.drop_incomplete();
  return c;
}

std::string too_short(std::size_t n, std::size_t stride, std::size_t have, std::size_t offset) {
  return "header announces " + std::to_string(n) + " points of " + std::to_string(stride) + " bytes but only " +
         std::to_string(have) + " data bytes follow the header (data starts at byte " + std::to_string(offset) + ")";
}

std::uint32_t read_u32(const char* p) {
  std::uint32_t v;
  std::memcpy(&v, p, 4);
  return v;
}

/// Converts DATA ascii lines into AoS records of the header's binary layout.
std::vector<char> ascii_records(const std::filesystem::path& path, const PcdHeader& h, std::string_view s,
                                std::size_t header_lines) {
  const std::size_t n = static_cast<std::size_t>(h.points);
  std::size_t tokens_per_point = 0;
  for (const PcdField& f : h.fields) tokens_per_point += f.count;
  const std::string_view body = s.substr(h.data_offset);
  // Every value needs at least one character and a separator.
  if (n > 0 && (body.size() + 1) / 2 / tokens_per_point < n)
    throw_format(path, "header announces " + std::to_string(n) + " points of " + std::to_string(tokens_per_point) +
                           " values but the ascii data holds only " + std::to_string(body.size()) + " bytes");
  std::vector<char> rec(n * h.stride);
  std::vector<std::string_view> tok;
  tok.reserve(tokens_per_point + 1);
  LineReader lines(body, header_lines);
  std::size_t point = 0;
  while (point < n) {
    const std::optional<std::string_view> l = lines.next();
    if (!l)
      throw_format(path, "header announces " + std::to_string(n) + " points but the ascii data ends after " +
                             std::to_string(point) + " (line " + std::to_string(lines.line()) + ")");
    const std::size_t line = lines.line();
    tok.clear();
    split_tokens(*l, tok);
    if (tok.empty() || tok[0].front() == '#') continue;
    if (tok.size() != tokens_per_point)
      throw_format(path, "line " + std::to_string(line) + ": " + std::to_string(tok.size()) + " values, expected " +
                             std::to_string(tokens_per_point));
    char* r = rec.data() + point * h.stride;
    std::size_t t = 0;
    for (const PcdField& f : h.fields) {
      const bool packed_rgb = (f.name == "rgb" || f.name == "rgba") && f.size == 4;
      for (std::size_t k = 0; k < f.count; ++k, ++t) {
        char* dst = r + f.offset + k * f.size;
        // PCL writes packed colours as the integer value of their bits.
        if (packed_rgb && parse_scalar(tok[t], Scalar::U32, dst)) continue;
        if (!parse_scalar(tok[t], f.scalar, dst))
          throw_format(path, "line " + std::to_string(line) + ": value '" + std::string(tok[t].substr(0, 40)) +
                                 "' of field '" + f.name + "' is not a valid " + f.type + std::to_string(f.size));
      }
    }
    ++point;
  }
  return rec;
}

std::size_t count_lines(std::string_view s, std::size_t upto) {
  return static_cast<std::size_t>(std::count(s.begin(), s.begin() + static_cast<std::ptrdiff_t>(upto), '\n'));
}

}  // namespace

PointCloud read_pcd(const MappedFile& file, FileInfo* info) {
  const std::filesystem::path& path = file.path();
  const std::string_view s = file.bytes();
  const PcdHeader h = parse_header(path, s);
  const std::size_t n = static_cast<std::size_t>(h.points);
  const std::size_t have = s.size() - h.data_offset;
  const char* data = s.data() + h.data_offset;
  PointCloud cloud;
  if (h.data == "binary") {
    if (h.stride != 0 && have / h.stride < n) throw_format(path, too_short(n, h.stride, have, h.data_offset));
    fill_cloud(make_columns(path, h, data, n, false), n, cloud);
  } else if (h.data == "binary_compressed") {
    if (have < 8)
      throw_format(path, "binary_compressed data is missing its two size words (" + std::to_string(have) +
                             " bytes after the header at byte " + std::to_string(h.data_offset) + ")");
    const std::uint32_t packed = read_u32(data), unpacked = read_u32(data + 4);
    const std::uint64_t expect = static_cast<std::uint64_t>(n) * h.stride;
    if (unpacked != expect)
      throw_format(path, "binary_compressed: uncompressed size " + std::to_string(unpacked) + " (byte " +
                             std::to_string(h.data_offset + 4) + ") differs from POINTS x point size = " +
                             std::to_string(expect));
    if (packed > have - 8)
      throw_format(path, "binary_compressed: compressed size " + std::to_string(packed) + " (byte " +
                             std::to_string(h.data_offset) + ") exceeds the " + std::to_string(have - 8) +
                             " bytes in the file: truncated");
    // LZF expands at most ~88x (264 bytes from a 3-byte back reference).
    if (static_cast<std::uint64_t>(unpacked) > static_cast<std::uint64_t>(packed) * 90 + 64)
      throw_format(path, "binary_compressed: " + std::to_string(packed) + " compressed bytes cannot hold " +
                             std::to_string(unpacked) + " bytes of LZF data");
    // Not zero-initialised: LZF writes every byte or the read fails.
    const std::unique_ptr<char[]> buf(new char[std::max<std::size_t>(unpacked, 1)]);
    if (unpacked > 0) {
      const unsigned got = lzf_decompress(data + 8, packed, buf.get(), unpacked);
      if (got != unpacked)
        throw_format(path, "binary_compressed: LZF block of " + std::to_string(packed) + " bytes at byte " +
                               std::to_string(h.data_offset + 8) + " does not decompress to the " +
                               std::to_string(unpacked) + " bytes announced (corrupt data; got " +
                               std::to_string(got) + ")");
    }
    fill_cloud(make_columns(path, h, buf.get(), n, true), n, cloud);
  } else if (h.data == "ascii") {
    const std::vector<char> rec = ascii_records(path, h, s, count_lines(s, h.data_offset));
    fill_cloud(make_columns(path, h, rec.data(), n, false), n, cloud);
  } else {
    throw_format(path, "header: unknown DATA '" + h.data + "' (expected ascii, binary or binary_compressed)");
  }
  // Organised only with more than one row (PCL's convention) and at least one
  // column; otherwise 0 x 0, as io.h documents, whatever the header said.
  if (h.height > 1 && h.width > 0) {
    cloud.width = static_cast<std::uint32_t>(h.width);
    cloud.height = static_cast<std::uint32_t>(h.height);
  }
  cloud.sensor_origin = h.viewpoint;
  if (info) {
    info->format = FileFormat::Pcd;
    info->encoding = h.data;
    info->fields.clear();
    for (const PcdField& f : h.fields) info->fields.push_back(f.name);
    info->stored_points = n;
    info->width = cloud.width;  // 0 x 0 for unorganised files (HEIGHT 1)
    info->height = cloud.height;
  }
  return cloud;
}

// ---- writer --------------------------------------------------------------------

namespace {

struct OutField {
  std::string name;
  char type;
  std::size_t size;
  std::size_t offset = 0;
  [[nodiscard]] Scalar text_scalar() const { return *pcd_scalar(type, size); }
};

}  // namespace

void write_pcd(std::ostream& out, const PointCloud& cloud, Encoding encoding, Precision precision) {
  const bool f64 = !positions_as_float(cloud.positions, precision);
  bool signed_labels = false;
  for (const std::int32_t l : cloud.labels) signed_labels |= l < 0;
  std::vector<OutField> fields;
  const std::size_t ps = f64 ? 8 : 4;
  fields.push_back({"x", 'F', ps});
  fields.push_back({"y", 'F', ps});
  fields.push_back({"z", 'F', ps});
  if (cloud.has_normals()) {
    fields.push_back({"normal_x", 'F', 4});
    fields.push_back({"normal_y", 'F', 4});
    fields.push_back({"normal_z", 'F', 4});
  }
  if (cloud.has_intensity()) fields.push_back({"intensity", 'F', 4});
  if (cloud.has_ring()) fields.push_back({"ring", 'U', 2});
  // Packed "rgb" 0x00RRGGBB as PCL writes it: in binary the float of
  // PointXYZRGB (TYPE F, the same bits); in ascii the unsigned integer of the
  // bits under TYPE U, since PCL's ascii reader parses a TYPE F value as a
  // float number.
  if (cloud.has_colors()) fields.push_back({"rgb", encoding == Encoding::Ascii ? 'U' : 'F', 4});
  // PCL's PointXYZL label is uint32: use it unless a label is negative.
  if (cloud.has_labels()) fields.push_back({"label", signed_labels ? 'I' : 'U', 4});
  std::size_t stride = 0;
  for (auto& f : fields) {
    f.offset = stride;
    stride += f.size;
  }

  // Organised clouds go back to their width x height grid.
  const std::size_t n_stored = cloud.size();
  const bool organised = cloud.is_organised() &&
                         static_cast<std::uint64_t>(cloud.width) * cloud.height == cloud.file_points();
  const std::size_t n = organised ? cloud.file_points() : n_stored;
  if (organised && !cloud.file_index.empty()) {
    std::vector<bool> used(n, false);
    for (std::size_t i = 0; i < n_stored; ++i) {
      const std::size_t j = cloud.file_index[i];
      if (j >= n || used[j])
        throw InvalidArgument("PCD: organised cloud: file_index[" + std::to_string(i) + "] = " + std::to_string(j) +
                              (j >= n ? " is out of range" : " is used twice"));
      used[j] = true;
    }
  }
  std::vector<char> rec(n * stride);
  if (organised && n != n_stored) {
    // Invalid points: NaN in float fields, 0 in integer fields.
    const float fnan = std::numeric_limits<float>::quiet_NaN();
    const double dnan = std::numeric_limits<double>::quiet_NaN();
    for (std::size_t j = 0; j < n; ++j) {
      char* r = rec.data() + j * stride;
      for (const auto& f : fields) {
        if (f.name == "rgb") continue;  // colour of a missing point: 0
        if (f.type == 'F') {
          if (f.size == 8)
            store(r + f.offset, dnan);
          else
            store(r + f.offset, fnan);
        }
      }
    }
  }
  for (std::size_t i = 0; i < n_stored; ++i) {
    const std::size_t j = organised ? cloud.index_in_file(i) : i;
    char* r = rec.data() + j * stride;
    std::size_t k = 0;
    const auto& p = cloud.positions[i];
    for (int a = 0; a < 3; ++a, ++k) {
      if (f64)
        store(r + fields[k].offset, p[a]);
      else
        store(r + fields[k].offset, static_cast<float>(p[a]));
    }
    if (cloud.has_normals())
      for (int a = 0; a < 3; ++a, ++k) store(r + fields[k].offset, cloud.normals[i][a]);
    if (cloud.has_intensity()) store(r + fields[k++].offset, cloud.intensity[i]);
    if (cloud.has_ring()) store(r + fields[k++].offset, cloud.ring[i]);
    if (cloud.has_colors()) {
      const Rgb c = cloud.colors[i];
      store(r + fields[k++].offset, (std::uint32_t{c.r} << 16) | (std::uint32_t{c.g} << 8) | std::uint32_t{c.b});
    }
    if (cloud.has_labels()) store(r + fields[k++].offset, cloud.labels[i]);
  }

  // Appends only: GCC 12 warns (-Wrestrict, a false positive) on some
  // std::string operator+ chains.
  std::string head = "# .PCD v0.7 - Point Cloud Data file format\nVERSION 0.7\nFIELDS";
  auto line = [&head](const char* key) {
    head += '\n';
    head += key;
  };
  for (const auto& f : fields) {
    head += ' ';
    head += f.name;
  }
  line("SIZE");
  for (const auto& f : fields) {
    head += ' ';
    head += std::to_string(f.size);
  }
  line("TYPE");
  for (const auto& f : fields) {
    head += ' ';
    head += f.type;
  }
  line("COUNT");
  for (std::size_t i = 0; i < fields.size(); ++i) head += " 1";
  line("WIDTH ");
  head += std::to_string(organised ? cloud.width : n);
  line("HEIGHT ");
  head += std::to_string(organised ? cloud.height : 1);
  line("VIEWPOINT ");
  if (cloud.sensor_origin) {
    for (int k = 0; k < 3; ++k) {
      head += detail::format_number((*cloud.sensor_origin)[k]);
      head += ' ';
    }
    head += "1 0 0 0";
  } else {
    head += "0 0 0 1 0 0 0";
  }
  line("POINTS ");
  head += std::to_string(n);
  line("DATA ");
  head += encoding == Encoding::Ascii ? "ascii\n" : encoding == Encoding::Binary ? "binary\n" : "binary_compressed\n";
  flush(out, head);

  if (encoding == Encoding::Binary) {
    out.write(rec.data(), static_cast<std::streamsize>(rec.size()));
  } else if (encoding == Encoding::BinaryCompressed) {
    std::vector<char> soa(rec.size());
    for (const auto& f : fields) {
      char* dst = soa.data() + f.offset * n;
      for (std::size_t j = 0; j < n; ++j) std::memcpy(dst + j * f.size, rec.data() + j * stride + f.offset, f.size);
    }
    if (soa.size() > std::numeric_limits<std::uint32_t>::max() / 2)
      throw InvalidArgument("PCD binary_compressed: the cloud is too large for one LZF block (" +
                            std::to_string(soa.size()) + " bytes); write binary instead");
    std::vector<char> packed(soa.size() + soa.size() / 16 + 64);
    unsigned size = 0;
    if (!soa.empty()) {
      size = lzf_compress(soa.data(), static_cast<unsigned>(soa.size()), packed.data(),
                          static_cast<unsigned>(packed.size()));
      if (size == 0) throw IoError("PCD binary_compressed: LZF compression failed");
    }
    char sizes[8];
    store(sizes, static_cast<std::uint32_t>(size));
    store(sizes + 4, static_cast<std::uint32_t>(soa.size()));
    out.write(sizes, 8);
    out.write(packed.data(), size);
  } else {
    std::vector<Scalar> types;
    for (const auto& f : fields) types.push_back(f.text_scalar());
    std::string buf;
    for (std::size_t j = 0; j < n; ++j) {
      const char* r = rec.data() + j * stride;
      for (std::size_t k = 0; k < fields.size(); ++k) {
        if (k) buf.push_back(' ');
        append_scalar(buf, r + fields[k].offset, types[k]);
      }
      buf.push_back('\n');
      flush_when_full(out, buf);
    }
    flush(out, buf);
  }
}

}  // namespace svkit::detail
