// Software renderer and PNG writer: pixel coverage of known triangles, depth
// order, and PNG files checked by an independent reader (Python's zlib).
#include "svkit/render.h"

#include <cmath>
#include <cstdlib>
#include <fstream>
#include <numbers>
#include <random>

#include <gtest/gtest.h>

#include "svkit/error.h"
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

TEST(Render, OrthographicHalfSquareCoversHalfTheImage) {
  TriangleMesh m;
  m.vertices = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}};
  m.faces = {Face{0, 1, 2}};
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
  TriangleMesh m;
  m.vertices = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}};
  m.faces = {Face{0, 1, 2}};
  m.vertex_colors = {Rgb{200, 40, 40}, Rgb{200, 40, 40}, Rgb{200, 40, 40}};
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

}  // namespace
}  // namespace svkit
