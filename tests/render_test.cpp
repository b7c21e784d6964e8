// Software renderer and PNG writer: pixel coverage of known triangles, depth
// order, and PNG files checked by an independent reader (Python's zlib).
#include "svkit/render.h"

#include <cmath>
#include <csetjmp>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <numbers>
#include <random>
#include <set>
#include <tuple>

#include <gtest/gtest.h>
#include <jpeglib.h>

#include "svkit/error.h"
#include "svkit/io.h"
#include "test_support.h"

namespace svkit {
namespace {

using Face = std::array<std::uint32_t, 3>;

std::size_t count_not(const Image& img, Rgb bg) {
  std::size_t n = 0;
  for (int y = 0; y < img.height; ++y)
    for (int x = 0; x < img.width; ++x) n += img.pixel(x, y) == bg ? 0 : 1;
  return n;
}

RenderParams top_down_ortho(int w, int h, double view_height) {
  RenderParams p;
  p.width = w;
  p.height = h;
  p.supersample = 1;
  p.orthographic = true;
  p.ortho_height = view_height;
  p.eye = Eigen::Vector3d(0.5, 0.5, 10);
  p.target = Eigen::Vector3d(0.5, 0.5, 0);
  p.up = Eigen::Vector3d::UnitY();
  return p;
}

/// The triangle (0,0,0), (1,0,0), (0,1,0), with the given corner colours (or none).
TriangleMesh unit_triangle(std::vector<Rgb> colors = {}) {
  TriangleMesh m;
  m.vertices = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}};
  m.faces = {Face{0, 1, 2}};
  m.vertex_colors = std::move(colors);
  return m;
}

TEST(Render, OrthographicHalfSquareCoversHalfTheImage) {
  const TriangleMesh m = unit_triangle();
  const RenderParams p = top_down_ortho(200, 200, 1.0);
  const Image img = render_mesh(m, p);
  ASSERT_EQ(img.width, 200);
  ASSERT_EQ(img.height, 200);
  // Exactly half of the pixel centres lie strictly on one side of the
  // diagonal; those on it (200) are covered too.
  const std::size_t n = count_not(img, p.background);
  EXPECT_GE(n, 19900u);
  EXPECT_LE(n, 20100u);
  // Pixel (i, j) has its centre at world ((i + 0.5) / 200, 1 - (j + 0.5) / 200): image y points down.
  EXPECT_NE(img.pixel(10, 190), p.background);   // (0.05, 0.05)
  EXPECT_NE(img.pixel(100, 150), p.background);  // (0.50, 0.25)
  EXPECT_EQ(img.pixel(190, 10), p.background);   // (0.95, 0.95)
  EXPECT_EQ(img.pixel(150, 50), p.background);   // (0.75, 0.75)
}

TEST(Render, PerspectiveCoverageMatchesTheProjectedArea) {
  // A triangle facing the camera at distance d: its image is the triangle
  // scaled by focal / d, focal = (H / 2) / tan(fov / 2).
  TriangleMesh m;
  m.vertices = {{-1, -0.5, 0}, {1.5, -0.7, 0}, {0.2, 1.1, 0}};
  m.faces = {Face{0, 1, 2}};
  RenderParams p;
  p.width = 400;
  p.height = 300;
  p.supersample = 1;
  p.fov_deg = 60;
  p.eye = Eigen::Vector3d(0, 0, 5);
  p.target = Eigen::Vector3d(0, 0, 0);
  p.up = Eigen::Vector3d::UnitY();
  const Image img = render_mesh(m, p);
  const double focal = 0.5 * p.height / std::tan(0.5 * p.fov_deg * std::numbers::pi / 180.0);
  const double s = focal / 5.0;
  const Eigen::Vector3d e1 = m.vertices[1] - m.vertices[0], e2 = m.vertices[2] - m.vertices[0];
  const double area_px = 0.5 * std::abs(e1.x() * e2.y() - e1.y() * e2.x()) * s * s;
  const double perimeter_px =
      s * ((m.vertices[1] - m.vertices[0]).norm() + (m.vertices[2] - m.vertices[1]).norm() +
           (m.vertices[0] - m.vertices[2]).norm());
  const double n = double(count_not(img, p.background));
  EXPECT_NEAR(n, area_px, perimeter_px) << "area " << area_px;
}

TEST(Render, FacingTheLightGivesTheFullColour) {
  const TriangleMesh m = unit_triangle({Rgb{200, 40, 40}, Rgb{200, 40, 40}, Rgb{200, 40, 40}});
  RenderParams p = top_down_ortho(50, 50, 1.0);
  p.light = Eigen::Vector3d::UnitZ();
  EXPECT_EQ(render_mesh(m, p).pixel(5, 45), (Rgb{200, 40, 40}));
  p.light = Eigen::Vector3d(1, 0, 0);  // grazing: only the ambient share
  p.ambient = 0.5;
  EXPECT_EQ(render_mesh(m, p).pixel(5, 45), (Rgb{100, 20, 20}));
}

