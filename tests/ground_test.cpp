// Ground and obstacle classes (ground.h) through reconstruct_lidar_frame, on
// scenes sampled on a 0.1 m grid with exact truth: flat ground with a box, a
// pole and a wall; a 10 degree ramp; a 15 cm kerb; a canopy over the road.
#include "svkit/ground.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <functional>
#include <numbers>
#include <vector>

#include <gtest/gtest.h>

#include "svkit/error.h"
#include "svkit/lidar_mesh.h"
#include "svkit/parallel.h"

namespace svkit {
namespace {

constexpr double kGround = -1.8;  // the sensor is at the origin, 1.8 m above the road
constexpr double kStep = 0.1;     // sampling

// Points with their true class and a tag naming the surface they lie on.
struct Scene {
  PointCloud cloud;
  std::vector<GroundClass> truth;
  std::vector<int> surface;
  void add(const Eigen::Vector3d& p, GroundClass c, int tag) {
    cloud.positions.push_back(p);
    truth.push_back(c);
    surface.push_back(tag);
  }
};

// The ground z = height(x, y) over [-r, r]^2, outside the footprint of the
// ego vehicle (within 2.5 m nothing is seen).
void add_ground(Scene& s, double r, const std::function<double(double, double)>& height, int tag,
                const std::function<bool(double, double)>& keep = {}) {
  for (double x = -r; x <= r; x += kStep)
    for (double y = -r; y <= r; y += kStep)
      if (std::hypot(x, y) > 2.5 && (!keep || keep(x, y))) s.add({x, y, height(x, y)}, GroundClass::Ground, tag);
}

// The faces of an axis-aligned box standing on z0 (its top too).
void add_box(Scene& s, const Eigen::Vector3d& lo, const Eigen::Vector3d& hi, int tag) {
  for (double x = lo.x(); x <= hi.x() + 1e-9; x += kStep)
    for (double z = lo.z() + kStep; z <= hi.z() + 1e-9; z += kStep) {
      s.add({x, lo.y(), z}, GroundClass::Obstacle, tag);
      s.add({x, hi.y(), z}, GroundClass::Obstacle, tag);
    }
  for (double y = lo.y(); y <= hi.y() + 1e-9; y += kStep)
    for (double z = lo.z() + kStep; z <= hi.z() + 1e-9; z += kStep) {
      s.add({lo.x(), y, z}, GroundClass::Obstacle, tag);
      s.add({hi.x(), y, z}, GroundClass::Obstacle, tag);
    }
  for (double x = lo.x(); x <= hi.x() + 1e-9; x += kStep)
    for (double y = lo.y(); y <= hi.y() + 1e-9; y += kStep) s.add({x, y, hi.z()}, GroundClass::Obstacle, tag);
}

void add_pole(Scene& s, const Eigen::Vector2d& at, double radius, double height, int tag) {
  for (double z = kGround + kStep; z <= kGround + height; z += kStep)
    for (int k = 0; k < 24; ++k) {
      const double a = 2.0 * std::numbers::pi * k / 24.0;
      s.add({at.x() + radius * std::cos(a), at.y() + radius * std::sin(a), z}, GroundClass::Obstacle, tag);
    }
}

// Share of the points with `tag` classed `c`.
double share(const Scene& s, const GroundResult& g, int tag, GroundClass c) {
  std::size_t n = 0, hit = 0;
  for (std::size_t i = 0; i < s.truth.size(); ++i)
    if (s.surface[i] == tag) {
      ++n;
      hit += g.point_class[i] == c;
    }
  EXPECT_GT(n, 0u) << "no point with tag " << tag;
  return n ? double(hit) / double(n) : 0.0;
}

LidarMeshResult run(const Scene& s, const LidarMeshParams& p = {}) { return reconstruct_lidar_frame(s.cloud, p); }

TEST(Ground, FlatGroundWithABoxAPoleAndAWall) {
  Scene s;
  enum { kRoad, kBox, kPole, kWall };
  add_ground(s, 14.0, [](double, double) { return kGround; }, kRoad);
  add_box(s, {5.0, -1.0, kGround}, {7.0, 1.0, kGround + 1.5}, kBox);
  add_pole(s, {-6.0, 4.0}, 0.1, 4.0, kPole);
  add_box(s, {-3.0, -9.0, kGround}, {6.0, -8.7, kGround + 3.0}, kWall);
  const LidarMeshResult r = run(s);
  const GroundResult& g = r.ground;
  ASSERT_EQ(g.point_class.size(), s.cloud.size());
  EXPECT_GE(share(s, g, kRoad, GroundClass::Ground), 0.99);
  // Obstacles: everything above ground_band of the default parameters.
  for (const int tag : {kBox, kPole, kWall}) EXPECT_GE(share(s, g, tag, GroundClass::Obstacle), 0.9) << tag;
  std::size_t high = 0, high_obstacle = 0;
  for (std::size_t i = 0; i < s.truth.size(); ++i)
    if (s.truth[i] == GroundClass::Obstacle && s.cloud.positions[i].z() > kGround + 0.3) {
      ++high;
      high_obstacle += g.point_class[i] == GroundClass::Obstacle;
    }
  EXPECT_EQ(high_obstacle, high) << "every obstacle point 0.3 m above the road";
  EXPECT_TRUE(g.height_estimated);
  EXPECT_NEAR(g.ground_height, kGround, 0.03);
  EXPECT_LT(g.slope_deg, 0.5);
  EXPECT_EQ(g.ground_points + g.obstacle_points + g.unknown_points, s.cloud.size());
  // The mesh carries the classes: grey ground, red obstacles.
  const auto cls = std::find_if(r.mesh.vertex_properties.begin(), r.mesh.vertex_properties.end(),
                                [](const VertexProperty& v) { return v.name == "class"; });
  ASSERT_NE(cls, r.mesh.vertex_properties.end());
  for (std::size_t v = 0; v < r.supervoxels.size(); ++v) {
    EXPECT_EQ(cls->values[v], double(static_cast<int>(g.supervoxel_class[v])));
    EXPECT_EQ(r.mesh.vertex_colors[v].r == 255, g.supervoxel_class[v] == GroundClass::Obstacle);
  }
}

TEST(Ground, ATenDegreeRampIsGround) {
  Scene s;
  enum { kRoad, kRamp, kTop };
  const double t = std::tan(10.0 * std::numbers::pi / 180.0);
  const auto height = [t](double x, double) { return kGround + t * std::clamp(x - 5.0, 0.0, 6.0); };
  add_ground(s, 14.0, height, kRoad, [](double x, double) { return x < 5.0; });
  add_ground(s, 14.0, height, kRamp, [](double x, double) { return x >= 5.0 && x < 11.0; });
  add_ground(s, 14.0, height, kTop, [](double x, double) { return x >= 11.0; });
  const GroundResult g = run(s).ground;
  for (const int tag : {kRoad, kRamp, kTop}) EXPECT_GE(share(s, g, tag, GroundClass::Ground), 0.99) << tag;
  // The ramp is reached by the growth from the sensor's foot, not joined later.
  const LidarMeshResult r = run(s);
  for (std::size_t v = 0; v < r.supervoxels.size(); ++v)
    if (r.supervoxels.centres[v].x() > 6.0) {
      EXPECT_EQ(r.ground.supervoxel_region[v], 1) << v;
    }
}

TEST(Ground, AFifteenCentimetreKerbLeavesRoadAndPavementGround) {
  Scene s;
  enum { kRoad, kPavement };
  add_ground(s, 14.0, [](double, double) { return kGround; }, kRoad, [](double, double y) { return y < 3.95; });
  add_ground(s, 14.0, [](double, double) { return kGround + 0.15; }, kPavement,
             [](double, double y) { return y >= 3.95; });
  const LidarMeshResult r = run(s);
  EXPECT_GE(share(s, r.ground, kRoad, GroundClass::Ground), 0.99);
  EXPECT_GE(share(s, r.ground, kPavement, GroundClass::Ground), 0.99);
  // A step limit below the kerb does not make the road or the pavement an
  // obstacle either (the pavement is level ground within obstacle_height).
  LidarMeshParams strict;
  strict.ground.max_step = 0.02;
  const LidarMeshResult c = run(s, strict);
  EXPECT_GE(share(s, c.ground, kRoad, GroundClass::Ground), 0.99);
  EXPECT_GE(share(s, c.ground, kPavement, GroundClass::Ground), 0.99);
}

TEST(Ground, ACanopyOverTheRoadLeavesTheRoadGround) {
  Scene s;
  enum { kRoad, kUnder, kCanopy };
  const auto under = [](double x, double y) { return x >= 6.0 && x <= 10.0 && std::abs(y) <= 2.0; };
  add_ground(s, 14.0, [](double, double) { return kGround; }, kRoad, [&](double x, double y) { return !under(x, y); });
  add_ground(s, 14.0, [](double, double) { return kGround; }, kUnder, under);
  for (double x = 6.0; x <= 10.0; x += kStep)
    for (double y = -2.0; y <= 2.0; y += kStep) s.add({x, y, kGround + 3.5}, GroundClass::Obstacle, kCanopy);
  const GroundResult g = run(s).ground;
  EXPECT_GE(share(s, g, kUnder, GroundClass::Ground), 0.99);
  EXPECT_GE(share(s, g, kRoad, GroundClass::Ground), 0.99);
  EXPECT_EQ(share(s, g, kCanopy, GroundClass::Obstacle), 1.0);
}

TEST(Ground, GivenSensorHeightAndThreadCountsAgree) {
  Scene s;
  add_ground(s, 12.0, [](double, double) { return kGround; }, 0);
  add_box(s, {4.0, 2.0, kGround}, {5.0, 3.0, kGround + 1.0}, 1);
  LidarMeshParams given;
  given.ground.sensor_height = 1.8;
  const GroundResult a = run(s).ground, b = run(s, given).ground;
  EXPECT_FALSE(b.height_estimated);
  EXPECT_DOUBLE_EQ(b.ground_height, kGround);
  EXPECT_EQ(a.point_class, b.point_class);
  GroundResult one;
  {
    const ThreadLimit limit(1);
    one = run(s).ground;
  }
  EXPECT_EQ(one.point_class, a.point_class);
  EXPECT_EQ(one.supervoxel_region, a.supervoxel_region);
}

TEST(Ground, NoGroundAndBadInput) {
  // A wall alone: nothing is level, everything in a supervoxel is an obstacle.
  Scene s;
  add_box(s, {4.0, -5.0, kGround}, {4.3, 5.0, kGround + 3.0}, 0);
  const GroundResult g = run(s).ground;
  EXPECT_EQ(g.ground_supervoxels, 0u);
  EXPECT_EQ(g.ground_points, 0u);
  EXPECT_EQ(g.plane, Eigen::Vector4d::Zero());
  const auto bad = [](const std::function<void(GroundParams&)>& set) {
    GroundParams p;
    set(p);
    EXPECT_THROW(p.validate(), InvalidArgument);
  };
  bad([](GroundParams& p) { p.max_slope_deg = 90.0; });
  bad([](GroundParams& p) { p.max_step = -0.1; });
  bad([](GroundParams& p) { p.obstacle_height = 0.0; });
  bad([](GroundParams& p) { p.ground_band = 0.5; });  // above obstacle_height
  bad([](GroundParams& p) { p.sensor_height = std::nan(""); });
  bad([](GroundParams& p) { p.seed_radius = 0.0; });
  bad([](GroundParams& p) { p.max_ground_gap = -1.0; });
  const Supervoxels none;
  const std::vector<Eigen::Vector3d> pts(2, Eigen::Vector3d::Zero());
  const std::vector<std::int32_t> ids = {0, -1};
  EXPECT_THROW((void)classify_ground(none, pts, ids, Eigen::Vector3d::Zero()), InvalidArgument) << "id out of range";
  EXPECT_THROW((void)classify_ground(none, pts, std::vector<std::int32_t>{-1}, Eigen::Vector3d::Zero()),
               InvalidArgument)
      << "one id for two points";
}

}  // namespace
}  // namespace svkit
