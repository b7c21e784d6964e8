// synth_bin: part templates (closed, symmetric), piles checked against the
// template moved by the true poses (points on their part's surface, no
// interpenetration, resting on the table or on each other), determinism,
// ground-truth files, pose_error; `svkit synth bin` end to end.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <set>
#include <string>
#include <vector>

#include <Eigen/Geometry>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "svkit/error.h"
#include "svkit/eval.h"
#include "svkit/io.h"
#include "svkit/neighbors.h"
#include "svkit/parallel.h"
#include "svkit/synth_bin.h"
#include "svkit/topology.h"
#include "test_support.h"

namespace svkit {
namespace {

namespace fs = std::filesystem;

// The template sample has about one point per mm^2: a point on the surface is
// within ~1 mm of a sample, and the tangent plane of that sample is within
// d^2 / (2 r) ~ 0.05 mm of the tube (r >= 16.85 mm) there.
constexpr double kOnSurface = 0.1;      // [mm] point-to-plane, noise-free points
constexpr double kPenetration = 0.3;    // [mm] deeper than this inside another part = interpenetration
constexpr double kContact = 0.6;        // [mm] closer than this = touching
constexpr double kNear = 2.5;           // [mm] nearest-sample radius for the plane test

using svkit::test::q;

/// Signed distance proxy to a template surface: the distance to the tangent
/// plane (negative inside) of the one among the nearest template samples
/// whose plane passes closest (so a point at a rim is measured against its
/// own face, not the other one), and the distance to the nearest sample.
struct SurfaceProbe {
  explicit SurfaceProbe(const BinTemplate& t) : tpl(t), index(t.cloud.positions) {}
  const BinTemplate& tpl;
  NeighborIndex index;
  void probe(const Eigen::Vector3d& p, double& plane, double& nearest) const {
    std::vector<std::uint32_t> idx;
    std::vector<double> d2;
    index.knn(p, 6, idx, d2);
    nearest = std::sqrt(d2[0]);
    plane = 1e9;
    for (std::size_t k = 0; k < idx.size(); ++k) {
      const double d = tpl.cloud.normals[idx[k]].cast<double>().dot(p - tpl.cloud.positions[idx[k]]);
      if (std::abs(d) < std::abs(plane)) plane = d;
    }
  }
};

/// Exact distance from p to triangle (a, b, c) (Ericson, Real-Time Collision
/// Detection 5.1.5).
double triangle_distance(const Eigen::Vector3d& p, const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                         const Eigen::Vector3d& c) {
  const Eigen::Vector3d ab = b - a, ac = c - a, ap = p - a;
  const double d1 = ab.dot(ap), d2 = ac.dot(ap);
  if (d1 <= 0 && d2 <= 0) return ap.norm();
  const Eigen::Vector3d bp = p - b;
  const double d3 = ab.dot(bp), d4 = ac.dot(bp);
  if (d3 >= 0 && d4 <= d3) return bp.norm();
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0 && d1 >= 0 && d3 <= 0) return (p - (a + d1 / (d1 - d3) * ab)).norm();
  const Eigen::Vector3d cp = p - c;
  const double d5 = ab.dot(cp), d6 = ac.dot(cp);
  if (d6 >= 0 && d5 <= d6) return cp.norm();
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0 && d2 >= 0 && d6 <= 0) return (p - (a + d2 / (d2 - d6) * ac)).norm();
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0)
    return (p - (b + (d4 - d3) / ((d4 - d3) + (d5 - d6)) * (c - b))).norm();
  const double denom = 1.0 / (va + vb + vc);
  return (p - (a + ab * (vb * denom) + ac * (vc * denom))).norm();
}