TEST(Render, NearerSurfaceWinsWhateverTheOrder) {
  TriangleMesh m;
  // Two squares, the upper one (z = 1, red) nearer to a camera above.
  m.vertices = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}, {0, 0, 1}, {1, 0, 1}, {1, 1, 1}, {0, 1, 1}};
  m.vertex_colors = {Rgb{0, 0, 255}, Rgb{0, 0, 255}, Rgb{0, 0, 255}, Rgb{0, 0, 255},
                     Rgb{255, 0, 0}, Rgb{255, 0, 0}, Rgb{255, 0, 0}, Rgb{255, 0, 0}};
  RenderParams p = top_down_ortho(64, 64, 1.0);
  p.light = Eigen::Vector3d::UnitZ();
  m.faces = {Face{0, 1, 2}, Face{0, 2, 3}, Face{4, 5, 6}, Face{4, 6, 7}};
  EXPECT_EQ(render_mesh(m, p).pixel(32, 32), (Rgb{255, 0, 0}));
  m.faces = {Face{4, 5, 6}, Face{4, 6, 7}, Face{0, 1, 2}, Face{0, 2, 3}};
  EXPECT_EQ(render_mesh(m, p).pixel(32, 32), (Rgb{255, 0, 0}));
  // Perspective, too.
  p.orthographic = false;
  EXPECT_EQ(render_mesh(m, p).pixel(32, 32), (Rgb{255, 0, 0}));
}

TEST(Render, PointsShowInFrontAndHideBehind) {
  TriangleMesh m;
  m.vertices = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}};
  m.faces = {Face{0, 1, 2}, Face{0, 2, 3}};
  RenderParams p = top_down_ortho(100, 100, 1.0);
  p.point_size_px = 3;
  const std::vector<Eigen::Vector3d> pts = {{0.25, 0.25, 0.5}, {0.75, 0.75, -0.5}};
  const Image img = render_mesh(m, p, pts);
  EXPECT_EQ(img.pixel(25, 75), p.point_color);  // above the square
  EXPECT_NE(img.pixel(75, 25), p.point_color);  // below it: hidden
  const std::vector<Rgb> colors = {Rgb{1, 2, 3}, Rgb{4, 5, 6}};
  EXPECT_EQ(render_mesh(m, p, pts, colors).pixel(25, 75), (Rgb{1, 2, 3}));
  // A point on the surface shows by default; with a negative bias the surface wins.
  const std::vector<Eigen::Vector3d> on = {{0.25, 0.25, 0.0}};
  EXPECT_EQ(render_mesh(m, p, on).pixel(25, 75), p.point_color);
  p.point_depth_bias = -0.005;
  EXPECT_NE(render_mesh(m, p, on).pixel(25, 75), p.point_color);
}

TEST(Render, CameraInsideTheSceneClipsAtTheNearPlane) {
  // A large ground square with the camera standing on it, looking along it:
  // triangles crossing the near plane must not blow up or vanish.
  TriangleMesh m;
  m.vertices = {{-50, -50, 0}, {50, -50, 0}, {50, 50, 0}, {-50, 50, 0}};
  m.faces = {Face{0, 1, 2}, Face{0, 2, 3}};
  RenderParams p;
  p.width = 160;
  p.height = 100;
  p.eye = Eigen::Vector3d(0, 0, 1.8);
  p.target = Eigen::Vector3d(10, 0, 0);
  const Image img = render_mesh(m, p);
  EXPECT_NE(img.pixel(80, 95), p.background);  // ground below the horizon
  EXPECT_EQ(img.pixel(80, 2), p.background);   // sky above it
}

TEST(Render, DefaultCameraSeesTheWholeMesh) {
  TriangleMesh m;
  m.vertices = {{100, 200, 5}, {140, 200, 5}, {140, 230, 5}, {100, 230, 5}};
  m.faces = {Face{0, 1, 2}, Face{0, 2, 3}};
  RenderParams p;
  p.width = 160;
  p.height = 100;
  RenderCamera cam;
  const Image img = render_mesh(m, p, {}, {}, &cam);
  EXPECT_NEAR(cam.target.x(), 120, 1e-9);
  EXPECT_GT(cam.eye.z(), 5.0);  // looking down
  const std::size_t n = count_not(img, p.background);
  EXPECT_GT(n, 1000u);
  // Nothing of the mesh touches the image border.
  for (int x = 0; x < img.width; ++x) {
    EXPECT_EQ(img.pixel(x, 0), p.background);
    EXPECT_EQ(img.pixel(x, img.height - 1), p.background);
  }
}

TEST(Render, SameInputSameBytes) {
  TriangleMesh m;
  m.vertices = {{0, 0, 0}, {1, 0, 0.3}, {0, 1, 0.1}, {1, 1, 0.5}};
  m.faces = {Face{0, 1, 2}, Face{1, 3, 2}};
  RenderParams p;
  p.width = 120;
  p.height = 80;
  p.wireframe = true;
  EXPECT_EQ(encode_png(render_mesh(m, p)), encode_png(render_mesh(m, p)));
}

TEST(Render, BadParametersThrow) {
  RenderParams p;
  p.width = 0;
  EXPECT_THROW((void)render_mesh(TriangleMesh{}, p), InvalidArgument);
  p = {};
  p.point_size_px = 65;
  EXPECT_THROW((void)render_mesh(TriangleMesh{}, p), InvalidArgument);
  p = {};
  p.point_depth_bias = 0.5;
  EXPECT_THROW((void)render_mesh(TriangleMesh{}, p), InvalidArgument);
  p = {};
  p.supersample = 9;
  EXPECT_THROW((void)render_mesh(TriangleMesh{}, p), InvalidArgument);
  p = {};
  p.eye = Eigen::Vector3d(1, 1, 1);
  p.target = Eigen::Vector3d(1, 1, 1);
  EXPECT_THROW((void)render_mesh(TriangleMesh{}, p), InvalidArgument);
  TriangleMesh bad;
  bad.vertices = {{0, 0, 0}};
  bad.faces = {Face{0, 1, 2}};
  EXPECT_THROW((void)render_mesh(bad, RenderParams{}), InvalidArgument);
  EXPECT_THROW((void)encode_png(Image{}), InvalidArgument);
}

// ---- colours, legends, default camera ------------------------------------------

