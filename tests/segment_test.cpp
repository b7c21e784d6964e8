// S2 segmentation: invariants of the stages (voxel graph, seeds, growth,
// refinement, merging) and of the pipeline, on small synthetic scenes whose
// answers are known (separated boxes, touching cylinders on a table), plus
// rescaling, offset and thread-count invariance and parameter errors.
#include "svkit/segment.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <numbers>
#include <set>
#include <utility>
#include <vector>

#include <gtest/gtest.h>

#include "svkit/error.h"
#include "svkit/eval.h"
#include "svkit/neighbors.h"
#include "svkit/normals.h"
#include "svkit/parallel.h"
#include "svkit/synth_bin.h"
#include "svkit/voxel_grid.h"

namespace svkit {
namespace {

// Deterministic jitter in [-a, a] (a hash of the index).
double jitter(std::size_t i, double a) {
  std::uint64_t h = (i + 1) * 0x9E3779B97F4A7C15ull;
  h ^= h >> 31;
  h *= 0xBF58476D1CE4E5B9ull;
  h ^= h >> 29;
  return a * (double(h % 2001) / 1000.0 - 1.0);
}

// A scene in camera coordinates (camera at the origin, table the plane
// z = -1, objects between), metres, with the ground-truth object of each point
// (0 = table). Only surfaces facing the camera are sampled.
struct Scene {
  PointCloud cloud;
  std::vector<int> truth;
  void add(const Eigen::Vector3d& p, int label) {
    const std::size_t i = cloud.positions.size();
    // Jitter below the sensor noise of a Kinect at 1 m, and no sample exactly
    // on a voxel boundary.
    cloud.positions.push_back(p + Eigen::Vector3d(jitter(3 * i, 0.0008), jitter(3 * i + 1, 0.0008), jitter(3 * i + 2, 0.0008)));
    truth.push_back(label);
  }
};

constexpr double kStep = 0.004;  // sample spacing [m]
constexpr double kTable = -1.0;  // table height [m]

void add_table(Scene& s, double half = 0.4) {
  for (double y = -half; y < half; y += kStep)
    for (double x = -half; x < half; x += kStep) s.add({x, y, kTable}, 0);
}

// An axis-aligned box standing on the table: top and the sides facing the camera.
void add_box(Scene& s, const Eigen::Vector3d& centre, const Eigen::Vector3d& size, int label) {
  const Eigen::Vector3d lo(centre.x() - size.x() / 2, centre.y() - size.y() / 2, kTable);
  const Eigen::Vector3d hi(centre.x() + size.x() / 2, centre.y() + size.y() / 2, kTable + size.z());
  // The table under the box is hidden.
  std::vector<std::uint32_t> keep;
  for (std::size_t i = 0; i < s.cloud.positions.size(); ++i) {
    const auto& p = s.cloud.positions[i];
    const bool under = s.truth[i] == 0 && p.x() > lo.x() && p.x() < hi.x() && p.y() > lo.y() && p.y() < hi.y();
    if (!under) keep.push_back(static_cast<std::uint32_t>(i));
  }
  Scene t;
  for (const auto i : keep) {
    t.cloud.positions.push_back(s.cloud.positions[i]);
    t.truth.push_back(s.truth[i]);
  }
  s = std::move(t);
  for (double y = lo.y(); y <= hi.y(); y += kStep)
    for (double x = lo.x(); x <= hi.x(); x += kStep) s.add({x, y, hi.z()}, label);
  const Eigen::Vector3d cam = Eigen::Vector3d::Zero();
  for (double z = lo.z() + kStep; z < hi.z(); z += kStep) {
    for (double y = lo.y(); y <= hi.y(); y += kStep) {
      if (cam.x() < lo.x()) s.add({lo.x(), y, z}, label);
      if (cam.x() > hi.x()) s.add({hi.x(), y, z}, label);
    }
    for (double x = lo.x(); x <= hi.x(); x += kStep) {
      if (cam.y() < lo.y()) s.add({x, lo.y(), z}, label);
      if (cam.y() > hi.y()) s.add({x, hi.y(), z}, label);
    }
  }
}

// A cylinder lying on the table along y: its upper half.
void add_cylinder(Scene& s, double x0, double radius, double length, int label) {
  const double zc = kTable + radius;
  const double dtheta = kStep / radius;
  for (double y = -length / 2; y <= length / 2; y += kStep)
    for (double th = 0.0; th <= std::numbers::pi; th += dtheta)
      s.add({x0 + radius * std::cos(th), y, zc + radius * std::sin(th)}, label);
}

SegmentParams scene_params() {
  SegmentParams p;
  p.voxel_size = 0.01;
  p.seed_size = 0.04;
  return p;
}

// Ground truth object -> the predicted label holding most of its points, and
// that label's precision and the object's recall.
struct Match {
  int label = 0;
  double precision = 0, recall = 0;
};
std::map<int, Match> match(const std::vector<int>& truth, const std::vector<std::int32_t>& pred) {
  std::map<int, std::map<int, std::size_t>> overlap;
  std::map<int, std::size_t> truth_size, pred_size;
  for (std::size_t i = 0; i < truth.size(); ++i) {
    ++truth_size[truth[i]];
    if (pred[i] > 0) {
      ++pred_size[pred[i]];
      ++overlap[truth[i]][pred[i]];
    }
  }
  std::map<int, Match> out;
  for (const auto& [g, m] : overlap) {
    if (g == 0) continue;
    auto best = std::max_element(m.begin(), m.end(), [](auto& a, auto& b) { return a.second < b.second; });
    out[g] = {best->first, double(best->second) / double(pred_size[best->first]),
              double(best->second) / double(truth_size[g])};
  }
  return out;
}

void expect_renumbered(const SegmentResult& r) {
  // Labels 0..n, each of 1..n used, first occurrences in increasing order.
  std::int32_t next = 1;
  std::set<std::int32_t> seen;
  for (const std::int32_t l : r.labels) {
    ASSERT_GE(l, 0);
    ASSERT_LE(l, static_cast<std::int32_t>(r.instances));
    if (l > 0 && seen.insert(l).second) {
      EXPECT_EQ(l, next);
      ++next;
    }
  }
  EXPECT_EQ(seen.size(), r.instances);
}

// A spherical cap (dome) of sphere radius r, height h, on the table.
void add_dome(Scene& s, const Eigen::Vector2d& c, double r, double h, int label) {
  const double zc = kTable + h - r;
  const double rim = std::sqrt(r * r - (r - h) * (r - h));
  std::vector<std::uint32_t> keep;
  Scene t;
  for (std::size_t i = 0; i < s.cloud.positions.size(); ++i) {
    const auto& p = s.cloud.positions[i];
    if (s.truth[i] == 0 && (Eigen::Vector2d(p.x(), p.y()) - c).norm() < rim) continue;  // hidden table
    t.cloud.positions.push_back(p);
    t.truth.push_back(s.truth[i]);
  }
  s = std::move(t);
  for (double y = c.y() - rim; y <= c.y() + rim; y += kStep)
    for (double x = c.x() - rim; x <= c.x() + rim; x += kStep) {
      const double d2 = (x - c.x()) * (x - c.x()) + (y - c.y()) * (y - c.y());
      if (d2 >= rim * rim) continue;
      s.add({x, y, zc + std::sqrt(r * r - d2)}, label);
    }
}

TEST(Segment, TwoSeparatedDomesOnAPlane) {
  Scene s;
  add_table(s);
  add_dome(s, {-0.15, 0.05}, 0.15, 0.06, 1);
  add_dome(s, {0.15, -0.05}, 0.12, 0.05, 2);
  const SegmentResult r = segment_instances(s.cloud, scene_params());
  ASSERT_EQ(r.labels.size(), s.cloud.size());
  expect_renumbered(r);
  EXPECT_TRUE(r.plane_found);
  EXPECT_EQ(r.instances, 2u);
  const auto m = match(s.truth, r.labels);
  ASSERT_EQ(m.size(), 2u);
  EXPECT_NE(m.at(1).label, m.at(2).label);
  // Recall: the band within one voxel of the table is removed with it, and
  // the refinement drops the noisiest points.
  for (const auto& [g, mm] : m) {
    EXPECT_GT(mm.precision, 0.99) << "object " << g;
    EXPECT_GT(mm.recall, 0.6) << "object " << g;
  }
  // The plane is background.
  std::size_t table = 0, table_labelled = 0;
  for (std::size_t i = 0; i < s.truth.size(); ++i)
    if (s.truth[i] == 0) {
      ++table;
      table_labelled += r.labels[i] > 0;
    }
  EXPECT_LT(double(table_labelled), 0.001 * double(table));
}

TEST(Segment, ProgressReportsAndCancels) {
  Scene s;
  add_table(s);
  add_dome(s, {-0.15, 0.05}, 0.15, 0.06, 1);
  std::vector<double> seen;
  const SegmentResult r = segment_instances(s.cloud, scene_params(), [&](double x) {
    seen.push_back(x);
    return true;
  });
  ASSERT_FALSE(seen.empty());
  EXPECT_TRUE(std::is_sorted(seen.begin(), seen.end()));
  EXPECT_DOUBLE_EQ(seen.back(), 1.0);
  // Reporting changes nothing.
  EXPECT_EQ(r.labels, segment_instances(s.cloud, scene_params()).labels);
  EXPECT_THROW((void)segment_instances(s.cloud, scene_params(), [](double x) { return x < 0.5; }), Cancelled);
}

TEST(Segment, TwoSeparatedBoxesAreNeverMixed) {
  // Fused merging (S2) keeps sharp 90-degree convex edges apart (delta about
  // 0.5 > 0.35), so a box may come out as faces; but no instance holds
  // points of both boxes, and the top face holds most of each box.
  Scene s;
  add_table(s);
  add_box(s, {-0.15, 0.05, 0}, {0.12, 0.14, 0.04}, 1);
  add_box(s, {0.15, -0.05, 0}, {0.14, 0.12, 0.05}, 2);
  const SegmentResult r = segment_instances(s.cloud, scene_params());
  expect_renumbered(r);
  std::map<std::int32_t, std::set<int>> objects;
  for (std::size_t i = 0; i < s.truth.size(); ++i)
    if (r.labels[i] > 0 && s.truth[i] > 0) objects[r.labels[i]].insert(s.truth[i]);
  for (const auto& [l, o] : objects) EXPECT_EQ(o.size(), 1u) << "instance " << l;
  const auto m = match(s.truth, r.labels);
  ASSERT_EQ(m.size(), 2u);
  for (const auto& [g, mm] : m) {
    EXPECT_GT(mm.precision, 0.99) << "object " << g;
    EXPECT_GT(mm.recall, 0.5) << "object " << g;
  }
}

// Two upright cylinders on the table, touching along a line.
Scene touching_cylinders() {
  Scene s;
  add_table(s);
  add_cylinder(s, -0.08, 0.08, 0.3, 1);
  add_cylinder(s, 0.08, 0.08, 0.3, 2);
  return s;
}

// touching_cylinders() segmented with `p`: split at the concave seam, each
// mostly whole. Returns the result.
SegmentResult expect_touching_cylinders_split(const SegmentParams& p) {
  const Scene s = touching_cylinders();
  SegmentResult r = segment_instances(s.cloud, p);
  expect_renumbered(r);
  const auto m = match(s.truth, r.labels);
  EXPECT_EQ(m.size(), 2u);
  if (m.size() != 2u) return r;
  EXPECT_NE(m.at(1).label, m.at(2).label);
  // The voxels along the seam hold points of both cylinders (1 cm voxels
  // on a line contact), so a few percent leak across.
  for (const auto& [g, mm] : m) {
    EXPECT_GT(mm.precision, 0.85) << "object " << g;
    EXPECT_GT(mm.recall, 0.5) << "object " << g;
  }
  return r;
}

TEST(Segment, TwoTouchingCylindersAreSplitAtTheConcaveSeam) { expect_touching_cylinders_split(scene_params()); }

TEST(Segment, ConvexPassesJoinTheFacesOfEachBox) {
  // MergeParams::convex_passes: the 90-degree convex edges of a box pass, so
  // each box is one instance (top and sides), and the concave contact with
  // the table (removed) or the other box never joins them.
  Scene s;
  add_table(s);
  add_box(s, {-0.15, 0.05, 0}, {0.12, 0.14, 0.04}, 1);
  add_box(s, {0.15, -0.05, 0}, {0.14, 0.12, 0.05}, 2);
  SegmentParams p = scene_params();
  p.merge.convex_passes = true;
  const SegmentResult r = segment_instances(s.cloud, p);
  expect_renumbered(r);
  const auto m = match(s.truth, r.labels);
  ASSERT_EQ(m.size(), 2u);
  EXPECT_NE(m.at(1).label, m.at(2).label);
  const auto faces = match(s.truth, segment_instances(s.cloud, scene_params()).labels);  // S2's test alone
  for (const auto& [g, mm] : m) {
    EXPECT_GT(mm.precision, 0.99) << "object " << g;
    EXPECT_GT(mm.recall, faces.at(g).recall + 0.1) << "object " << g;  // the sides joined the top
  }
}

TEST(Segment, BorderVoteKeepsTouchingCylindersApartAndEachWhole) {
  // MergeParams::border_vote: regions join only when enough of the pairs
  // between them pass; the seam between two touching cylinders stays a cut,
  // and the patches of each cylinder still join.
  SegmentParams p = scene_params();
  p.merge.border_vote = 0.3;
  const SegmentResult r = expect_touching_cylinders_split(p);
  p.merge.border_vote = 1.0;  // every pair between two regions must pass: fewer joins, never more
  const SegmentResult strict = segment_instances(touching_cylinders().cloud, p);
  EXPECT_GE(strict.instances, r.instances);
  EXPECT_LE(strict.merge.merged_pairs, r.merge.merged_pairs);
}

// Drops the points of `s` for which hidden(position, truth) holds: the
// surfaces a contact or a nearer object hides from the camera.
template <class Hidden>
void drop_points(Scene& s, Hidden hidden) {
  Scene t;
  for (std::size_t i = 0; i < s.cloud.positions.size(); ++i)
    if (!hidden(s.cloud.positions[i], s.truth[i])) {
      t.cloud.positions.push_back(s.cloud.positions[i]);
      t.truth.push_back(s.truth[i]);
    }
  s = std::move(t);
}

// An upright cylinder standing on the table at (x0, y0): its top disk and
// the side facing the camera (the origin).
void add_upright_cylinder(Scene& s, double x0, double y0, double radius, double height, int label) {
  drop_points(s, [&](const Eigen::Vector3d& p, int g) {
    return g == 0 && std::hypot(p.x() - x0, p.y() - y0) < radius;  // the table under it
  });
  const double top = kTable + height;
  for (double y = y0 - radius; y <= y0 + radius; y += kStep)
    for (double x = x0 - radius; x <= x0 + radius; x += kStep)
      if (std::hypot(x - x0, y - y0) < radius) s.add({x, y, top}, label);
  const double dtheta = kStep / radius;
  for (double th = 0.0; th < 2.0 * std::numbers::pi; th += dtheta) {
    const Eigen::Vector2d n(std::cos(th), std::sin(th));
    const Eigen::Vector2d q = Eigen::Vector2d(x0, y0) + radius * n;
    if (n.dot(-q) <= 0.0) continue;  // faces away from the camera
    for (double z = kTable + kStep; z < top; z += kStep) s.add({q.x(), q.y(), z}, label);
  }
}

// A hemispherical bowl resting on the table at (x0, y0), rim up: its inside.
void add_bowl(Scene& s, double x0, double y0, double radius, int label) {
  drop_points(s, [&](const Eigen::Vector3d& p, int g) { return g == 0 && std::hypot(p.x() - x0, p.y() - y0) < radius; });
  const double zc = kTable + radius;  // centre of the sphere = the rim's plane
  for (double y = y0 - radius; y <= y0 + radius; y += kStep)
    for (double x = x0 - radius; x <= x0 + radius; x += kStep) {
      const double d2 = (x - x0) * (x - x0) + (y - y0) * (y - y0);
      if (d2 < radius * radius) s.add({x, y, zc - std::sqrt(radius * radius - d2)}, label);
    }
}

// Objects whose points fall mostly (> 5 %) in more than one segment, and
// segments holding more than 5 % of the points of more than one object.
struct Split {
  int cut_objects = 0, joined_segments = 0;
};
Split splits(const Scene& s, const SegmentResult& r) {
  std::map<int, std::map<std::int32_t, std::size_t>> by_object;
  std::map<int, std::size_t> object_points;
  for (std::size_t i = 0; i < s.truth.size(); ++i)
    if (s.truth[i] > 0) {
      ++object_points[s.truth[i]];
      if (r.labels[i] > 0) ++by_object[s.truth[i]][r.labels[i]];
    }
  Split out;
  std::map<std::int32_t, int> objects_in_segment;
  for (const auto& [g, segs] : by_object) {
    int big = 0;
    for (const auto& [l, n] : segs)
      if (n > object_points[g] / 20) {
        ++big;
        ++objects_in_segment[l];
      }
    out.cut_objects += big > 1 ? 1 : 0;
  }
  for (const auto& [l, n] : objects_in_segment) out.joined_segments += n > 1 ? 1 : 0;
  return out;
}

// The four ways a segmentation of stacked objects goes wrong, as small exact
// scenes: two boxes touching side by side (different heights), a box on a
// box, an upright cylinder (top disk and side) and a hemispherical bowl.
Scene touching_boxes() {
  Scene s;
  add_table(s);
  add_box(s, {0.11, 0.05, 0}, {0.12, 0.14, 0.06}, 1);
  add_box(s, {0.23, 0.05, 0}, {0.12, 0.14, 0.10}, 2);
  // Where they touch, box 2's face towards the camera and box 1's far face are hidden.
  drop_points(s, [](const Eigen::Vector3d& p, int g) { return g == 2 && p.x() < 0.171 && p.z() < kTable + 0.06; });
  drop_points(s, [](const Eigen::Vector3d& p, int g) { return g == 1 && p.x() > 0.169; });
  return s;
}

Scene box_on_box() {
  Scene s;
  add_table(s);
  add_box(s, {0.15, 0.05, 0}, {0.20, 0.20, 0.06}, 1);
  // Box 1's top under box 2 is hidden; box 2 is a box on the table lifted by box 1's height.
  drop_points(s, [](const Eigen::Vector3d& p, int g) {
    return g == 1 && std::abs(p.x() - 0.15) < 0.05 && std::abs(p.y() - 0.05) < 0.05 && p.z() > kTable + 0.059;
  });
  Scene top;
  add_box(top, {0.15, 0.05, 0}, {0.10, 0.10, 0.06}, 2);
  for (std::size_t i = 0; i < top.cloud.positions.size(); ++i)
    if (top.truth[i] == 2) s.add(top.cloud.positions[i] + Eigen::Vector3d(0, 0, 0.06), 2);
  return s;
}

Scene upright_cylinder() {
  Scene s;
  add_table(s);
  add_upright_cylinder(s, 0.15, 0.05, 0.04, 0.15, 1);
  return s;
}

Scene bowl() {
  Scene s;
  add_table(s);
  add_bowl(s, 0.12, 0.05, 0.08, 1);
  return s;
}

TEST(Segment, FailureModeScenesNeverJoinTwoObjects) {
  // The default merging (S2's fused distance) keeps every object apart from
  // every other in all four scenes, but cuts the 90-degree convex edges
  // (box faces, the cylinder's top from its side) and the bowl's concave
  // inside into pieces: doc/segment.md, known limits.
  for (const auto& [name, scene] : {std::pair{"touching boxes", touching_boxes()}, std::pair{"box on box", box_on_box()},
                                    std::pair{"upright cylinder", upright_cylinder()}, std::pair{"bowl", bowl()}}) {
    const SegmentResult r = segment_instances(scene.cloud, scene_params());
    expect_renumbered(r);
    const Split sp = splits(scene, r);
    EXPECT_EQ(sp.joined_segments, 0) << name;
    EXPECT_GE(r.instances, 1u) << name;
  }
}

TEST(Segment, ConvexCreasesAndBorderVoteGiveOneSegmentPerObject) {
  // With MergeParams::convex_passes and border_vote 0.3 the faces of each
  // box and the cylinder's top and side join across their convex edges,
  // while the concave contact between the boxes still separates them.
  SegmentParams p = scene_params();
  p.merge.convex_passes = true;
  p.merge.border_vote = 0.3;
  for (const auto& [name, scene, objects] :
       {std::tuple{"touching boxes", touching_boxes(), 2u}, std::tuple{"upright cylinder", upright_cylinder(), 1u}}) {
    const SegmentResult r = segment_instances(scene.cloud, p);
    const Split sp = splits(scene, r);
    EXPECT_EQ(r.instances, objects) << name;
    EXPECT_EQ(sp.cut_objects, 0) << name;
    EXPECT_EQ(sp.joined_segments, 0) << name;
    const auto m = match(scene.truth, r.labels);
    // (The refinement drops points along the sharp edges: recall 0.78-0.89.)
    for (const auto& [g, mm] : m) EXPECT_GT(mm.recall, 0.7) << name << " object " << g;
  }
  // The default cuts both (their faces are separate segments).
  for (const Scene& scene : {touching_boxes(), upright_cylinder()})
    EXPECT_GT(splits(scene, segment_instances(scene.cloud, scene_params())).cut_objects, 0);
}

TEST(Segment, EmptyAndPlaneOnlyCloudsGiveZeroInstances) {
  const SegmentResult empty = segment_instances(PointCloud{}, scene_params());
  EXPECT_EQ(empty.instances, 0u);
  EXPECT_TRUE(empty.labels.empty());
  Scene s;
  add_table(s);
  const SegmentResult plane = segment_instances(s.cloud, scene_params());
  EXPECT_EQ(plane.labels.size(), s.cloud.size());
  EXPECT_TRUE(plane.plane_found);
  // A noisy plane leaves at most a few outlier voxels, never an instance of size.
  std::size_t labelled = 0;
  for (const auto l : plane.labels) labelled += l > 0;
  EXPECT_LT(double(labelled), 0.001 * double(s.cloud.size()));
  // Derived voxel and seed sizes work on it too.
  const SegmentResult derived = segment_instances(s.cloud, SegmentParams{});
  const double spacing = median_spacing(NeighborIndex(s.cloud.positions));
  EXPECT_NEAR(derived.voxel_size, 5.0 * spacing, 1e-9 * spacing);
  EXPECT_DOUBLE_EQ(derived.seed_size, 4.0 * derived.voxel_size);
}

TEST(Segment, BadParametersThrow) {
  Scene s;
  add_table(s, 0.05);
  auto bad = [&](auto change) {
    SegmentParams p = scene_params();
    change(p);
    EXPECT_THROW((void)segment_instances(s.cloud, p), InvalidArgument);
  };
  bad([](SegmentParams& p) { p.voxel_size = -1; });
  bad([](SegmentParams& p) { p.voxel_size = std::nan(""); });
  bad([](SegmentParams& p) { p.seed_size = 0.005; });  // below the voxel
  bad([](SegmentParams& p) { p.plane_threshold = 0; });
  bad([](SegmentParams& p) { p.merge.threshold = 0; });
  bad([](SegmentParams& p) { p.merge.concavity_tolerance_deg = 95; });
  bad([](SegmentParams& p) { p.vccs.max_iterations = 0; });
  bad([](SegmentParams& p) { p.vccs.spatial_weight = 0, p.vccs.normal_weight = 0; });
  bad([](SegmentParams& p) { p.mls.residual_sigma = -1; });
  bad([](SegmentParams& p) { p.normal_k = 2; });
  bad([](SegmentParams& p) { p.mls.member_sigma = -1; });
  bad([](SegmentParams& p) { p.mls.member_floor = std::nan(""); });
  bad([](SegmentParams& p) { p.mls.min_fit_points = -1; });
  bad([](SegmentParams& p) { p.bridge.min_nodes = 5; });
  bad([](SegmentParams& p) { p.bridge.max_gap = 0; });
  bad([](SegmentParams& p) { p.bridge.max_radius = 0.1; });  // below min_radius
  bad([](SegmentParams& p) { p.bridge.min_occluded = 1.5; });
  bad([](SegmentParams& p) { p.bridge.max_axis_angle_deg = std::nan(""); });
  bad([](SegmentParams& p) { p.bridge.max_junction_angle_deg = 91.0; });
  EXPECT_THROW((void)parse_merge_method("watershed"), InvalidArgument);
  EXPECT_THROW((void)parse_merge_method("euclidean"), InvalidArgument) << "a SegmentMethod, not a merging";
  EXPECT_EQ(parse_merge_method(to_string(MergeMethod::Lccp)), MergeMethod::Lccp);
  EXPECT_EQ(parse_segment_method(to_string(SegmentMethod::Euclidean)), SegmentMethod::Euclidean);
  EXPECT_THROW((void)parse_segment_method("fused"), InvalidArgument);
  bad([](SegmentParams& p) { p.method = static_cast<SegmentMethod>(7); });
}

Scene pile_scene() {
  Scene s;
  add_table(s, 0.3);
  add_dome(s, {-0.14, 0.0}, 0.1, 0.05, 1);
  add_dome(s, {0.03, 0.0}, 0.1, 0.05, 2);  // touches dome 1
  add_cylinder(s, 0.21, 0.06, 0.2, 3);
  return s;
}

TEST(Segment, SameLabelsForAnyThreadCount) {
  const Scene s = pile_scene();
  const std::pair<SegmentMethod, MergeMethod> methods[] = {{SegmentMethod::Supervoxels, MergeMethod::Fused},
                                                            {SegmentMethod::Supervoxels, MergeMethod::Lccp},
                                                            {SegmentMethod::Euclidean, MergeMethod::Fused}};
  for (const auto& [method, merge] : methods) {
    SegmentParams p = scene_params();
    p.method = method;
    p.merge.method = merge;
    SegmentResult one, many;
    {
      const ThreadLimit t(1);
      one = segment_instances(s.cloud, p);
    }
    {
      const ThreadLimit t(4);
      many = segment_instances(s.cloud, p);
    }
    EXPECT_EQ(one.labels, many.labels) << to_string(method) << " " << to_string(merge);
    EXPECT_EQ(one.kept_points, many.kept_points);
  }
}

TEST(Segment, RescaledAndOffsetInputGivesTheSameLabels) {
  const Scene s = pile_scene();
  const SegmentResult ref = segment_instances(s.cloud, scene_params());
  ASSERT_GE(ref.instances, 2u);
  // Millimetres: every length x 1000.
  PointCloud mm = s.cloud;
  for (auto& p : mm.positions) p *= 1000.0;
  SegmentParams pm = scene_params();
  pm.voxel_size *= 1000.0;
  pm.seed_size *= 1000.0;
  const SegmentResult rm = segment_instances(mm, pm);
  EXPECT_EQ(rm.instances, ref.instances);
  // Far from the origin (camera moved along): labels agree on all but a few
  // points (voxel boundaries move by rounding).
  PointCloud far = s.cloud;
  const Eigen::Vector3d offset(4.0e5, -3.0e5, 1.0e3);
  for (auto& p : far.positions) p += offset;
  SegmentParams pf = scene_params();
  pf.viewpoint = offset;
  const SegmentResult rf = segment_instances(far, pf);
  EXPECT_EQ(rf.instances, ref.instances);
  for (const SegmentResult* r : {&rm, &rf}) {
    std::size_t differ = 0;
    for (std::size_t i = 0; i < ref.labels.size(); ++i) differ += r->labels[i] != ref.labels[i];
    EXPECT_LT(double(differ), 0.01 * double(ref.labels.size()));
  }
}

// The stages by hand on the pile: partition, connectivity, symmetry.
TEST(Segment, StagesPartitionAndConnectivity) {
  const Scene s = pile_scene();
  const SegmentParams p = scene_params();
  const Voxels vox = voxel_grid(s.cloud.positions, VoxelGridParams{p.voxel_size});
  std::vector<std::uint32_t> all(vox.size());
  for (std::size_t i = 0; i < all.size(); ++i) all[i] = static_cast<std::uint32_t>(i);
  NormalParams np;
  np.k = 10;
  const auto normals = estimate_normals(vox.centroids, np);
  const VoxelGraph g = voxel_graph(vox, all, normals);
  // 26-adjacency symmetric, checked against the coordinates.
  for (std::size_t i = 0; i < g.size(); ++i)
    for (const auto j : g.of(i)) {
      EXPECT_LE((g.coords[i] - g.coords[j]).cwiseAbs().maxCoeff(), 1);
      const auto back = g.of(j);
      EXPECT_TRUE(std::binary_search(back.begin(), back.end(), static_cast<std::uint32_t>(i)));
    }
  const VccsParams vp;
  const double seed = p.seed_size;
  const auto seeds = seed_vccs(g, seed, vp);
  ASSERT_GT(seeds.size(), 10u);
  EXPECT_THROW((void)seed_vccs(g, 0.0, vp), InvalidArgument);
  EXPECT_THROW((void)seed_vccs(g, 0.5 * g.voxel_size, vp), InvalidArgument) << "seed below the voxel";
  EXPECT_THROW((void)grow_vccs(g, seeds, std::nan(""), vp), InvalidArgument);
  const VccsSupervoxels sv = grow_vccs(g, seeds, seed, vp);
  ASSERT_EQ(sv.size(), seeds.size());
  // Every node in at most one supervoxel; counts add up; every supervoxel is
  // connected in the voxel graph and within reach of its centre.
  std::vector<std::uint32_t> count(sv.size(), 0);
  std::size_t unassigned = 0;
  for (std::size_t i = 0; i < g.size(); ++i) {
    if (sv.node_labels[i] < 0) {
      ++unassigned;
      continue;
    }
    const auto l = static_cast<std::size_t>(sv.node_labels[i]);
    ++count[l];
    EXPECT_LE((g.centroids[i] - sv.centres[l]).norm(), 2.0 * vp.reach_factor * seed);
  }
  EXPECT_EQ(unassigned, sv.unassigned);
  EXPECT_EQ(count, sv.node_counts);
  for (std::size_t l = 0; l < sv.size(); ++l) {
    std::vector<char> seen(g.size(), 0);
    std::vector<std::uint32_t> stack;
    std::size_t start = 0;
    while (sv.node_labels[start] != static_cast<std::int32_t>(l)) ++start;
    stack.push_back(static_cast<std::uint32_t>(start));
    seen[start] = 1;
    std::size_t reached = 0;
    while (!stack.empty()) {
      const auto v = stack.back();
      stack.pop_back();
      ++reached;
      for (const auto u : g.of(v))
        if (!seen[u] && sv.node_labels[u] == static_cast<std::int32_t>(l)) {
          seen[u] = 1;
          stack.push_back(u);
        }
    }
    EXPECT_EQ(reached, sv.node_counts[l]) << "supervoxel " << l << " is not connected";
  }
  // Adjacency symmetric and only between touching supervoxels.
  for (std::size_t a = 0; a < sv.size(); ++a)
    for (const auto b : sv.adjacency.of(a)) {
      EXPECT_NE(a, b);
      const auto back = sv.adjacency.of(b);
      EXPECT_TRUE(std::binary_search(back.begin(), back.end(), static_cast<std::uint32_t>(a)));
    }
  // Refinement keeps a subset of the supervoxel points; patches and merge.
  const Patches patches = refine_mls(s.cloud.positions, vox.point_to_voxel, g, sv, Eigen::Vector3d::Zero(), seed);
  EXPECT_EQ(patches.input_points, s.cloud.size() - [&] {
    std::size_t out = 0;
    for (std::size_t i = 0; i < s.cloud.size(); ++i) {
      const auto node = std::lower_bound(g.voxel.begin(), g.voxel.end(), vox.point_to_voxel[i]) - g.voxel.begin();
      out += sv.node_labels[static_cast<std::size_t>(node)] < 0;
    }
    return out;
  }());
  EXPECT_GT(patches.kept_fraction(), 0.8);
  EXPECT_LE(patches.kept_points, patches.input_points);
  for (std::size_t s2 = 0; s2 < patches.size(); ++s2) EXPECT_NEAR(patches.normals[s2].norm(), 1.0f, 1e-5f);
  const MergeResult m = merge_patches(patches, seed);
  // Each instance is a connected set of patches in the patch adjacency.
  for (std::size_t inst = 0; inst < m.instances; ++inst) {
    std::vector<std::uint32_t> members;
    for (std::size_t q = 0; q < patches.size(); ++q)
      if (m.patch_instance[q] == static_cast<std::int32_t>(inst)) members.push_back(static_cast<std::uint32_t>(q));
    ASSERT_FALSE(members.empty());
    std::set<std::uint32_t> reached{members[0]};
    std::vector<std::uint32_t> stack{members[0]};
    while (!stack.empty()) {
      const auto v = stack.back();
      stack.pop_back();
      for (const auto u : patches.adjacency.of(v))
        if (m.patch_instance[u] == static_cast<std::int32_t>(inst) && reached.insert(u).second) stack.push_back(u);
    }
    EXPECT_EQ(reached.size(), members.size()) << "instance " << inst << " is not connected";
  }
}

// The cloud as one supervoxel of a 1 cm voxel grid whose voxel normals are
// all `normal`, refined with R_seed = 4 cm, the viewpoint at the origin.
Patches refine_as_one_supervoxel(const PointCloud& c, const Eigen::Vector3f& normal, const MlsParams& mp = {}) {
  const Voxels vox = voxel_grid(c.positions, VoxelGridParams{0.01});
  std::vector<std::uint32_t> all(vox.size());
  for (std::size_t j = 0; j < all.size(); ++j) all[j] = static_cast<std::uint32_t>(j);
  const VoxelGraph g = voxel_graph(vox, all, std::vector<Eigen::Vector3f>(vox.size(), normal));
  VccsSupervoxels sv;
  sv.node_labels.assign(g.size(), 0);  // everything one supervoxel
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const auto& q : c.positions) mean += q / static_cast<double>(c.size());
  sv.centres = {mean};
  sv.normals = {normal};
  sv.node_counts = {static_cast<std::uint32_t>(g.size())};
  sv.adjacency.offsets = {0, 0};
  return refine_mls(c.positions, vox.point_to_voxel, g, sv, Eigen::Vector3d::Zero(), 0.04, mp);
}

TEST(Segment, RefinementDropsPointsOffThePatchSurface) {
  // One flat patch with a few points floating 3 voxels above it (adhesion).
  PointCloud c;
  std::size_t i = 0;
  for (double y = 0; y < 0.04; y += 0.002)
    for (double x = 0; x < 0.04; x += 0.002) c.positions.emplace_back(x, y, -1.0 + jitter(i++, 0.0003));
  const std::size_t surface = c.size();
  for (int k = 0; k < 6; ++k) c.positions.emplace_back(0.01 + 0.004 * k, 0.02, -1.0 + 0.03);
  MlsParams mp;
  mp.min_neighbors = 0;  // the fit alone must drop them
  const Patches p = refine_as_one_supervoxel(c, Eigen::Vector3f::UnitZ(), mp);
  for (std::size_t j = surface; j < c.size(); ++j) EXPECT_EQ(p.point_patch[j], Patches::kNone) << j;
  std::size_t kept_surface = 0;
  for (std::size_t j = 0; j < surface; ++j) kept_surface += p.point_patch[j] == 0;
  EXPECT_GT(double(kept_surface), 0.95 * double(surface));
  EXPECT_NEAR(p.normals[0].z(), 1.0f, 1e-3f);
  EXPECT_NEAR(p.centroids[0].z(), -1.0, 1e-3);
  // Without refinement every point stays.
  mp.enabled = false;
  const Patches none = refine_as_one_supervoxel(c, Eigen::Vector3f::UnitZ(), mp);
  EXPECT_EQ(none.kept_points, c.size());
}

// A supervoxel too small to fit (fewer than MlsParams::min_fit_points after
// the radius test): its radius outliers near the plane through its points are
// candidates for the rejoin step, one far off that plane is not.
TEST(Segment, RefinementOffersTheRadiusOutliersOfAnUnfittedPatch) {
  PointCloud c;
  std::size_t i = 0;
  for (int y = 0; y < 3; ++y)
    for (int x = 0; x < 3; ++x) c.positions.emplace_back(0.002 * x, 0.002 * y, -1.0 + jitter(i++, 0.0002));
  const std::size_t cluster = c.size();  // 9 points, each with >= 3 others within R_voxel
  for (const double x : {0.03, 0.045, 0.06}) c.positions.emplace_back(x, 0.002, -1.0);  // isolated, in the plane
  const std::size_t far = c.size();
  c.positions.emplace_back(0.02, 0.03, -1.0 + 0.03);  // isolated, 3 R_voxel above it
  MlsParams mp;
  const Patches p = refine_as_one_supervoxel(c, Eigen::Vector3f::UnitZ(), mp);
  ASSERT_LT(cluster, static_cast<std::size_t>(mp.min_fit_points));
  for (std::size_t j = 0; j < cluster; ++j) EXPECT_EQ(p.point_patch[j], 0) << j;
  for (std::size_t j = cluster; j < far; ++j) {
    EXPECT_EQ(p.point_patch[j], Patches::kNone) << j;
    EXPECT_EQ(p.point_candidate[j], 0) << j;
  }
  EXPECT_EQ(p.point_patch[far], Patches::kNone);
  EXPECT_EQ(p.point_candidate[far], Patches::kNone);
  EXPECT_EQ(p.kept_points, cluster);
  mp.member_radius_outliers = false;
  const Patches q = refine_as_one_supervoxel(c, Eigen::Vector3f::UnitZ(), mp);
  for (std::size_t j = cluster; j < c.size(); ++j) EXPECT_EQ(q.point_candidate[j], Patches::kNone) << j;
}

// A flat patch seen exactly edge-on (the viewpoint in its plane): which side
// faces the viewpoint is decided by rounding, so the patch normal takes the
// side of the supervoxel's voxel normal instead.
TEST(Segment, RefinementOrientsAnEdgeOnPatchLikeItsVoxelNormal) {
  PointCloud c;
  for (int y = 0; y < 10; ++y)
    for (int x = 0; x < 10; ++x) c.positions.emplace_back(0.1 + 0.002 * x, 0.002 * y, 0.0);
  for (const float sign : {1.0f, -1.0f}) {
    // The viewpoint (the origin) lies in the plane z = 0 of the patch.
    const Patches p = refine_as_one_supervoxel(c, Eigen::Vector3f(0, 0, sign));
    ASSERT_EQ(p.kept_points, c.size());
    EXPECT_NEAR(p.normals[0].z(), sign, 1e-4f);
  }
}

TEST(Segment, ConvexityTest) {
  // Box edge seen from above: top patch and side patch -> convex.
  const Eigen::Vector3d top(-0.02, 0, 0), side(0, 0, -0.02);
  const Eigen::Vector3f up = Eigen::Vector3f::UnitZ(), out = Eigen::Vector3f::UnitX();
  EXPECT_TRUE(is_convex(top, up, side, out, 10.0, true));
  EXPECT_TRUE(is_convex(side, out, top, up, 10.0, true));  // symmetric
  // Box side standing on a table patch -> concave.
  const Eigen::Vector3d table(0.02, 0, 0), wall(0, 0, 0.02);
  EXPECT_FALSE(is_convex(table, up, wall, out, 10.0, true));
  EXPECT_FALSE(is_convex(wall, out, table, up, 10.0, true));
  // Slightly concave but within the tolerance -> convex.
  const Eigen::Vector3f tilted = Eigen::Vector3f(std::sin(0.05f), 0, std::cos(0.05f));
  EXPECT_TRUE(is_convex(Eigen::Vector3d(-0.02, 0, 0), tilted, Eigen::Vector3d(0.02, 0, 0), up, 10.0, true) ||
              is_convex(Eigen::Vector3d(0.02, 0, 0), tilted, Eigen::Vector3d(-0.02, 0, 0), up, 10.0, true));
  // Sanity criterion: a connection along the planes' intersection line.
  const Eigen::Vector3f a = Eigen::Vector3f(1, 0, 1).normalized(), b = Eigen::Vector3f(-1, 0, 1).normalized();
  EXPECT_FALSE(is_convex(Eigen::Vector3d(0, 0, 0), a, Eigen::Vector3d(0, 0.03, 0), b, 10.0, true));
}

// A cylinder lying along y with its upper half seen from the camera, split
// into two coaxial pieces: by a second cylinder lying across it on top (the
// occluder hides the middle), or by a real gap where the table is seen.
Scene occluded_cylinder_scene(bool occluder) {
  constexpr double kR = 0.05, kOcc = 0.04, kLength = 0.5;
  Scene s;
  add_table(s);
  const double zc = kTable + kR;
  for (double y = -kLength / 2; y <= kLength / 2; y += kStep) {
    if (std::abs(y) < kOcc + kStep) continue;  // hidden by the occluder, or the gap
    for (double th = 0.0; th <= std::numbers::pi; th += kStep / kR)
      s.add({kR * std::cos(th), y, zc + kR * std::sin(th)}, 1);
  }
  if (occluder) {
    const double zo = kTable + 2.0 * kR + kOcc;  // resting on top of the first cylinder
    for (double x = -0.15; x <= 0.15; x += kStep)
      for (double th = 0.0; th <= std::numbers::pi; th += kStep / kOcc)
        s.add({x, kOcc * std::cos(th), zo + kOcc * std::sin(th)}, 2);
  }
  return s;
}

// The label holding most points of object 1 that lie in a piece (`in_piece`
// of the position), 0 if none.
template <class InPiece>
std::int32_t majority_label(const Scene& s, const std::vector<std::int32_t>& labels, InPiece in_piece) {
  std::map<std::int32_t, std::size_t> count;
  for (std::size_t i = 0; i < s.truth.size(); ++i)
    if (s.truth[i] == 1 && labels[i] > 0 && in_piece(s.cloud.positions[i])) ++count[labels[i]];
  auto best = std::max_element(count.begin(), count.end(), [](auto& x, auto& y) { return x.second < y.second; });
  return best == count.end() ? 0 : best->first;
}

// The label of the cylinder's piece on one side (y < 0 or y > 0) of the occluder.
std::int32_t piece_label(const Scene& s, const std::vector<std::int32_t>& labels, bool positive_y) {
  return majority_label(s, labels, [&](const Eigen::Vector3d& q) { return (q.y() > 0) == positive_y; });
}

// Object 1's two pieces (labels a and b) are one instance, object 2 another.
void expect_joined(const Scene& s, const SegmentResult& r, std::int32_t a, std::int32_t b) {
  const auto m = match(s.truth, r.labels);
  ASSERT_EQ(m.count(1), 1u);
  ASSERT_EQ(m.count(2), 1u);
  EXPECT_GT(a, 0);
  EXPECT_EQ(a, b);                     // both pieces in one instance
  EXPECT_GT(m.at(1).recall, 0.6);      // (the grazing sides are dropped: recall below 1)
  EXPECT_GT(m.at(1).precision, 0.99);  // and not with the occluder
  EXPECT_GT(m.at(2).precision, 0.99);
  EXPECT_NE(m.at(1).label, m.at(2).label);
}

TEST(Segment, BridgeJoinsTheCylinderPiecesAroundAnOccluder) {
  const Scene s = occluded_cylinder_scene(true);
  SegmentParams p = scene_params();
  const SegmentResult r = segment_instances(s.cloud, p);
  expect_joined(s, r, piece_label(s, r.labels, false), piece_label(s, r.labels, true));
  EXPECT_GE(r.bridged_pairs, 1u);
  // Without the bridge the pieces are separate instances (the test can fail).
  p.bridge.enabled = false;
  const SegmentResult r0 = segment_instances(s.cloud, p);
  EXPECT_NE(piece_label(s, r0.labels, false), piece_label(s, r0.labels, true));
  EXPECT_LT(match(s.truth, r0.labels).at(1).recall, 0.5);
  EXPECT_EQ(r0.bridged_pairs, 0u);
}

TEST(Segment, BridgeKeepsCoaxialPiecesApartAcrossAVisibleGap) {
  // The same two pieces, but the table is seen between them: two objects.
  const Scene s = occluded_cylinder_scene(false);
  SegmentParams p = scene_params();
  const SegmentResult r = segment_instances(s.cloud, p);
  EXPECT_EQ(r.bridged_pairs, 0u);
  // It is the line of sight that keeps them apart: the shape tests alone
  // would join them.
  p.bridge.min_occluded = 0.0;
  p.bridge.max_conflict = 1.0;
  const SegmentResult joined = segment_instances(s.cloud, p);
  EXPECT_GE(joined.bridged_pairs, 1u);
  EXPECT_EQ(piece_label(s, joined.labels, false), piece_label(s, joined.labels, true));
  std::set<std::int32_t> left, right;
  for (std::size_t i = 0; i < s.truth.size(); ++i)
    if (s.truth[i] == 1 && r.labels[i] > 0) (s.cloud.positions[i].y() < 0 ? left : right).insert(r.labels[i]);
  ASSERT_FALSE(left.empty());
  ASSERT_FALSE(right.empty());
  for (const std::int32_t l : left) EXPECT_EQ(right.count(l), 0u) << "label " << l << " spans the gap";
}

// A tee lying on the table: the run along y (radius 0.05), the branch along
// +x from the run's axis (radius 0.04, to x = 0.3), their upper halves seen
// from the camera. With `plate`, a plate held above the tee hides the junction
// (x in [-0.08, 0.13], y >= -0.02): the run is seen for y < -0.02 and the
// branch for x > 0.13, two pieces with perpendicular axes. Without it, the
// same two pieces alone on the table (no junction: the table is seen where it
// would be). Labels: 1 = tee, 2 = plate.
Scene hidden_tee_scene(bool plate) {
  constexpr double kRun = 0.05, kBranch = 0.04, kPlateZ = kTable + 2.0 * kRun + 0.03;
  const double zc = kTable + kRun;
  auto under_plate = [&](const Eigen::Vector3d& p) {  // the ray to the camera crosses the plate
    const Eigen::Vector3d q = p * (kPlateZ / p.z());
    return q.x() > -0.08 && q.x() < 0.13 && q.y() > -0.02 && q.y() < 0.3;
  };
  Scene tee;
  for (double y = -0.25; y <= 0.25; y += kStep)
    for (double th = 0.0; th <= std::numbers::pi; th += kStep / kRun) {
      const Eigen::Vector3d p(kRun * std::cos(th), y, zc + kRun * std::sin(th));
      const bool in_branch = p.x() > 0.0 && y * y + (p.z() - zc) * (p.z() - zc) < kBranch * kBranch;
      if (!in_branch && !under_plate(p)) tee.add(p, 1);
    }
  for (double x = 0.0; x <= 0.3; x += kStep)
    for (double th = 0.0; th <= std::numbers::pi; th += kStep / kBranch) {
      const Eigen::Vector3d p(x, kBranch * std::cos(th), zc + kBranch * std::sin(th));
      if (x * x + (p.z() - zc) * (p.z() - zc) >= kRun * kRun && !under_plate(p)) tee.add(p, 1);
    }
  Scene s;
  add_table(s);
  if (plate) {
    Scene t;  // the table hidden by the plate is not seen
    for (std::size_t i = 0; i < s.truth.size(); ++i)
      if (!under_plate(s.cloud.positions[i])) t.add(s.cloud.positions[i], 0);
    s = std::move(t);
  }
  for (std::size_t i = 0; i < tee.truth.size(); ++i) s.add(tee.cloud.positions[i], 1);
  if (plate)
    for (double y = -0.02; y < 0.3; y += kStep)
      for (double x = -0.08; x < 0.13; x += kStep) s.add({x, y, kPlateZ}, 2);
  return s;
}

// The label holding most points of the tee's run (x < 0.06) or branch.
std::int32_t tee_piece_label(const Scene& s, const std::vector<std::int32_t>& labels, bool branch) {
  return majority_label(s, labels, [&](const Eigen::Vector3d& q) { return (q.x() > 0.06) == branch; });
}

TEST(Segment, JunctionJoinsTheRunAndTheBranchOfATeeAroundAnOccluder) {
  const Scene s = hidden_tee_scene(true);
  SegmentParams p = scene_params();
  const SegmentResult r = segment_instances(s.cloud, p);
  expect_joined(s, r, tee_piece_label(s, r.labels, false), tee_piece_label(s, r.labels, true));
  EXPECT_GE(r.junction_pairs, 1u);
  EXPECT_GE(r.bridged_pairs, r.junction_pairs);
  // Straight cylinders only: the pieces stay apart (the test can fail).
  p.bridge.junctions = false;
  const SegmentResult r0 = segment_instances(s.cloud, p);
  EXPECT_NE(tee_piece_label(s, r0.labels, false), tee_piece_label(s, r0.labels, true));
  EXPECT_LT(match(s.truth, r0.labels).at(1).recall, 0.6);
  EXPECT_EQ(r0.junction_pairs, 0u);
}

TEST(Segment, JunctionKeepsPerpendicularPiecesApartWhenTheTableIsSeenBetween) {
  // The same two pieces with nothing over the junction: the table is seen
  // where the hidden sections would be, so they are two objects.
  const Scene s = hidden_tee_scene(false);
  SegmentParams p = scene_params();
  const SegmentResult r = segment_instances(s.cloud, p);
  EXPECT_EQ(r.junction_pairs, 0u);
  const std::int32_t run = tee_piece_label(s, r.labels, false), branch = tee_piece_label(s, r.labels, true);
  EXPECT_GT(run, 0);
  EXPECT_GT(branch, 0);
  EXPECT_NE(run, branch);
  // It is the line of sight that keeps them apart: the shape tests alone
  // would join them.
  p.bridge.min_occluded = 0.0;
  p.bridge.max_conflict = 1.0;
  const SegmentResult joined = segment_instances(s.cloud, p);
  EXPECT_GE(joined.junction_pairs, 1u);
  EXPECT_EQ(tee_piece_label(s, joined.labels, false), tee_piece_label(s, joined.labels, true));
}

// Acceptance on synthetic piles (svkit synth bin, mm, --voxel 2
// --seed 8 as in S2 Table 2), tee and elbow, seeds 1-6 (the piles the
// parameters were chosen on): S2's recognition rate (precision > 0.95) and
// the stricter one (and recall > 0.5) >= 0.95 over the instances of all piles
// together (measured 0.986 and 0.978), precision >= 0.98 as the mean over the
// piles (0.990) and on each pile of seeds 1-2. (Per pile, elbow seed 5 has
// precision 0.888: one of its 9 parts is 28 points scattered over 20 x 40 mm,
// no two within 6 mm, which no stage keeps; see doc/segment.md.)
TEST(Segment, SyntheticPilesMeetTheAccuracyTargetsWithRecall) {
  constexpr double kMinPrecision = 0.98;
  constexpr double kMinRecognition = 0.95;
  SegmentParams p;
  p.voxel_size = 2.0;
  p.seed_size = 8.0;
  std::size_t instances = 0, recognised = 0, strict = 0, piles = 0;
  double precision = 0.0;
  for (const BinPart part : {BinPart::Tee, BinPart::Elbow})
    for (const std::uint64_t seed : {1u, 2u, 3u, 4u, 5u, 6u}) {
      SynthBinParams bp;
      bp.part = part;
      bp.seed = seed;
      bp.parts = 8 + static_cast<int>((3 * seed) % 7);
      const SynthBinScene scene = synth_bin(bp);
      const SegmentResult r = segment_instances(scene.cloud, p);
      const SegmentationScore sc = score_segmentation(scene.cloud.labels, r.labels);
      ASSERT_EQ(sc.gt_instances, static_cast<std::size_t>(bp.parts));
      if (seed <= 2) {
        EXPECT_GE(sc.mean_precision, kMinPrecision) << to_string(part) << " seed " << seed;
      }
      const double n = static_cast<double>(sc.gt_instances);
      instances += sc.gt_instances;
      recognised += static_cast<std::size_t>(std::lround(sc.recognition_rate * n));
      strict += static_cast<std::size_t>(std::lround(sc.recognition_rate_with_recall * n));
      precision += sc.mean_precision;
      ++piles;
    }
  EXPECT_GE(precision / static_cast<double>(piles), kMinPrecision);
  EXPECT_GE(double(recognised) / double(instances), kMinRecognition);
  EXPECT_GE(double(strict) / double(instances), kMinRecognition);
}

// The stricter recognition rate (precision > 0.95 AND recall > 0.5: S2's
// rate alone rewards over-segmentation) on piles NOT used for choosing the
// parameters (those were tee and elbow seeds 1-6; but the junctions' reach
// rule came from looking at tee 8 part 1 here, doc/segment.md): target
// 0.95, measured 0.965 pooled over these 8 piles (83 of 86; 0.978 on seeds
// 1-6, 0.991 on 11-20, 0.973 on 21-30, 0.986 on the fresh seeds 31-40, run
// once). Each addition to S2 must raise it
// without costing precision (by more than 0.005 per pile): giving the
// refinement's near-surface points back (SegmentParams::rejoin, with the
// radius outliers of unfitted patches; 0.802 without it), joining the pieces
// of occluded cylinders (SegmentParams::bridge; 0.907 without it) and the run
// and branch of tees with a hidden junction (BridgeParams::junctions; 0.942
// with the straight bridge only). doc/segment.md has the per-pile figures.
TEST(Segment, SyntheticPilesStrictRecognitionHeldOutMeetsTarget) {
  constexpr double kMinPrecision = 0.98;        // per pile
  constexpr double kMinRecognition = 0.95;      // both rates, pooled
  SegmentParams p;
  p.voxel_size = 2.0;
  p.seed_size = 8.0;
  SegmentParams dropped = p;
  dropped.rejoin = false;
  SegmentParams unbridged = p;
  unbridged.bridge.enabled = false;
  SegmentParams straight = p;
  straight.bridge.junctions = false;
  std::size_t instances = 0, recognised = 0, strict = 0, strict_dropped = 0, strict_unbridged = 0, strict_straight = 0;
  for (const BinPart part : {BinPart::Tee, BinPart::Elbow})
    for (const std::uint64_t seed : {7u, 8u, 9u, 10u}) {
      SynthBinParams bp;
      bp.part = part;
      bp.seed = seed;
      bp.parts = 8 + static_cast<int>((3 * seed) % 7);
      const SynthBinScene scene = synth_bin(bp);
      const SegmentationScore sc = score_segmentation(scene.cloud.labels, segment_instances(scene.cloud, p).labels);
      const SegmentationScore sd =
          score_segmentation(scene.cloud.labels, segment_instances(scene.cloud, dropped).labels);
      const SegmentationScore su =
          score_segmentation(scene.cloud.labels, segment_instances(scene.cloud, unbridged).labels);
      const SegmentationScore ss =
          score_segmentation(scene.cloud.labels, segment_instances(scene.cloud, straight).labels);
      ASSERT_EQ(sc.gt_instances, static_cast<std::size_t>(bp.parts));
      EXPECT_GE(sc.mean_precision, kMinPrecision) << to_string(part) << " seed " << seed;
      EXPECT_GE(sc.mean_precision, sd.mean_precision - 0.005) << to_string(part) << " seed " << seed;
      EXPECT_GE(sc.mean_precision, su.mean_precision - 0.005) << to_string(part) << " seed " << seed;
      EXPECT_GE(sc.mean_precision, ss.mean_precision - 0.005) << to_string(part) << " seed " << seed;
      const double n = static_cast<double>(sc.gt_instances);
      instances += sc.gt_instances;
      recognised += static_cast<std::size_t>(std::lround(sc.recognition_rate * n));
      strict += static_cast<std::size_t>(std::lround(sc.recognition_rate_with_recall * n));
      strict_dropped += static_cast<std::size_t>(std::lround(sd.recognition_rate_with_recall * n));
      strict_unbridged += static_cast<std::size_t>(std::lround(su.recognition_rate_with_recall * n));
      strict_straight += static_cast<std::size_t>(std::lround(ss.recognition_rate_with_recall * n));
    }
  const double total = static_cast<double>(instances);
  EXPECT_GE(static_cast<double>(recognised) / total, kMinRecognition);
  EXPECT_GE(static_cast<double>(strict) / total, kMinRecognition);
  EXPECT_GT(strict, strict_dropped);
  EXPECT_GT(strict, strict_unbridged);
  EXPECT_GT(strict, strict_straight);
}

}  // namespace
}  // namespace svkit
