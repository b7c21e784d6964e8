// End-to-end tests of the svkit program (info, convert, filter, normals): the
// real binary runs on the files in data/, and what it writes is checked by
// reading it back -- with svkit's reader for attribute round trips, and with a
// small independent PCD header/ASCII parser below where that is enough.
//
// The expected counts and bounding boxes of data/ were computed once by an
// independent decoder (plain Python with its own LZF decompressor), not by
// svkit.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "svkit/io.h"
#include "svkit/point_cloud.h"
#include "svkit/voxel_grid.h"
#include "test_support.h"

namespace fs = std::filesystem;
using svkit::test::data_path;
using svkit::test::TempDir;

namespace {

// Runs the program; in a sanitizer build a report on stderr fails the test
// even when the exit code happens to be the expected one (ASan exits with 1).
svkit::test::CommandResult run_svkit(const std::string& args) {
  auto r = svkit::test::run_svkit(args);
  EXPECT_EQ(r.err.find("Sanitizer"), std::string::npos) << "svkit " << args << "\n" << r.err;
  EXPECT_EQ(r.err.find("runtime error:"), std::string::npos) << "svkit " << args << "\n" << r.err;
  return r;
}

// Float32 coordinates printed and parsed back: relative error of one float ulp
// plus the 1e-4 absolute slack of the reference values' printout.
constexpr double kBoxTolerance = 1e-4;

using svkit::test::q;

nlohmann::json info_json(const fs::path& file, const std::string& extra = "") {
  const auto r = run_svkit("info " + q(file) + " --json " + extra);
  EXPECT_EQ(r.exit_code, 0) << r.err;
  return nlohmann::json::parse(r.out);
}

struct Expected {
  std::string path;
  std::string encoding;
  std::size_t stored;
  std::size_t finite;
  std::uint32_t width, height;  // 0 x 0 = unorganised
  std::vector<std::string> fields;
};

// Every point file of data/, with counts from the independent decoder.
const std::vector<Expected>& expected_data() {
  static const std::vector<Expected> table = {
      {"lidar/251370668.pcd", "binary", 69088, 69088, 0, 0, {"x", "y", "z", "intensity"}},
      {"lidar/251371071.pcd", "binary", 69792, 69792, 0, 0, {"x", "y", "z", "intensity"}},
      {"registration/bun0.pcd", "ascii", 397, 397, 0, 0, {"x", "y", "z", "normal_x", "normal_y", "normal_z", "curvature"}},
      {"registration/chef.pcd", "binary_compressed", 5092, 5092, 0, 0, {"x", "y", "z", "normal_x", "normal_y", "normal_z"}},
      {"registration/rs1.pcd", "binary_compressed", 289541, 289541, 0, 0, {"x", "y", "z"}},
      {"tabletop/milk_cartoon_all_small_clorox.pcd", "binary_compressed", 307200, 241407, 640, 480, {"x", "y", "z", "rgba"}},
      {"tabletop/test16.pcd", "binary_compressed", 307200, 187775, 640, 480, {"label", "x", "y", "z", "rgba"}},
      {"tabletop/test34.pcd", "binary_compressed", 307200, 173386, 640, 480, {"label", "x", "y", "z", "rgba"}},
      {"tabletop/test57.pcd", "binary_compressed", 307200, 171483, 640, 480, {"label", "x", "y", "z", "rgba"}},
  };
  return table;
}

bool is_point_file(const fs::path& p) {
  static const std::set<std::string> exts = {".pcd", ".ply", ".xyz", ".off", ".obj", ".bin", ".pts", ".asc"};
  return exts.count(p.extension().string()) > 0;
}

// The header of a PCD file, parsed without svkit: KEY -> rest of the line.
std::map<std::string, std::string> pcd_header(const fs::path& file) {
  std::ifstream in(file, std::ios::binary);
  std::map<std::string, std::string> h;
  std::string line;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    const auto sp = line.find(' ');
    const std::string key = line.substr(0, sp);
    h[key] = sp == std::string::npos ? "" : line.substr(sp + 1);
    if (key == "DATA") break;
  }
  return h;
}

// The data rows of an ASCII PCD file, parsed without svkit.
std::vector<std::vector<double>> pcd_ascii_rows(const fs::path& file) {
  std::ifstream in(file);
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind("DATA", 0) == 0) break;
  }
  std::vector<std::vector<double>> rows;
  while (std::getline(in, line)) {
    if (line.empty()) continue;
    std::istringstream ss(line);
    std::vector<double> row;
    std::string tok;
    while (ss >> tok) row.push_back(tok == "nan" || tok == "NaN" ? NAN : std::stod(tok));
    rows.push_back(row);
  }
  return rows;
}