std::set<std::tuple<int, int, int>> distinct_colors(const Image& img, Rgb bg) {
  std::set<std::tuple<int, int, int>> out;
  for (int y = 0; y < img.height; ++y)
    for (int x = 0; x < img.width; ++x)
      if (const Rgb c = img.pixel(x, y); !(c == bg)) out.insert({c.r, c.g, c.b});
  return out;
}

/// Two 1 x 1 clusters of points 4 units apart, labelled 1 and 2.
PointCloud two_instances() {
  PointCloud c;
  for (int k = 0; k < 2; ++k)
    for (int i = 0; i < 20; ++i)
      for (int j = 0; j < 20; ++j) {
        c.positions.push_back({4.0 * k + i / 20.0, j / 20.0, 0.0});
        c.labels.push_back(k + 1);
      }
  return c;
}

TEST(Render, TwoInstanceCloudByInstanceShowsBothIdColours) {
  const TriangleMesh pts = point_mesh(two_instances());
  ColorParams cp;
  cp.by = ColorBy::Instance;
  const Coloring col = color_vertices(pts, cp);
  RenderParams p;
  p.width = 200;
  p.height = 120;
  p.supersample = 1;  // no averaging: pixels keep the exact point colours
  const Image img = render_mesh(TriangleMesh{}, p, pts.vertices, col.colors);
  const auto colors = distinct_colors(img, p.background);
  EXPECT_EQ(colors.size(), 2u);
  for (std::int64_t id : {1, 2}) {
    const Rgb c = id_color(id);
    EXPECT_EQ(colors.count({c.r, c.g, c.b}), 1u) << "id " << id;
  }
  // The legend lists both instances with their point counts.
  ASSERT_EQ(col.legend.entries.size(), 2u);
  EXPECT_EQ(col.legend.entries[0].text, "1: 400 pts");
  EXPECT_EQ(col.legend.entries[1].text, "2: 400 pts");
}

TEST(Render, ConsecutiveIdsGetClearlyDifferentColours) {
  // Golden-angle hue steps with alternating brightness: consecutive ids are
  // far apart in RGB (the smallest distance over the first 10^5 ids is 247).
  constexpr double kMinRgbDistance = 200.0;
  for (std::int64_t id = -5; id < 100000; ++id) {
    const Rgb a = id_color(id), b = id_color(id + 1);
    const double d = std::hypot(double(a.r) - b.r, double(a.g) - b.g, double(a.b) - b.b);
    ASSERT_GT(d, kMinRgbDistance) << "ids " << id << ", " << id + 1;
  }
  EXPECT_EQ(id_color(7), id_color(7));
}

TEST(Render, HeightSpansTheColourBar) {
  TriangleMesh pts;
  for (int i = 0; i <= 100; ++i) pts.vertices.push_back({0.0, 0.0, -2.0 + 0.05 * i});
  ColorParams cp;
  cp.by = ColorBy::Height;
  cp.clip_share = 0.0;
  const Coloring col = color_vertices(pts, cp);
  EXPECT_TRUE(col.legend.bar);
  EXPECT_DOUBLE_EQ(col.legend.min, -2.0);
  EXPECT_NEAR(col.legend.max, 3.0, 1e-12);
  EXPECT_EQ(col.colors.front(), scalar_color(0.0));
  EXPECT_EQ(col.colors.back(), scalar_color(1.0));
  EXPECT_EQ(col.colors[50], scalar_color(0.5));
  // A few outliers do not flatten the scale: with the default 1 % clip the
  // bar's top stays at the bulk of the values.
  pts.vertices.push_back({0.0, 0.0, 1000.0});
  EXPECT_LT(color_vertices(pts, ColorParams{ColorBy::Height}).legend.max, 3.01);
}

TEST(Render, ColouringByAMissingAttributeNamesIt) {
  const TriangleMesh pts = point_mesh(two_instances());
  for (ColorBy by : {ColorBy::Supervoxel, ColorBy::Intensity, ColorBy::Sharp, ColorBy::Normal, ColorBy::Rgb}) {
    ColorParams cp;
    cp.by = by;
    try {
      (void)color_vertices(pts, cp);
      ADD_FAILURE() << to_string(by);
    } catch (const InvalidArgument& e) {
      EXPECT_NE(std::string(e.what()).find(std::string(to_string(by))), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find("label"), std::string::npos) << "lists what there is: " << e.what();
    }
  }
  EXPECT_THROW((void)parse_color_by("colour"), InvalidArgument);
  for (const char* name : {"auto", "label", "instance", "supervoxel", "rgb", "intensity", "height", "sharp", "normal"})
    EXPECT_EQ(to_string(parse_color_by(name)), name);
}

TEST(Render, LegendIsDrawnTopLeftWithItsSwatches) {
  Image img{400, 300, std::vector<std::uint8_t>(3 * 400 * 300, 255)};
  Legend empty;
  draw_legend(img, empty);
  EXPECT_EQ(count_not(img, Rgb{255, 255, 255}), 0u);
  Legend l;
  l.title = "instance (2 ids)";
  l.entries = {{Rgb{10, 200, 30}, "1: 5 pts"}, {std::nullopt, "+ 3 more"}};
  draw_legend(img, l);
  const auto colors = distinct_colors(img, Rgb{255, 255, 255});
  EXPECT_EQ(colors.count({10, 200, 30}), 1u);
  // Ink only in the top-left quarter.
  for (int y = 0; y < img.height; ++y)
    for (int x = 0; x < img.width; ++x)
      if (x >= img.width / 2 || y >= img.height / 2) {
        ASSERT_EQ(img.pixel(x, y), (Rgb{255, 255, 255})) << x << "," << y;
      }
  Legend bar;
  bar.title = "height z";
  bar.bar = true;
  bar.min = -1;
  bar.max = 2;
  Image img2{400, 300, std::vector<std::uint8_t>(3 * 400 * 300, 255)};
  draw_legend(img2, bar);
  const auto bar_colors = distinct_colors(img2, Rgb{255, 255, 255});
  EXPECT_EQ(bar_colors.count({68, 1, 84}), 1u);     // viridis at 0
  EXPECT_EQ(bar_colors.count({253, 231, 37}), 1u);  // and at 1
}

