// `svkit mesh` end to end on the real frames of data/: written meshes read
// back, report keys, per-point supervoxel file, batch mode, exit codes.
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <optional>
#include <fstream>
#include <sstream>
#include <string>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "svkit/io.h"
#include "svkit/plane.h"
#include "svkit/lidar_mesh.h"
#include "svkit/topology.h"
#include "test_support.h"

namespace svkit {
namespace {

namespace fs = std::filesystem;
using test::run_svkit;

using svkit::test::q;

const fs::path kFrameA = test::data_path("lidar/251370668.pcd");
const fs::path kFrameB = test::data_path("lidar/251371071.pcd");

TEST(MeshCli, OneFrameWritesMeshReportAndSupervoxels) {
  const test::TempDir dir;
  const auto r = run_svkit("mesh " + q(kFrameA) + " -o " + q(dir / "a.ply") + " --report " + q(dir / "r.json") +
                           " --supervoxels " + q(dir / "s.txt") + " --quiet");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const nlohmann::json rep = nlohmann::json::parse(test::read_file(dir / "r.json"));
  for (const char* key : {"points", "voxels", "supervoxels", "sharp_supervoxels", "isolated_supervoxels",
                          "unassigned_voxels", "vertices", "edges", "faces", "boundary_edges", "nonmanifold_edges",
                          "max_edge", "timing_ms", "coverage"})
    EXPECT_TRUE(rep.contains(key)) << key;
  for (const char* key : {"voxel", "normals", "seeds", "clustering", "adjacency", "triangulation", "sharp", "total"})
    EXPECT_TRUE(rep["timing_ms"].contains(key)) << key;
  ASSERT_FALSE(rep["coverage"]["bands"].empty());
  EXPECT_DOUBLE_EQ(rep["coverage"]["bands"][0]["range_min"].get<double>(), 0.0);
  EXPECT_DOUBLE_EQ(rep["coverage"]["bands"][0]["range_max"].get<double>(), 5.0);
  EXPECT_GE(rep["coverage"]["share"].get<double>(), 0.85);
  EXPECT_DOUBLE_EQ(rep["coverage"]["min_range"].get<double>(), 2.5);
  EXPECT_LE(rep["coverage"]["aspect"]["share_above"].get<double>(), 0.2);
  EXPECT_EQ(rep["nonmanifold_edges"].get<int>(), 0);

  // svkit stats --points gives the report's coverage block (one implementation).
  const auto st = run_svkit("stats " + q(dir / "a.ply") + " --points " + q(kFrameA) + " --json");
  ASSERT_EQ(st.exit_code, 0) << st.err;
  const nlohmann::json stats = nlohmann::json::parse(st.out);
  EXPECT_EQ(stats["quality"]["covered"], rep["coverage"]["covered"]);
  EXPECT_EQ(stats["quality"]["points"], rep["coverage"]["points"]);
  EXPECT_EQ(stats["quality"]["aspect"]["above_limit"], rep["coverage"]["aspect"]["above_limit"]);
  EXPECT_EQ(stats["quality"]["bands"].size(), rep["coverage"]["bands"].size());
  const auto st_text = run_svkit("stats " + q(dir / "a.ply") + " --points " + q(kFrameA) + " --tolerance 0.5");
  ASSERT_EQ(st_text.exit_code, 0) << st_text.err;
  EXPECT_NE(st_text.out.find("coverage"), std::string::npos);
  EXPECT_NE(st_text.out.find("aspect ratio"), std::string::npos);
  EXPECT_EQ(run_svkit("stats " + q(dir / "a.ply") + " --points " + q(kFrameA) + " --tolerance -1").exit_code, 1);

  // The mesh as written: what the report says, clean.
  const TriangleMesh mesh = read_mesh(dir / "a.ply");
  EXPECT_EQ(mesh.num_vertices(), rep["vertices"].get<std::size_t>());
  EXPECT_EQ(mesh.num_faces(), rep["faces"].get<std::size_t>());
  EXPECT_TRUE(mesh_topology(mesh).is_clean_manifold());
  ASSERT_EQ(mesh.vertex_colors.size(), mesh.num_vertices());
  bool has_id = false, has_width = false;
  for (const auto& p : mesh.vertex_properties) {
    has_id |= p.name == "supervoxel_id";
    has_width |= p.name == "width";
  }
  EXPECT_TRUE(has_id && has_width);

  // One "id sharp" line per point of the file; no-returns (0,0,0) get -1 0.
  const PointCloud cloud = read_point_cloud(kFrameA);
  std::ifstream in(dir / "s.txt");
  std::string line;
  std::size_t lines = 0, unassigned = 0, sharp = 0;
  while (std::getline(in, line)) {
    std::istringstream ls(line);
    long id = 0;
    int s = 0;
    ASSERT_TRUE(ls >> id >> s) << "line " << lines;
    ASSERT_GE(id, -1);
    ASSERT_LT(id, rep["supervoxels"].get<long>());
    ASSERT_TRUE(s == 0 || s == 1);
    if (id < 0) {
      ++unassigned;
      EXPECT_EQ(s, 0);
    }
    if (lines < cloud.size() && cloud.positions[lines].isZero()) {
      EXPECT_EQ(id, -1);
    }
    sharp += s;
    ++lines;
  }
  EXPECT_EQ(lines, cloud.file_points());
  EXPECT_GT(unassigned, 0u);
  EXPECT_GT(sharp, 0u);
}

TEST(MeshCli, ClassesArePerPointOfTheFileAndOnTheMesh) {
  const test::TempDir dir;
  const auto r = run_svkit("mesh " + q(kFrameA) + " -o " + q(dir / "a.ply") + " --report " + q(dir / "r.json") +
                           " --supervoxels " + q(dir / "s.txt") + " --classes " + q(dir / "c.txt") + " --quiet");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const nlohmann::json rep = nlohmann::json::parse(test::read_file(dir / "r.json"));
  const nlohmann::json& cls = rep["classes"];
  // One line per point of the file: 0 exactly for the points in no supervoxel
  // (the no-returns at 0,0,0 among them), 1 or 2 for the rest.
  std::istringstream classes(test::read_file(dir / "c.txt")), labels(test::read_file(dir / "s.txt"));
  const PointCloud cloud = read_point_cloud(kFrameA);
  std::size_t n = 0, counts[3] = {0, 0, 0};
  int c = 0, id = 0, sharp = 0;
  while (classes >> c) {
    ASSERT_TRUE(labels >> id >> sharp);
    ASSERT_TRUE(c >= 0 && c <= 2) << c;
    EXPECT_EQ(c == 0, id < 0) << "point " << n;
    if (cloud.positions[n].isZero()) {
      EXPECT_EQ(c, 0);
    }
    ++counts[c];
    ++n;
  }
  EXPECT_EQ(n, cloud.size());
  EXPECT_EQ(counts[0], cls["unknown_points"].get<std::size_t>());
  EXPECT_EQ(counts[1], cls["ground_points"].get<std::size_t>());
  EXPECT_EQ(counts[2], cls["obstacle_points"].get<std::size_t>());
  EXPECT_GT(counts[1], cloud.size() / 5) << "the road around the vehicle";
  EXPECT_GT(counts[2], cloud.size() / 5) << "the walls";
  EXPECT_TRUE(rep["timing_ms"].contains("classes"));
  // The road at the vehicle's foot is ground: the points 2.5-6 m from the
  // sensor within 5 cm of the RANSAC plane through them (the frame is tilted
  // by about 6 degrees against the road, so no height threshold will do).
  std::vector<Eigen::Vector3d> foot;
  std::vector<int> foot_class;
  std::istringstream again(test::read_file(dir / "c.txt"));
  for (std::size_t i = 0; i < cloud.size() && again >> c; ++i) {
    const double d = std::hypot(cloud.positions[i].x(), cloud.positions[i].y());
    if (d < 2.5 || d > 6.0) continue;
    foot.push_back(cloud.positions[i]);
    foot_class.push_back(c);
  }
  PlaneParams pp;
  pp.distance_threshold = 0.05;
  const PlaneResult road = fit_plane_ransac(foot, pp);
  ASSERT_TRUE(road.success);
  ASSERT_GT(road.inliers.size(), 5000u);
  EXPECT_GT(std::abs(road.coefficients.z()), 0.98) << "a level plane";
  std::size_t road_ground = 0;
  for (const std::uint32_t i : road.inliers) road_ground += foot_class[i] == 1;
  EXPECT_GT(double(road_ground) / double(road.inliers.size()), 0.99);
  // The mesh: a class property per vertex, grey ground and red obstacles.
  const TriangleMesh mesh = read_mesh(dir / "a.ply");
  const auto prop = std::find_if(mesh.vertex_properties.begin(), mesh.vertex_properties.end(),
                                 [](const VertexProperty& v) { return v.name == "class"; });
  ASSERT_NE(prop, mesh.vertex_properties.end());
  for (std::size_t v = 0; v < mesh.num_vertices(); ++v) {
    ASSERT_TRUE(prop->values[v] == 1.0 || prop->values[v] == 2.0) << v;
    EXPECT_EQ(mesh.vertex_colors[v].r == 255, prop->values[v] == 2.0) << v;
  }
}

TEST(MeshCli, SameBytesForOneAndTwoThreadsAndOtherFormats) {
  const test::TempDir dir;
  ASSERT_EQ(run_svkit("mesh " + q(kFrameB) + " -o " + q(dir / "1.ply") + " --threads 1 --quiet").exit_code, 0);
  ASSERT_EQ(run_svkit("mesh " + q(kFrameB) + " -o " + q(dir / "2.ply") + " --threads 2 --quiet").exit_code, 0);
  EXPECT_EQ(test::read_file(dir / "1.ply"), test::read_file(dir / "2.ply"));
  for (const char* ext : {"off", "obj"}) {
    const fs::path out = dir / (std::string("m.") + ext);
    ASSERT_EQ(run_svkit("mesh " + q(kFrameB) + " -o " + q(out) + " --quiet").exit_code, 0) << ext;
    EXPECT_EQ(read_mesh(out).num_faces(), read_mesh(dir / "1.ply").num_faces()) << ext;
  }
}

TEST(MeshCli, SeveralFramesGoToAFolderWithOneReportObjectEach) {
  const test::TempDir dir;
  const auto r = run_svkit("mesh " + q(kFrameA) + " " + q(kFrameB) + " -o " + q(dir / "out") + " --report " +
                           q(dir / "r.json") + " --supervoxels " + q(dir / "labels") + " --projection xy --quiet");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_TRUE(fs::exists(dir / "out" / "251370668.ply"));
  EXPECT_TRUE(fs::exists(dir / "out" / "251371071.ply"));
  EXPECT_TRUE(fs::exists(dir / "labels" / "251371071.txt"));
  const nlohmann::json rep = nlohmann::json::parse(test::read_file(dir / "r.json"));
  ASSERT_EQ(rep["frames"].size(), 2u);
  EXPECT_EQ(rep["params"]["surface"]["projection"], "xy");
  // Every LidarMeshParams field (the sensor only when --sensor gives it).
  const nlohmann::json fields = nlohmann::json::parse(LidarMeshParams{}.to_json());
  for (const auto& [key, value] : fields.items()) {
    if (key == "sensor") continue;
    EXPECT_TRUE(rep["params"].contains(key)) << key;
  }
  for (const auto& f : rep["frames"]) {
    EXPECT_GT(f["faces"].get<int>(), 0);
    EXPECT_TRUE(f["timing_ms"].contains("total"));
  }
  // A folder as input: the same frames.
  fs::create_directories(dir / "in");
  fs::copy_file(kFrameA, dir / "in" / "a.pcd");
  fs::copy_file(kFrameB, dir / "in" / "b.pcd");
  ASSERT_EQ(run_svkit("mesh " + q(dir / "in") + " -o " + q(dir / "out2") + " --quiet").exit_code, 0);
  EXPECT_TRUE(fs::exists(dir / "out2" / "a.ply"));
  EXPECT_TRUE(fs::exists(dir / "out2" / "b.ply"));
}

TEST(MeshCli, SensorDefaultsToTheSensorOriginTheFileRecords) {
  // svkit synth writes the sensor position as the PCD VIEWPOINT; `mesh`
  // without --sensor takes it (the same bytes as giving it), and --sensor
  // overrides it.
  const test::TempDir dir;
  const fs::path scan = dir / "scan.pcd";
  ASSERT_EQ(run_svkit("synth lidar --seed 2 --sensor 6,-4,0 -q -o " + q(scan)).exit_code, 0);
  ASSERT_EQ(read_point_cloud(scan).sensor_origin, std::optional<Eigen::Vector3d>(Eigen::Vector3d(6, -4, 0)));
  const auto run = [&](const std::string& name, const std::string& extra) {
    const auto r = run_svkit("mesh " + q(scan) + " -o " + q(dir / (name + ".ply")) + " --report " +
                             q(dir / (name + ".json")) + " -q" + extra);
    EXPECT_EQ(r.exit_code, 0) << r.err;
    return nlohmann::json::parse(test::read_file(dir / (name + ".json")));
  };
  const nlohmann::json dflt = run("default", ""), given = run("given", " --sensor 6,-4,0"),
                       origin = run("origin", " --sensor 0,0,0");
  EXPECT_EQ(dflt["sensor_from"], "file");
  EXPECT_EQ(given["sensor_from"], "option");
  EXPECT_EQ(dflt["sensor"], nlohmann::json({6.0, -4.0, 0.0}));
  EXPECT_FALSE(dflt["params"].contains("sensor"));
  EXPECT_EQ(given["params"]["sensor"], nlohmann::json({6.0, -4.0, 0.0}));
  EXPECT_EQ(test::read_file(dir / "default.ply"), test::read_file(dir / "given.ply"));
  EXPECT_NE(test::read_file(dir / "default.ply"), test::read_file(dir / "origin.ply"));
  // Seen from the right place, 90 % of the near points are covered.
  EXPECT_GE(dflt["coverage"]["share"].get<double>(), 0.9);
  // A file without a sensor pose (PLY) meshes from the origin.
  const fs::path ply = dir / "scan.ply";
  ASSERT_EQ(run_svkit("convert -q " + q(scan) + " -o " + q(ply)).exit_code, 0);
  const auto r = run_svkit("mesh " + q(ply) + " -o " + q(dir / "p.ply") + " --report " + q(dir / "p.json") + " -q");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const nlohmann::json p = nlohmann::json::parse(test::read_file(dir / "p.json"));
  EXPECT_EQ(p["sensor_from"], "default");
  EXPECT_EQ(test::read_file(dir / "p.ply"), test::read_file(dir / "origin.ply"));
}

// A bad input in a batch fails the run (first failure in input order, exit
// 2), and the run writes nothing: no mesh of the good inputs, no folder.
TEST(MeshCli, ABadFileInABatchFailsTheRunAndWritesNothing) {
  const test::TempDir dir;
  fs::create_directories(dir / "in");
  fs::copy_file(kFrameA, dir / "in" / "a.pcd");
  std::ofstream(dir / "in" / "b.pcd") << "VERSION 0.7\nFIELDS x y z\n";  // truncated header
  fs::copy_file(kFrameB, dir / "in" / "c.pcd");
  for (const char* threads : {"1", "2"}) {
    const fs::path out = dir / (std::string("out") + threads);
    const auto r = test::expect_failed_run_changes_nothing(
        dir.path(), "mesh " + q(dir / "in") + " -o " + q(out) + " --quiet --threads " + threads, 2);
    EXPECT_NE(r.err.find("b.pcd"), std::string::npos) << r.err;
  }
}

// The mesh, the supervoxel file and the report are committed together: a
// report that cannot be written leaves the old mesh and supervoxel file,
// and a batch leaves no folder.
TEST(MeshCli, AFailingReportLeavesNoMeshAndNoSupervoxels) {
  const test::TempDir dir;
  const std::string bad_report = " --report " + q(dir / "nodir" / "r.json");
  test::expect_failed_run_changes_nothing(dir.path(),
                                          "mesh -q " + q(kFrameA) + " -o " + q(dir / "m.ply") + " --supervoxels " +
                                              q(dir / "sv.txt") + bad_report,
                                          2, {dir / "m.ply", dir / "sv.txt"});
  test::expect_failed_run_changes_nothing(dir.path(),
                                          "mesh -q " + q(kFrameA) + " " + q(kFrameB) + " -o " + q(dir / "out" / "m") +
                                              " --supervoxels " + q(dir / "sv") + bad_report,
                                          2);
}

TEST(MeshCli, SeveralInputsWithAMeshFileNameAsOutputAreAUsageError) {
  const test::TempDir dir;
  const auto r = test::expect_failed_run_changes_nothing(
      dir.path(), "mesh -q " + q(kFrameA) + " " + q(kFrameB) + " -o " + q(dir / "single.ply"), 1);
  EXPECT_NE(r.err.find("folder"), std::string::npos) << r.err;
}

TEST(MeshCli, ErrorsMapToExitCodes) {
  const test::TempDir dir;
  EXPECT_EQ(run_svkit("mesh " + q(dir / "missing.pcd") + " -o " + q(dir / "m.ply")).exit_code, 2);
  EXPECT_EQ(run_svkit("mesh " + q(kFrameA) + " -o " + q(dir / "m.ply") + " --projection cylinder").exit_code, 1);
  EXPECT_EQ(run_svkit("mesh " + q(kFrameA) + " -o " + q(dir / "m.ply") + " --sensor 1,2").exit_code, 1);
  EXPECT_EQ(run_svkit("mesh " + q(kFrameA) + " -o " + q(dir / "m.ply") + " --voxel 0").exit_code, 1);
  EXPECT_EQ(run_svkit("mesh " + q(kFrameA) + " -o " + q(dir / "m.ply") + " --sharp-threshold 3").exit_code, 1);
  EXPECT_FALSE(fs::exists(dir / "m.ply")) << "no output after a failed run";
  // An empty frame is a valid, empty mesh.
  PointCloud empty;
  empty.positions = {{0, 0, 0}};
  write_point_cloud(dir / "empty.pcd", empty);
  const auto r = run_svkit("mesh " + q(dir / "empty.pcd") + " -o " + q(dir / "e.ply") + " --quiet");
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(read_mesh(dir / "e.ply").num_faces(), 0u);
}

}  // namespace
}  // namespace svkit