void write_text(const fs::path& p, const std::string& text) {
  std::ofstream out(p, std::ios::binary);
  out << text;
}

// A closed tetrahedron: 4 vertices, 4 faces, outward orientation.
const char* kTetraOff =
    "OFF\n4 4 0\n0 0 0\n1 0 0\n0 1 0\n0 0 1\n3 0 2 1\n3 0 1 3\n3 0 3 2\n3 1 2 3\n";

// A file whose header promises more than it holds.
fs::path make_truncated_pcd(const TempDir& tmp) {
  const std::string full = svkit::test::read_file(data_path("lidar/251370668.pcd"));
  const fs::path bad = tmp / "truncated.pcd";
  write_text(bad, full.substr(0, 5000));
  return bad;
}

std::size_t files_in(const fs::path& dir) {
  return static_cast<std::size_t>(std::distance(fs::directory_iterator(dir), fs::directory_iterator{}));
}

}  // namespace

// ---------------------------------------------------------------- info

TEST(CliInfo, CountsMatchIndependentDecoderForEveryDataFile) {
  std::set<std::string> found;
  for (const auto& e : fs::recursive_directory_iterator(data_path(""))) {
    if (e.is_regular_file() && is_point_file(e.path()))
      found.insert(fs::relative(e.path(), data_path("")).generic_string());
  }
  // The two sample files the README's examples use must be shipped.
  ASSERT_TRUE(found.count("tabletop/test34.pcd"));
  ASSERT_TRUE(found.count("lidar/251370668.pcd"));
  std::set<std::string> known;
  for (const auto& x : expected_data()) {
    known.insert(x.path);
    if (!found.count(x.path)) continue;  // not shipped in this checkout
    SCOPED_TRACE(x.path);
    const auto j = info_json(data_path(x.path));
    EXPECT_EQ(j["format"], "pcd");
    EXPECT_EQ(j["encoding"], x.encoding);
    EXPECT_EQ(j["fields"].get<std::vector<std::string>>(), x.fields);
    EXPECT_EQ(j["stored_points"].get<std::size_t>(), x.stored);
    EXPECT_EQ(j["finite_points"].get<std::size_t>(), x.finite);
    EXPECT_EQ(j["organised"].get<bool>(), x.width > 0);
    EXPECT_EQ(j["width"].get<std::uint32_t>(), x.width);
    EXPECT_EQ(j["height"].get<std::uint32_t>(), x.height);
    EXPECT_GT(j["median_spacing"].get<double>(), 0.0);
    EXPECT_FALSE(j["bounding_box"].is_null());
  }
  for (const auto& f : found) EXPECT_TRUE(known.count(f)) << f << " is in data/ but has no expected counts here";
}

TEST(CliInfo, LidarBoundingBoxAndSpacingArePlausible) {
  const auto j = info_json(data_path("lidar/251370668.pcd"));
  const std::vector<double> lo = {-23.337478637695312, -74.68161010742188, -2.957335948944092};
  const std::vector<double> hi = {19.024696350097656, 8.919509887695312, 10.79593563079834};
  for (int a = 0; a < 3; ++a) {
    EXPECT_NEAR(j["bounding_box"]["min"][a].get<double>(), lo[a], kBoxTolerance);
    EXPECT_NEAR(j["bounding_box"]["max"][a].get<double>(), hi[a], kBoxTolerance);
  }
  // HDL-32E rings: neighbouring returns are centimetres to decimetres apart.
  const double spacing = j["median_spacing"].get<double>();
  EXPECT_GT(spacing, 0.001);
  EXPECT_LT(spacing, 0.5);
  EXPECT_EQ(j["attributes"], "intensity");
}