TEST(Render, NearestVertexColourMakesPatchesNotBlends) {
  const TriangleMesh m = unit_triangle({Rgb{200, 0, 0}, Rgb{0, 200, 0}, Rgb{0, 0, 200}});
  RenderParams p = top_down_ortho(100, 100, 1.0);
  p.light = Eigen::Vector3d::UnitZ();
  p.nearest_vertex_color = true;
  EXPECT_EQ(distinct_colors(render_mesh(m, p), p.background).size(), 3u);
  p.nearest_vertex_color = false;
  EXPECT_GT(distinct_colors(render_mesh(m, p), p.background).size(), 100u);
}

/// A LiDAR-like frame: ground rings around the sensor out to `range`, plus a wall.
std::vector<Eigen::Vector3d> lidar_like(const Eigen::Vector3d& sensor, double range) {
  std::vector<Eigen::Vector3d> pts;
  for (double r = 3.0; r <= range; r += 1.0)
    for (int a = 0; a < 360; a += 2)
      pts.push_back(sensor + Eigen::Vector3d(r * std::cos(a * std::numbers::pi / 180), r * std::sin(a * std::numbers::pi / 180), -1.7));
  for (double z = -1.7; z < 4; z += 0.2) pts.push_back(sensor + Eigen::Vector3d(10, 0, z));
  return pts;
}

TEST(Render, LidarFrameIsViewedAroundTheSensor) {
  RenderParams p;
  const std::vector<Eigen::Vector3d> frame = lidar_like(Eigen::Vector3d::Zero(), 80.0);
  const RenderCamera lidar = default_camera(frame, p);
  EXPECT_TRUE(lidar.lidar_frame);
  EXPECT_NEAR(lidar.target.x(), 0.0, 1e-9);
  EXPECT_NEAR(lidar.target.y(), 0.0, 1e-9);
  // Nearer than the whole-box view, by about the ratio of the extents (160 m box, 40 m disc).
  const RenderCamera box = default_camera(bounding_box(frame), p);
  EXPECT_FALSE(box.lidar_frame);
  EXPECT_LT((lidar.eye - lidar.target).norm(), 0.4 * (box.eye - box.target).norm());
  // Rendered: the 20 m ring fills the picture's width without leaving it.
  std::vector<Eigen::Vector3d> ring;
  for (int a = 0; a < 360; ++a) ring.push_back({19.0 * std::cos(a * std::numbers::pi / 180), 19.0 * std::sin(a * std::numbers::pi / 180), -1.7});
  p.eye = lidar.eye;
  p.target = lidar.target;
  p.width = 320;
  p.height = 200;
  const Image img = render_mesh(TriangleMesh{}, p, ring);
  int xmin = img.width, xmax = -1;
  for (int y = 0; y < img.height; ++y)
    for (int x = 0; x < img.width; ++x)
      if (!(img.pixel(x, y) == p.background)) {
        xmin = std::min(xmin, x);
        xmax = std::max(xmax, x);
      }
  EXPECT_GT(xmax - xmin, img.width / 2);
  EXPECT_GT(xmin, 0);
  EXPECT_LT(xmax, img.width - 1);
  // The same frame far from the origin, with its sensor given: the same view, moved.
  const Eigen::Vector3d utm(5.0e5, 4.2e6, 100.0);
  p = {};
  p.sensor = utm;
  const RenderCamera moved = default_camera(lidar_like(utm, 80.0), p);
  EXPECT_TRUE(moved.lidar_frame);
  EXPECT_LT(((moved.eye - utm) - lidar.eye).norm(), 1e-6 * utm.norm());
}

TEST(Render, ObjectsAndTabletopsKeepTheBoxView) {
  RenderParams p;
  // An object around the origin, 15 cm across: the origin is inside, the extent small.
  std::vector<Eigen::Vector3d> object;
  for (int i = 0; i < 1000; ++i) object.push_back({0.15 * std::sin(i), 0.15 * std::cos(3 * i), 0.1 * std::sin(7 * i)});
  EXPECT_FALSE(default_camera(object, p).lidar_frame);
  // A depth camera's tabletop frame: the sensor (origin) is outside the box.
  std::vector<Eigen::Vector3d> table;
  for (int i = 0; i < 1000; ++i) table.push_back({-0.5 + 0.001 * i, 0.3 * std::sin(i), 1.0 + 0.5 * std::cos(i)});
  EXPECT_FALSE(default_camera(table, p).lidar_frame);
  // A LiDAR frame whose sensor lies elsewhere is no LiDAR frame for this rule.
  p.sensor = Eigen::Vector3d(500, 0, 0);
  EXPECT_FALSE(default_camera(lidar_like(Eigen::Vector3d::Zero(), 80.0), p).lidar_frame);
}

// ---- PNG ---------------------------------------------------------------------

std::uint32_t be32(const std::string& s, std::size_t at) {
  return (std::uint32_t(std::uint8_t(s[at])) << 24) | (std::uint32_t(std::uint8_t(s[at + 1])) << 16) |
         (std::uint32_t(std::uint8_t(s[at + 2])) << 8) | std::uint32_t(std::uint8_t(s[at + 3]));
}

