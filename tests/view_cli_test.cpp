// `svkit view` without a browser: the page's embedded scene (geometry,
// colours, thinning, camera) read back from the written HTML with a base64
// decoder of the test's own, checked against svkit's render colour code and
// the documented thinning rule; the usage and I/O errors. (The page in a real
// browser: tests/view_test.py.)
#include <cmath>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "svkit/io.h"
#include "svkit/render.h"
#include "test_support.h"

namespace svkit {
namespace {

namespace fs = std::filesystem;
using test::q;
using test::run_svkit;

std::vector<std::uint8_t> decode_base64(const std::string& s) {
  std::vector<std::uint8_t> out;
  std::uint32_t acc = 0;
  int bits = 0;
  for (char c : s) {
    int v;
    if (c >= 'A' && c <= 'Z') v = c - 'A';
    else if (c >= 'a' && c <= 'z') v = c - 'a' + 26;
    else if (c >= '0' && c <= '9') v = c - '0' + 52;
    else if (c == '+') v = 62;
    else if (c == '/') v = 63;
    else break;  // '=' padding
    acc = acc << 6 | std::uint32_t(v);
    bits += 6;
    if (bits >= 8) {
      bits -= 8;
      out.push_back(std::uint8_t(acc >> bits & 0xff));
    }
  }
  return out;
}

std::vector<float> floats(const std::string& b64) {
  const auto bytes = decode_base64(b64);
  std::vector<float> f(bytes.size() / 4);
  std::memcpy(f.data(), bytes.data(), 4 * f.size());
  return f;
}

/// The scene object of a page written by svkit view.
nlohmann::json scene_of(const fs::path& page) {
  const std::string html = test::read_file(page);
  const std::string open = "<script type=\"application/json\" id=\"svkit-scene\">";
  const auto a = html.find(open);
  const auto b = html.find("</script>", a);
  EXPECT_NE(a, std::string::npos);
  return nlohmann::json::parse(html.substr(a + open.size(), b - a - open.size()));
}

/// An ASCII PLY cloud of n points on a helix with an int label per point (i / 50 + 1, every 7th 0 = background).
fs::path write_cloud(const test::TempDir& dir, int n) {
  const fs::path p = dir / "cloud.ply";
  std::ofstream out(p);
  out << "ply\nformat ascii 1.0\nelement vertex " << n
      << "\nproperty float x\nproperty float y\nproperty float z\nproperty int label\nend_header\n";
  for (int i = 0; i < n; ++i)
    out << std::cos(0.05 * i) << " " << std::sin(0.05 * i) << " " << 0.01 * i << " " << (i % 7 == 0 ? 0 : i / 50 + 1)
        << "\n";
  return p;
}

#if SVKIT_TEST_VIEWER

TEST(ViewCli, ThinsToTheBudgetEvenlyInFileOrder) {
  test::TempDir dir;
  const int n = 1000, budget = 300;
  const fs::path cloud = write_cloud(dir, n);
  const auto r = run_svkit("view " + q(cloud) + " -o " + q(dir / "p.html") + " --budget " + std::to_string(budget));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const nlohmann::json s = scene_of(dir / "p.html");
  EXPECT_EQ(s["points_total"], n);
  EXPECT_EQ(s["points_shown"], budget);
  const auto& layer = s["layers"][0];
  const std::vector<float> pos = floats(layer["positions"]);
  ASSERT_EQ(pos.size(), 3u * budget);
  const TriangleMesh mesh = read_mesh(cloud);
  const double tol = 1e-5;  // float32 positions relative to the box centre, coordinates below 10
  for (int j = 0; j < budget; ++j) {
    const auto& v = mesh.vertices[static_cast<std::size_t>(j) * n / budget];
    for (int a = 0; a < 3; ++a)
      ASSERT_NEAR(pos[3 * j + a] + s["origin"][a].get<double>(), v[a], tol) << "point " << j << " axis " << a;
  }
}

TEST(ViewCli, ColoursAreThoseOfSvkitRender) {
  test::TempDir dir;
  const int n = 400;
  const fs::path cloud = write_cloud(dir, n);
  const auto r = run_svkit("view " + q(cloud) + " -o " + q(dir / "p.html") + " --color-by instance");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const nlohmann::json s = scene_of(dir / "p.html");
  EXPECT_EQ(s["color_by"], "instance");
  const TriangleMesh mesh = read_mesh(cloud);
  for (const char* by : {"instance", "label", "height"}) {
    ASSERT_TRUE(s["layers"][0]["colorings"].contains(by)) << by;
    ColorParams cp;
    cp.by = parse_color_by(by);
    cp.legend_entries = 256;
    const Coloring want = color_vertices(mesh, cp);
    const auto got = decode_base64(s["layers"][0]["colorings"][by]["colors"]);
    ASSERT_EQ(got.size(), 3u * n) << by;
    for (int i = 0; i < n; ++i)
      ASSERT_TRUE(got[3 * i] == want.colors[i].r && got[3 * i + 1] == want.colors[i].g &&
                  got[3 * i + 2] == want.colors[i].b)
          << by << " point " << i;
    EXPECT_EQ(s["layers"][0]["colorings"][by]["legend"]["title"], want.legend.title) << by;
    EXPECT_EQ(s["layers"][0]["colorings"][by]["legend"]["entries"].size(), want.legend.entries.size()) << by;
  }
  // No normals, no intensity in the file: the page does not offer them.
  EXPECT_FALSE(s["layers"][0]["colorings"].contains("normal"));
  EXPECT_FALSE(s["layers"][0]["colorings"].contains("intensity"));
  // The camera is svkit render's default for these points.
  const RenderCamera cam = default_camera(std::span<const Eigen::Vector3d>(mesh.vertices));
  for (int a = 0; a < 3; ++a) EXPECT_NEAR(s["camera"]["eye_world"][a].get<double>(), cam.eye[a], 1e-9);
}

TEST(ViewCli, TextFromTheCommandLineCannotEndTheScript) {
  test::TempDir dir;
  const fs::path cloud = write_cloud(dir, 20);
  std::ofstream(dir / "r.json") << R"({"note": "</script><script>alert(1)</script>", "figure": 1.5})";
  const auto r = run_svkit("view " + q(cloud) + " -o " + q(dir / "p.html") + " --report " + q(dir / "r.json") +
                           " --title '</title><b>x'");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const std::string html = test::read_file(dir / "p.html");
  EXPECT_EQ(html.find("<b>x"), std::string::npos);
  EXPECT_EQ(html.find("alert(1)</script>"), std::string::npos);
  const nlohmann::json s = scene_of(dir / "p.html");
  EXPECT_EQ(s["report"]["note"], "</script><script>alert(1)</script>");
  EXPECT_EQ(s["title"], "</title><b>x");
}

TEST(ViewCli, BadOptionsAndInputsFailAndWriteNothing) {
  test::TempDir dir;
  const fs::path cloud = write_cloud(dir, 20);
  const std::string page = " -o " + q(dir / "p.html");
  test::expect_failed_run_changes_nothing(dir.path(), "view " + q(cloud) + page + " --budget 0", 1);
  test::expect_failed_run_changes_nothing(dir.path(), "view " + q(cloud) + page + " --color-by colour", 1);
  const auto r = test::expect_failed_run_changes_nothing(dir.path(), "view " + q(cloud) + page + " --color-by supervoxel", 1);
  EXPECT_NE(r.err.find("supervoxel"), std::string::npos) << r.err;
  test::expect_failed_run_changes_nothing(dir.path(), "view " + q(cloud) + page + " --report " + q(dir / "none.json"), 2);
  std::ofstream(dir / "bad.json") << "{not json";
  test::expect_failed_run_changes_nothing(dir.path(), "view " + q(cloud) + page + " --report " + q(dir / "bad.json"), 2);
  // An old page stays as it was when the run fails.
  test::expect_failed_run_changes_nothing(dir.path(), "view " + q(cloud) + page + " --budget 0", 1, {dir / "p.html"});
}

#else

TEST(ViewCli, BuiltWithoutTheViewerSaysSo) {
  test::TempDir dir;
  const fs::path cloud = write_cloud(dir, 20);
  const auto r = test::expect_failed_run_changes_nothing(dir.path(), "view " + q(cloud) + " -o " + q(dir / "p.html"), 3);
  EXPECT_NE(r.err.find("without the viewer"), std::string::npos) << r.err;
}

#endif

}  // namespace
}  // namespace svkit
