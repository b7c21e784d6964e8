// Colours for points and mesh vertices by attribute, and the legend drawn
// over a picture (svkit/render.h): id palette, viridis scale, a 5 x 7 bitmap
// font.
#include <algorithm>
#include <array>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <map>
#include <string>

#include "core/json_internal.h"
#include "svkit/error.h"
#include "svkit/render.h"

namespace svkit {
namespace {

constexpr std::array<std::pair<ColorBy, std::string_view>, 9> kColorByNames = {{
    {ColorBy::Auto, "auto"},
    {ColorBy::Label, "label"},
    {ColorBy::Instance, "instance"},
    {ColorBy::Supervoxel, "supervoxel"},
    {ColorBy::Rgb, "rgb"},
    {ColorBy::Intensity, "intensity"},
    {ColorBy::Height, "height"},
    {ColorBy::Sharp, "sharp"},
    {ColorBy::Normal, "normal"},
}};

std::uint8_t unit_to_byte(double x) { return static_cast<std::uint8_t>(std::lround(std::clamp(x, 0.0, 1.0) * 255.0)); }

Rgb hsv(double h_deg, double s, double v) {
  const double h = h_deg / 60.0;
  const int i = static_cast<int>(h) % 6;
  const double f = h - std::floor(h);
  const double p = v * (1 - s), q = v * (1 - s * f), t = v * (1 - s * (1 - f));
  double r = 0, g = 0, b = 0;
  switch (i) {
    case 0: r = v, g = t, b = p; break;
    case 1: r = q, g = v, b = p; break;
    case 2: r = p, g = v, b = t; break;
    case 3: r = p, g = q, b = v; break;
    case 4: r = t, g = p, b = v; break;
    default: r = v, g = p, b = q; break;
  }
  return {unit_to_byte(r), unit_to_byte(g), unit_to_byte(b)};
}

const VertexProperty* find_property(const TriangleMesh& mesh, std::string_view name) {
  for (const auto& p : mesh.vertex_properties)
    if (p.name == name) return &p;
  return nullptr;
}

// "position, colours, normals, properties label, intensity" for error messages.
std::string attribute_list(const TriangleMesh& mesh) {
  std::string s = "position";
  if (!mesh.vertex_colors.empty()) s += ", colours";
  if (!mesh.vertex_normals.empty()) s += ", normals";
  for (std::size_t i = 0; i < mesh.vertex_properties.size(); ++i)
    s += (i == 0 ? ", properties " : ", ") + mesh.vertex_properties[i].name;
  return s;
}

[[noreturn]] void throw_missing(const TriangleMesh& mesh, ColorBy by, const std::string& what) {
  throw InvalidArgument("colour by " + std::string(to_string(by)) + " needs " + what + "; the " +
                        std::to_string(mesh.num_vertices()) + " vertices have " + attribute_list(mesh));
}

const VertexProperty& require_property(const TriangleMesh& mesh, ColorBy by, std::string_view name, const char* hint) {
  const VertexProperty* p = find_property(mesh, name);
  if (!p) throw_missing(mesh, by, "the vertex property '" + std::string(name) + "' (" + hint + ")");
  return *p;
}

// "3 pts" for a cloud, "3 vertices" for a mesh.
std::string count_text(std::size_t n, bool points) {
  return std::to_string(n) + (points ? (n == 1 ? " pt" : " pts") : (n == 1 ? " vertex" : " vertices"));
}

/// Ids: one colour each; ids below `first_id` get the none colour.
Coloring color_ids(bool points, const std::vector<double>& values, std::int64_t first_id, const char* none_name,
                   const ColorParams& p, std::string title) {
  Coloring out;
  out.colors.resize(values.size());
  std::map<std::int64_t, std::size_t> counts;
  std::size_t none = 0;
  for (std::size_t i = 0; i < values.size(); ++i) {
    const std::int64_t id = std::isfinite(values[i]) ? std::llround(values[i]) : first_id - 1;
    if (id < first_id) {
      out.colors[i] = p.none_color;
      ++none;
    } else {
      out.colors[i] = id_color(id);
      ++counts[id];
    }
  }
  out.legend.title = std::move(title) + " (" + std::to_string(counts.size()) + (counts.size() == 1 ? " id)" : " ids)");
  std::size_t more = 0;
  for (const auto& [id, n] : counts) {
    if (out.legend.entries.size() >= static_cast<std::size_t>(p.legend_entries)) {
      ++more;
      continue;
    }
    out.legend.entries.push_back({id_color(id), std::to_string(id) + ": " + count_text(n, points)});
  }
  if (more > 0) out.legend.entries.push_back({std::nullopt, "+ " + std::to_string(more) + " more"});
  if (none > 0) out.legend.entries.push_back({p.none_color, std::string(none_name) + ": " + count_text(none, points)});
  return out;
}

/// Scalars on the viridis scale between the clip_share quantiles.
Coloring color_scalars(const std::vector<double>& values, const ColorParams& p, std::string title) {
  Coloring out;
  std::vector<double> finite;
  finite.reserve(values.size());
  for (double v : values)
    if (std::isfinite(v)) finite.push_back(v);
  double lo = 0.0, hi = 0.0;
  if (!finite.empty()) {
    const auto at = [&](double share) {
      const auto k = static_cast<std::size_t>(std::floor(share * double(finite.size() - 1)));
      std::nth_element(finite.begin(), finite.begin() + static_cast<std::ptrdiff_t>(k), finite.end());
      return finite[k];
    };
    lo = at(p.clip_share);
    hi = at(1.0 - p.clip_share);
  }
  const double span = hi - lo;
  out.colors.resize(values.size());
  for (std::size_t i = 0; i < values.size(); ++i)
    out.colors[i] = !std::isfinite(values[i]) ? p.none_color : scalar_color(span > 0 ? (values[i] - lo) / span : 0.5);
  out.legend.title = std::move(title);
  out.legend.bar = true;
  out.legend.min = lo;
  out.legend.max = hi;
  return out;
}

// ---- 5 x 7 font --------------------------------------------------------------

struct Glyph {
  char c;
  const char* rows;  // 7 rows of 5, '#' = ink
};

// Upper-case letters, digits and the punctuation the legends use; lower case
// is drawn as upper case, anything else as a blank.
constexpr Glyph kFont[] = {
    {'A', ".###.#...##...#######...##...##...#"}, {'B', "####.#...##...#####.#...##...#####."},
    {'C', ".###.#...##....#....#....#...#.###."}, {'D', "####.#...##...##...##...##...#####."},
    {'E', "######....#....####.#....#....#####"}, {'F', "######....#....####.#....#....#...."},
    {'G', ".###.#...##....#.####...##...#.####"}, {'H', "#...##...##...#######...##...##...#"},
    {'I', ".###...#....#....#....#....#...###."}, {'J', "..###...#....#....#....#.#..#..##.."},
    {'K', "#...##..#.#.#..##...#.#..#..#.#...#"}, {'L', "#....#....#....#....#....#....#####"},
    {'M', "#...###.###.#.##.#.##...##...##...#"}, {'N', "#...##...###..##.#.##..###...##...#"},
    {'O', ".###.#...##...##...##...##...#.###."}, {'P', "####.#...##...#####.#....#....#...."},
    {'Q', ".###.#...##...##...##.#.##..#..##.#"}, {'R', "####.#...##...#####.#.#..#..#.#...#"},
    {'S', ".#####....#.....###.....#....#####."}, {'T', "#####..#....#....#....#....#....#.."},
    {'U', "#...##...##...##...##...##...#.###."}, {'V', "#...##...##...##...##...#.#.#...#.."},
    {'W', "#...##...##...##.#.##.#.##.#.#.#.#."}, {'X', "#...##...#.#.#...#...#.#.#...##...#"},
    {'Y', "#...##...#.#.#...#....#....#....#.."}, {'Z', "#####....#...#...#...#...#....#####"},
    {'0', ".###.#...##..###.#.###..##...#.###."}, {'1', "..#...##....#....#....#....#...###."},
    {'2', ".###.#...#....#...#...#...#...#####"}, {'3', "####.....#....#.###.....#....#####."},
    {'4', "...#...##..#.#.#..#.#####...#....#."}, {'5', "######....####.....#....##...#.###."},
    {'6', "..##..#...#....####.#...##...#.###."}, {'7', "#####....#...#...#...#....#....#..."},
    {'8', ".###.#...##...#.###.#...##...#.###."}, {'9', ".###.#...##...#.####....#...#..##.."},
    {'.', ".........................##...##..."}, {'-', "................###................"},
    {'+', ".......#....#..#####..#....#......."}, {',', "....................##....#...#...."},
    {':', "......##...##.........##...##......"}, {'(', "...#...#...#....#....#.....#.....#."},
    {')', ".#.....#.....#....#....#...#...#..."}, {'[', ".###..#....#....#....#....#....###."},
    {']', ".###....#....#....#....#....#..###."}, {'/', "....#....#...#...#...#...#....#...."},
    {'=', "..........#####.....#####.........."}, {'>', ".#.....#.....#.....#...#...#...#..."},
    {'_', "..............................#####"}, {'%', "##...##..#...#...#...#...#..##...##"},
};

consteval bool font_is_well_formed() {
  for (const Glyph& g : kFont) {
    int n = 0;
    while (g.rows[n] == '#' || g.rows[n] == '.') ++n;
    if (n != 35 || g.rows[n] != '\0') return false;
  }
  return true;
}
static_assert(font_is_well_formed(), "every glyph is 7 rows of 5 '#' or '.'");

const char* glyph_rows(char c) {
  const char u = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
  for (const Glyph& g : kFont)
    if (g.c == u) return g.rows;
  return nullptr;
}

constexpr int kGlyphW = 5, kGlyphH = 7, kAdvance = 6, kLineH = 10;  // font cells [font px]

void fill_rect(Image& img, int x0, int y0, int w, int h, Rgb c) {
  for (int y = std::max(0, y0); y < std::min(img.height, y0 + h); ++y)
    for (int x = std::max(0, x0); x < std::min(img.width, x0 + w); ++x) {
      const auto i = 3 * (static_cast<std::size_t>(y) * static_cast<std::size_t>(img.width) + static_cast<std::size_t>(x));
      img.rgb[i] = c.r;
      img.rgb[i + 1] = c.g;
      img.rgb[i + 2] = c.b;
    }
}

void draw_text(Image& img, int x0, int y0, std::string_view text, int scale, Rgb ink) {
  for (std::size_t k = 0; k < text.size(); ++k) {
    const char* rows = glyph_rows(text[k]);
    if (!rows) continue;
    const int gx = x0 + static_cast<int>(k) * kAdvance * scale;
    for (int r = 0; r < kGlyphH; ++r)
      for (int c = 0; c < kGlyphW; ++c)
        if (rows[r * kGlyphW + c] == '#') fill_rect(img, gx + c * scale, y0 + r * scale, scale, scale, ink);
  }
}

int text_width(std::string_view text, int scale) { return static_cast<int>(text.size()) * kAdvance * scale; }

std::string number_text(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.4g", v);
  return buf;
}

}  // namespace

ColorBy parse_color_by(std::string_view name) {
  std::string choices;
  for (const auto& [by, text] : kColorByNames) {
    if (text == name) return by;
    choices += (choices.empty() ? "" : ", ") + std::string(text);
  }
  throw InvalidArgument("unknown colouring '" + std::string(name) + "'; expected one of " + choices);
}

std::string_view to_string(ColorBy by) {
  for (const auto& [b, text] : kColorByNames)
    if (b == by) return text;
  return "?";
}

Rgb id_color(std::int64_t id) {
  constexpr double kGoldenAngleDeg = 137.50776405;
  double h = std::fmod(static_cast<double>(id) * kGoldenAngleDeg, 360.0);
  if (h < 0) h += 360.0;
  return hsv(h, 0.85, id % 2 != 0 ? 0.95 : 0.75);
}

Rgb scalar_color(double t) {
  // viridis at t = 0, 1/8, ..., 1 (matplotlib's table), linear in between.
  static constexpr std::array<std::array<double, 3>, 9> kViridis = {{{68, 1, 84},
                                                                      {71, 44, 122},
                                                                      {59, 81, 139},
                                                                      {44, 113, 142},
                                                                      {33, 144, 141},
                                                                      {39, 173, 129},
                                                                      {92, 200, 99},
                                                                      {170, 220, 50},
                                                                      {253, 231, 37}}};
  const double x = std::isfinite(t) ? std::clamp(t, 0.0, 1.0) * 8.0 : 0.0;
  const auto i = static_cast<std::size_t>(std::min(7.0, std::floor(x)));
  const double f = x - double(i);
  std::array<std::uint8_t, 3> c{};
  for (std::size_t k = 0; k < 3; ++k) c[k] = static_cast<std::uint8_t>(std::lround((1 - f) * kViridis[i][k] + f * kViridis[i + 1][k]));
  return {c[0], c[1], c[2]};
}

void ColorParams::validate() const {
  if (legend_entries < 0 || legend_entries > 256)
    throw InvalidArgument("legend entries must be 0..256, got " + std::to_string(legend_entries));
  if (!(clip_share >= 0.0 && clip_share < 0.5)) throw InvalidArgument("clip share must be in [0, 0.5), got " + std::to_string(clip_share));
}

std::string ColorParams::to_json() const {
  return detail::json_text({{"by", std::string(svkit::to_string(by))},
                            {"legend_entries", legend_entries},
                            {"clip_share", clip_share},
                            {"none_color", detail::json_value(none_color)}});
}

Coloring color_vertices(const TriangleMesh& mesh, const ColorParams& p) {
  p.validate();
  mesh.validate();
  const std::size_t n = mesh.num_vertices();
  const bool points = mesh.faces.empty();
  switch (p.by) {
    case ColorBy::Auto: return Coloring{mesh.vertex_colors, {}};
    case ColorBy::Rgb:
      if (mesh.vertex_colors.empty()) throw_missing(mesh, p.by, "vertex colours");
      return Coloring{mesh.vertex_colors, {}};
    case ColorBy::Label:
      return color_ids(points, require_property(mesh, p.by, "label", "a labelled cloud, or a labels file").values, 0, "no label", p, "label");
    case ColorBy::Instance:
      return color_ids(points, require_property(mesh, p.by, "label", "svkit segment's output, or its labels file").values, 1,
                       "background", p, "instance");
    case ColorBy::Supervoxel:
      return color_ids(points, require_property(mesh, p.by, "supervoxel_id", "svkit mesh's vertices, or its --supervoxels file").values,
                       0, "no supervoxel", p, "supervoxel");
    case ColorBy::Intensity:
      return color_scalars(require_property(mesh, p.by, "intensity", "a LiDAR cloud's intensity field").values, p, "intensity");
    case ColorBy::Height: {
      std::vector<double> z(n);
      for (std::size_t i = 0; i < n; ++i) z[i] = mesh.vertices[i].z();
      return color_scalars(z, p, "height z");
    }
    case ColorBy::Sharp: {
      const VertexProperty& s = require_property(mesh, p.by, "sharp", "svkit mesh's vertices, or the second column of its --supervoxels file");
      constexpr Rgb kSharp{220, 30, 30};
      Coloring out;
      out.colors.resize(n);
      std::size_t sharp = 0;
      for (std::size_t i = 0; i < n; ++i) {
        const bool on = s.values[i] != 0.0;
        sharp += on ? 1 : 0;
        out.colors[i] = on ? kSharp : p.none_color;
      }
      out.legend.title = "sharp";
      out.legend.entries = {{kSharp, "sharp: " + count_text(sharp, points)},
                            {p.none_color, "not sharp: " + count_text(n - sharp, points)}};
      return out;
    }
    case ColorBy::Normal: {
      if (mesh.vertex_normals.empty()) throw_missing(mesh, p.by, "vertex normals (svkit normals computes them)");
      Coloring out;
      out.colors.resize(n);
      for (std::size_t i = 0; i < n; ++i) {
        const Eigen::Vector3f& v = mesh.vertex_normals[i];
        out.colors[i] = {unit_to_byte(0.5 * (v.x() + 1)), unit_to_byte(0.5 * (v.y() + 1)), unit_to_byte(0.5 * (v.z() + 1))};
      }
      out.legend.title = "normal x,y,z = r,g,b";
      out.legend.entries = {{Rgb{255, 128, 128}, "+x"}, {Rgb{128, 255, 128}, "+y"}, {Rgb{128, 128, 255}, "+z"}};
      return out;
    }
  }
  return {};
}

TriangleMesh point_mesh(const PointCloud& cloud) {
  cloud.validate();
  TriangleMesh m;
  m.vertices = cloud.positions;
  m.vertex_colors = cloud.colors;
  m.vertex_normals = cloud.normals;
  if (cloud.has_labels())
    m.vertex_properties.push_back({"label", VertexProperty::Type::Int32, {cloud.labels.begin(), cloud.labels.end()}});
  if (cloud.has_intensity())
    m.vertex_properties.push_back({"intensity", VertexProperty::Type::Float32, {cloud.intensity.begin(), cloud.intensity.end()}});
  return m;
}

void draw_legend(Image& img, const Legend& legend) {
  if (legend.title.empty() || img.width < 1 || img.height < 1) return;
  const int s = std::max(1, (img.height + 150) / 400);  // font pixel [image px]: 1 below 650 px high, 2 up to 1049, ...
  const int pad = 4 * s, line = kLineH * s;
  // Content, line by line: the title, then entries or the bar and its ends.
  const std::string lo = number_text(legend.min), hi = number_text(legend.max);
  const int bar_w = 24 * kAdvance * s, swatch = kGlyphH * s;
  int w = text_width(legend.title, s);
  int lines = 1;
  for (const auto& e : legend.entries) w = std::max(w, swatch + 2 * s + text_width(e.text, s));
  lines += static_cast<int>(legend.entries.size());
  if (legend.bar) {
    w = std::max({w, bar_w, text_width(lo, s) + text_width(hi, s) + kAdvance * s});
    lines += 2;
  }
  const int x0 = pad, y0 = pad;
  const int pw = w + 2 * pad, ph = lines * line + 2 * pad - (line - kGlyphH * s);
  constexpr Rgb kPanel{255, 255, 255}, kFrame{90, 90, 90}, kInk{20, 20, 20};
  fill_rect(img, x0 - s, y0 - s, pw + 2 * s, ph + 2 * s, kFrame);
  fill_rect(img, x0, y0, pw, ph, kPanel);
  int x = x0 + pad, y = y0 + pad;
  draw_text(img, x, y, legend.title, s, kInk);
  y += line;
  for (const auto& e : legend.entries) {
    if (e.swatch) fill_rect(img, x, y, swatch, swatch, *e.swatch);
    draw_text(img, x + swatch + 2 * s, y, e.text, s, kInk);
    y += line;
  }
  if (legend.bar) {
    const int bw = std::max(bar_w, w);
    for (int i = 0; i < bw; ++i) fill_rect(img, x + i, y, 1, swatch, scalar_color(bw > 1 ? double(i) / double(bw - 1) : 0.5));
    y += line;
    draw_text(img, x, y, lo, s, kInk);
    draw_text(img, x + bw - text_width(hi, s), y, hi, s, kInk);
  }
}

}  // namespace svkit