TEST(CliInfo, TextOutputShowsOrganisedSizeAndBothCounts) {
  const auto r = run_svkit("info " + q(data_path("tabletop/test34.pcd")));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("640 x 480"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("307200"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("173386"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("binary_compressed"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("median spacing"), std::string::npos) << r.out;
}

TEST(CliInfo, MeshFileReportsFaces) {
  TempDir tmp;
  write_text(tmp / "tetra.off", kTetraOff);
  const auto j = info_json(tmp / "tetra.off");
  EXPECT_EQ(j["format"], "off");
  EXPECT_EQ(j["stored_points"].get<std::size_t>(), 4u);
  EXPECT_EQ(j["finite_points"].get<std::size_t>(), 4u);
  EXPECT_EQ(j["faces"].get<std::size_t>(), 4u);
}

TEST(CliInfo, InputFormatOverridesTheExtension) {
  TempDir tmp;
  fs::copy_file(data_path("registration/bun0.pcd"), tmp / "bunny.dat");
  const auto j = info_json(tmp / "bunny.dat", "--input-format pcd");
  EXPECT_EQ(j["finite_points"].get<std::size_t>(), 397u);
  // Without it the extension is unknown: a usage error.
  EXPECT_EQ(run_svkit("info " + q(tmp / "bunny.dat")).exit_code, 1);
}

// ---------------------------------------------------------------- convert

TEST(CliConvert, LidarRoundTripThroughPlyAndAsciiPcdIsExact) {
  TempDir tmp;
  const auto src = data_path("lidar/251370668.pcd");
  ASSERT_EQ(run_svkit("convert -q " + q(src) + " " + q(tmp / "a.ply")).exit_code, 0);
  auto r = run_svkit("convert " + q(tmp / "a.ply") + " " + q(tmp / "b.pcd") + " --encoding ascii");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  ASSERT_EQ(run_svkit("convert -q " + q(tmp / "b.pcd") + " " + q(tmp / "c.pcd") + " --encoding compressed").exit_code,
            0);

  const svkit::PointCloud original = svkit::read_point_cloud(src);
  for (const char* name : {"a.ply", "b.pcd", "c.pcd"}) {
    SCOPED_TRACE(name);
    const svkit::PointCloud back = svkit::read_point_cloud(tmp / name);
    ASSERT_EQ(back.size(), original.size());
    ASSERT_EQ(back.intensity.size(), original.size());
    for (std::size_t i = 0; i < original.size(); ++i) {
      ASSERT_EQ(back.positions[i], original.positions[i]) << i;
      ASSERT_EQ(back.intensity[i], original.intensity[i]) << i;
    }
  }
  // The ASCII file, parsed without svkit, holds the same numbers.
  const auto h = pcd_header(tmp / "b.pcd");
  EXPECT_EQ(h.at("DATA"), "ascii");
  EXPECT_EQ(h.at("POINTS"), "69088");
  const auto rows = pcd_ascii_rows(tmp / "b.pcd");
  ASSERT_EQ(rows.size(), original.size());
  for (std::size_t i = 0; i < rows.size(); i += 997) {
    ASSERT_GE(rows[i].size(), 3u);
    for (int a = 0; a < 3; ++a) EXPECT_EQ(static_cast<float>(rows[i][a]), static_cast<float>(original.positions[i][a]));
  }
  EXPECT_EQ(pcd_header(tmp / "c.pcd").at("DATA"), "binary_compressed");
}

TEST(CliConvert, OrganisedTabletopKeepsLayoutLabelsAndColours) {
  TempDir tmp;
  const auto src = data_path("tabletop/test34.pcd");
  ASSERT_EQ(run_svkit("convert -q " + q(src) + " " + q(tmp / "o.pcd") + " --encoding compressed").exit_code, 0);
  const auto j = info_json(tmp / "o.pcd");
  EXPECT_EQ(j["stored_points"].get<std::size_t>(), 307200u);
  EXPECT_EQ(j["finite_points"].get<std::size_t>(), 173386u);
  EXPECT_EQ(j["width"].get<std::uint32_t>(), 640u);
  EXPECT_EQ(j["height"].get<std::uint32_t>(), 480u);
  const auto h = pcd_header(tmp / "o.pcd");
  EXPECT_EQ(h.at("WIDTH"), "640");
  EXPECT_EQ(h.at("HEIGHT"), "480");

  const svkit::PointCloud a = svkit::read_point_cloud(src);
  const svkit::PointCloud b = svkit::read_point_cloud(tmp / "o.pcd");
  ASSERT_EQ(a.size(), b.size());
  EXPECT_EQ(a.positions, b.positions);
  EXPECT_EQ(a.labels, b.labels);
  EXPECT_EQ(a.colors, b.colors);
  EXPECT_EQ(a.file_index, b.file_index);

  // To PLY: the finite points only, attributes kept.
  ASSERT_EQ(run_svkit("convert -q " + q(src) + " " + q(tmp / "o.ply")).exit_code, 0);
  const svkit::PointCloud c = svkit::read_point_cloud(tmp / "o.ply");
  ASSERT_EQ(c.size(), 173386u);
  EXPECT_EQ(a.positions, c.positions);
  EXPECT_EQ(a.labels, c.labels);
  EXPECT_EQ(a.colors, c.colors);
}

TEST(CliConvert, MeshKeepsItsFacesAcrossFormats) {
  TempDir tmp;
  write_text(tmp / "tetra.off", kTetraOff);
  ASSERT_EQ(run_svkit("convert -q " + q(tmp / "tetra.off") + " " + q(tmp / "tetra.ply")).exit_code, 0);
  ASSERT_EQ(run_svkit("convert -q " + q(tmp / "tetra.ply") + " " + q(tmp / "tetra.obj")).exit_code, 0);
  const svkit::TriangleMesh m = svkit::read_mesh(tmp / "tetra.obj");
  EXPECT_EQ(m.num_vertices(), 4u);
  ASSERT_EQ(m.num_faces(), 4u);
  // Same faces, same orientation (up to the rotation of each corner triple).
  auto canonical = [](std::array<std::uint32_t, 3> f) {
    std::rotate(f.begin(), std::min_element(f.begin(), f.end()), f.end());
    return f;
  };
  std::set<std::array<std::uint32_t, 3>> faces;
  for (const auto& f : m.faces) faces.insert(canonical(f));
  EXPECT_TRUE(faces.count({0, 2, 1}));
  EXPECT_TRUE(faces.count({0, 1, 3}));
  EXPECT_TRUE(faces.count({0, 3, 2}));
  EXPECT_TRUE(faces.count({1, 2, 3}));
  EXPECT_EQ(info_json(tmp / "tetra.ply")["faces"].get<std::size_t>(), 4u);
}

TEST(CliConvert, OutputFormatOptionOverridesTheExtension) {
  TempDir tmp;
  ASSERT_EQ(run_svkit("convert -q " + q(data_path("registration/bun0.pcd")) + " " + q(tmp / "out.dat") +
                      " --output-format ply")
                .exit_code,
            0);
  EXPECT_EQ(svkit::test::read_file(tmp / "out.dat").substr(0, 4), "ply\n");
  EXPECT_EQ(info_json(tmp / "out.dat", "--input-format ply")["finite_points"].get<std::size_t>(), 397u);
}

// ---------------------------------------------------------------- filter

TEST(CliFilter, VoxelOutputHasOnePointPerOccupiedVoxel) {
  TempDir tmp;
  const auto src = data_path("lidar/251370668.pcd");
  const auto r = run_svkit("filter " + q(src) + " -o " + q(tmp / "v.pcd") + " --voxel 0.5 --report " +
                           q(tmp / "r.json"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const svkit::PointCloud cloud = svkit::read_point_cloud(src);
  svkit::VoxelGridParams vp;
  vp.voxel_size = 0.5;
  const std::size_t voxels = svkit::voxel_grid(cloud.positions, vp).size();
  ASSERT_GT(voxels, 100u);
  ASSERT_LT(voxels, cloud.size());
  EXPECT_EQ(info_json(tmp / "v.pcd")["finite_points"].get<std::size_t>(), voxels);
  EXPECT_EQ(pcd_header(tmp / "v.pcd").at("POINTS"), std::to_string(voxels));

  const auto report = nlohmann::json::parse(svkit::test::read_file(tmp / "r.json"));
  ASSERT_EQ(report["steps"].size(), 1u);
  EXPECT_EQ(report["steps"][0]["step"], "voxel_grid");
  EXPECT_EQ(report["steps"][0]["kept"].get<std::size_t>(), voxels);
  EXPECT_EQ(report["steps"][0]["removed"].get<std::size_t>(), cloud.size() - voxels);
  EXPECT_EQ(report["input_points"].get<std::size_t>(), cloud.size());
  EXPECT_EQ(report["output_points"].get<std::size_t>(), voxels);
}

TEST(CliFilter, StepsRunInTheDocumentedOrderWhateverTheCommandLineOrder) {
  TempDir tmp;
  const auto src = data_path("tabletop/test34.pcd");
  const auto r = run_svkit("filter " + q(src) + " --voxel 0.01 --radius-outliers 0.02,3 --sor 6,1.0 --remove-plane 0.01 -o " +
                           q(tmp / "f.pcd") + " --report " + q(tmp / "r.json") + " --threads 2");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto report = nlohmann::json::parse(svkit::test::read_file(tmp / "r.json"));
  const std::vector<std::string> order = {"remove_plane", "statistical_outliers", "radius_outliers", "voxel_grid"};
  ASSERT_EQ(report["steps"].size(), order.size());
  std::size_t points = 173386;
  EXPECT_EQ(report["input_points"].get<std::size_t>(), points);
  for (std::size_t s = 0; s < order.size(); ++s) {
    const auto& step = report["steps"][s];
    SCOPED_TRACE(order[s]);
    EXPECT_EQ(step["step"], order[s]);
    EXPECT_EQ(step["input_points"].get<std::size_t>(), points);
    EXPECT_EQ(step["kept"].get<std::size_t>() + step["removed"].get<std::size_t>(), points);
    points = step["kept"].get<std::size_t>();
  }
  // The table of the tabletop scene is the largest plane: a large share goes.
  EXPECT_TRUE(report["steps"][0]["plane_found"].get<bool>());
  EXPECT_GT(report["steps"][0]["removed"].get<std::size_t>(), 173386u / 5);
  EXPECT_EQ(report["output_points"].get<std::size_t>(), points);
  EXPECT_EQ(info_json(tmp / "f.pcd")["finite_points"].get<std::size_t>(), points);
}

TEST(CliFilter, OutlierRemovalKeepsTheOrganisedLayout) {
  TempDir tmp;
  const auto r = run_svkit("filter -q " + q(data_path("tabletop/test34.pcd")) + " -o " + q(tmp / "s.pcd") +
                           " --sor 6,1.0 --report " + q(tmp / "r.json"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_TRUE(r.out.empty()) << "--quiet printed: " << r.out;
  const auto report = nlohmann::json::parse(svkit::test::read_file(tmp / "r.json"));
  const std::size_t kept = report["steps"][0]["kept"].get<std::size_t>();
  EXPECT_LT(kept, 173386u);
  EXPECT_GT(kept, 173386u / 2);
  const auto j = info_json(tmp / "s.pcd");
  EXPECT_EQ(j["width"].get<std::uint32_t>(), 640u);
  EXPECT_EQ(j["height"].get<std::uint32_t>(), 480u);
  EXPECT_EQ(j["stored_points"].get<std::size_t>(), 307200u);
  EXPECT_EQ(j["finite_points"].get<std::size_t>(), kept);
}

TEST(CliFilter, SameOutputForOneAndTwoThreads) {
  TempDir tmp;
  const std::string args = " --sor 8,2.0 --radius-outliers 0.1,2 --voxel 0.2 -q -o ";
  const auto src = q(data_path("lidar/251371071.pcd"));
  ASSERT_EQ(run_svkit("filter " + src + args + q(tmp / "t1.pcd") + " --threads 1").exit_code, 0);
  ASSERT_EQ(run_svkit("filter " + src + args + q(tmp / "t2.pcd") + " --threads 2").exit_code, 0);
  EXPECT_EQ(svkit::test::read_file(tmp / "t1.pcd"), svkit::test::read_file(tmp / "t2.pcd"));
}

// ---------------------------------------------------------------- normals

TEST(CliNormals, UnitNormalsFacingTheViewpointOnePerPoint) {
  TempDir tmp;
  const auto src = data_path("lidar/251370668.pcd");
  const auto r = run_svkit("normals " + q(src) + " -o " + q(tmp / "n.pcd") + " --k 12 --viewpoint 0,0,0");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const svkit::PointCloud in = svkit::read_point_cloud(src);
  const svkit::PointCloud out = svkit::read_point_cloud(tmp / "n.pcd");
  ASSERT_EQ(out.size(), in.size());
  ASSERT_EQ(out.normals.size(), in.size());
  EXPECT_EQ(out.intensity, in.intensity);  // other attributes kept
  constexpr double kUnitTolerance = 1e-5;  // float32 normals
  for (std::size_t i = 0; i < out.size(); ++i) {
    const Eigen::Vector3d n = out.normals[i].cast<double>();
    ASSERT_NEAR(n.norm(), 1.0, kUnitTolerance) << i;
    ASSERT_GE(n.dot(-out.positions[i]), -1e-9) << i;
  }
  const auto h = pcd_header(tmp / "n.pcd");
  EXPECT_NE(h.at("FIELDS").find("normal_x"), std::string::npos) << h.at("FIELDS");
}

TEST(CliNormals, ViewpointFlipsTheOrientation) {
  TempDir tmp;
  const auto src = data_path("registration/bun0.pcd");
  ASSERT_EQ(run_svkit("normals -q " + q(src) + " -o " + q(tmp / "a.ply") + " --viewpoint 0,0,10").exit_code, 0);
  ASSERT_EQ(run_svkit("normals -q " + q(src) + " -o " + q(tmp / "b.ply") + " --viewpoint 0,0,-10").exit_code, 0);
  const svkit::PointCloud a = svkit::read_point_cloud(tmp / "a.ply");
  const svkit::PointCloud b = svkit::read_point_cloud(tmp / "b.ply");
  ASSERT_EQ(a.normals.size(), 397u);
  ASSERT_EQ(b.normals.size(), 397u);
  const Eigen::Vector3d up(0, 0, 10), down(0, 0, -10);
  for (std::size_t i = 0; i < a.size(); ++i) {
    EXPECT_GE(a.normals[i].cast<double>().dot(up - a.positions[i]), -1e-9) << i;
    EXPECT_GE(b.normals[i].cast<double>().dot(down - b.positions[i]), -1e-9) << i;
  }
}

TEST(CliNormals, ViewpointDefaultsToTheSensorOriginOfTheFile) {
  // bun0 with its PCD VIEWPOINT set above / below it: without --viewpoint the
  // normals face that sensor origin (and the output keeps it); --viewpoint wins.
  TempDir tmp;
  svkit::PointCloud cloud = svkit::read_point_cloud(data_path("registration/bun0.pcd"));
  cloud.sensor_origin = Eigen::Vector3d(0, 0, 10);
  svkit::write_point_cloud(tmp / "up.pcd", cloud);
  cloud.sensor_origin = Eigen::Vector3d(0, 0, -10);
  svkit::write_point_cloud(tmp / "down.pcd", cloud);
  ASSERT_EQ(run_svkit("normals -q " + q(tmp / "up.pcd") + " -o " + q(tmp / "a.pcd")).exit_code, 0);
  ASSERT_EQ(run_svkit("normals -q " + q(tmp / "down.pcd") + " -o " + q(tmp / "b.pcd")).exit_code, 0);
  ASSERT_EQ(run_svkit("normals -q " + q(tmp / "up.pcd") + " -o " + q(tmp / "c.pcd") + " --viewpoint 0,0,-10").exit_code,
            0);
  const svkit::PointCloud a = svkit::read_point_cloud(tmp / "a.pcd");
  const svkit::PointCloud b = svkit::read_point_cloud(tmp / "b.pcd");
  const svkit::PointCloud c = svkit::read_point_cloud(tmp / "c.pcd");
  ASSERT_EQ(a.sensor_origin, std::optional<Eigen::Vector3d>(Eigen::Vector3d(0, 0, 10)));
  ASSERT_EQ(a.normals.size(), 397u);
  const Eigen::Vector3d up(0, 0, 10), down(0, 0, -10);
  std::size_t flipped = 0;
  for (std::size_t i = 0; i < a.size(); ++i) {
    EXPECT_GE(a.normals[i].cast<double>().dot(up - a.positions[i]), -1e-9) << i;
    EXPECT_GE(b.normals[i].cast<double>().dot(down - b.positions[i]), -1e-9) << i;
    EXPECT_EQ(c.normals[i], b.normals[i]) << i;
    flipped += a.normals[i].dot(b.normals[i]) < 0.0f ? 1 : 0;
  }
  EXPECT_GT(flipped, 300u);  // the two defaults really differ
}

TEST(CliNormals, JetMethodAndThreadCountsGiveUnitNormals) {
  TempDir tmp;
  const auto src = q(data_path("registration/chef.pcd"));
  ASSERT_EQ(run_svkit("normals -q " + src + " -o " + q(tmp / "j1.pcd") + " --method jet --k 16 --threads 1").exit_code, 0);
  ASSERT_EQ(run_svkit("normals -q " + src + " -o " + q(tmp / "j2.pcd") + " --method jet --k 16 --threads 2").exit_code, 0);
  EXPECT_EQ(svkit::test::read_file(tmp / "j1.pcd"), svkit::test::read_file(tmp / "j2.pcd"));
  const svkit::PointCloud c = svkit::read_point_cloud(tmp / "j1.pcd");
  ASSERT_EQ(c.normals.size(), 5092u);
  for (const auto& n : c.normals) ASSERT_NEAR(n.norm(), 1.0f, 1e-5f);
}

// ---------------------------------------------------------------- exit codes

TEST(CliExitCodes, UsageErrorsAreOne) {
  TempDir tmp;
  const auto lidar = q(data_path("lidar/251370668.pcd"));
  const auto out = " -o " + q(tmp / "out.pcd");
  const std::vector<std::string> usage = {
      "",                                              // no command
      "frobnicate",                                    // unknown command
      "info " + lidar + " --no-such-option",           // unknown option
      "info",                                          // missing positional
      "filter " + lidar + out + " --voxel 0",          // zero voxel
      "filter " + lidar + out + " --voxel=-0.1",       // negative voxel
      "filter " + lidar + out + " --voxel abc",        // not a number
      "filter " + lidar + out,                         // no step
      "filter " + lidar + out + " --sor 6",            // malformed pair
      "filter " + lidar + out + " --sor 0,1",          // k < 1
      "filter " + lidar + out + " --radius-outliers=-1,2",
      "filter " + lidar + out + " --remove-plane 0",
      "normals " + lidar + out + " --k 2",             // k < 3
      "normals " + lidar + out + " --radius=-1",       // negative radius
      "normals " + lidar + out + " --viewpoint 1,2",   // two components
      "normals " + lidar + out + " --viewpoint a,b,c", // not numbers
      "normals " + lidar + out + " --viewpoint 1,2,3,4",
      "normals " + lidar + out + " --viewpoint 1,nan,3",
      "normals " + lidar + out + " --method svd",
      "normals " + lidar + out + " --threads=-1",
      "normals " + lidar + " -o " + q(tmp / "out.bin"),  // KITTI .bin cannot hold normals
      "convert " + lidar + " " + q(tmp / "out.pcd") + " --encoding zip",
      "convert " + lidar + " " + q(tmp / "out.unknown"),
      "info " + lidar + " --input-format nope",
  };
  for (const auto& args : usage) {
    const auto r = run_svkit(args);
    EXPECT_EQ(r.exit_code, 1) << "svkit " << args << "\n" << r.err;
    EXPECT_FALSE(r.err.empty()) << "svkit " << args << ": no message";
  }
  EXPECT_FALSE(fs::exists(tmp / "out.pcd"));
}

TEST(CliExitCodes, ParameterErrorsWinOverAMissingInput) {
  TempDir tmp;
  const auto missing = q(tmp / "missing.pcd");
  EXPECT_EQ(run_svkit("filter " + missing + " -o " + q(tmp / "o.pcd") + " --voxel 0").exit_code, 1);
  EXPECT_EQ(run_svkit("normals " + missing + " -o " + q(tmp / "o.pcd") + " --k 1").exit_code, 1);
}

TEST(CliExitCodes, InputErrorsAreTwo) {
  TempDir tmp;
  const auto missing = q(tmp / "missing.pcd");
  const auto bad = q(make_truncated_pcd(tmp));
  const auto out = q(tmp / "o.pcd");
  for (const auto& args : {"info " + missing, "convert " + missing + " " + out,
                           "filter " + missing + " -o " + out + " --voxel 0.1",
                           "normals " + missing + " -o " + out, "info " + bad, "convert " + bad + " " + out,
                           "filter " + bad + " -o " + out + " --voxel 0.1", "normals " + bad + " -o " + out}) {
    const auto r = run_svkit(args);
    EXPECT_EQ(r.exit_code, 2) << "svkit " << args << "\n" << r.err;
    EXPECT_NE(r.err.find("error"), std::string::npos) << r.err;
  }
  // An output folder that does not exist.
  const auto r = run_svkit("convert " + q(data_path("registration/bun0.pcd")) + " " + q(tmp / "no" / "dir" / "o.pcd"));
  EXPECT_EQ(r.exit_code, 2) << r.err;
}

TEST(CliExitCodes, FailedRunLeavesTheExistingOutputIntact) {
  TempDir tmp;
  const std::string previous = "previous good content\n";
  const fs::path out = tmp / "out.pcd";
  write_text(out, previous);
  const auto bad = make_truncated_pcd(tmp);
  const std::size_t files_before = files_in(tmp.path());

  EXPECT_EQ(run_svkit("convert " + q(bad) + " " + q(out)).exit_code, 2);
  EXPECT_EQ(run_svkit("filter " + q(bad) + " -o " + q(out) + " --voxel 0.1 --report " + q(tmp / "r.json")).exit_code,
            2);
  EXPECT_EQ(run_svkit("normals " + q(bad) + " -o " + q(out)).exit_code, 2);
  EXPECT_EQ(run_svkit("normals " + q(data_path("registration/bun0.pcd")) + " -o " + q(out) + " --k 2").exit_code, 1);
  EXPECT_EQ(svkit::test::read_file(out), previous);
  // No temporary file and no report left behind.
  EXPECT_EQ(files_in(tmp.path()), files_before);
}

// The outputs of a run are committed together: a report that cannot be
// written costs the run its cloud too, and the old cloud stays.
TEST(CliExitCodes, AFailingReportLeavesNoFilteredCloud) {
  TempDir tmp;
  svkit::test::expect_failed_run_changes_nothing(
      tmp.path(),
      "filter -q " + q(data_path("registration/bun0.pcd")) + " -o " + q(tmp / "out.pcd") + " --voxel 0.01 --report " +
          q(tmp / "nodir" / "r.json"),
      2, {tmp / "out.pcd"});
}

TEST(CliExitCodes, OutputsNamingOneFileOrAFolderWriteNothing) {
  TempDir tmp;
  const std::string in = q(data_path("registration/bun0.pcd"));
  const auto r = svkit::test::expect_failed_run_changes_nothing(
      tmp.path(), "filter -q " + in + " -o " + q(tmp / "x.pcd") + " --voxel 0.01 --report " + q(tmp / "x.pcd"), 1);
  EXPECT_NE(r.err.find("two outputs"), std::string::npos) << r.err;
  fs::create_directories(tmp / "folder.pcd");
  const auto f = svkit::test::expect_failed_run_changes_nothing(tmp.path(), "convert -q " + in + " " + q(tmp / "folder.pcd"), 2);
  EXPECT_NE(f.err.find("is a folder"), std::string::npos) << f.err;
}

TEST(CliExitCodes, OutputReplacedOnlyOnSuccess) {
  TempDir tmp;
  const fs::path out = tmp / "out.pcd";
  write_text(out, "old\n");
  ASSERT_EQ(run_svkit("convert -q " + q(data_path("registration/bun0.pcd")) + " " + q(out)).exit_code, 0);
  EXPECT_EQ(pcd_header(out).at("POINTS"), "397");
  EXPECT_EQ(files_in(tmp.path()), 1u);
}

// ---------------------------------------------------------------- help and terminal output

TEST(CliHelp, TopLevelListsCommandsAndExitCodes) {
  const auto r = run_svkit("--help");
  ASSERT_EQ(r.exit_code, 0);
  for (const char* s : {"info", "convert", "filter", "normals", "Exit codes", "usage error"})
    EXPECT_NE(r.out.find(s), std::string::npos) << s << "\n" << r.out;
}

TEST(CliHelp, VersionIsPrintedAndInTheReports) {
  const auto r = run_svkit("--version");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(r.out.rfind("svkit ", 0), 0u) << r.out;
  const std::string version = r.out.substr(6, r.out.find_last_not_of("\n") - 5);
  EXPECT_FALSE(version.empty());
  TempDir tmp;
  ASSERT_EQ(run_svkit("filter -q " + q(data_path("registration/bun0.pcd")) + " -o " + q(tmp / "f.pcd") +
                      " --voxel 0.01 --report " + q(tmp / "r.json"))
                .exit_code,
            0);
  EXPECT_EQ(nlohmann::json::parse(svkit::test::read_file(tmp / "r.json"))["svkit_version"], version);
}

TEST(CliHelp, AnUnknownCommandIsNamedWithTheCommands) {
  const auto r = run_svkit("foo x.pcd");
  EXPECT_EQ(r.exit_code, 1);
  for (const char* s : {"'foo'", "info", "convert", "mesh", "localize"}) EXPECT_NE(r.err.find(s), std::string::npos) << s << "\n" << r.err;
}

TEST(CliHelp, EveryOptionIsListedWithItsUnitAndDefault) {
  struct Case {
    const char* command;
    std::vector<std::string> must_contain;
  };
  const std::vector<Case> cases = {
      {"info", {"FILE", "--input-format", "--json", "auto"}},
      {"convert", {"IN", "OUT", "--input-format", "--output-format", "--encoding", "binary", "ascii", "compressed",
                   "--quiet"}},
      {"filter", {"IN", "--output", "--voxel", "--sor", "--radius-outliers", "--remove-plane", "--report",
                  "--threads", "--quiet", "--input-format", "input units", "[count]", "fixed order", "Off unless given"}},
      {"normals", {"IN", "--output", "--k", "=16", "--radius", "=0", "input units", "[count]", "--method", "=pca", "jet",
                   "--viewpoint", "0,0,0", "--threads", "--quiet", "--input-format"}},
  };
  for (const auto& c : cases) {
    const auto r = run_svkit(std::string(c.command) + " --help");
    ASSERT_EQ(r.exit_code, 0) << c.command;
    for (const auto& s : c.must_contain) EXPECT_NE(r.out.find(s), std::string::npos) << c.command << ": " << s << "\n" << r.out;
  }
}

TEST(CliOutput, NoProgressBarWhenStderrIsNotATerminal) {
  TempDir tmp;
  const auto r = run_svkit("normals " + q(data_path("registration/bun0.pcd")) + " -o " + q(tmp / "n.pcd"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(r.err.find('\r'), std::string::npos);
  EXPECT_TRUE(r.err.empty()) << r.err;
  EXPECT_NE(r.out.find("397"), std::string::npos) << r.out;  // the summary
  const auto quiet = run_svkit("normals -q " + q(data_path("registration/bun0.pcd")) + " -o " + q(tmp / "m.pcd"));
  EXPECT_TRUE(quiet.out.empty()) << quiet.out;
}