/// Exact signed distance to a closed mesh, brute force (negative inside, by
/// the parity of crossings of a ray in a direction no face is parallel to).
double signed_distance(const TriangleMesh& m, const Eigen::Vector3d& p) {
  double d = 1e300;
  int crossings = 0;
  const Eigen::Vector3d dir = Eigen::Vector3d(0.5377, 0.6143, 0.5774).normalized();
  for (const auto& f : m.faces) {
    const Eigen::Vector3d &a = m.vertices[f[0]], &b = m.vertices[f[1]], &c = m.vertices[f[2]];
    d = std::min(d, triangle_distance(p, a, b, c));
    const Eigen::Vector3d e1 = b - a, e2 = c - a, h = dir.cross(e2);
    const double det = e1.dot(h);
    if (std::abs(det) < 1e-15) continue;
    const Eigen::Vector3d s = p - a;
    const double u = s.dot(h) / det;
    if (u < 0 || u > 1) continue;
    const Eigen::Vector3d qv = s.cross(e1);
    const double v = dir.dot(qv) / det;
    if (v < 0 || u + v > 1) continue;
    crossings += e2.dot(qv) / det > 0;
  }
  return crossings % 2 ? -d : d;
}

Eigen::Vector3d to_template(const Eigen::Matrix4d& pose, const Eigen::Vector3d& p) {
  return pose.topLeftCorner<3, 3>().transpose() * (p - pose.topRightCorner<3, 1>());
}
Eigen::Vector3d to_scene(const Eigen::Matrix4d& pose, const Eigen::Vector3d& p) {
  return pose.topLeftCorner<3, 3>() * p + pose.topRightCorner<3, 1>();
}

SynthBinParams small(BinPart part, std::uint64_t seed, int parts = 8) {
  SynthBinParams p;
  p.part = part;
  p.seed = seed;
  p.parts = parts;
  p.image_width = 320;  // 2.4 mm pixels: enough for the checks, fast under sanitizers
  p.image_height = 240;
  return p;
}

class SynthBinPart : public ::testing::TestWithParam<BinPart> {};

TEST_P(SynthBinPart, TemplateIsAClosedCleanMeshAroundItsBoxCentre) {
  const BinTemplate t = synth_bin_template(GetParam());
  const MeshTopology topo = mesh_topology(t.mesh);
  EXPECT_TRUE(topo.is_clean_manifold());
  EXPECT_EQ(topo.boundary_edges, 0u);
  EXPECT_EQ(topo.connected_components, 1u);
  EXPECT_EQ(topo.euler_characteristic, 2);  // a sphere-like closed surface
  double volume = 0.0;
  for (const auto& f : t.mesh.faces)
    volume += t.mesh.vertices[f[0]].dot(t.mesh.vertices[f[1]].cross(t.mesh.vertices[f[2]])) / 6.0;
  EXPECT_GT(volume, 0.0);  // outward faces
  const BoundingBox box = bounding_box(t.mesh.vertices);
  EXPECT_NEAR((box.min + box.max).norm(), 0.0, 1e-9);
  EXPECT_NEAR((box.max - box.min).norm(), t.size, 1e-9);
  EXPECT_GT(t.size, 60.0);   // industrial fittings, mm
  EXPECT_LT(t.size, 200.0);
  ASSERT_EQ(t.cloud.normals.size(), t.cloud.size());
  EXPECT_GT(t.cloud.size(), 5000u);
  for (const auto& n : t.cloud.normals) ASSERT_NEAR(n.norm(), 1.0, 1e-5);
  // Normals point outwards: a step along the normal leaves the solid, i.e.
  // the sample moved out is farther from the box centre on average.
  double outward = 0.0;
  for (std::size_t i = 0; i < t.cloud.size(); ++i)
    outward += t.cloud.normals[i].cast<double>().dot(t.cloud.positions[i]);
  EXPECT_GT(outward, 0.0);
}