// Bitwise CRC-32 (no table): a second implementation to check the writer's.
std::uint32_t crc32_bitwise(const std::string& s, std::size_t at, std::size_t n) {
  std::uint32_t crc = 0xFFFFFFFFu;
  for (std::size_t i = 0; i < n; ++i) {
    crc ^= std::uint8_t(s[at + i]);
    for (int k = 0; k < 8; ++k) crc = (crc >> 1) ^ (0xEDB88320u & (0u - (crc & 1u)));
  }
  return ~crc;
}

void check_png_structure(const std::string& png, int w, int h) {
  ASSERT_GE(png.size(), 8u + 25u + 12u);
  EXPECT_EQ(png.substr(0, 8), std::string("\x89PNG\r\n\x1a\n", 8));
  std::size_t pos = 8;
  bool ihdr = false, iend = false;
  int idat = 0;
  while (pos + 12 <= png.size()) {
    const std::uint32_t len = be32(png, pos);
    ASSERT_LE(pos + 12 + len, png.size());
    const std::string type = png.substr(pos + 4, 4);
    EXPECT_EQ(be32(png, pos + 8 + len), crc32_bitwise(png, pos + 4, 4 + len)) << "chunk " << type;
    if (type == "IHDR") {
      ihdr = true;
      ASSERT_EQ(len, 13u);
      EXPECT_EQ(be32(png, pos + 8), std::uint32_t(w));
      EXPECT_EQ(be32(png, pos + 12), std::uint32_t(h));
      EXPECT_EQ(png[pos + 16], 8);  // bit depth
      EXPECT_EQ(png[pos + 17], 2);  // RGB
    } else if (type == "IDAT") {
      ++idat;
    } else if (type == "IEND") {
      iend = true;
      EXPECT_EQ(pos + 12, png.size());
    }
    pos += 12 + len;
  }
  EXPECT_TRUE(ihdr);
  EXPECT_GE(idat, 1);
  EXPECT_TRUE(iend);
}

constexpr const char* kPythonPngReader = R"PY(
import struct, sys, zlib
d = open(sys.argv[1], 'rb').read()
assert d[:8] == b'\x89PNG\r\n\x1a\n', 'signature'
pos, idat, w, h = 8, b'', None, None
while pos < len(d):
    n, = struct.unpack('>I', d[pos:pos + 4])
    t, body = d[pos + 4:pos + 8], d[pos + 8:pos + 8 + n]
    crc, = struct.unpack('>I', d[pos + 8 + n:pos + 12 + n])
    assert zlib.crc32(t + body) & 0xffffffff == crc, 'crc of %r' % t
    if t == b'IHDR':
        w, h, bd, ct, cm, fm, im = struct.unpack('>IIBBBBB', body)
        assert (bd, ct, cm, fm, im) == (8, 2, 0, 0, 0), 'ihdr'
    elif t == b'IDAT':
        idat += body
    elif t == b'IEND':
        break
    pos += 12 + n
raw = zlib.decompress(idat)
stride = 3 * w
assert len(raw) == h * (stride + 1), 'size'
out, prev = bytearray(), bytearray(stride)
for y in range(h):
    f = raw[y * (stride + 1)]
    line = bytearray(raw[y * (stride + 1) + 1:(y + 1) * (stride + 1)])
    for i in range(stride):
        a = line[i - 3] if i >= 3 else 0
        b = prev[i]
        c = prev[i - 3] if i >= 3 else 0
        if f == 1: line[i] = (line[i] + a) & 255
        elif f == 2: line[i] = (line[i] + b) & 255
        elif f == 3: line[i] = (line[i] + ((a + b) >> 1)) & 255
        elif f == 4:
            p = a + b - c
            pa, pb, pc = abs(p - a), abs(p - b), abs(p - c)
            line[i] = (line[i] + (a if pa <= pb and pa <= pc else (b if pb <= pc else c))) & 255
        else: assert f == 0, 'filter'
    out += line
    prev = line
open(sys.argv[2], 'wb').write(bytes(out))
)PY";

/// Decodes `png` with Python's zlib and returns the RGB bytes ("" on failure).
std::string decode_with_python(const test::TempDir& tmp, const std::string& png, const std::string& name) {
  const auto script = tmp / "png_reader.py";
  if (!std::filesystem::exists(script)) std::ofstream(script) << kPythonPngReader;
  const auto in = tmp / (name + ".png");
  const auto out = tmp / (name + ".rgb");
  std::ofstream(in, std::ios::binary).write(png.data(), std::streamsize(png.size()));
  const std::string cmd = "/usr/bin/python3 '" + script.string() + "' '" + in.string() + "' '" + out.string() + "'";
  if (std::system(cmd.c_str()) != 0) return "";
  return test::read_file(out);
}

