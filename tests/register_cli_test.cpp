// `svkit register` and `svkit localize` end to end on the real files of
// data/: the LiDAR pair against its ground truth (3 cm, 0.2 degrees), the
// chef template found in the cluttered rs1 scene (inlier fraction of the
// right pose at 5 mm voxels / 12.5 mm; checked visually once), the pose file format, the localize
// JSON, bad input and the unit warning.
#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include <Eigen/Geometry>
#include <Eigen/LU>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "svkit/io.h"
#include "svkit/registration.h"
#include "svkit/synth_bin.h"
#include "svkit/voxel_grid.h"
#include "test_support.h"

namespace svkit {
namespace {

namespace fs = std::filesystem;
using test::run_svkit;

using svkit::test::q;

// A pose file: exactly 4 lines of 4 numbers.
Eigen::Matrix4d read_pose_file(const fs::path& path) {
  std::ifstream in(path);
  Eigen::Matrix4d m;
  std::string line;
  int rows = 0;
  while (std::getline(in, line)) {
    std::istringstream ls(line);
    for (int c = 0; c < 4; ++c) EXPECT_TRUE(ls >> m(rows, c)) << "line " << rows << ": " << line;
    double extra;
    EXPECT_FALSE(ls >> extra) << "more than 4 numbers on line " << rows;
    ++rows;
  }
  EXPECT_EQ(rows, 4);
  return m;
}

void expect_rigid(const Eigen::Matrix4d& m) {
  const Eigen::Matrix3d r = m.topLeftCorner<3, 3>();
  EXPECT_LT((r.transpose() * r - Eigen::Matrix3d::Identity()).norm(), 1e-9);
  EXPECT_NEAR(r.determinant(), 1.0, 1e-9);
  EXPECT_EQ(m.row(3), Eigen::RowVector4d(0, 0, 0, 1));
}

TEST(RegisterCli, LidarPairMatchesTheGroundTruth) {
  const test::TempDir dir;
  const auto r = run_svkit("register " + q(test::data_path("lidar/251371071.pcd")) + " " +
                           q(test::data_path("lidar/251370668.pcd")) + " -o " + q(dir / "T.txt") + " --quiet");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const Eigen::Matrix4d est = read_pose_file(dir / "T.txt");
  expect_rigid(est);
  // data/README.md: the ground truth maps points of 251371071 into the frame of 251370668.
  const Eigen::Matrix4d truth = read_pose_file(test::data_path("lidar/T_251370668_from_251371071.txt"));
  const PoseDifference d = pose_difference(est, truth);
  EXPECT_LT(d.translation, 0.03);   // target: 3 cm
  EXPECT_LT(d.rotation_deg, 0.2);   // ... and 0.2 degrees
}

TEST(RegisterCli, ChefFoundInTheClutteredScene) {
  // Checked once by eye (the moved template drawn over the scene): the right
  // pose covers the chef figure with ~42 % of the template's voxels within
  // 12.5 mm of the scene (the template is a whole model, the scene one view);
  // wrong poses found on the way scored 30-36 %.
  const test::TempDir dir;
  const auto r = run_svkit("register " + q(test::data_path("registration/chef.pcd")) + " " +
                           q(test::data_path("registration/rs1.pcd")) + " -o " + q(dir / "T.txt") + " --report " +
                           q(dir / "r.json") +
                           " --voxel 0.005 --normal-radius 0.01 --feature-radius 0.025 --max-distance 0.0125"
                           " --iterations 50000 --seed 1 --quiet");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const nlohmann::json rep = nlohmann::json::parse(test::read_file(dir / "r.json"));
  EXPECT_TRUE(rep["success"].get<bool>());
  // The share of the template's 5 mm voxels within 12.5 mm of the scene's.
  const Eigen::Matrix4d pose = read_pose_file(dir / "T.txt");
  const auto voxels = [](const char* file) {
    const PointCloud c = read_point_cloud(test::data_path(file));
    return downsample(c, voxel_grid(c.positions, VoxelGridParams{0.005})).positions;
  };
  const std::vector<Eigen::Vector3d> scene = voxels("registration/rs1.pcd");
  EXPECT_GT(evaluate_fitness(voxels("registration/chef.pcd"), NeighborIndex(scene), pose, 0.0125).inlier_fraction, 0.40);
  EXPECT_GT(rep["fitness_mse"].get<double>(), 0.0);
  EXPECT_LT(rep["fitness_mse"].get<double>(), 0.0125 * 0.0125);
  EXPECT_GT(rep["overlap"].get<double>(), 0.0);
  EXPECT_LT(rep["overlap"].get<double>(), 1.0);
  EXPECT_GT(rep["params"]["fine_voxel"].get<double>(), 0.0);
  for (const char* key : {"pose", "inlier_rmse", "fitness", "overlap", "sac_ia", "icp", "params", "timing_ms", "source_voxels"})
    EXPECT_TRUE(rep.contains(key)) << key;
  // Every RegistrationParams field, the distances as used.
  const nlohmann::json fields = nlohmann::json::parse(RegistrationParams{}.to_json());
  for (const auto& [key, value] : fields.items())
    EXPECT_TRUE(rep["params"].contains(key)) << key;
  EXPECT_EQ(rep["params"]["normal_radius"], 0.01);
  EXPECT_EQ(rep["params"]["max_correspondence_distance"], 0.0125);
  EXPECT_EQ(rep["params"]["sac_ia"]["seed"], 1);
  expect_rigid(read_pose_file(dir / "T.txt"));
}

TEST(RegisterCli, BadInputAndUnits) {
  const test::TempDir dir;
  const fs::path chef = test::data_path("registration/chef.pcd");
  auto r = run_svkit("register " + q(dir / "missing.pcd") + " " + q(chef) + " -o " + q(dir / "T.txt"));
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("missing.pcd"), std::string::npos) << r.err;
  r = run_svkit("register " + q(chef) + " " + q(chef) + " -o " + q(dir / "T.txt") + " --icp wrong");
  EXPECT_EQ(r.exit_code, 1);
  r = run_svkit("register " + q(chef) + " " + q(chef) + " -o " + q(dir / "T.txt") + " --voxel -1");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_FALSE(fs::exists(dir / "T.txt"));
  // Three points: no pose, exit 3, a message, no file.
  {
    std::ofstream f(dir / "three.xyz");
    f << "0 0 0\n1 0 0\n0 1 0\n";
  }
  r = run_svkit("register " + q(dir / "three.xyz") + " " + q(chef) + " -o " + q(dir / "T.txt") + " --quiet");
  EXPECT_EQ(r.exit_code, 3) << r.err;
  EXPECT_FALSE(r.err.empty());
  EXPECT_FALSE(fs::exists(dir / "T.txt"));
  // With --report: the report says why, still no pose file.
  r = run_svkit("register " + q(dir / "three.xyz") + " " + q(chef) + " -o " + q(dir / "T.txt") + " --quiet --report " +
                q(dir / "fail.json"));
  EXPECT_EQ(r.exit_code, 3) << r.err;
  EXPECT_FALSE(nlohmann::json::parse(test::read_file(dir / "fail.json"))["success"].get<bool>());
  EXPECT_FALSE(fs::exists(dir / "T.txt"));
  // The pose and the report are committed together.
  test::expect_failed_run_changes_nothing(dir.path(),
                                          "register -q " + q(chef) + " " + q(chef) + " -o " + q(dir / "old.txt") +
                                              " --report " + q(dir / "nodir" / "r.json"),
                                          2, {dir / "old.txt"});
  // The template in mm against itself in m: warned (whatever the pose).
  PointCloud mm = read_point_cloud(chef);
  for (auto& p : mm.positions) p *= 1000.0;
  write_point_cloud(dir / "mm.pcd", mm);
  r = run_svkit("register " + q(dir / "mm.pcd") + " " + q(chef) + " -o " + q(dir / "T.txt") + " --quiet --iterations 100");
  EXPECT_NE(r.err.find("mismatched units"), std::string::npos) << r.err;
  // Identity of identical clouds through the CLI, the pose file exact.
  r = run_svkit("register " + q(chef) + " " + q(chef) + " -o " + q(dir / "I.txt") + " --quiet");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const PoseDifference d = pose_difference(read_pose_file(dir / "I.txt"), Eigen::Matrix4d::Identity());
  EXPECT_LT(d.rotation_deg, 1e-6);
  EXPECT_LT(d.translation, 1e-8);
}

TEST(LocalizeCli, WritesPosesAsJson) {
  // Scene: the chef moved by a known pose (label 1), a 3-point segment (2),
  // background (0); label file in file order; template: chef.pcd.
  const test::TempDir dir;
  const PointCloud part = read_point_cloud(test::data_path("registration/chef.pcd"));
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  m.topLeftCorner<3, 3>() = Eigen::AngleAxisd(1.2, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  m.topRightCorner<3, 1>() = Eigen::Vector3d(0.3, -0.1, 0.5);
  PointCloud scene;
  std::vector<std::int32_t> labels;
  for (std::size_t i = 0; i < part.size(); ++i) {
    scene.positions.push_back(m.topLeftCorner<3, 3>() * part.positions[i] + m.topRightCorner<3, 1>());
    scene.normals.push_back((m.topLeftCorner<3, 3>() * part.normals[i].cast<double>()).cast<float>());
    labels.push_back(1);
  }
  for (int i = 0; i < 3; ++i) {
    scene.positions.emplace_back(5.0, 0.01 * i, 0.0);
    scene.normals.emplace_back(0.0f, 0.0f, 1.0f);
    labels.push_back(2);
  }
  scene.positions.emplace_back(-5.0, 0.0, 0.0);
  scene.normals.emplace_back(0.0f, 0.0f, 1.0f);
  labels.push_back(0);
  write_point_cloud(dir / "scene.pcd", scene);
  write_labels(dir / "L.txt", labels);
  const auto r = run_svkit("localize " + q(dir / "scene.pcd") + " --labels " + q(dir / "L.txt") + " --template " +
                           q(test::data_path("registration/chef.pcd")) + " -o " + q(dir / "poses.json") + " --quiet");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const nlohmann::json j = nlohmann::json::parse(test::read_file(dir / "poses.json"));
  ASSERT_TRUE(j.contains("instances") && j.contains("high_registration_rate") && j.contains("total_ms"));
  ASSERT_EQ(j["instances"].size(), 2u);
  const auto& a = j["instances"][0];
  for (const char* key : {"label", "pose", "fitness_mse", "inlier_fraction", "high_match", "converged", "ms"})
    EXPECT_TRUE(a.contains(key)) << key;
  EXPECT_EQ(a["label"].get<int>(), 1);
  Eigen::Matrix4d est;
  ASSERT_EQ(a["pose"].size(), 4u);
  for (int row = 0; row < 4; ++row)
    for (int c = 0; c < 4; ++c) est(row, c) = a["pose"][static_cast<std::size_t>(row)][static_cast<std::size_t>(c)].get<double>();
  expect_rigid(est);
  const PoseDifference d = pose_difference(est, m);
  EXPECT_LT(d.rotation_deg, 2.0);
  EXPECT_LT(d.translation, 0.003);  // 1 % of the chef's 0.32 m
  EXPECT_TRUE(a["high_match"].get<bool>());
  EXPECT_GT(a["inlier_fraction"].get<double>(), 0.95);
  const auto& b = j["instances"][1];
  EXPECT_EQ(b["label"].get<int>(), 2);
  EXPECT_FALSE(b["success"].get<bool>());
  EXPECT_FALSE(b["high_match"].get<bool>());
  EXPECT_NE(b["message"].get<std::string>().find("3 points"), std::string::npos);
  EXPECT_DOUBLE_EQ(j["high_registration_rate"].get<double>(), 0.5);
  // Wrong label count: a clear usage error.
  write_labels(dir / "short.txt", std::vector<std::int32_t>{1, 1});
  const auto bad = run_svkit("localize " + q(dir / "scene.pcd") + " --labels " + q(dir / "short.txt") + " --template " +
                             q(test::data_path("registration/chef.pcd")) + " -o " + q(dir / "p2.json") + " --quiet");
  EXPECT_EQ(bad.exit_code, 1);
  EXPECT_NE(bad.err.find("labels"), std::string::npos) << bad.err;
}


// Parts with more than 30 % seen, and how many of them some registered
// instance of poses.json `j` (a high match, when asked) puts within 2 mm /
// 5 degrees of the truth, modulo the symmetries.
std::pair<std::size_t, std::size_t> parts_found(const nlohmann::json& j, const BinPoses& truth,
                                                const std::vector<Eigen::Matrix4d>& symmetries, bool high_only) {
  std::size_t visible = 0, matched = 0;
  for (std::size_t k = 0; k < truth.poses.size(); ++k) {
    if (truth.visible_fraction[k] <= 0.3) continue;
    ++visible;
    for (const auto& in : j["instances"]) {
      if (!in["success"].get<bool>() || (high_only && !in["high_match"].get<bool>())) continue;
      Eigen::Matrix4d est;
      for (int row = 0; row < 4; ++row)
        for (int c = 0; c < 4; ++c)
          est(row, c) = in["pose"][static_cast<std::size_t>(row)][static_cast<std::size_t>(c)].get<double>();
      const PoseError e = pose_error(est, truth.poses[k], symmetries);
      if (e.translation <= 2.0 && e.rotation_deg <= 5.0) {
        ++matched;
        break;
      }
    }
  }
  return {visible, matched};
}

// The README's example as written: a PLY stores no viewpoint and none is
// given, so the segment normals point away from each segment's centroid
// ("segment_normals": "outward"); every part with more than 30 % seen is
// then a high match within 2 mm / 5 degrees (modulo the tee's symmetry).
TEST(LocalizeCli, ReadmeExampleWithoutAViewpoint) {
  const test::TempDir dir;
  ASSERT_EQ(run_svkit("synth bin --part tee --seed 1 -o " + q(dir / "pile.ply") + " --poses " + q(dir / "poses.json") +
                      " --template " + q(dir / "tee.ply") + " --quiet").exit_code, 0);
  ASSERT_EQ(run_svkit("segment " + q(dir / "pile.ply") + " -o " + q(dir / "inst.ply") + " --labels " +
                      q(dir / "pile.txt") + " --voxel 2 --seed 8 --quiet").exit_code, 0);
  const auto r = run_svkit("localize " + q(dir / "pile.ply") + " --labels " + q(dir / "pile.txt") + " --template " +
                           q(dir / "tee.ply") + " -o " + q(dir / "found.json") + " --quiet");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const nlohmann::json j = nlohmann::json::parse(test::read_file(dir / "found.json"));
  EXPECT_EQ(j["segment_normals"], "outward");
  EXPECT_EQ(j["viewpoint_from"], "default");
  const BinPoses truth = read_bin_poses(dir / "poses.json");
  const auto symmetries = synth_bin_template(BinPart::Tee).symmetries;
  const auto [visible, matched] = parts_found(j, truth, symmetries, true);
  ASSERT_GE(visible, 3u);
  EXPECT_EQ(matched, visible);
  EXPECT_EQ(run_svkit("localize " + q(dir / "pile.ply") + " --labels " + q(dir / "pile.txt") + " --template " +
                      q(dir / "tee.ply") + " -o " + q(dir / "x.json") + " --normals sideways").exit_code, 1);
}

TEST(LocalizeCli, SegmentInsideThenLocalize) {
  // svkit localize --segment: the scene is segmented by segment_instances
  // (as svkit segment would) and every instance registered to the template.
  const test::TempDir dir;
  const auto g = run_svkit("synth bin --part tee --seed 3 --parts 8 -o " + q(dir / "pile.ply") + " --poses " +
                           q(dir / "poses.json") + " --template " + q(dir / "tee.ply") + " --quiet");
  ASSERT_EQ(g.exit_code, 0) << g.err;
  const auto r = run_svkit("localize " + q(dir / "pile.ply") + " --segment --segment-voxel 2 --segment-seed 8" +
                           " --template " + q(dir / "tee.ply") + " --voxel 2 --normal-radius 6 --feature-radius 12" +
                           " --max-distance 4 --viewpoint 0,0,700 -o " + q(dir / "found.json") + " --quiet");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const nlohmann::json j = nlohmann::json::parse(test::read_file(dir / "found.json"));
  ASSERT_TRUE(j.contains("segment_instances") && j.contains("segment_ms"));
  const auto found = j["segment_instances"].get<std::size_t>();
  EXPECT_GE(found, 4u);
  EXPECT_EQ(j["instances"].size(), found) << "one entry per segmented instance";
  // At least half of the well-visible parts are matched by some instance
  // within 2 mm / 5 degrees, modulo the tee's symmetry.
  const BinPoses truth = read_bin_poses(dir / "poses.json");
  const auto symmetries = synth_bin_template(BinPart::Tee).symmetries;
  const auto [visible, matched] = parts_found(j, truth, symmetries, false);
  ASSERT_GT(visible, 0u);
  EXPECT_GE(2 * matched, visible) << matched << " of " << visible << " parts with > 30 % seen";
  // --labels and --segment exclude each other; one of them is needed.
  EXPECT_EQ(run_svkit("localize " + q(dir / "pile.ply") + " --segment --labels x.txt --template " + q(dir / "tee.ply") +
                      " -o " + q(dir / "x.json")).exit_code, 1);
  EXPECT_EQ(run_svkit("localize " + q(dir / "pile.ply") + " --template " + q(dir / "tee.ply") + " -o " +
                      q(dir / "x.json")).exit_code, 1);
}

}  // namespace
}  // namespace svkit
