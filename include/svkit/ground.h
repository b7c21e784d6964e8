#pragma once
/// \file ground.h
/// Ground and obstacles of a LiDAR frame from its supervoxels: what a wheel
/// can use, and what stands on or above it. The frame is in a z-up frame
/// (the sensor's spin axis), as every frame svkit reads or synthesises.
///
/// Method
/// 1. A supervoxel is *level* when the plane of its own points (centroid and
///    PCA normal; a single scan line keeps the supervoxel's normal) is within
///    max_slope_deg of +z and its points lie within max_step / 2 (rms) of it.
/// 2. The ground plane at the sensor's foot is z = sensor.z - sensor_height,
///    or, with sensor_height 0, a RANSAC plane through the level supervoxels
///    within seed_radius and half a metre below the sensor (the road around
///    a vehicle is the largest level surface there; a plane, since the
///    sensor may be tilted against the road).
/// 3. Ground grows from the level supervoxels within seed_radius on that
///    plane (within obstacle_height) through the supervoxel adjacency: a
///    level neighbour joins when the two tangent planes meet at the midpoint
///    of the centres within max_step. Planes that meet are one continuous
///    surface (a slope, a ramp); planes that do not are a step or a surface
///    above another (a car roof, a canopy over the road).
/// 4. Outwards, in passes while something joins: a supervoxel not yet ground
///    joins when it lies on the local ground, the tangent plane of the
///    horizontally nearest ground supervoxel within max_ground_gap (a level
///    one with its centre within obstacle_height of it, any other with all
///    its points within ground_band), and not above nearby ground (more than
///    obstacle_height + d tan 5 degrees above a ground centre at horizontal
///    distance d <= max_ground_gap: a roof, a box top, a canopy). Level
///    joiners grow as in 3.
/// 5. Per point: the height h above its reference plane (its own
///    supervoxel's for level ground; the local ground's for the rest; the
///    plane through all ground supervoxels when none is within
///    max_ground_gap). A point of a ground supervoxel is ground when h <=
///    obstacle_height, else an obstacle; a point of any other supervoxel is
///    an obstacle when h > ground_band, else ground. Points in no supervoxel
///    (no-returns, unassigned voxels) are unknown.
///
/// O(N + P S log S) for N points, S supervoxels and P passes of step 4;
/// deterministic (sequential growth in id order).
#include <cstddef>
#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "svkit/supervoxels.h"

namespace svkit {

/// Per-point and per-supervoxel classes; the values are those of
/// `svkit mesh --classes` files.
enum class GroundClass : std::uint8_t {
  Unknown = 0,   ///< no-return, or a point in no supervoxel
  Ground = 1,    ///< a surface a wheel can use
  Obstacle = 2,  ///< anything standing on or above the ground
};

struct GroundParams {
  /// Steepest surface that is still ground [deg], in [0, 90). Defaults for
  /// cars: 15 (a 10 degree ramp is ground; road grades stay below 10).
  double max_slope_deg = 15.0;
  /// Largest step between neighbouring ground supervoxels [m], >= 0: the gap
  /// between their tangent planes at the midpoint of the centres. 0.08: a
  /// 10-15 cm kerb is an edge of the ground region, not a slope of it.
  double max_step = 0.08;
  /// A point this far above the local ground is an obstacle [m], > 0.
  double obstacle_height = 0.25;
  /// A point of a non-ground supervoxel at most this far above the local
  /// ground is ground [m], in [0, obstacle_height] (the foot of a wall).
  double ground_band = 0.1;
  /// Sensor above the ground at its foot [m], >= 0; 0 = estimated (step 2).
  double sensor_height = 0.0;
  /// Ground seeds lie within this horizontal distance of the sensor [m], > 0.
  double seed_radius = 10.0;
  /// Local ground from supervoxels at most this far away horizontally [m], > 0.
  double max_ground_gap = 4.0;
  void validate() const;  ///< throws svkit::InvalidArgument
  /// Every field as a JSON object (field name -> value), as the reports print it.
  [[nodiscard]] std::string to_json() const;
};

struct GroundResult {
  std::vector<GroundClass> supervoxel_class;  ///< per supervoxel: Ground or Obstacle
  /// Per supervoxel: 1 when the growth from the sensor's foot reached it
  /// (step 3), 2 when it joined in step 4 (beyond a step or a gap), else 0.
  std::vector<std::uint8_t> supervoxel_region;
  std::vector<GroundClass> point_class;       ///< per point given
  /// Plane a x + b y + c z + d = 0 (unit normal, c > 0) fitted to the ground
  /// supervoxels' centres (weighted by voxels); zero without ground.
  Eigen::Vector4d plane = Eigen::Vector4d::Zero();
  double slope_deg = 0.0;      ///< of that plane against the horizontal
  double ground_height = 0.0;  ///< z of the step-2 plane below the sensor (given or estimated) [m]
  bool height_estimated = false;
  std::size_t ground_supervoxels = 0, obstacle_supervoxels = 0;
  std::size_t ground_points = 0, obstacle_points = 0, unknown_points = 0;
};

/// Classes of the supervoxels of one frame and of its points. `points` and
/// `point_supervoxel` (one supervoxel id or -1 per point) are any cloud's
/// points with their supervoxels, e.g. a cloud and
/// LidarMeshResult::point_supervoxel; `supervoxels` carries the adjacency.
[[nodiscard]] GroundResult classify_ground(const Supervoxels& supervoxels, std::span<const Eigen::Vector3d> points,
                                           std::span<const std::int32_t> point_supervoxel,
                                           const Eigen::Vector3d& sensor, const GroundParams& params = {});

}  // namespace svkit
