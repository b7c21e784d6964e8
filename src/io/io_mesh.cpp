// OFF and OBJ meshes (text). Written by svkit rather than through OpenMesh 9.0,
// whose OFF/OBJ readers and writers pass positions through float32 and whose
// OFF reader hangs on malformed headers; see doc/formats.md ("Meshes").
#include <algorithm>
#include <cmath>
#include <limits>
#include <ostream>
#include <string>

#include "io/io_internal.h"

namespace svkit::detail {

namespace {

/// The lines of a text file that hold tokens, with their numbers; '#' starts
/// a comment.
class Lines {
 public:
  explicit Lines(std::string_view s) : lines_(s) {}
  /// Next line with tokens, false at the end.
  bool next(std::vector<std::string_view>& tok) {
    while (const std::optional<std::string_view> next = lines_.next()) {
      std::string_view l = *next;
      if (const std::size_t hash = l.find('#'); hash != std::string_view::npos) l = l.substr(0, hash);
      tok.clear();
      split_tokens(l, tok);
      if (!tok.empty()) return true;
    }
    return false;
  }
  [[nodiscard]] std::size_t line() const { return lines_.line(); }
  [[nodiscard]] std::size_t remaining() const { return lines_.remaining(); }

 private:
  LineReader lines_;
};

double number(const std::filesystem::path& path, std::string_view t, std::size_t line, const char* what) {
  double v;
  if (!parse_scalar(t, Scalar::F64, reinterpret_cast<char*>(&v)))
    throw_format(path, "line " + std::to_string(line) + ": " + what + " '" + std::string(t.substr(0, 40)) +
                           "' is not a number");
  return v;
}

std::int64_t integer(const std::filesystem::path& path, std::string_view t, std::size_t line, const char* what) {
  std::int64_t v;
  if (!parse_scalar(t, Scalar::I64, reinterpret_cast<char*>(&v)))
    throw_format(path, "line " + std::to_string(line) + ": " + what + " '" + std::string(t.substr(0, 40)) +
                           "' is not an integer");
  return v;
}

std::uint8_t color_value(const std::filesystem::path& path, std::string_view t, std::size_t line, bool unit) {
  const double v = number(path, t, line, "colour");
  return to_color8(v, unit ? Scalar::F64 : Scalar::U8);
}

void fan(TriangleMesh& mesh, const std::vector<std::uint32_t>& poly) {
  for (std::size_t k = 1; k + 1 < poly.size(); ++k) mesh.faces.push_back({poly[0], poly[k], poly[k + 1]});
}

void append_row(std::string& buf, const Eigen::Vector3d& p) {
  for (int a = 0; a < 3; ++a) {
    buf.push_back(' ');
    append_number(buf, p[a]);
  }
}
void append_row(std::string& buf, const Eigen::Vector3f& p) {
  for (int a = 0; a < 3; ++a) {
    buf.push_back(' ');
    append_number(buf, p[a]);
  }
}

// ---- OFF ----------------------------------------------------------------------

TriangleMesh read_off(const std::filesystem::path& path, std::string_view s, FileInfo* info) {
  Lines lines(s);
  std::vector<std::string_view> tok;
  if (!lines.next(tok)) throw_format(path, s.empty() ? "empty file" : "no OFF header");
  // [C][N]OFF, optionally followed by the counts on the same line.
  std::string key(tok[0]);
  bool colors = false, normals = false;
  if (!key.ends_with("OFF")) throw_format(path, "line " + std::to_string(lines.line()) + ": not an OFF file (header '" +
                                                    key.substr(0, 40) + "')");
  for (std::size_t k = 0; k + 3 < key.size(); ++k) {
    if (key[k] == 'C')
      colors = true;
    else if (key[k] == 'N')
      normals = true;
    else
      throw_format(path, "header '" + key + "': only OFF, COFF, NOFF and CNOFF are supported (no texture, 4D or "
                                           "nD variants)");
  }
  std::vector<std::string_view> counts(tok.begin() + 1, tok.end());
  if (counts.size() == 1 && counts[0] == "BINARY") throw_format(path, "binary OFF is not supported");
  if (counts.empty()) {
    if (!lines.next(tok)) throw_format(path, "header has no vertex/face counts");
    counts = tok;
  }
  if (counts.size() < 2)
    throw_format(path, "line " + std::to_string(lines.line()) + ": expected 'vertices faces [edges]'");
  const std::int64_t nv = integer(path, counts[0], lines.line(), "vertex count");
  const std::int64_t nf = integer(path, counts[1], lines.line(), "face count");
  if (nv < 0 || nf < 0) throw_format(path, "line " + std::to_string(lines.line()) + ": negative count");
  // A vertex line needs at least 6 bytes ("0 0 0\n"), a face line 8.
  const std::size_t left = lines.remaining();
  if (static_cast<std::uint64_t>(nv) > left / 6 + 1 || static_cast<std::uint64_t>(nf) > left / 8 + 1 ||
      static_cast<std::uint64_t>(nv) * 6 + static_cast<std::uint64_t>(nf) * 8 > left + 2)
    throw_format(path, "header announces " + std::to_string(nv) + " vertices and " + std::to_string(nf) +
                           " faces but only " + std::to_string(left) + " bytes follow");
  if (nv > std::numeric_limits<std::uint32_t>::max()) throw_format(path, "too many vertices");
  TriangleMesh mesh;
  const auto n = static_cast<std::size_t>(nv);
  mesh.vertices.reserve(n);
  if (normals) mesh.vertex_normals.reserve(n);
  if (colors) mesh.vertex_colors.reserve(n);
  const std::size_t need = 3 + (normals ? 3 : 0) + (colors ? 3 : 0);
  for (std::size_t i = 0; i < n; ++i) {
    if (!lines.next(tok))
      throw_format(path, "file ends after " + std::to_string(i) + " of " + std::to_string(n) + " vertices");
    if (tok.size() < need)
      throw_format(path, "line " + std::to_string(lines.line()) + ": vertex " + std::to_string(i) + " has " +
                             std::to_string(tok.size()) + " values, expected " + std::to_string(need));
    const std::size_t L = lines.line();
    mesh.vertices.emplace_back(number(path, tok[0], L, "coordinate"), number(path, tok[1], L, "coordinate"),
                               number(path, tok[2], L, "coordinate"));
    std::size_t k = 3;
    if (normals) {
      mesh.vertex_normals.emplace_back(static_cast<float>(number(path, tok[3], L, "normal")),
                                       static_cast<float>(number(path, tok[4], L, "normal")),
                                       static_cast<float>(number(path, tok[5], L, "normal")));
      k = 6;
    }
    if (colors) {
      // Integers 0..255, or floats 0..1 when any channel has a decimal point.
      const bool unit = std::any_of(tok.begin() + static_cast<std::ptrdiff_t>(k),
                                    tok.begin() + static_cast<std::ptrdiff_t>(k + 3),
                                    [](std::string_view t) { return t.find_first_of(".eE") != std::string_view::npos; });
      mesh.vertex_colors.push_back(Rgb{color_value(path, tok[k], L, unit), color_value(path, tok[k + 1], L, unit),
                                       color_value(path, tok[k + 2], L, unit)});
    }
  }
  std::vector<std::uint32_t> poly;
  mesh.faces.reserve(static_cast<std::size_t>(nf));
  for (std::int64_t f = 0; f < nf; ++f) {
    if (!lines.next(tok))
      throw_format(path, "file ends after " + std::to_string(f) + " of " + std::to_string(nf) + " faces");
    const std::size_t L = lines.line();
    const std::int64_t k = integer(path, tok[0], L, "corner count");
    if (k < 3 || static_cast<std::size_t>(k) + 1 > tok.size())
      throw_format(path, "line " + std::to_string(L) + ": face " + std::to_string(f) + " announces " +
                             std::to_string(k) + " corners and has " + std::to_string(tok.size() - 1) +
                             " values (at least 3 corners needed)");
    poly.clear();
    for (std::int64_t c = 1; c <= k; ++c) {
      const std::int64_t v = integer(path, tok[static_cast<std::size_t>(c)], L, "vertex index");
      if (v < 0 || v >= nv)
        throw_format(path, "line " + std::to_string(L) + ": face " + std::to_string(f) + " refers to vertex " +
                               std::to_string(v) + " but the file has " + std::to_string(nv) + " vertices");
      poly.push_back(static_cast<std::uint32_t>(v));
    }
    fan(mesh, poly);
  }
  if (info) {
    info->encoding = "ascii";
    info->fields = {"x", "y", "z"};
    if (normals) info->fields.insert(info->fields.end(), {"nx", "ny", "nz"});
    if (colors) info->fields.insert(info->fields.end(), {"red", "green", "blue"});
    info->stored_points = n;
    info->faces = static_cast<std::size_t>(nf);
  }
  return mesh;
}

// Plain `OFF` (what meshio and most readers take), or `COFF` with integer
// colours when the mesh has them. Normals are not written: NOFF is refused
// by meshio and dropped by most other readers; PLY and OBJ keep them.
void write_off(std::ostream& out, const TriangleMesh& mesh) {
  const bool colors = !mesh.vertex_colors.empty();
  std::string buf = colors ? "COFF\n" : "OFF\n";
  buf += std::to_string(mesh.num_vertices()) + " " + std::to_string(mesh.num_faces()) + " 0\n";
  for (std::size_t i = 0; i < mesh.num_vertices(); ++i) {
    append_row(buf, mesh.vertices[i]);
    if (colors)
      for (const std::uint8_t c : {mesh.vertex_colors[i].r, mesh.vertex_colors[i].g, mesh.vertex_colors[i].b}) {
        buf.push_back(' ');
        append_number(buf, static_cast<std::int64_t>(c));
      }
    buf.push_back('\n');
    flush_when_full(out, buf);
  }
  for (const auto& f : mesh.faces) {
    buf += "3";
    for (const std::uint32_t v : f) {
      buf.push_back(' ');
      append_number(buf, static_cast<std::int64_t>(v));
    }
    buf.push_back('\n');
    flush_when_full(out, buf);
  }
  flush(out, buf);
}

// ---- OBJ ----------------------------------------------------------------------

TriangleMesh read_obj(const std::filesystem::path& path, std::string_view s, FileInfo* info) {
  if (s.empty()) throw_format(path, "empty file");
  Lines lines(s);
  std::vector<std::string_view> tok;
  TriangleMesh mesh;
  std::vector<Eigen::Vector3f> vn;
  bool any_color = false;
  std::size_t face_records = 0;
  std::vector<std::uint32_t> poly;
  struct PendingFace {
    std::size_t line;
    std::size_t first;  // into pending_idx
    std::size_t count;
  };
  std::vector<std::int64_t> corners;  // resolved 0-based vertex indices, checked at the end
  std::vector<PendingFace> pending;
  std::vector<std::pair<std::int64_t, std::int64_t>> normal_refs;  // (vertex, normal) 0-based
  while (lines.next(tok)) {
    const std::size_t L = lines.line();
    const std::string_view key = tok[0];
    if (key == "v") {
      if (tok.size() != 4 && tok.size() != 5 && tok.size() != 7)
        throw_format(path, "line " + std::to_string(L) + ": 'v' needs x y z [w] or x y z r g b, got " +
                               std::to_string(tok.size() - 1) + " values");
      mesh.vertices.emplace_back(number(path, tok[1], L, "coordinate"), number(path, tok[2], L, "coordinate"),
                                 number(path, tok[3], L, "coordinate"));
      if (tok.size() == 7) {
        if (!any_color) mesh.vertex_colors.resize(mesh.vertices.size() - 1);
        any_color = true;
        mesh.vertex_colors.push_back(Rgb{color_value(path, tok[4], L, true), color_value(path, tok[5], L, true),
                                         color_value(path, tok[6], L, true)});
      } else if (any_color) {
        mesh.vertex_colors.emplace_back();
      }
    } else if (key == "vn") {
      if (tok.size() != 4)
        throw_format(path, "line " + std::to_string(L) + ": 'vn' needs 3 values, got " + std::to_string(tok.size() - 1));
      vn.emplace_back(static_cast<float>(number(path, tok[1], L, "normal")),
                      static_cast<float>(number(path, tok[2], L, "normal")),
                      static_cast<float>(number(path, tok[3], L, "normal")));
    } else if (key == "f") {
      if (tok.size() < 4)
        throw_format(path, "line " + std::to_string(L) + ": face " + std::to_string(face_records) + " has " +
                               std::to_string(tok.size() - 1) + " corners (at least 3 needed)");
      pending.push_back({L, corners.size(), tok.size() - 1});
      for (std::size_t c = 1; c < tok.size(); ++c) {
        const std::string_view t = tok[c];
        const std::size_t slash = t.find('/');
        std::int64_t v = integer(path, t.substr(0, slash), L, "vertex index");
        // 1-based; negative counts back from the last vertex so far.
        v = v < 0 ? static_cast<std::int64_t>(mesh.vertices.size()) + v : v - 1;
        if (v < 0 || (tok[c].front() == '-' && v >= static_cast<std::int64_t>(mesh.vertices.size())))
          throw_format(path, "line " + std::to_string(L) + ": face " + std::to_string(face_records) +
                                 " refers to vertex '" + std::string(t) + "', out of range");
        corners.push_back(v);
        if (slash != std::string_view::npos) {
          const std::size_t slash2 = t.find('/', slash + 1);
          if (slash2 != std::string_view::npos && slash2 + 1 < t.size()) {
            std::int64_t n = integer(path, t.substr(slash2 + 1), L, "normal index");
            n = n < 0 ? static_cast<std::int64_t>(vn.size()) + n : n - 1;
            normal_refs.emplace_back(v, n);
          }
        }
      }
      ++face_records;
    } else {
      // vt, o, g, s, usemtl, mtllib, l, p, ...: valid OBJ, not kept.
      static constexpr std::string_view kKnown[] = {"vt", "vp", "l", "p", "o", "g", "s", "usemtl", "mtllib",
                                                    "cstype", "deg", "bmat", "step", "curv", "curv2", "surf",
                                                    "parm", "trim", "hole", "scrv", "sp", "end", "con", "mg",
                                                    "bevel", "c_interp", "d_interp", "lod", "shadow_obj",
                                                    "trace_obj", "ctech", "stech"};
      if (std::find(std::begin(kKnown), std::end(kKnown), key) == std::end(kKnown))
        throw_format(path, "line " + std::to_string(L) + ": unknown OBJ statement '" +
                               std::string(key.substr(0, 40)) + "'");
    }
  }
  const auto nv = static_cast<std::int64_t>(mesh.vertices.size());
  for (std::size_t f = 0; f < pending.size(); ++f) {
    poly.clear();
    for (std::size_t c = 0; c < pending[f].count; ++c) {
      const std::int64_t v = corners[pending[f].first + c];
      if (v >= nv)
        throw_format(path, "line " + std::to_string(pending[f].line) + ": face " + std::to_string(f) +
                               " refers to vertex " + std::to_string(v + 1) + " but the file has " +
                               std::to_string(nv) + " vertices");
      poly.push_back(static_cast<std::uint32_t>(v));
    }
    fan(mesh, poly);
  }
  if (!vn.empty()) {
    // Corner normals become vertex normals; without face references, the
    // i-th normal belongs to the i-th vertex when the counts agree.
    if (!normal_refs.empty()) {
      mesh.vertex_normals.assign(mesh.vertices.size(), Eigen::Vector3f::Zero());
      for (const auto& [v, n] : normal_refs) {
        if (n < 0 || n >= static_cast<std::int64_t>(vn.size()))
          throw_format(path, "a face refers to normal " + std::to_string(n + 1) + " but the file has " +
                                 std::to_string(vn.size()) + " normals");
        mesh.vertex_normals[static_cast<std::size_t>(v)] = vn[static_cast<std::size_t>(n)];
      }
    } else if (vn.size() == mesh.vertices.size()) {
      mesh.vertex_normals = vn;
    }
  }
  if (info) {
    info->encoding = "ascii";
    info->fields = {"x", "y", "z"};
    if (!mesh.vertex_normals.empty()) info->fields.insert(info->fields.end(), {"nx", "ny", "nz"});
    if (any_color) info->fields.insert(info->fields.end(), {"red", "green", "blue"});
    info->stored_points = mesh.vertices.size();
    info->faces = face_records;
  }
  return mesh;
}

void write_obj(std::ostream& out, const TriangleMesh& mesh) {
  const bool normals = !mesh.vertex_normals.empty(), colors = !mesh.vertex_colors.empty();
  std::string buf = "# written by svkit: " + std::to_string(mesh.num_vertices()) + " vertices, " +
                    std::to_string(mesh.num_faces()) + " faces\n";
  for (std::size_t i = 0; i < mesh.num_vertices(); ++i) {
    buf += "v";
    append_row(buf, mesh.vertices[i]);
    if (colors)  // the common "v x y z r g b" extension, channels 0..1
      for (const std::uint8_t c : {mesh.vertex_colors[i].r, mesh.vertex_colors[i].g, mesh.vertex_colors[i].b}) {
        buf.push_back(' ');
        append_number(buf, c / 255.0);
      }
    buf.push_back('\n');
    flush_when_full(out, buf);
  }
  if (normals)
    for (const auto& n : mesh.vertex_normals) {
      buf += "vn";
      append_row(buf, n);
      buf.push_back('\n');
      flush_when_full(out, buf);
    }
  for (const auto& f : mesh.faces) {
    buf += "f";
    for (const std::uint32_t v : f) {
      buf.push_back(' ');
      append_number(buf, static_cast<std::int64_t>(v) + 1);
      if (normals) {
        buf += "//";
        append_number(buf, static_cast<std::int64_t>(v) + 1);
      }
    }
    buf.push_back('\n');
    flush_when_full(out, buf);
  }
  flush(out, buf);
}

}  // namespace

TriangleMesh read_text_mesh(const MappedFile& file, FileFormat format, FileInfo* info) {
  const std::filesystem::path& path = file.path();
  TriangleMesh mesh = format == FileFormat::Off ? read_off(path, file.bytes(), info) : read_obj(path, file.bytes(), info);
  if (info) info->format = format;
  return mesh;
}

void write_text_mesh(std::ostream& out, const TriangleMesh& mesh, FileFormat format) {
  if (format == FileFormat::Off)
    write_off(out, mesh);
  else
    write_obj(out, mesh);
}

}  // namespace svkit::detail
