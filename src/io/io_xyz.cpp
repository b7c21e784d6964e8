// XYZ / TXT / PTS / CSV text point clouds: one point per line, columns
// separated by spaces, tabs, commas or semicolons. Column meaning from a
// "# columns: ..." (or CloudCompare "//X,Y,Z,...") line, else from the column
// count (doc/formats.md).
#include <algorithm>
#include <cmath>
#include <ostream>
#include <string>

#include "io/io_internal.h"

namespace svkit::detail {

namespace {

enum class Col { Skip, X, Y, Z, Nx, Ny, Nz, Intensity, Ring, R, G, B, Label };

Col column_from_name(std::string_view name) {
  const std::string n = lower(name);
  if (n == "x") return Col::X;
  if (n == "y") return Col::Y;
  if (n == "z") return Col::Z;
  if (n == "nx" || n == "normal_x") return Col::Nx;
  if (n == "ny" || n == "normal_y") return Col::Ny;
  if (n == "nz" || n == "normal_z") return Col::Nz;
  if (n == "intensity" || n == "i" || n == "scalar_intensity") return Col::Intensity;
  if (n == "ring") return Col::Ring;
  if (n == "r" || n == "red") return Col::R;
  if (n == "g" || n == "green") return Col::G;
  if (n == "b" || n == "blue") return Col::B;
  if (n == "label") return Col::Label;
  return Col::Skip;
}

bool is_color_column(const std::vector<double>& v, std::size_t cols, std::size_t c) {
  for (std::size_t i = c; i < v.size(); i += cols)
    if (!(v[i] >= 0 && v[i] <= 255 && v[i] == std::floor(v[i]))) return false;
  return true;
}

bool are_color_columns(const std::vector<double>& v, std::size_t cols, std::size_t first) {
  return is_color_column(v, cols, first) && is_color_column(v, cols, first + 1) && is_color_column(v, cols, first + 2);
}

}  // namespace

PointCloud read_xyz(const MappedFile& file, FileInfo* info) {
  const std::filesystem::path& path = file.path();
  const std::string_view s = file.bytes();
  std::vector<Col> named;
  std::vector<std::string> names;
  std::vector<double> values;  // row-major
  std::vector<float> values_f;  // the same tokens parsed as float32 (exact float attributes)
  std::vector<std::string_view> tok;
  std::size_t cols = 0, first_line = 0;
  LineReader lines(s);
  while (const std::optional<std::string_view> next = lines.next()) {
    std::string_view l = *next;
    const std::size_t line = lines.line();
    while (!l.empty() && (l.front() == ' ' || l.front() == '\t')) l.remove_prefix(1);
    if (l.empty() || l == "\r") continue;
    const bool slashes = l.starts_with("//");
    if (l.front() == '#' || slashes) {
      // Column names, if they come before the data.
      std::string_view rest = l.substr(slashes ? 2 : 1);
      while (!rest.empty() && rest.front() == ' ') rest.remove_prefix(1);
      if (cols == 0 && (slashes || lower(rest.substr(0, 8)) == "columns:")) {
        if (!slashes) rest.remove_prefix(8);
        tok.clear();
        split_tokens(rest, tok, true);
        named.clear();
        names.clear();
        for (const auto t : tok) {
          named.push_back(column_from_name(t));
          names.emplace_back(t);
        }
      }
      continue;
    }
    tok.clear();
    split_tokens(l, tok, true);
    if (tok.empty()) continue;
    if (cols == 0) {
      cols = tok.size();
      first_line = line;
      if (!named.empty() && named.size() != cols)
        throw_format(path, "line " + std::to_string(line) + ": " + std::to_string(cols) + " columns but the column line names " +
                               std::to_string(named.size()));
    } else if (tok.size() != cols) {
      throw_format(path, "line " + std::to_string(line) + ": " + std::to_string(tok.size()) + " columns, expected " +
                             std::to_string(cols) + " as on line " + std::to_string(first_line));
    }
    for (std::size_t k = 0; k < tok.size(); ++k) {
      double v;
      float f = 0;
      if (!parse_scalar(tok[k], Scalar::F64, reinterpret_cast<char*>(&v)))
        throw_format(path, "line " + std::to_string(line) + ", column " + std::to_string(k + 1) + ": '" +
                               std::string(tok[k].substr(0, 40)) + "' is not a number");
      if (k >= 3 && !parse_scalar(tok[k], Scalar::F32, reinterpret_cast<char*>(&f))) f = static_cast<float>(v);
      values.push_back(v);
      values_f.push_back(f);
    }
  }
  if (cols == 0 && named.empty() && s.empty()) throw_format(path, "empty file");
  std::vector<Col> map = named;
  if (map.empty()) {
    switch (cols) {
      case 0:
      case 3: map = {Col::X, Col::Y, Col::Z}; break;
      case 4: map = {Col::X, Col::Y, Col::Z, Col::Intensity}; break;
      case 6:
        map = are_color_columns(values, cols, 3) ? std::vector<Col>{Col::X, Col::Y, Col::Z, Col::R, Col::G, Col::B}
                                                 : std::vector<Col>{Col::X, Col::Y, Col::Z, Col::Nx, Col::Ny, Col::Nz};
        break;
      case 7: map = {Col::X, Col::Y, Col::Z, Col::Intensity, Col::R, Col::G, Col::B}; break;
      case 9:
        map = are_color_columns(values, cols, 3) && !are_color_columns(values, cols, 6)
                  ? std::vector<Col>{Col::X, Col::Y, Col::Z, Col::R, Col::G, Col::B, Col::Nx, Col::Ny, Col::Nz}
                  : std::vector<Col>{Col::X, Col::Y, Col::Z, Col::Nx, Col::Ny, Col::Nz, Col::R, Col::G, Col::B};
        break;
      default:
        throw_format(path, "line " + std::to_string(first_line) + ": " + std::to_string(cols) +
                               " columns; without a '# columns: ...' line svkit reads 3 (x y z), 4 (x y z intensity), "
                               "6 (x y z r g b, or x y z nx ny nz), 7 (x y z intensity r g b) or 9 (x y z nx ny nz r g "
                               "b) columns");
    }
    if (cols == 0) cols = 3;
  }
  auto where = [&map](Col c) -> std::optional<std::size_t> {
    const auto it = std::find(map.begin(), map.end(), c);
    if (it == map.end()) return std::nullopt;
    return static_cast<std::size_t>(it - map.begin());
  };
  if (!where(Col::X) || !where(Col::Y) || !where(Col::Z))
    throw_format(path, "the column line names no x, y and z columns");
  if (cols == 0) cols = map.size();  // a column line and no data: no points
  const std::size_t n = values.size() / cols;
  const char* base = reinterpret_cast<const char*>(values.data());
  const char* base_f = reinterpret_cast<const char*>(values_f.data());
  auto dcol = [&](std::size_t k) { return Column{column_base(base, 8 * k, n), 8 * cols, Scalar::F64, false}; };
  auto fcol = [&](std::size_t k) {
    return k < 3 ? dcol(k) : Column{column_base(base_f, 4 * k, n), 4 * cols, Scalar::F32, false};
  };
  PointColumns c;
  c.x = dcol(*where(Col::X));
  c.y = dcol(*where(Col::Y));
  c.z = dcol(*where(Col::Z));
  if (where(Col::Nx) && where(Col::Ny) && where(Col::Nz)) {
    c.nx = fcol(*where(Col::Nx));
    c.ny = fcol(*where(Col::Ny));
    c.nz = fcol(*where(Col::Nz));
  }
  if (where(Col::Intensity)) c.intensity = fcol(*where(Col::Intensity));
  if (where(Col::Ring)) c.ring = dcol(*where(Col::Ring));
  if (where(Col::Label)) c.label = dcol(*where(Col::Label));
  std::vector<std::uint8_t> rgb;
  if (where(Col::R) && where(Col::G) && where(Col::B)) {
    // Colours are 0..255 in text files (rounded and clamped).
    rgb.resize(3 * n);
    const std::size_t kr = *where(Col::R), kg = *where(Col::G), kb = *where(Col::B);
    for (std::size_t i = 0; i < n; ++i) {
      rgb[3 * i] = to_color8(values[i * cols + kr], Scalar::U8);
      rgb[3 * i + 1] = to_color8(values[i * cols + kg], Scalar::U8);
      rgb[3 * i + 2] = to_color8(values[i * cols + kb], Scalar::U8);
    }
    const char* b = reinterpret_cast<const char*>(rgb.data());
    c.red = Column{column_base(b, 0, n), 3, Scalar::U8, false};
    c.green = Column{column_base(b, 1, n), 3, Scalar::U8, false};
    c.blue = Column{column_base(b, 2, n), 3, Scalar::U8, false};
  }
  PointCloud cloud;
  fill_cloud(c, n, cloud);
  if (info) {
    info->format = FileFormat::Xyz;
    info->encoding = "ascii";
    info->fields.clear();
    static constexpr const char* kNames[] = {"_", "x", "y", "z", "nx", "ny", "nz", "intensity", "ring", "r", "g", "b", "label"};
    for (std::size_t k = 0; k < map.size(); ++k)
      info->fields.emplace_back(k < names.size() ? names[k] : kNames[static_cast<int>(map[k])]);
    info->stored_points = n;
  }
  return cloud;
}

void write_xyz(std::ostream& out, const PointCloud& cloud) {
  std::string buf = "# columns: x y z";
  if (cloud.has_normals()) buf += " nx ny nz";
  if (cloud.has_intensity()) buf += " intensity";
  if (cloud.has_ring()) buf += " ring";
  if (cloud.has_colors()) buf += " r g b";
  if (cloud.has_labels()) buf += " label";
  buf += "\n";
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    const auto& p = cloud.positions[i];
    for (int a = 0; a < 3; ++a) {
      if (a) buf.push_back(' ');
      append_number(buf, p[a]);
    }
    if (cloud.has_normals())
      for (int a = 0; a < 3; ++a) {
        buf.push_back(' ');
        append_number(buf, cloud.normals[i][a]);
      }
    if (cloud.has_intensity()) {
      buf.push_back(' ');
      append_number(buf, cloud.intensity[i]);
    }
    if (cloud.has_ring()) {
      buf.push_back(' ');
      append_number(buf, static_cast<std::int64_t>(cloud.ring[i]));
    }
    if (cloud.has_colors()) {
      for (const std::uint8_t v : {cloud.colors[i].r, cloud.colors[i].g, cloud.colors[i].b}) {
        buf.push_back(' ');
        append_number(buf, static_cast<std::int64_t>(v));
      }
    }
    if (cloud.has_labels()) {
      buf.push_back(' ');
      append_number(buf, static_cast<std::int64_t>(cloud.labels[i]));
    }
    buf.push_back('\n');
    flush_when_full(out, buf);
  }
  flush(out, buf);
}

}  // namespace svkit::detail
