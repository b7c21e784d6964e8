// PLY reader and writer: ascii, binary_little_endian and binary_big_endian,
// any scalar type, vertex attributes, faces (triangulated), unknown elements
// skipped. Used for point clouds and for meshes (see doc/formats.md for why
// meshes do not go through OpenMesh's PLY writer).
#include <algorithm>
#include <cctype>
#include <charconv>
#include <cmath>
#include <cstring>
#include <limits>
#include <ostream>
#include <string>

#include "io/io_internal.h"

namespace svkit::detail {

namespace {

enum class PlyFormat { Ascii, BinaryLE, BinaryBE };

struct PlyProperty {
  std::string name;
  Scalar type = Scalar::F32;
  bool list = false;
  Scalar count_type = Scalar::U8;  ///< lists only
  std::size_t offset = 0;          ///< scalars: bytes from the start of a record
};

struct PlyElement {
  std::string name;
  std::uint64_t count = 0;
  std::vector<PlyProperty> props;
  bool has_lists = false;
  std::size_t scalar_bytes = 0;  ///< bytes of the scalar properties of one record
  std::size_t min_bytes = 0;     ///< smallest binary record (lists empty)
};

struct PlyHeader {
  PlyFormat format = PlyFormat::Ascii;
  std::vector<PlyElement> elements;
  std::size_t data_offset = 0;
  std::size_t header_lines = 0;
};

std::optional<Scalar> ply_scalar(std::string_view t) {
  if (t == "char" || t == "int8") return Scalar::I8;
  if (t == "uchar" || t == "uint8") return Scalar::U8;
  if (t == "short" || t == "int16") return Scalar::I16;
  if (t == "ushort" || t == "uint16") return Scalar::U16;
  if (t == "int" || t == "int32") return Scalar::I32;
  if (t == "uint" || t == "uint32") return Scalar::U32;
  if (t == "float" || t == "float32") return Scalar::F32;
  if (t == "double" || t == "float64") return Scalar::F64;
  if (t == "int64") return Scalar::I64;
  if (t == "uint64") return Scalar::U64;
  return std::nullopt;
}

const char* ply_type_name(Scalar t) {
  switch (t) {
    case Scalar::I8: return "char";
    case Scalar::U8: return "uchar";
    case Scalar::I16: return "short";
    case Scalar::U16: return "ushort";
    case Scalar::I32: return "int";
    case Scalar::U32: return "uint";
    case Scalar::I64: return "int64";
    case Scalar::U64: return "uint64";
    case Scalar::F32: return "float";
    case Scalar::F64: return "double";
  }
  return "float";
}

PlyHeader parse_header(const std::filesystem::path& path, std::string_view s) {
  if (s.empty()) throw_format(path, "empty file");
  PlyHeader h;
  LineReader lines(s);
  std::vector<std::string_view> tok;
  bool have_format = false;
  while (true) {
    const std::optional<std::string_view> l = lines.next();
    if (!l) throw_format(path, "header has no end_header line (read " + std::to_string(lines.line()) + " lines)");
    const std::size_t line = lines.line();
    tok.clear();
    split_tokens(*l, tok);
    const std::string where = "header line " + std::to_string(line) + ": ";
    if (line == 1) {
      if (tok.size() != 1 || tok[0] != "ply") throw_format(path, "not a PLY file (first line is not 'ply')");
      continue;
    }
    if (tok.empty()) continue;
    const std::string_view key = tok[0];
    if (key == "comment" || key == "obj_info") continue;
    if (key == "format") {
      if (tok.size() != 3) throw_format(path, where + "format needs a name and a version");
      if (tok[1] == "ascii")
        h.format = PlyFormat::Ascii;
      else if (tok[1] == "binary_little_endian")
        h.format = PlyFormat::BinaryLE;
      else if (tok[1] == "binary_big_endian")
        h.format = PlyFormat::BinaryBE;
      else
        throw_format(path, where + "unknown format '" + std::string(tok[1]) + "'");
      have_format = true;
    } else if (key == "element") {
      if (tok.size() != 3) throw_format(path, where + "element needs a name and a count");
      PlyElement e;
      e.name = std::string(tok[1]);
      const auto r = std::from_chars(tok[2].data(), tok[2].data() + tok[2].size(), e.count);
      if (r.ec != std::errc{} || r.ptr != tok[2].data() + tok[2].size())
        throw_format(path, where + "element count '" + std::string(tok[2]) + "' is not a non-negative integer");
      h.elements.push_back(std::move(e));
    } else if (key == "property") {
      if (h.elements.empty()) throw_format(path, where + "property before any element");
      PlyElement& e = h.elements.back();
      PlyProperty p;
      if (tok.size() == 5 && tok[1] == "list") {
        const auto ct = ply_scalar(tok[2]);
        const auto it = ply_scalar(tok[3]);
        if (!ct || scalar_is_float(*ct))
          throw_format(path, where + "list count type '" + std::string(tok[2]) + "' is not an integer type");
        if (!it) throw_format(path, where + "unknown property type '" + std::string(tok[3]) + "'");
        p.list = true;
        p.count_type = *ct;
        p.type = *it;
        p.name = std::string(tok[4]);
        e.has_lists = true;
        e.min_bytes += scalar_size(p.count_type);
      } else if (tok.size() == 3) {
        const auto t = ply_scalar(tok[1]);
        if (!t) throw_format(path, where + "unknown property type '" + std::string(tok[1]) + "'");
        p.type = *t;
        p.name = std::string(tok[2]);
        p.offset = e.scalar_bytes;
        e.scalar_bytes += scalar_size(p.type);
        e.min_bytes += scalar_size(p.type);
      } else {
        throw_format(path, where + "malformed property line");
      }
      e.props.push_back(std::move(p));
    } else if (key == "end_header") {
      h.data_offset = lines.pos();
      h.header_lines = line;
      break;
    } else {
      throw_format(path, where + "unknown keyword '" + std::string(key.substr(0, 40)) + "'");
    }
  }
  if (!have_format) throw_format(path, "header has no format line");
  return h;
}

/// What the reader keeps of one PLY file.
struct PlyData {
  PlyHeader header;
  const PlyElement* vertex = nullptr;
  std::size_t n_vertices = 0;
  // Vertex records: scalar properties at PlyProperty::offset, `stride` apart;
  // either in the mapped file or in `own` (converted ascii / records with lists).
  const char* vbase = nullptr;
  std::size_t vstride = 0;
  bool vswap = false;
  std::vector<char> own;
  std::vector<std::array<std::uint32_t, 3>> faces;
  std::size_t face_records = 0;
};

/// Sequential reader over the data section (binary).
struct BinCursor {
  const std::filesystem::path& path;
  std::string_view s;
  std::size_t pos;
  bool swap;
  void need(std::size_t n, const std::string& what) const {
    if (s.size() - pos < n)
      throw_format(path, "truncated data: " + what + " needs " + std::to_string(n) + " bytes at byte " +
                             std::to_string(pos) + " but the file ends at byte " + std::to_string(s.size()));
  }
  double scalar(Scalar t, const std::string& what) {
    const std::size_t n = scalar_size(t);
    need(n, what);
    const double v = load_scalar(s.data() + pos, t, swap);
    pos += n;
    return v;
  }
};

/// Sequential tokenizer over the data section (ascii), counting lines.
struct TextCursor {
  const std::filesystem::path& path;
  std::string_view s;
  std::size_t pos;
  std::size_t line;  ///< line of the last token
  std::string_view next(const std::string& what) {
    while (pos < s.size()) {
      const char ch = s[pos];
      if (ch == '\n') {
        ++line;
        ++pos;
      } else if (ch == ' ' || ch == '\t' || ch == '\r' || ch == '\v' || ch == '\f') {
        ++pos;
      } else {
        break;
      }
    }
    if (pos >= s.size()) throw_format(path, "line " + std::to_string(line) + ": data ends before " + what);
    const std::size_t start = pos;
    while (pos < s.size() && !std::isspace(static_cast<unsigned char>(s[pos]))) ++pos;
    return s.substr(start, pos - start);
  }
  void scalar(Scalar t, char* dst, const std::string& what) {
    const std::string_view tk = next(what);
    if (!parse_scalar(tk, t, dst))
      throw_format(path, "line " + std::to_string(line) + ": '" + std::string(tk.substr(0, 40)) + "' is not a valid " +
                             ply_type_name(t) + " for " + what);
  }
  double number(Scalar t, const std::string& what) {
    char buf[8];
    scalar(t, buf, what);
    return load_scalar(buf, t, false);
  }
};

bool is_face_list(const PlyElement& e, const PlyProperty& p) {
  return e.name == "face" && p.list && (p.name == "vertex_indices" || p.name == "vertex_index") &&
         !scalar_is_float(p.type);
}

/// Fan-triangulates one polygon of face record `face`. Indices are checked
/// here when the vertex element came first (the usual order), else at the end.
void add_polygon(const std::filesystem::path& path, PlyData& d, const std::vector<std::int64_t>& poly,
                 std::size_t face, bool vertices_known) {
  if (poly.size() < 3)
    throw_format(path, "face " + std::to_string(face) + " has " + std::to_string(poly.size()) +
                           " corners (at least 3 needed)");
  const std::int64_t limit =
      vertices_known ? static_cast<std::int64_t>(d.n_vertices) : std::numeric_limits<std::uint32_t>::max();
  for (const std::int64_t v : poly)
    if (v < 0 || v >= limit)
      throw_format(path, "face " + std::to_string(face) + " refers to vertex " + std::to_string(v) +
                             (vertices_known ? " but the file has " + std::to_string(d.n_vertices) + " vertices"
                                             : std::string(", out of range")));
  for (std::size_t k = 1; k + 1 < poly.size(); ++k)
    d.faces.push_back({static_cast<std::uint32_t>(poly[0]), static_cast<std::uint32_t>(poly[k]),
                       static_cast<std::uint32_t>(poly[k + 1])});
}

PlyData read_ply(const std::filesystem::path& path, const MappedFile& file) {
  const std::string_view s = file.bytes();
  PlyData d;
  d.header = parse_header(path, s);
  const PlyHeader& h = d.header;
  const bool ascii = h.format == PlyFormat::Ascii;
  const bool swap = h.format == PlyFormat::BinaryBE;
  BinCursor bin{path, s, h.data_offset, swap};
  TextCursor text{path, s, h.data_offset, h.header_lines + 1};
  std::vector<std::int64_t> poly;
  for (const PlyElement& e : h.elements) {
    const bool is_vertex = e.name == "vertex";
    if (is_vertex && d.vertex) throw_format(path, "header has two vertex elements");
    if (e.props.empty() || e.count == 0) {
      if (is_vertex) {
        d.vertex = &e;
        d.n_vertices = 0;
      }
      continue;  // nothing stored
    }
    // Check the announced count against the bytes left before allocating.
    const std::size_t left = ascii ? s.size() - text.pos : s.size() - bin.pos;
    const std::size_t per = ascii ? 2 * e.props.size() : e.min_bytes;
    if (e.count > left / per + (ascii ? 1 : 0))
      throw_format(path, "element '" + e.name + "' announces " + std::to_string(e.count) + " records of at least " +
                             std::to_string(per) + " bytes but only " + std::to_string(left) + " bytes are left at byte " +
                             std::to_string(ascii ? text.pos : bin.pos));
    const std::size_t n = static_cast<std::size_t>(e.count);
    if (is_vertex) {
      if (n > std::numeric_limits<std::uint32_t>::max())
        throw_format(path, "vertex count " + std::to_string(n) + " is more than svkit supports (2^32 - 1)");
      d.vertex = &e;
      d.n_vertices = n;
      d.vstride = e.scalar_bytes;
    }
    const bool faces = e.name == "face";
    if (faces) d.face_records = n;
    if (!ascii && !e.has_lists) {
      // Fixed-size records: use them in place.
      if (is_vertex) {
        d.vbase = s.data() + bin.pos;
        d.vswap = swap;
      }
      bin.pos += n * e.scalar_bytes;
      continue;
    }
    if (is_vertex) {
      d.own.resize(n * e.scalar_bytes);
      d.vbase = d.own.data();
      d.vswap = false;
    }
    if (faces) d.faces.reserve(n);
    for (std::size_t i = 0; i < n; ++i) {
      for (const PlyProperty& p : e.props) {
        if (!p.list) {
          char* dst = is_vertex ? d.own.data() + i * e.scalar_bytes + p.offset : nullptr;
          if (ascii) {
            char tmp[8];
            text.scalar(p.type, dst ? dst : tmp, "property '" + p.name + "' of " + e.name + " " + std::to_string(i));
          } else {
            const std::size_t k = scalar_size(p.type);
            bin.need(k, "property '" + p.name + "' of " + e.name + " " + std::to_string(i));
            if (dst) {
              std::memcpy(dst, s.data() + bin.pos, k);
              if (swap) std::reverse(dst, dst + k);
            }
            bin.pos += k;
          }
          continue;
        }
        const std::string what = "list '" + p.name + "' of " + e.name + " " + std::to_string(i);
        const double cnt = ascii ? text.number(p.count_type, what) : bin.scalar(p.count_type, what);
        if (cnt < 0) throw_format(path, what + ": negative list length " + std::to_string(cnt));
        // Every entry takes at least one byte (binary) or two (ascii): a
        // longer list than the rest of the file is truncated data.
        if (cnt > static_cast<double>(s.size()))
          throw_format(path, what + ": list length " + std::to_string(cnt) + " exceeds the file size");
        const std::size_t m = static_cast<std::size_t>(cnt);
        const bool keep = faces && is_face_list(e, p);
        if (keep) poly.clear();
        auto index = [&](double v) {
          const std::optional<std::int64_t> k = exact_int64(v);
          if (!k) throw_format(path, what + ": vertex index " + std::to_string(v) + " is not an integer");
          return *k;
        };
        if (!ascii) {
          bin.need(m * scalar_size(p.type), what);
          if (keep)
            for (std::size_t k = 0; k < m; ++k)
              poly.push_back(index(load_scalar(s.data() + bin.pos + k * scalar_size(p.type), p.type, swap)));
          bin.pos += m * scalar_size(p.type);
        } else {
          for (std::size_t k = 0; k < m; ++k) {
            const double v = text.number(p.type, what);
            if (keep) poly.push_back(index(v));
          }
        }
        if (keep) add_polygon(path, d, poly, i, d.vertex != nullptr);
      }
    }
  }
  if (!d.vertex) throw_format(path, "no vertex element");
  for (std::size_t f = 0; f < d.faces.size(); ++f)
    for (const std::uint32_t v : d.faces[f])
      if (v >= d.n_vertices)
        throw_format(path, "face " + std::to_string(f) + " (triangle) refers to vertex " + std::to_string(v) +
                               " but the file has " + std::to_string(d.n_vertices) + " vertices");
  return d;
}

bool iequals(std::string_view a, std::string_view b) {
  return a.size() == b.size() && lower(a) == lower(b);
}

const PlyProperty* find_prop(const PlyElement& e, std::span<const std::string_view> names) {
  for (const std::string_view n : names)
    for (const PlyProperty& p : e.props)
      if (!p.list && iequals(p.name, n)) return &p;
  return nullptr;
}

using Names = std::span<const std::string_view>;
constexpr std::string_view kX[]{"x"}, kY[]{"y"}, kZ[]{"z"}, kNx[]{"nx", "normal_x"}, kNy[]{"ny", "normal_y"},
    kNz[]{"nz", "normal_z"}, kIntensity[]{"intensity", "scalar_intensity"}, kRing[]{"ring"},
    kLabel[]{"label", "scalar_label"}, kRed[]{"red", "r", "diffuse_red"}, kGreen[]{"green", "g", "diffuse_green"},
    kBlue[]{"blue", "b", "diffuse_blue"};

PointColumns vertex_columns(const std::filesystem::path& path, const PlyData& d) {
  const PlyElement& e = *d.vertex;
  auto col = [&](const PlyProperty& p) {
    return Column{column_base(d.vbase, p.offset, d.n_vertices), d.vstride, p.type, d.vswap};
  };
  auto opt = [&](Names names) -> std::optional<Column> {
    const PlyProperty* p = find_prop(e, names);
    if (!p) return std::nullopt;
    return col(*p);
  };
  const PlyProperty* x = find_prop(e, kX);
  const PlyProperty* y = find_prop(e, kY);
  const PlyProperty* z = find_prop(e, kZ);
  if (!x || !y || !z) throw_format(path, "the vertex element has no x, y and z properties");
  PointColumns c;
  c.x = col(*x);
  c.y = col(*y);
  c.z = col(*z);
  c.nx = opt(kNx);
  c.ny = opt(kNy);
  c.nz = opt(kNz);
  c.intensity = opt(kIntensity);
  c.ring = opt(kRing);
  c.label = opt(kLabel);
  c.red = opt(kRed);
  c.green = opt(kGreen);
  c.blue = opt(kBlue);
  c.drop_incomplete();
  return c;
}

void fill_info(const PlyData& d, FileInfo* info) {
  if (!info) return;
  info->format = FileFormat::Ply;
  info->encoding = d.header.format == PlyFormat::Ascii      ? "ascii"
                   : d.header.format == PlyFormat::BinaryLE ? "binary_little_endian"
                                                            : "binary_big_endian";
  info->fields.clear();
  for (const PlyProperty& p : d.vertex->props) info->fields.push_back(p.name);
  info->stored_points = d.n_vertices;
  info->faces = d.face_records;
}

}  // namespace

PointCloud read_ply_cloud(const MappedFile& file, FileInfo* info) {
  const std::filesystem::path& path = file.path();
  const PlyData d = read_ply(path, file);
  PointCloud cloud;
  fill_cloud(vertex_columns(path, d), d.n_vertices, cloud);
  fill_info(d, info);
  return cloud;
}

TriangleMesh read_ply_mesh(const MappedFile& file, FileInfo* info) {
  const std::filesystem::path& path = file.path();
  PlyData d = read_ply(path, file);
  const PointColumns c = vertex_columns(path, d);
  const std::size_t n = d.n_vertices;
  TriangleMesh mesh;
  mesh.vertices.resize(n);
  for (std::size_t i = 0; i < n; ++i) mesh.vertices[i] = {c.x.get(i), c.y.get(i), c.z.get(i)};
  if (c.has_normals()) {
    mesh.vertex_normals.resize(n);
    for (std::size_t i = 0; i < n; ++i)
      mesh.vertex_normals[i] = {static_cast<float>(c.nx->get(i)), static_cast<float>(c.ny->get(i)),
                                static_cast<float>(c.nz->get(i))};
  }
  if (c.has_rgb()) {
    mesh.vertex_colors.resize(n);
    for (std::size_t i = 0; i < n; ++i)
      mesh.vertex_colors[i] = Rgb{to_color8(c.red->get(i), c.red->type), to_color8(c.green->get(i), c.green->type),
                                  to_color8(c.blue->get(i), c.blue->type)};
  }
  // Every other scalar vertex property is kept as an extra property.
  for (const PlyProperty& p : d.vertex->props) {
    if (p.list) continue;
    const std::string& nm = p.name;
    auto among = [&nm](Names names) {
      return std::any_of(names.begin(), names.end(), [&nm](std::string_view v) { return iequals(nm, v); });
    };
    if (among(kX) || among(kY) || among(kZ) || (c.has_normals() && (among(kNx) || among(kNy) || among(kNz))) ||
        (c.has_rgb() && (among(kRed) || among(kGreen) || among(kBlue))))
      continue;
    VertexProperty vp;
    vp.name = nm;
    vp.type = scalar_is_float(p.type) ? VertexProperty::Type::Float32 : VertexProperty::Type::Int32;
    vp.values.resize(n);
    const Column col{column_base(d.vbase, p.offset, n), d.vstride, p.type, d.vswap};
    for (std::size_t i = 0; i < n; ++i) vp.values[i] = col.get(i);
    mesh.vertex_properties.push_back(std::move(vp));
  }
  mesh.faces = std::move(d.faces);
  fill_info(d, info);
  return mesh;
}

// ---- writer --------------------------------------------------------------------

namespace {

struct OutProp {
  std::string name;
  Scalar type;
  std::size_t offset = 0;
};

}  // namespace

void write_ply(std::ostream& out, const PlyWriteData& d, bool ascii, Precision precision) {
  const std::size_t n = d.positions.size();
  const Scalar pt = positions_as_float(d.positions, precision) ? Scalar::F32 : Scalar::F64;
  std::vector<OutProp> props{{"x", pt}, {"y", pt}, {"z", pt}};
  if (!d.normals.empty())
    for (const char* nm : {"nx", "ny", "nz"}) props.push_back({nm, Scalar::F32});
  if (!d.intensity.empty()) props.push_back({"intensity", Scalar::F32});
  if (!d.ring.empty()) props.push_back({"ring", Scalar::U16});
  if (!d.colors.empty())
    for (const char* nm : {"red", "green", "blue"}) props.push_back({nm, Scalar::U8});
  if (!d.labels.empty()) props.push_back({"label", Scalar::I32});
  for (const VertexProperty& p : d.extra) {
    const bool bad_name = p.name.empty() || std::any_of(p.name.begin(), p.name.end(), [](char ch) {
                            return std::isspace(static_cast<unsigned char>(ch)) != 0;
                          });
    if (bad_name) throw InvalidArgument("PLY: vertex property name '" + p.name + "' is empty or has spaces");
    for (const OutProp& q : props)
      if (q.name == p.name) throw InvalidArgument("PLY: vertex property '" + p.name + "' is written twice");
    props.push_back({p.name, p.type == VertexProperty::Type::Int32 ? Scalar::I32 : Scalar::F32});
  }
  std::size_t stride = 0;
  for (OutProp& p : props) {
    p.offset = stride;
    stride += scalar_size(p.type);
  }

  std::string head = "ply\nformat ";
  head += ascii ? "ascii 1.0\n" : "binary_little_endian 1.0\n";
  head += "comment written by svkit\nelement vertex " + std::to_string(n) + "\n";
  for (const OutProp& p : props) {
    head += "property ";
    head += ply_type_name(p.type);
    head += ' ';
    head += p.name;
    head += '\n';
  }
  if (!d.faces.empty())
    head += "element face " + std::to_string(d.faces.size()) + "\nproperty list uchar int vertex_indices\n";
  head += "end_header\n";
  flush(out, head);

  // Vertex records in chunks.
  constexpr std::size_t kChunk = 1 << 14;
  std::vector<char> rec(std::min(n, kChunk) * stride);
  std::string text;
  for (std::size_t c0 = 0; c0 < n; c0 += kChunk) {
    const std::size_t c1 = std::min(n, c0 + kChunk);
    for (std::size_t i = c0; i < c1; ++i) {
      char* r = rec.data() + (i - c0) * stride;
      std::size_t k = 0;
      for (int a = 0; a < 3; ++a, ++k) {
        if (pt == Scalar::F64)
          store(r + props[k].offset, d.positions[i][a]);
        else
          store(r + props[k].offset, static_cast<float>(d.positions[i][a]));
      }
      if (!d.normals.empty())
        for (int a = 0; a < 3; ++a, ++k) store(r + props[k].offset, d.normals[i][a]);
      if (!d.intensity.empty()) store(r + props[k++].offset, d.intensity[i]);
      if (!d.ring.empty()) store(r + props[k++].offset, d.ring[i]);
      if (!d.colors.empty()) {
        store(r + props[k++].offset, d.colors[i].r);
        store(r + props[k++].offset, d.colors[i].g);
        store(r + props[k++].offset, d.colors[i].b);
      }
      if (!d.labels.empty()) store(r + props[k++].offset, d.labels[i]);
      for (std::size_t e = 0; e < d.extra.size(); ++e, ++k) {
        const double v = d.extra[e].values[i];
        if (props[k].type == Scalar::I32)
          store(r + props[k].offset, static_cast<std::int32_t>(std::clamp(
                                       std::round(std::isnan(v) ? 0.0 : v), -2147483648.0, 2147483647.0)));
        else
          store(r + props[k].offset, static_cast<float>(v));
      }
    }
    if (!ascii) {
      out.write(rec.data(), static_cast<std::streamsize>((c1 - c0) * stride));
      continue;
    }
    for (std::size_t i = c0; i < c1; ++i) {
      const char* r = rec.data() + (i - c0) * stride;
      for (std::size_t k = 0; k < props.size(); ++k) {
        if (k) text.push_back(' ');
        append_scalar(text, r + props[k].offset, props[k].type);
      }
      text.push_back('\n');
    }
    flush(out, text);
  }

  // Faces.
  for (const auto& t : d.faces) {
    if (ascii) {
      text += "3";
      for (const std::uint32_t v : t) {
        text.push_back(' ');
        append_number(text, static_cast<std::int64_t>(v));
      }
      text.push_back('\n');
    } else {
      append_bytes(text, std::uint8_t{3});
      for (const std::uint32_t v : t) append_bytes(text, static_cast<std::int32_t>(v));
    }
    flush_when_full(out, text);
  }
  flush(out, text);
}

}  // namespace svkit::detail