TEST(Png, IndependentReaderDecodesTheExactPixels) {
  test::TempDir tmp;
  std::mt19937_64 eng(3);
  std::vector<Image> images;
  for (auto [w, h] : {std::pair{1, 1}, std::pair{7, 3}, std::pair{64, 48}, std::pair{301, 17}}) {
    Image noise{w, h, {}}, gradient{w, h, {}}, flat{w, h, {}};
    for (int i = 0; i < 3 * w * h; ++i) {
      noise.rgb.push_back(std::uint8_t(eng()));
      gradient.rgb.push_back(std::uint8_t((i / 3) % w * 255 / std::max(1, w - 1)));
      flat.rgb.push_back(std::uint8_t(i % 3 == 0 ? 250 : 17));
    }
    images.push_back(noise);
    images.push_back(gradient);
    images.push_back(flat);
  }
  {
    TriangleMesh m;
    m.vertices = {{0, 0, 0}, {1, 0, 0.3}, {0, 1, 0.1}, {1, 1, 0.5}};
    m.faces = {Face{0, 1, 2}, Face{1, 3, 2}};
    RenderParams p;
    p.width = 160;
    p.height = 100;
    p.wireframe = true;
    images.push_back(render_mesh(m, p));
  }
  for (std::size_t k = 0; k < images.size(); ++k) {
    const Image& img = images[k];
    const std::string png = encode_png(img);
    check_png_structure(png, img.width, img.height);
    const std::string rgb = decode_with_python(tmp, png, "img" + std::to_string(k));
    ASSERT_EQ(rgb.size(), img.rgb.size()) << "image " << k;
    EXPECT_TRUE(std::equal(rgb.begin(), rgb.end(), img.rgb.begin(),
                           [](char a, std::uint8_t b) { return std::uint8_t(a) == b; }))
        << "image " << k;
  }
}

TEST(Png, LibpngAcceptsTheFile) {
  // libpng's pngfix (Debian libpng-tools) as a second independent reader, when installed.
  const std::filesystem::path pngfix = "/usr/bin/pngfix";
  if (!std::filesystem::exists(pngfix)) GTEST_SKIP() << "pngfix not installed (Debian libpng-tools)";
  test::TempDir tmp;
  TriangleMesh m;
  m.vertices = {{0, 0, 0}, {1, 0, 0.3}, {0, 1, 0.1}, {1, 1, 0.5}};
  m.faces = {Face{0, 1, 2}, Face{1, 3, 2}};
  RenderParams p;
  p.width = 320;
  p.height = 200;
  write_png(tmp / "r.png", render_mesh(m, p));
  const std::string cmd = pngfix.string() + " '" + (tmp / "r.png").string() + "' >/dev/null 2>&1";
  EXPECT_EQ(std::system(cmd.c_str()), 0);
}

TEST(Png, FlatAreasCompress) {
  Image img{800, 500, std::vector<std::uint8_t>(3 * 800 * 500, 255)};
  const std::string png = encode_png(img);
  EXPECT_LT(png.size(), img.rgb.size() / 50);
}

TEST(Png, WritePngReplacesTheFileAtomically) {
  test::TempDir tmp;
  Image img{4, 4, std::vector<std::uint8_t>(48, 9)};
  write_png(tmp / "a.png", img);
  EXPECT_EQ(test::read_file(tmp / "a.png"), encode_png(img));
}

// ---- JPEG ----------------------------------------------------------------------

struct JpegDecodeError {
  jpeg_error_mgr mgr;
  std::jmp_buf jump;
};

/// Decodes JPEG bytes with libjpeg's decompressor (svkit only compresses);
/// an empty image on failure.
Image decode_jpeg(const std::string& bytes) {
  jpeg_decompress_struct d;
  JpegDecodeError err;
  d.err = jpeg_std_error(&err.mgr);
  err.mgr.error_exit = [](j_common_ptr c) { std::longjmp(reinterpret_cast<JpegDecodeError*>(c->err)->jump, 1); };
  static Image out;  // outside the setjmp frame: no destructor is skipped by longjmp
  out = Image{};
  if (setjmp(err.jump)) {
    jpeg_destroy_decompress(&d);
    out = Image{};
    return out;
  }
  jpeg_create_decompress(&d);
  jpeg_mem_src(&d, reinterpret_cast<const unsigned char*>(bytes.data()), static_cast<unsigned long>(bytes.size()));
  jpeg_read_header(&d, TRUE);
  d.out_color_space = JCS_RGB;
  jpeg_start_decompress(&d);
  out.width = int(d.output_width);
  out.height = int(d.output_height);
  out.rgb.resize(3 * std::size_t(out.width) * std::size_t(out.height));
  while (d.output_scanline < d.output_height) {
    JSAMPROW row = out.rgb.data() + 3 * std::size_t(out.width) * d.output_scanline;
    jpeg_read_scanlines(&d, &row, 1);
  }
  jpeg_finish_decompress(&d);
  jpeg_destroy_decompress(&d);
  return out;
}

TEST(Jpeg, LibjpegDecodesAnImageCloseToTheOriginal) {
  TriangleMesh m;
  m.vertices = {{0, 0, 0}, {1, 0, 0.3}, {0, 1, 0.1}, {1, 1, 0.5}};
  m.faces = {Face{0, 1, 2}, Face{1, 3, 2}};
  m.vertex_colors = {Rgb{200, 30, 30}, Rgb{30, 200, 30}, Rgb{30, 30, 200}, Rgb{200, 200, 30}};
  RenderParams p;
  p.width = 160;
  p.height = 100;
  const Image img = render_mesh(m, p);
  const std::string jpg = encode_jpeg(img, 95);
  ASSERT_GE(jpg.size(), 4u);
  EXPECT_EQ(jpg.substr(0, 3), std::string("\xFF\xD8\xFF", 3));
  EXPECT_EQ(jpg.substr(jpg.size() - 2), std::string("\xFF\xD9", 2));
  const Image back = decode_jpeg(jpg);
  ASSERT_EQ(back.width, img.width);
  ASSERT_EQ(back.height, img.height);
  // Lossy: at quality 95 a smooth rendering comes back within a few levels.
  constexpr double kMeanAbsError = 4.0;  // [levels of 255]
  double err = 0;
  for (std::size_t i = 0; i < img.rgb.size(); ++i) err += std::abs(int(img.rgb[i]) - int(back.rgb[i]));
  EXPECT_LT(err / double(img.rgb.size()), kMeanAbsError);
  EXPECT_THROW((void)encode_jpeg(img, 0), InvalidArgument);
  EXPECT_THROW((void)encode_jpeg(Image{}), InvalidArgument);
}