TEST_P(SynthBinPart, SymmetriesMapTheTemplateOntoItself) {
  const BinTemplate t = synth_bin_template(GetParam());
  ASSERT_EQ(t.symmetries.size(), 2u);  // proper rotations of a tee (C2v) / elbow (C2v): two each
  EXPECT_TRUE(t.symmetries[0].isIdentity(0.0));
  const SurfaceProbe probe(t);
  for (const auto& s : t.symmetries) {
    const Eigen::Matrix3d r = s.topLeftCorner<3, 3>();
    EXPECT_TRUE((r.transpose() * r).isIdentity(1e-12));
    EXPECT_NEAR(r.determinant(), 1.0, 1e-12);
    EXPECT_TRUE((s * s).isIdentity(1e-12));  // half turns
    std::size_t off = 0;
    for (std::size_t i = 0; i < t.mesh.vertices.size(); ++i) {
      double plane = 0, nearest = 0;
      probe.probe(to_scene(s, t.mesh.vertices[i]), plane, nearest);
      off += nearest > kNear || std::abs(plane) > kOnSurface;
    }
    // Rim vertices may find a sample of the other face: a few per mille.
    EXPECT_LT(off, t.mesh.vertices.size() / 100) << off;
  }
  // And a rotation that is not a symmetry does not map it onto itself.
  Eigen::Matrix4d bad = Eigen::Matrix4d::Identity();
  bad.topLeftCorner<3, 3>() = Eigen::AngleAxisd(0.5, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  std::size_t off = 0;
  for (const auto& v : t.mesh.vertices) {
    double plane = 0, nearest = 0;
    probe.probe(to_scene(bad, v), plane, nearest);
    off += nearest > kNear || std::abs(plane) > kOnSurface;
  }
  EXPECT_GT(off, t.mesh.vertices.size() / 4);
}

TEST_P(SynthBinPart, PileGroundTruth) {
  SynthBinParams params = small(GetParam(), 5, 10);
  params.depth_noise = 0.0;  // labelled points exactly on their part
  const SynthBinScene s = synth_bin(params);
  const BinTemplate& t = s.part_template;
  const SurfaceProbe probe(t);
  const std::size_t K = 10;
  ASSERT_EQ(s.poses.size(), K);
  ASSERT_EQ(s.visible_fraction.size(), K);
  ASSERT_EQ(s.part_points.size(), K);

  // Organised layout, labels in range, counts consistent.
  const PointCloud& c = s.cloud;
  c.validate();
  EXPECT_EQ(c.width, 320u);
  EXPECT_EQ(c.height, 240u);
  EXPECT_EQ(c.file_points(), 320u * 240u);
  ASSERT_EQ(c.labels.size(), c.size());
  std::vector<std::size_t> count(K + 1, 0);
  for (auto l : c.labels) {
    ASSERT_GE(l, 0);
    ASSERT_LE(l, static_cast<std::int32_t>(K));
    ++count[static_cast<std::size_t>(l)];
  }
  for (std::size_t k = 0; k < K; ++k) {
    EXPECT_EQ(count[k + 1], s.part_points[k]);
    EXPECT_GE(s.visible_fraction[k], 0.0);
    EXPECT_LE(s.visible_fraction[k], 0.75);  // the underside is never seen
    if (s.part_points[k] > 20) {
      EXPECT_GT(s.visible_fraction[k], 0.0) << k;
    }
    if (s.visible_fraction[k] > 0.15) {
      EXPECT_GT(s.part_points[k], 0u) << k;
    }
    const Eigen::Matrix3d r = s.poses[k].topLeftCorner<3, 3>();
    EXPECT_TRUE((r.transpose() * r).isIdentity(1e-9));
    EXPECT_NEAR(r.determinant(), 1.0, 1e-9);
  }
  // Points labelled k lie on part k.
  for (std::size_t i = 0; i < c.size(); ++i) {
    if (c.labels[i] <= 0) continue;
    double plane = 0, nearest = 0;
    probe.probe(to_template(s.poses[static_cast<std::size_t>(c.labels[i] - 1)], c.positions[i]), plane, nearest);
    if (nearest < kNear && std::abs(plane) < kOnSurface) continue;
    const double exact =
        signed_distance(t.mesh, to_template(s.poses[static_cast<std::size_t>(c.labels[i] - 1)], c.positions[i]));
    ASSERT_LT(std::abs(exact), kOnSurface) << i << " label " << c.labels[i];
  }
  // The table (label 0, not adhesion) is the plane z = 0; most label-0
  // points are table.
  std::size_t table = 0;
  for (std::size_t i = 0; i < c.size(); ++i) table += c.labels[i] == 0 && std::abs(c.positions[i].z()) < 1e-6;
  EXPECT_GT(table, c.size() / 2);

  // Parts lie above the table, do not interpenetrate, and rest on the table
  // or on another part.
  std::size_t on_table = 0, touching_pairs = 0;
  for (std::size_t k = 0; k < K; ++k) {
    double low = 1e9;
    for (const auto& v : t.cloud.positions) low = std::min(low, to_scene(s.poses[k], v).z());
    EXPECT_GE(low, -1e-6) << k;
    bool supported = low < kContact;
    on_table += supported;
    for (std::size_t j = 0; j < K; ++j) {
      if (j == k) continue;
      const Eigen::Vector3d dc = s.poses[j].topRightCorner<3, 1>() - s.poses[k].topRightCorner<3, 1>();
      if (dc.norm() > t.size) continue;
      double closest = 1e9;
      std::size_t inside = 0;
      double deepest = 0.0;
      for (std::size_t i = 0; i < t.cloud.size(); i += 3) {
        const Eigen::Vector3d p = to_template(s.poses[j], to_scene(s.poses[k], t.cloud.positions[i]));
        double plane = 0, nearest = 0;
        probe.probe(p, plane, nearest);
        if (nearest < kNear) {
          closest = std::min(closest, std::abs(plane));
          if (plane < -kPenetration) {  // a candidate: check exactly
            const double exact = signed_distance(t.mesh, p);
            inside += exact < -kPenetration;
            deepest = std::min(deepest, exact);
          }
        }
      }
      EXPECT_EQ(inside, 0u) << "part " << k + 1 << " penetrates part " << j + 1 << " by " << -deepest << " mm";
      if (closest < kContact) {
        supported = true;
        touching_pairs += j > k;
      }
    }
    EXPECT_TRUE(supported) << "part " << k + 1 << " floats";
  }
  EXPECT_GE(on_table, 1u);
  EXPECT_GE(touching_pairs, 2u);  // a pile, not a scatter
  EXPECT_GT(s.adhesion_points, 0u);
}

TEST_P(SynthBinPart, NoisyPointsStayWithinNoiseOfTheirPart) {
  SynthBinParams params = small(GetParam(), 9, 8);
  params.depth_noise = 0.5;
  const SynthBinScene s = synth_bin(params);
  const SurfaceProbe probe(s.part_template);
  double sum_sq = 0;
  std::size_t n = 0, far = 0;
  for (std::size_t i = 0; i < s.cloud.size(); ++i) {
    const auto l = s.cloud.labels[i];
    if (l <= 0) continue;
    double plane = 0, nearest = 0;
    probe.probe(to_template(s.poses[static_cast<std::size_t>(l - 1)], s.cloud.positions[i]), plane, nearest);
    sum_sq += plane * plane;
    ++n;
    // 5 sigma along the ray: farther from the surface only at grazing angles.
    far += std::abs(plane) > 5 * 0.5 + kOnSurface;
  }
  ASSERT_GT(n, 1000u);
  const double rms = std::sqrt(sum_sq / static_cast<double>(n));
  EXPECT_GT(rms, 0.1);  // the noise is there
  EXPECT_LT(rms, 0.6);  // sigma 0.5 at the table, less higher up, projected on the normal
  EXPECT_LT(far, n / 1000 + 1);
}

INSTANTIATE_TEST_SUITE_P(Parts, SynthBinPart, ::testing::Values(BinPart::Tee, BinPart::Elbow),
                         [](const auto& info) { return std::string(to_string(info.param)); });

TEST(SynthBin, SameSeedSameBytesOtherSeedDiffers) {
  const test::TempDir dir;
  const SynthBinParams p = small(BinPart::Tee, 3, 6);
  write_point_cloud(dir / "a.ply", synth_bin(p).cloud);
  write_point_cloud(dir / "b.ply", synth_bin(p).cloud);
  SynthBinParams other = p;
  other.seed = 4;
  write_point_cloud(dir / "c.ply", synth_bin(other).cloud);
  const std::string a = test::read_file(dir / "a.ply");
  EXPECT_EQ(a, test::read_file(dir / "b.ply"));
  EXPECT_NE(a, test::read_file(dir / "c.ply"));
}

TEST(SynthBin, SameResultForOneAndManyThreads) {
  const SynthBinParams p = small(BinPart::Elbow, 11, 7);
  SynthBinScene one, many;
  {
    const ThreadLimit limit(1);
    one = synth_bin(p);
  }
  {
    const ThreadLimit limit(4);
    many = synth_bin(p);
  }
  EXPECT_EQ(one.cloud.positions, many.cloud.positions);
  EXPECT_EQ(one.cloud.labels, many.cloud.labels);
  EXPECT_EQ(one.cloud.file_index, many.cloud.file_index);
  ASSERT_EQ(one.poses.size(), many.poses.size());
  for (std::size_t k = 0; k < one.poses.size(); ++k) EXPECT_TRUE(one.poses[k] == many.poses[k]) << k;
  EXPECT_EQ(one.visible_fraction, many.visible_fraction);
  EXPECT_EQ(one.adhesion_points, many.adhesion_points);
}

TEST(SynthBin, AdhesionZeroAddsNoBridges) {
  SynthBinParams p = small(BinPart::Elbow, 2, 8);
  p.adhesion = 0.0;
  p.flying_pixels = 0.0;
  const SynthBinScene s = synth_bin(p);
  EXPECT_EQ(s.adhesion_points, 0u);
  EXPECT_EQ(s.flying_points, 0u);
  // Every label-0 point is then on the table.
  for (std::size_t i = 0; i < s.cloud.size(); ++i)
    if (s.cloud.labels[i] == 0) {
      ASSERT_NEAR(s.cloud.positions[i].z(), 0.0, 5 * p.depth_noise) << i;
    }
}

TEST(SynthBin, PoseErrorIsZeroForASymmetricAlternative) {
  for (BinPart part : {BinPart::Tee, BinPart::Elbow}) {
    const BinTemplate t = synth_bin_template(part);
    Eigen::Matrix4d truth = Eigen::Matrix4d::Identity();
    truth.topLeftCorner<3, 3>() = Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
    truth.topRightCorner<3, 1>() = Eigen::Vector3d(10, -20, 30);
    for (const auto& s : t.symmetries) {
      const PoseError e = pose_error(truth * s, truth, t.symmetries);
      EXPECT_NEAR(e.rotation_deg, 0.0, 1e-5);
      EXPECT_NEAR(e.translation, 0.0, 1e-9);
    }
    // Without the symmetries the alternative is a half turn away.
    const PoseError plain = pose_error(truth * t.symmetries[1], truth, {Eigen::Matrix4d::Identity()});
    EXPECT_NEAR(plain.rotation_deg, 180.0, 1e-5);
    // A known error: 10 degrees about z, 3 mm along x.
    Eigen::Matrix4d est = truth;
    est.topLeftCorner<3, 3>() = Eigen::AngleAxisd(10.0 * M_PI / 180.0, Eigen::Vector3d::UnitZ()).toRotationMatrix() *
                                truth.topLeftCorner<3, 3>();
    est(0, 3) += 3.0;
    const PoseError e = pose_error(est, truth, t.symmetries);
    EXPECT_NEAR(e.rotation_deg, 10.0, 1e-6);
    EXPECT_NEAR(e.translation, 3.0, 1e-9);
  }
}

TEST(SynthBin, PosesJsonRoundTrips) {
  const test::TempDir dir;
  const SynthBinScene s = synth_bin(small(BinPart::Elbow, 7, 5));
  write_bin_poses(dir / "p.json", s);
  const BinPoses b = read_bin_poses(dir / "p.json");
  EXPECT_EQ(b.part, BinPart::Elbow);
  ASSERT_EQ(b.poses.size(), s.poses.size());
  for (std::size_t k = 0; k < s.poses.size(); ++k) {
    EXPECT_EQ(b.labels[k], static_cast<std::int32_t>(k + 1));
    EXPECT_TRUE(b.poses[k] == s.poses[k]) << k;  // exact doubles
    EXPECT_EQ(b.visible_fraction[k], s.visible_fraction[k]);
    EXPECT_EQ(b.points[k], s.part_points[k]);
  }
  {
    std::ofstream bad(dir / "bad.json");
    bad << "{\"part\": \"tee\", \"parts\": [{\"label\": 1, \"pose\": [[1, 0, 0]]}]}";
  }
  EXPECT_THROW((void)read_bin_poses(dir / "bad.json"), FormatError);
  EXPECT_THROW((void)read_bin_poses(dir / "missing.json"), IoError);
}

TEST(SynthBin, BadParametersThrow) {
  auto bad = [](auto edit) {
    SynthBinParams p;
    edit(p);
    EXPECT_THROW(p.validate(), InvalidArgument);
  };
  bad([](SynthBinParams& p) { p.parts = 0; });
  bad([](SynthBinParams& p) { p.camera_height = 0; });
  bad([](SynthBinParams& p) { p.image_width = 4; });
  bad([](SynthBinParams& p) { p.fov_deg = 180; });
  bad([](SynthBinParams& p) { p.depth_noise = -1; });
  bad([](SynthBinParams& p) { p.adhesion = -0.5; });
  bad([](SynthBinParams& p) { p.flying_pixels = 2; });
  EXPECT_THROW((void)parse_bin_part("flange"), InvalidArgument);
  EXPECT_EQ(parse_bin_part("elbow"), BinPart::Elbow);
}

TEST(SynthBinCli, WritesCloudLabelsPosesAndTemplate) {
  const test::TempDir dir;
  const auto r = test::run_svkit("synth bin --part elbow --seed 3 --parts 9 -o " + q(dir / "pile.pcd") + " --labels " +
                                 q(dir / "gt.txt") + " --poses " + q(dir / "poses.json") + " --template " +
                                 q(dir / "elbow.ply") + " --quiet");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const PointCloud c = read_point_cloud(dir / "pile.pcd");
  EXPECT_EQ(c.width, 640u);
  EXPECT_EQ(c.height, 480u);
  const auto gt = read_labels(dir / "gt.txt");
  ASSERT_EQ(gt.size(), 640u * 480u);  // file order, lost pixels included
  EXPECT_EQ(gt, to_file_order<std::int32_t>(c, c.labels, 0));
  const BinPoses poses = read_bin_poses(dir / "poses.json");
  EXPECT_EQ(poses.poses.size(), 9u);
  std::set<std::int32_t> labels(gt.begin(), gt.end());
  EXPECT_LE(labels.size(), 10u);
  EXPECT_GE(labels.size(), 6u);  // most parts seen
  const TriangleMesh m = read_mesh(dir / "elbow.ply");
  EXPECT_EQ(m.num_faces(), synth_bin_template(BinPart::Elbow).mesh.num_faces());
  EXPECT_TRUE(mesh_topology(m).is_clean_manifold());

  // The ground truth scored against itself through svkit eval.
  const auto e = test::run_svkit("eval --gt " + q(dir / "gt.txt") + " --pred " + q(dir / "pile.pcd") + " --json");
  ASSERT_EQ(e.exit_code, 0) << e.err;
  EXPECT_DOUBLE_EQ(nlohmann::json::parse(e.out)["recognition_rate_with_recall"].get<double>(), 1.0);

  // PLY output: one label per stored point.
  ASSERT_EQ(test::run_svkit("synth bin --part tee --seed 1 --parts 3 -o " + q(dir / "t.ply") + " --labels " +
                            q(dir / "t.txt") + " --quiet")
                .exit_code,
            0);
  EXPECT_EQ(read_labels(dir / "t.txt").size(), read_point_cloud(dir / "t.ply").size());

  // All five outputs are committed together: a template that cannot be
  // written leaves the old pile, labels, poses and template cloud.
  test::expect_failed_run_changes_nothing(dir.path(),
                                          "synth bin -q --parts 3 -o " + q(dir / "t.ply") + " --labels " + q(dir / "t.txt") +
                                              " --poses " + q(dir / "p.json") + " --template-cloud " + q(dir / "c.ply") +
                                              " --template " + q(dir / "nodir" / "tee.ply"),
                                          2, {dir / "t.ply", dir / "t.txt", dir / "p.json", dir / "c.ply"});

  EXPECT_EQ(test::run_svkit("synth bin --part flange -o " + q(dir / "x.ply")).exit_code, 1);
  EXPECT_EQ(test::run_svkit("synth bin --parts 0 -o " + q(dir / "x.ply")).exit_code, 1);
}

}  // namespace
}  // namespace svkit
