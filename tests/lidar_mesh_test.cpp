// The whole pipeline (reconstruct_lidar_frame) on the two real HDL-32E frames
// of data/ and on synthetic frames with exact ground truth: invariants, not
// snapshots.
#include "svkit/lidar_mesh.h"

#include <algorithm>
#include <cmath>
#include <iostream>
#include <map>
#include <numbers>
#include <thread>

#include <Eigen/Geometry>
#include <gtest/gtest.h>

#include "svkit/error.h"
#include "svkit/io.h"
#include "svkit/metrics.h"
#include "svkit/parallel.h"
#include "svkit/synth.h"
#include "svkit/topology.h"
#include "test_support.h"

namespace svkit {
namespace {

// What a mesh of a real frame must reach.
constexpr double kMaxIsolatedShare = 0.05;   // at most 5% of supervoxels without a neighbour
constexpr double kMinNearCoverage = 0.90;    // points within 12 m of the sensor within 0.2 m of the mesh
constexpr double kCoverageTolerance = 0.2;   // [m]
constexpr double kNearRange = 12.0;          // [m]

std::vector<Eigen::Vector3d> valid_points(const PointCloud& c, const LidarMeshParams& p = {}) {
  std::vector<Eigen::Vector3d> out;
  for (const auto& q : c.positions)
    if (q.allFinite() && (q - p.sensor).norm() >= p.min_range) out.push_back(q);
  return out;
}

double near_coverage(const PointCloud& c, const TriangleMesh& m, const LidarMeshParams& p = {}) {
  CoverageParams cp;
  cp.threshold = kCoverageTolerance;
  cp.max_range = kNearRange;
  cp.sensor = p.sensor;
  return mesh_coverage(m, valid_points(c, p), cp).share();
}

void expect_clean_mesh(const LidarMeshResult& r, const LidarMeshParams& p, const std::string& what) {
  SCOPED_TRACE(what);
  ASSERT_NO_THROW(r.mesh.validate());
  const MeshTopology t = mesh_topology(r.mesh);
  EXPECT_EQ(t.nonmanifold_edges, 0u);
  EXPECT_EQ(t.nonmanifold_vertices, 0u);
  EXPECT_EQ(t.inconsistent_edges, 0u) << "consistently oriented";
  EXPECT_EQ(t.degenerate_faces, 0u);
  EXPECT_EQ(t.duplicate_faces, 0u);
  EXPECT_LE(t.edge_length_max, p.surface.max_edge);
  // The result's topology is that of its mesh (OpenMesh checks mesh_topology
  // itself: openmesh_crosscheck_test.cpp).
  EXPECT_EQ(r.topology.vertices, r.mesh.num_vertices());
  EXPECT_EQ(r.topology.faces, r.mesh.num_faces());
  // Faces face the sensor.
  std::size_t away = 0;
  for (const auto& f : r.mesh.faces) {
    const auto& v = r.mesh.vertices;
    const Eigen::Vector3d n = (v[f[1]] - v[f[0]]).cross(v[f[2]] - v[f[0]]);
    away += n.dot(p.sensor - (v[f[0]] + v[f[1]] + v[f[2]]) / 3.0) <= 0.0;
  }
  EXPECT_EQ(away, 0u);
}

void expect_partition(const LidarMeshResult& r, const PointCloud& cloud) {
  const Supervoxels& sv = r.supervoxels;
  ASSERT_EQ(sv.voxel_labels.size(), r.voxels);
  std::vector<std::uint32_t> count(sv.size(), 0);
  std::size_t unassigned = 0;
  for (const auto l : sv.voxel_labels) {
    ASSERT_GE(l, -1);
    ASSERT_LT(l, static_cast<std::int32_t>(sv.size()));
    if (l < 0)
      ++unassigned;
    else
      ++count[static_cast<std::size_t>(l)];
  }
  EXPECT_EQ(count, sv.voxel_counts) << "every voxel in exactly one supervoxel";
  EXPECT_EQ(unassigned, r.supervoxels.unassigned_voxels) << "or reported unassigned";
  ASSERT_EQ(r.point_supervoxel.size(), cloud.size());
  ASSERT_EQ(r.point_sharp.size(), cloud.size());
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    const std::int32_t s = r.point_supervoxel[i];
    if (s < 0) {
      EXPECT_EQ(r.point_sharp[i], 0);
      continue;
    }
    EXPECT_EQ(r.point_sharp[i], r.sharp.sharp[static_cast<std::size_t>(s)]);
  }
  // Symmetric, sorted adjacency.
  const SupervoxelAdjacency& a = sv.adjacency;
  ASSERT_EQ(a.offsets.size(), sv.size() + 1);
  for (std::uint32_t s = 0; s < sv.size(); ++s) {
    const auto nb = a.of(s);
    EXPECT_TRUE(std::is_sorted(nb.begin(), nb.end()));
    EXPECT_TRUE(std::adjacent_find(nb.begin(), nb.end()) == nb.end());
    for (const auto b : nb) EXPECT_TRUE(a.contains(b, s));
  }
}

// The two real frames, reconstructed once.
class RealFrames : public ::testing::Test {
 protected:
  struct Frame {
    std::string name;
    PointCloud cloud;
    LidarMeshResult result;
  };
  static void SetUpTestSuite() {
    for (const char* name : {"251370668", "251371071"}) {
      Frame f;
      f.name = name;
      f.cloud = read_point_cloud(test::data_path(std::string("lidar/") + name + ".pcd"));
      f.result = reconstruct_lidar_frame(f.cloud);
      frames().push_back(std::move(f));
    }
  }
  static std::vector<Frame>& frames() {
    static std::vector<Frame> f;
    return f;
  }
  // The real frames in turn, `copies` of them 150 m apart (four: 277 k
  // points, above the 2^18 threshold of the parallel passes over the input,
  // the usable-point scan's and the voxel grid's, taken with two or more
  // workers). With `usable_only`, without the frames' no-returns: then the
  // pipeline reads the cloud itself, where otherwise it copies the usable
  // points out.
  static PointCloud frames_apart(int copies, bool usable_only) {
    const double min_range = LidarMeshParams{}.min_range;  // sensor at the origin
    PointCloud out;
    for (int copy = 0; copy < copies; ++copy)
      for (const auto& q : frames()[copy % 2].cloud.positions)
        if (!usable_only || (q.allFinite() && q.norm() >= min_range))
          out.positions.push_back(q + Eigen::Vector3d(150.0 * copy, 0.0, 0.0));
    return out;
  }
};

TEST_F(RealFrames, MeshIsCleanAndCoversTheNearRange) {
  const LidarMeshParams p;
  for (const Frame& f : frames()) {
    const LidarMeshResult& r = f.result;
    expect_clean_mesh(r, p, f.name);
    expect_partition(r, f.cloud);
    ASSERT_GT(r.supervoxels.size(), 0u);
    const double isolated = double(r.supervoxels.adjacency.isolated()) / double(r.supervoxels.size());
    const double coverage = near_coverage(f.cloud, r.mesh);
    std::cout << f.name << ": points " << r.points << " voxels " << r.voxels << " supervoxels "
              << r.supervoxels.size() << " isolated " << isolated << " sharp " << r.sharp.sharp_count << " faces "
              << r.topology.faces << " F/V " << r.topology.faces_per_vertex() << " coverage<12m " << coverage << " total "
              << r.timing_ms.total << " ms\n";
    EXPECT_LE(isolated, kMaxIsolatedShare) << f.name;
    EXPECT_GE(coverage, kMinNearCoverage) << f.name;
    EXPECT_GT(r.topology.faces_per_vertex(), 0.5) << f.name;
    EXPECT_GT(r.invalid_points, 0u) << "HDL frames store no-returns at the sensor";
  }
}

// Everything a frame's result holds, compared exactly (the mesh through its
// PLY bytes).
void expect_same_result(const LidarMeshResult& a, const LidarMeshResult& b, const std::string& what) {
  SCOPED_TRACE(what);
  EXPECT_EQ(a.point_supervoxel, b.point_supervoxel);
  EXPECT_EQ(a.point_sharp, b.point_sharp);
  EXPECT_EQ(a.supervoxels.voxel_labels, b.supervoxels.voxel_labels);
  EXPECT_EQ(a.supervoxels.widths, b.supervoxels.widths);
  EXPECT_EQ(a.supervoxels.adjacency.neighbors, b.supervoxels.adjacency.neighbors);
  EXPECT_EQ(a.sharp.sharp, b.sharp.sharp);
  EXPECT_EQ(a.mesh.faces, b.mesh.faces);
  EXPECT_EQ(a.points, b.points);
  EXPECT_EQ(a.invalid_points, b.invalid_points);
  EXPECT_EQ(a.voxels, b.voxels);
  EXPECT_EQ(a.seeds, b.seeds);
  EXPECT_EQ(a.supervoxels.unassigned_voxels, b.supervoxels.unassigned_voxels);
  EXPECT_EQ(a.topology.edges, b.topology.edges);
  EXPECT_EQ(a.topology.boundary_edges, b.topology.boundary_edges);
  EXPECT_EQ(a.topology.edge_length_max, b.topology.edge_length_max);
  const test::TempDir dir;
  write_mesh(dir / "a.ply", a.mesh);
  write_mesh(dir / "b.ply", b.mesh);
  EXPECT_EQ(test::read_file(dir / "a.ply"), test::read_file(dir / "b.ply"));
}

TEST_F(RealFrames, VertexPropertiesAgreeWithTheSupervoxelsTheirClassesAndSharpFlags) {
  for (const Frame& f : frames()) {
    const TriangleMesh& m = f.result.mesh;
    ASSERT_EQ(m.vertex_properties.size(), 4u) << f.name;
    const VertexProperty &id = m.vertex_properties[0], &cls = m.vertex_properties[2], &sharp = m.vertex_properties[3];
    EXPECT_EQ(id.name, "supervoxel_id");
    EXPECT_EQ(cls.name, "class");
    EXPECT_EQ(sharp.name, "sharp");
    EXPECT_EQ(cls.type, VertexProperty::Type::Int32);
    EXPECT_EQ(sharp.type, VertexProperty::Type::Int32);
    std::size_t sharp_vertices = 0, ground_vertices = 0;
    for (std::size_t v = 0; v < m.num_vertices(); ++v) {
      const auto s = static_cast<std::size_t>(id.values[v]);
      ASSERT_LT(s, f.result.sharp.sharp.size());
      ASSERT_EQ(sharp.values[v], f.result.sharp.sharp[s] ? 1.0 : 0.0) << f.name << " vertex " << v;
      const GroundClass c = f.result.ground.supervoxel_class[s];
      ASSERT_EQ(cls.values[v], double(static_cast<int>(c))) << f.name << " vertex " << v;
      EXPECT_EQ(m.vertex_colors[v] == (Rgb{255, 0, 0}), c == GroundClass::Obstacle) << "red = obstacle";
      sharp_vertices += sharp.values[v] == 1.0 ? 1 : 0;
      ground_vertices += c == GroundClass::Ground ? 1 : 0;
    }
    EXPECT_GT(sharp_vertices, 0u) << f.name;  // both frames have obstacles
    EXPECT_GT(ground_vertices, m.num_vertices() / 10) << f.name;  // and a road around the vehicle
  }
}

TEST_F(RealFrames, SameOutputBytesForOneAndEightThreads) {
  const PointCloud four = frames_apart(4, false);
  const PointCloud five_usable = frames_apart(5, true);
  ASSERT_GT(five_usable.size(), std::size_t{1} << 18);
  const std::vector<std::pair<const PointCloud*, std::string>> inputs = {
      {&frames()[0].cloud, "real a"}, {&four, "four frames"}, {&five_usable, "five frames, usable points only"}};
  for (const auto& [cloud, what] : inputs) {
    LidarMeshResult one, eight;
    {
      const ThreadLimit t(1);
      one = reconstruct_lidar_frame(*cloud);
    }
    {
      const ThreadLimit t(8);
      eight = reconstruct_lidar_frame(*cloud);
    }
    expect_same_result(one, eight, what + ", 1 and 8 threads");
  }
}

// No state survives a call: frames of very different sizes and kinds (large,
// tiny, degenerate, large again) give the same results in either order, and
// so does a call made from within another one's progress callback or on
// another thread.
TEST_F(RealFrames, CallsAreIndependentOfEachOther) {
  SynthSceneParams sp;
  sp.seed = 2;
  const PointCloud synth = synth_lidar_frame(sp).cloud;
  const PointCloud four = frames_apart(4, false);
  ASSERT_GT(four.size(), std::size_t{1} << 18);
  PointCloud invalid;  // NaN, Inf and no-returns among valid points
  for (int i = 0; i < 50; ++i)
    for (int j = 0; j < 50; ++j) {
      invalid.positions.emplace_back(3.0 + 0.04 * i, -1.0 + 0.04 * j, -1.8);
      if ((i + j) % 7 == 0) invalid.positions.emplace_back(std::nan(""), 0.0, 0.0);
      if ((i + j) % 11 == 0) invalid.positions.emplace_back(0.0, 0.0, 0.0);
    }
  PointCloud three;
  three.positions = {{3, 0, -1}, {3, 0.1, -1}, {3.1, 0, -1}};
  const PointCloud empty;
  const std::vector<std::pair<const PointCloud*, std::string>> sequence = {
      {&four, "four frames"}, {&frames()[0].cloud, "real a"}, {&three, "three points"}, {&empty, "empty"},
      {&synth, "synthetic"}, {&invalid, "invalid points"}, {&frames()[1].cloud, "real b"}};
  std::vector<LidarMeshResult> forward;
  for (const auto& [cloud, what] : sequence) forward.push_back(reconstruct_lidar_frame(*cloud));
  for (std::size_t i = sequence.size(); i-- > 0;)
    expect_same_result(reconstruct_lidar_frame(*sequence[i].first), forward[i], sequence[i].second + ", reversed");

  const Frame& a = frames()[0];
  const Frame& b = frames()[1];
  int inner_calls = 0;
  const LidarMeshResult outer = reconstruct_lidar_frame(a.cloud, {}, [&](double f) {
    if (f > 0.3 && inner_calls == 0) {
      ++inner_calls;
      expect_same_result(reconstruct_lidar_frame(b.cloud), b.result, "inner call");
    }
    return true;
  });
  EXPECT_EQ(inner_calls, 1);
  expect_same_result(outer, a.result, "outer call");
  std::thread([&] { expect_same_result(reconstruct_lidar_frame(b.cloud), b.result, "other thread"); }).join();
}

// Input and sensor translated together: the voxel grid (anchored at the
// cloud's corner) moves along, so only rounding (1e-14 m near the origin,
// 1e-9 m at 5e6) differs. Decisions that tie to that precision may flip,
// hence the tolerances.
void expect_translated(const PointCloud& cloud, const LidarMeshResult& base, const Eigen::Vector3d& t,
                       double min_agreement, double max_face_change) {
  PointCloud moved = cloud;
  for (auto& q : moved.positions) q += t;
  LidarMeshParams p;
  p.sensor = t;
  const LidarMeshResult r = reconstruct_lidar_frame(moved, p);
  expect_clean_mesh(r, p, "translated");
  std::size_t same = 0;
  for (std::size_t i = 0; i < cloud.size(); ++i) same += r.point_supervoxel[i] == base.point_supervoxel[i];
  EXPECT_GE(double(same) / double(cloud.size()), min_agreement);
  EXPECT_LE(std::abs(double(r.topology.faces) - double(base.topology.faces)), max_face_change * double(base.topology.faces));
  // Vertices of supervoxels with the same id sit where they sat, moved by t.
  std::vector<double> shift;
  for (std::size_t v = 0; v < std::min(r.supervoxels.size(), base.supervoxels.size()); ++v)
    shift.push_back((r.mesh.vertices[v] - t - base.mesh.vertices[v]).norm());
  ASSERT_FALSE(shift.empty());
  std::nth_element(shift.begin(), shift.begin() + static_cast<std::ptrdiff_t>(shift.size() / 2), shift.end());
  EXPECT_LT(shift[shift.size() / 2], 1e-6);
}

TEST_F(RealFrames, TranslationMovesTheMeshAndChangesNothingElse) {
  const Frame& f = frames()[0];
  expect_translated(f.cloud, f.result, Eigen::Vector3d(12.5, -7.25, 0.5), 0.995, 0.005);
}

TEST_F(RealFrames, LargeOffsetChangesNothingBeyondTolerance) {
  const Frame& f = frames()[0];
  expect_translated(f.cloud, f.result, Eigen::Vector3d(4.0e5, 5.2e6, 87.0), 0.99, 0.01);
}

TEST_F(RealFrames, RotationAboutTheSensorChangesFiguresOnlyWithinTolerance) {
  // A rotation re-aligns the voxel grid with the data, so voxels (and all
  // that follows) differ in detail; the figures must not.
  const Frame& f = frames()[1];
  const Eigen::Matrix3d R = Eigen::AngleAxisd(0.7, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  const Eigen::Vector3d t(-3.0, 12.0, 0.5);
  PointCloud moved = f.cloud;
  for (auto& q : moved.positions) q = R * q + t;
  LidarMeshParams p;
  p.sensor = t;
  const LidarMeshResult r = reconstruct_lidar_frame(moved, p);
  expect_clean_mesh(r, p, "rotated");
  const auto rel = [](double a, double b) { return std::abs(a - b) / std::max(1.0, b); };
  EXPECT_LT(rel(double(r.supervoxels.size()), double(f.result.supervoxels.size())), 0.05);
  EXPECT_LT(rel(double(r.topology.faces), double(f.result.topology.faces)), 0.10);
  EXPECT_NEAR(near_coverage(moved, r.mesh, p), near_coverage(f.cloud, f.result.mesh), 0.03);
}

TEST(LidarMesh, BadInputGivesAnErrorOrAValidMesh) {
  const auto check = [](const PointCloud& c, const std::string& what) -> LidarMeshResult {
    SCOPED_TRACE(what);
    LidarMeshResult r;
    try {
      r = reconstruct_lidar_frame(c);
    } catch (const std::exception& e) {
      ADD_FAILURE() << "threw: " << e.what();
      return r;
    }
    EXPECT_NO_THROW(r.mesh.validate());
    const MeshTopology t = mesh_topology(r.mesh);
    EXPECT_TRUE(t.is_clean_manifold());
    EXPECT_EQ(r.point_supervoxel.size(), c.size());
    return r;
  };
  PointCloud empty;
  EXPECT_EQ(check(empty, "empty").topology.faces, 0u);
  PointCloud three;
  three.positions = {{3, 0, -1}, {3, 0.1, -1}, {3.1, 0, -1}};
  EXPECT_EQ(check(three, "three points").topology.faces, 0u);
  PointCloud line, wall, dup, nan, zeros;
  for (int i = 0; i < 3000; ++i) line.positions.emplace_back(2.0 + 0.01 * i, 1.0 + 0.005 * i, -1.0);
  EXPECT_EQ(check(line, "collinear").topology.faces, 0u);
  // The collinear case of doc/robustness.md's hostile-geometry table: 2,000
  // points on a line at steps that do not round exactly, whose supervoxel
  // centres are collinear only up to rounding; it used to give one sliver.
  PointCloud near_line;
  for (int i = 0; i < 2000; ++i) {
    const double t = 10.0 * i / 1999.0;
    near_line.positions.emplace_back(3.0 + t, 1.0 + 0.5 * t, -1.5);
  }
  EXPECT_EQ(check(near_line, "collinear up to rounding").topology.faces, 0u);
  for (int i = 0; i < 60; ++i)
    for (int j = 0; j < 40; ++j) wall.positions.emplace_back(3.0 + 0.05 * i, 0.0, -1.0 + 0.05 * j);
  EXPECT_EQ(check(wall, "coplanar vertical, through the sensor").topology.faces, 0u);
  for (int i = 0; i < 2000; ++i) dup.positions.emplace_back(5.0, 1.0, -1.5);
  check(dup, "one point repeated");
  for (int i = 0; i < 50; ++i)
    for (int j = 0; j < 50; ++j) {
      nan.positions.emplace_back(3.0 + 0.04 * i, -1.0 + 0.04 * j, -1.8);
      if ((i + j) % 7 == 0) nan.positions.emplace_back(std::nan(""), 0.0, 0.0);
      if ((i + j) % 11 == 0) nan.positions.emplace_back(1.0, std::numeric_limits<double>::infinity(), 0.0);
    }
  const LidarMeshResult rn = check(nan, "NaN and Inf mixed in");
  EXPECT_GT(rn.topology.faces, 0u);
  EXPECT_GT(rn.invalid_points, 0u);
  for (std::size_t i = 0; i < nan.size(); ++i)
    if (!nan.positions[i].allFinite()) {
      EXPECT_EQ(rn.point_supervoxel[i], -1);
    }
  zeros.positions.assign(500, Eigen::Vector3d::Zero());
  EXPECT_EQ(check(zeros, "only no-returns").points, 0u);
}

TEST(LidarMesh, BadParametersThrow) {
  const auto expect_bad = [](const std::function<void(LidarMeshParams&)>& set, const char* what) {
    LidarMeshParams p;
    set(p);
    EXPECT_THROW(p.validate(), InvalidArgument) << what;
    EXPECT_THROW((void)reconstruct_lidar_frame(PointCloud{}, p), InvalidArgument) << what;
  };
  expect_bad([](auto& p) { p.voxel_size = 0.0; }, "voxel 0");
  expect_bad([](auto& p) { p.seeds.seed_size = 0.1; }, "seed below voxel");
  expect_bad([](auto& p) { p.surface.max_edge = -1.0; }, "negative max edge");
  expect_bad([](auto& p) { p.sharp.threshold = 2.0; }, "threshold above 1");
  expect_bad([](auto& p) { p.normal_k = 2; }, "k below 3");
  expect_bad([](auto& p) { p.growth.k_max = 300; }, "k_max above 255");
  expect_bad([](auto& p) { p.sensor.x() = std::nan(""); }, "NaN sensor");
  expect_bad([](auto& p) { p.min_range = -1.0; }, "negative min range");
  expect_bad([](auto& p) { p.adjacency.reliable_factor = -1.0; }, "negative reliable factor");
}

TEST(LidarMesh, ProgressReportsAndCancels) {
  SynthSceneParams sp;
  sp.flat = true;
  const SynthLidarFrame f = synth_lidar_frame(sp);
  double last = -1.0;
  bool monotone = true;
  (void)reconstruct_lidar_frame(f.cloud, {}, [&](double x) {
    monotone &= x >= last;
    last = x;
    return true;
  });
  EXPECT_TRUE(monotone);
  EXPECT_DOUBLE_EQ(last, 1.0);
  EXPECT_THROW((void)reconstruct_lidar_frame(f.cloud, {}, [](double x) { return x < 0.5; }), Cancelled);
}

// ---- synthetic frames with ground truth ----------------------------------

// Flat ground seen by the default synthetic sensor (HDL-32E at 1.84 m) and
// its mesh, made once for the tests below.
struct FlatGround {
  SynthSceneParams scene;
  SynthLidarFrame frame;
  LidarMeshResult mesh;
};
const FlatGround& flat_ground() {
  static const FlatGround g = [] {
    FlatGround out;
    out.scene.flat = true;
    out.frame = synth_lidar_frame(out.scene);
    out.mesh = reconstruct_lidar_frame(out.frame.cloud);
    return out;
  }();
  return g;
}

TEST(LidarMeshSynthetic, FlatGroundIsOneConnectedMeshWithoutSharpSupervoxels) {
  const LidarMeshResult& r = flat_ground().mesh;
  expect_clean_mesh(r, {}, "flat");
  EXPECT_EQ(r.sharp.sharp_count, 0u);
  // Where the scan lines are well within max_edge of each other the ground is
  // one piece: the faces within 8 m of the sensor are in the largest
  // component (a face or two at the fringe may hang on by a vertex only).
  const std::size_t nf = r.mesh.faces.size();
  std::vector<std::size_t> parent(nf);
  for (std::size_t i = 0; i < nf; ++i) parent[i] = i;
  const auto root = [&](std::size_t x) {
    while (parent[x] != x) x = parent[x] = parent[parent[x]];
    return x;
  };
  std::map<std::pair<std::uint32_t, std::uint32_t>, std::size_t> edge_face;
  for (std::size_t i = 0; i < nf; ++i)
    for (int k = 0; k < 3; ++k) {
      const auto a = r.mesh.faces[i][k], b = r.mesh.faces[i][(k + 1) % 3];
      const auto [it, fresh] = edge_face.emplace(std::make_pair(std::min(a, b), std::max(a, b)), i);
      if (!fresh) parent[root(i)] = root(it->second);
    }
  std::map<std::size_t, std::size_t> size;
  for (std::size_t i = 0; i < nf; ++i) ++size[root(i)];
  std::size_t largest = 0, best = 0;
  for (const auto& [k, s] : size)
    if (s > best) {
      best = s;
      largest = k;
    }
  std::size_t near = 0, near_outside = 0;
  for (std::size_t i = 0; i < nf; ++i) {
    const auto& v = r.mesh.vertices;
    const auto& fc = r.mesh.faces[i];
    const Eigen::Vector3d c = (v[fc[0]] + v[fc[1]] + v[fc[2]]) / 3.0;
    if (c.head<2>().norm() > 8.0) continue;
    ++near;
    near_outside += root(i) != largest;
  }
  EXPECT_GT(near, 500u);
  EXPECT_LE(double(near_outside), 0.005 * double(near));
  std::cout << "flat ground: " << size.size() << " components, largest " << best << " of " << nf << " faces\n";
}

TEST(LidarMeshSynthetic, ScenesAreMeshedAccuratelyWallsIncluded) {
  // Within 12 m of the sensor, 95% of the mesh surface lies within 0.05 m of
  // the true surface (noise sigma 0.02 m); walls are meshed; coverage holds.
  constexpr double kMinAccurateShare = 0.95;
  for (const std::uint64_t seed : {1u, 2u, 3u}) {
    SynthSceneParams sp;
    sp.seed = seed;
    SynthLidarParams lp;
    lp.seed = seed;
    const SynthLidarFrame f = synth_lidar_frame(sp, lp);
    const LidarMeshResult r = reconstruct_lidar_frame(f.cloud);
    expect_clean_mesh(r, {}, "seed " + std::to_string(seed));
    SurfaceAccuracyParams ap;
    ap.sampling.radius = kNearRange;
    ap.sampling.samples = 50000;
    ap.sampling.seed = seed;
    const SurfaceAccuracy acc = surface_accuracy(r.mesh, f.scene, ap);
    std::size_t wall_faces = 0;
    for (const auto& fc : r.mesh.faces) {
      bool wall = true;
      for (const auto v : fc) {
        const std::int32_t o = f.scene.object_at(r.mesh.vertices[v]);
        wall &= o >= 0 && f.object_class[static_cast<std::size_t>(o)] == SynthClass::Wall;
      }
      wall_faces += wall;
    }
    const double coverage = near_coverage(f.cloud, r.mesh);
    std::cout << "synthetic seed " << seed << ": accurate share " << acc.share_within_tolerance << " p95 " << acc.p95
              << " wall faces " << wall_faces << " coverage<12m " << coverage << "\n";
    EXPECT_GE(acc.share_within_tolerance, kMinAccurateShare) << "seed " << seed;
    EXPECT_GT(wall_faces, 20u) << "seed " << seed;
    EXPECT_GE(coverage, kMinNearCoverage) << "seed " << seed;
  }
}

// Ground points on a polar grid between the scan lines (range 3.25-15 m in
// 0.25 m steps, azimuth in 1 degree steps; the innermost ring meets the
// ground at 3.1 m) and their distance to the mesh:
// a tear between two rings leaves grid points far from every face.
TEST(LidarMeshSynthetic, FlatGroundSeenByHdl32eIsCoveredTo15mWithoutTears) {
  const SynthSceneParams& sp = flat_ground().scene;
  const SynthLidarFrame& f = flat_ground().frame;
  const LidarMeshResult& r = flat_ground().mesh;
  // Every returned point 2.5-15 m from the sensor, per 5 m band.
  const MeshQuality q = mesh_quality(r.mesh, f.cloud.positions);
  ASSERT_EQ(q.coverage.bands.size(), 3u);
  for (const RangeBand& b : q.coverage.bands) {
    EXPECT_GT(b.points, 1000u) << b.range_min;
    EXPECT_GE(b.share(), 0.99) << "band " << b.range_min << "-" << b.range_max << " m";
  }
  std::vector<Eigen::Vector3d> grid;
  for (double range = 3.25; range <= 15.0; range += 0.25)
    for (int a = 0; a < 360; ++a) {
      const double az = a * std::numbers::pi / 180.0;
      grid.emplace_back(range * std::cos(az), range * std::sin(az), -sp.sensor_height);
    }
  const std::vector<double> d = distances_to_mesh(r.mesh, grid);
  std::size_t torn = 0;
  double worst = 0.0;
  for (const double x : d) {
    torn += x > 0.1;
    worst = std::max(worst, x);
  }
  std::cout << "flat ground 3-15 m: " << torn << " of " << grid.size() << " grid points beyond 0.1 m of the mesh, worst "
            << worst << " m; coverage " << q.coverage.share() << "\n";
  EXPECT_LE(double(torn), 0.002 * double(grid.size()));
  // Face shape within 15 m: at most 5 % of the faces with a 3D aspect ratio
  // above 10.
  std::size_t faces = 0, slivers = 0;
  for (const auto& fc : r.mesh.faces) {
    const auto& v = r.mesh.vertices;
    if (((v[fc[0]] + v[fc[1]] + v[fc[2]]) / 3.0).head<2>().norm() > 15.0) continue;
    ++faces;
    slivers += triangle_aspect_ratio(v[fc[0]], v[fc[1]], v[fc[2]]) > 10.0;
  }
  std::cout << "flat ground: " << slivers << " of " << faces << " faces within 15 m with aspect ratio > 10\n";
  EXPECT_GT(faces, 1000u);
  EXPECT_LE(double(slivers), 0.05 * double(faces));
}

// A pole and a box standing on the ground, each 1.2 m in front of a wall
// (well within max_edge and the reliable distance): no face joins either of
// them to the wall. A vertex belongs to the object whose surface is nearest.
TEST(LidarMeshSynthetic, PoleAndBoxAreNotBridgedToTheWallBehind) {
  for (const double azimuth_offset : {0.0, 0.05, 0.11}) {
    SynthScene scene;
    const double ground_z = -1.84;
    const auto add = [&](SynthClass cls, SynthPrimitive::Kind kind, const Eigen::Vector3d& centre,
                         const Eigen::Vector3d& half, double radius) {
      SynthPrimitive p;
      p.kind = kind;
      p.center = centre;
      p.half_size = half;
      p.radius = radius;
      p.object = scene.add_object(cls);
      scene.primitives.push_back(p);
      return p.object;
    };
    using Kind = SynthPrimitive::Kind;
    add(SynthClass::Ground, Kind::Plane, Eigen::Vector3d(0, 0, ground_z), Eigen::Vector3d::Zero(), 0.0);
    const std::int32_t wall = add(SynthClass::Wall, Kind::Box, Eigen::Vector3d(9.15, 0.0, ground_z + 2.0),
                                  Eigen::Vector3d(0.15, 10.0, 2.0), 0.0);
    const std::int32_t pole = add(SynthClass::Pole, Kind::Cylinder, Eigen::Vector3d(7.7, -2.0, ground_z + 1.75),
                                  Eigen::Vector3d(0, 0, 1.75), 0.1);
    const std::int32_t box = add(SynthClass::Box, Kind::Box, Eigen::Vector3d(7.3, 2.5, ground_z + 0.5),
                                 Eigen::Vector3d(0.5, 0.5, 0.5), 0.0);
    SynthLidarParams lp;
    lp.azimuth_offset_deg = azimuth_offset;
    const SynthLidarFrame f = synth_lidar_frame(scene, lp);
    const LidarMeshResult r = reconstruct_lidar_frame(f.cloud);
    expect_clean_mesh(r, {}, "pole and box");
    std::size_t pole_faces = 0, box_faces = 0, bridged = 0;
    for (const auto& fc : r.mesh.faces) {
      bool on_wall = false, on_pole = false, on_box = false;
      for (const auto v : fc) {
        const std::int32_t o = scene.object_at(r.mesh.vertices[v]);
        on_wall |= o == wall;
        on_pole |= o == pole;
        on_box |= o == box;
      }
      pole_faces += on_pole;
      box_faces += on_box;
      bridged += on_wall && (on_pole || on_box);
    }
    SCOPED_TRACE("azimuth offset " + std::to_string(azimuth_offset));
    EXPECT_GT(box_faces, 5u);  // the box is meshed (a 0.1 m pole may be a strip of isolated supervoxels)
    EXPECT_EQ(bridged, 0u) << pole_faces << " pole faces, " << box_faces << " box faces";
  }
}

}  // namespace
}  // namespace svkit