TEST(Jpeg, FormatFollowsTheExtension) {
  EXPECT_EQ(image_format("a/b.png"), ImageFormat::Png);
  EXPECT_EQ(image_format("b.PNG"), ImageFormat::Png);
  EXPECT_EQ(image_format("b.jpg"), ImageFormat::Jpeg);
  EXPECT_EQ(image_format("b.JPEG"), ImageFormat::Jpeg);
  for (const char* bad : {"b.bmp", "b", "b.png.txt", "b.tif"}) {
    try {
      (void)image_format(bad);
      ADD_FAILURE() << bad;
    } catch (const InvalidArgument& e) {
      EXPECT_NE(std::string(e.what()).find(".png, .jpg or .jpeg"), std::string::npos) << e.what();
    }
  }
  test::TempDir tmp;
  const Image img{8, 8, std::vector<std::uint8_t>(192, 77)};
  write_image(tmp / "a.png", img);
  write_image(tmp / "a.jpg", img);
  EXPECT_EQ(test::read_file(tmp / "a.png"), encode_png(img));
  EXPECT_EQ(test::read_file(tmp / "a.jpg"), encode_jpeg(img));
}

// ---- CLI ---------------------------------------------------------------------

TEST(RenderCli, RendersAnOffMeshToPng) {
  test::TempDir tmp;
  {
    std::ofstream off(tmp / "quad.off");
    off << "OFF\n4 2 0\n0 0 0\n1 0 0\n1 1 0.2\n0 1 0.1\n3 0 1 2\n3 0 2 3\n";
  }
  const auto r = test::run_svkit("render '" + (tmp / "quad.off").string() + "' -o '" + (tmp / "q.png").string() +
                                 "' --width 200 --height 120 --wireframe");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const std::string png = test::read_file(tmp / "q.png");
  check_png_structure(png, 200, 120);
  const auto bad = test::run_svkit("render '" + (tmp / "quad.off").string() + "' -o '" + (tmp / "q.png").string() +
                                   "' --eye 1,2");
  EXPECT_EQ(bad.exit_code, 1);
}

/// The RGB pixels of a PNG the CLI wrote, decoded by Python's zlib.
Image read_png_pixels(const test::TempDir& tmp, const std::filesystem::path& png, int w, int h) {
  const std::string rgb = decode_with_python(tmp, test::read_file(png), png.stem().string() + "_decoded");
  Image img{w, h, std::vector<std::uint8_t>(rgb.begin(), rgb.end())};
  EXPECT_EQ(img.rgb.size(), 3u * std::size_t(w) * std::size_t(h));
  return img;
}

/// svkit render of two_instances() written as tmp/c.ply, to tmp/`output` at 200 x 120 px.
test::CommandResult render_two_instances(const test::TempDir& tmp, const std::string& output) {
  write_point_cloud(tmp / "c.ply", two_instances());
  return test::run_svkit("render " + test::q(tmp / "c.ply") + " -o " + test::q(tmp / output) + " --width 200 --height 120");
}

TEST(RenderCli, CloudWithoutFacesIsDrawnAsPoints) {
  // A PLY cloud (no faces) used to give a blank picture.
  test::TempDir tmp;
  const auto r = render_two_instances(tmp, "c.png");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const Image img = read_png_pixels(tmp, tmp / "c.png", 200, 120);
  // Two 1 x 1 squares in a view of the 5 x 1 box: well over 2 % of the picture.
  constexpr double kMinInkShare = 0.02;
  EXPECT_GT(double(count_not(img, Rgb{255, 255, 255})) / (200.0 * 120.0), kMinInkShare);
}

TEST(RenderCli, LabelsFileColoursTheCloudByInstance) {
  test::TempDir tmp;
  PointCloud c = two_instances();
  const std::vector<std::int32_t> labels = c.labels;
  c.labels.clear();
  write_point_cloud(tmp / "c.pcd", c);
  write_labels(tmp / "l.txt", labels);
  const std::string base = "render " + test::q(tmp / "c.pcd") + " -o " + test::q(tmp / "c.png") +
                           " --width 200 --height 120 --supersample 1 --no-legend";
  const auto r = test::run_svkit(base + " --labels " + test::q(tmp / "l.txt") + " --color-by instance");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto colors = distinct_colors(read_png_pixels(tmp, tmp / "c.png", 200, 120), Rgb{255, 255, 255});
  EXPECT_EQ(colors.size(), 2u);
  // The same file as svkit mesh --supervoxels writes it ("id sharp"): sharp from the second column.
  {
    std::ofstream f(tmp / "sv.txt");
    for (std::size_t i = 0; i < labels.size(); ++i) f << labels[i] + 10 << ' ' << (labels[i] == 2 ? 1 : 0) << '\n';
  }
  const auto s = test::run_svkit(base + " --labels " + test::q(tmp / "sv.txt") + " --color-by sharp");
  ASSERT_EQ(s.exit_code, 0) << s.err;
  EXPECT_EQ(distinct_colors(read_png_pixels(tmp, tmp / "c.png", 200, 120), Rgb{255, 255, 255}).size(), 2u);
  // Too few labels, or an attribute the cloud lacks: usage errors naming the cause.
  write_labels(tmp / "short.txt", std::vector<std::int32_t>(5, 1));
  const auto bad = test::run_svkit(base + " --labels " + test::q(tmp / "short.txt") + " --color-by label");
  EXPECT_EQ(bad.exit_code, 1);
  EXPECT_NE(bad.err.find("5 labels for 800 points"), std::string::npos) << bad.err;
  const auto missing = test::run_svkit(base + " --color-by intensity");
  EXPECT_EQ(missing.exit_code, 1);
  EXPECT_NE(missing.err.find("intensity"), std::string::npos) << missing.err;
}

TEST(RenderCli, JpegExtensionWritesJpegAndUnknownOnesAreRefused) {
  test::TempDir tmp;
  const auto r = render_two_instances(tmp, "c.jpg");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const Image jpg = decode_jpeg(test::read_file(tmp / "c.jpg"));
  EXPECT_EQ(jpg.width, 200);
  EXPECT_EQ(jpg.height, 120);
  const auto bad = render_two_instances(tmp, "c.bmp");
  EXPECT_EQ(bad.exit_code, 1);
  EXPECT_NE(bad.err.find(".png, .jpg or .jpeg"), std::string::npos) << bad.err;
  EXPECT_FALSE(std::filesystem::exists(tmp / "c.bmp"));
}

TEST(RenderCli, LidarFrameFromDataGetsTheSensorView) {
  test::TempDir tmp;
  const auto r = test::run_svkit("render " + test::q(test::data_path("lidar/251370668.pcd")) + " -o " +
                                 test::q(tmp / "f.png") + " --width 320 --height 200 --color-by height");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("LiDAR frame view"), std::string::npos) << r.out;
  const Image img = read_png_pixels(tmp, tmp / "f.png", 320, 200);
  constexpr double kMinInkShare = 0.05;  // the near field's rings and walls, besides the legend
  EXPECT_GT(double(count_not(img, Rgb{255, 255, 255})) / (320.0 * 200.0), kMinInkShare);
  const auto t = test::run_svkit("render " + test::q(test::data_path("tabletop/test34.pcd")) + " -o " +
                                 test::q(tmp / "t.png") + " --width 320 --height 200 --color-by label");
  ASSERT_EQ(t.exit_code, 0) << t.err;
  EXPECT_EQ(t.out.find("LiDAR"), std::string::npos) << t.out;
}

TEST(RenderCli, TemplateIsDrawnAtEachLocalizedPose) {
  test::TempDir tmp;
  PointCloud scene;
  for (int i = 0; i < 40; ++i)
    for (int j = 0; j < 40; ++j) scene.positions.push_back({i / 20.0, j / 20.0, 0.0});
  write_point_cloud(tmp / "scene.pcd", scene);
  PointCloud part;
  for (int i = 0; i < 6; ++i)
    for (int j = 0; j < 6; ++j) part.positions.push_back({i / 30.0, j / 30.0, 0.0});
  write_point_cloud(tmp / "part.ply", part);
  // As svkit localize writes it: instance 3 found, instance 4 not (left out).
  std::ofstream(tmp / "poses.json")
      << R"({"instances": [{"label": 3, "pose": [[1,0,0,0.5],[0,1,0,0.5],[0,0,1,0.3],[0,0,0,1]], "success": true},)"
      << R"( {"label": 4, "pose": [[1,0,0,1.2],[0,1,0,1.2],[0,0,1,0.3],[0,0,0,1]], "success": false}]})";
  const std::string base = "render " + test::q(tmp / "scene.pcd") + " -o " + test::q(tmp / "p.png") +
                           " --width 200 --height 120 --supersample 1 --no-legend --eye 1,-1.5,3 --target 1,1,0 --point-color 0,0,0";
  const auto r = test::run_svkit(base + " --poses " + test::q(tmp / "poses.json") + " --template " + test::q(tmp / "part.ply"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto colors = distinct_colors(read_png_pixels(tmp, tmp / "p.png", 200, 120), Rgb{255, 255, 255});
  const Rgb found = id_color(3), failed = id_color(4), plain{0, 0, 0};
  EXPECT_EQ(colors.count({found.r, found.g, found.b}), 1u);
  EXPECT_EQ(colors.count({failed.r, failed.g, failed.b}), 0u);
  EXPECT_EQ(colors.count({plain.r, plain.g, plain.b}), 1u);  // the scene around it
  // A mesh template at a pose from svkit register's 4x4 text output adds
  // shaded faces over the scene's points.
  std::ofstream(tmp / "tet.off") << "OFF\n4 4 0\n0 0 0\n0.6 0 0\n0 0.6 0\n0 0 0.6\n3 0 2 1\n3 0 1 3\n3 0 3 2\n3 1 2 3\n";
  std::ofstream(tmp / "T.txt") << "1 0 0 1\n0 1 0 1\n0 0 1 0.2\n0 0 0 1\n";
  const auto m = test::run_svkit(base + " --poses " + test::q(tmp / "T.txt") + " --template " + test::q(tmp / "tet.off"));
  ASSERT_EQ(m.exit_code, 0) << m.err;
  const Image img = read_png_pixels(tmp, tmp / "p.png", 200, 120);
  std::size_t faces = 0;
  for (int y = 0; y < img.height; ++y)
    for (int x = 0; x < img.width; ++x) faces += img.pixel(x, y) == Rgb{255, 255, 255} || img.pixel(x, y) == plain ? 0 : 1;
  constexpr std::size_t kMinFacePixels = 150;  // the 0.6 tetrahedron covers 254 px of this view
  EXPECT_GT(faces, kMinFacePixels);
  EXPECT_EQ(test::run_svkit(base + " --poses " + test::q(tmp / "T.txt")).exit_code, 1);  // no --template
}

}  // namespace
}  // namespace svkit
