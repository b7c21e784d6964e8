#pragma once
/// \file lidar_mesh.h
/// One sparse LiDAR frame -> variable-scale supervoxels -> dual Delaunay
/// surface mesh with sharp (obstacle) supervoxels: the whole method of
/// Zhang & Nakamura 2015 ("Surface Reconstruction with Sparse Point Clouds of
/// Velodyne Sensor") as one library call, composed of the stages in
/// voxel_grid.h, supervoxels.h, sharp.h and surface.h. `svkit mesh` runs
/// exactly this. See doc/mesh.md for the method, the parameters and figures.
///
/// \code
///   svkit::PointCloud frame = svkit::read_point_cloud("251370668.pcd");
///   svkit::LidarMeshResult r = svkit::reconstruct_lidar_frame(frame);
///   svkit::write_mesh("frame.ply", r.mesh);  // red vertices = sharp supervoxels
/// \endcode
#include <cstddef>
#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "svkit/mesh.h"
#include "svkit/point_cloud.h"
#include "svkit/progress.h"
#include "svkit/sharp.h"
#include "svkit/supervoxels.h"
#include "svkit/surface.h"
#include "svkit/topology.h"

namespace svkit {

/// All parameters, each with its unit, default and range. Lengths are in the
/// cloud's units (metres for LiDAR); the defaults are S1's for an HDL-32E.
struct LidarMeshParams {
  // Step 1: space dividing.
  double voxel_size = 0.2;  ///< voxel edge [m], > 0 (S1: 0.2)
  int normal_k = 16;        ///< voxel centres in a normal's PCA neighbourhood, the voxel included [count], >= 3
  Eigen::Vector3d sensor = Eigen::Vector3d::Zero();  ///< sensor position [m]; normals and faces face it
  /// Points closer than this to the sensor are no-returns and skipped [m],
  /// >= 0 (HDL-32E frames store a missing return as 0,0,0, the sensor itself).
  double min_range = 0.1;
  // Step 2: seeding.
  double seed_size = 1.0;         ///< seed cube edge [m], >= voxel_size (S1: 1.0)
  double seed_min_fraction = 0.3; ///< cube seeds with >= this x the median count of cubes at its range, [0, 1]
  int seed_min_voxels = 2;        ///< cubes with fewer voxels never seed [count], >= 1
  int seed_range_window = 64;     ///< cubes whose median count is the reference at a range [count], >= 1
  int seed_levels = 1;            ///< dense cubes are halved up to this many times (octree) [count], [0, 8]
  double seed_split_fill = 0.3;   ///< halve when two octants hold this x (octant / voxel)^2 voxels, >= 0
  // Step 3: clustering.
  double spatial_weight = 1.0;  ///< mu of S1 Eq. 2, >= 0
  double normal_weight = 1.0;   ///< theta of S1 Eq. 2, >= 0 (mu + theta > 0)
  double reach_factor = 1.0;    ///< voxels join within reach_factor x seed_size of a centre [ratio], > 0
  int k_initial = 4;            ///< K of the first expansion [count], >= 1
  int k_step = 4;               ///< K grows by this per expansion [count], >= 0
  int k_max = 16;               ///< largest K [count], in [k_initial, 255]
  int max_expansions = 64;      ///< cap on expansions [count], >= 1
  // Step 4: adjacency.
  double reliable_factor = 4.0;     ///< reliable distance = this x the pair's mean width (S1: 2), >= 0
  double max_gap_slope_deg = 90.0;  ///< discontinuous pairs: max angle of the gap to both tangent planes [deg], [0, 90]
  // Step 5: dual Delaunay mesh.
  Projection projection = Projection::Spherical;  ///< triangulation domain
  double max_edge = 2.0;                          ///< longest mesh edge [m], > 0 (S1: 2 x seed size)
  bool split_nonmanifold_vertices = true;         ///< split bow-tie vertices into one copy per fan
  double max_normal_deviation_deg = 68.0;         ///< drop faces deviating more from a corner's normal [deg], [0, 180]
  // Step 6: sharp supervoxels.
  double sharp_threshold = 0.99; ///< sharp when |sum of normals| < this x members, [0, 1]
  int sharp_min_voxels = 4;      ///< smaller supervoxels are not judged [count], >= 1

  void validate() const;  ///< throws svkit::InvalidArgument naming the field
  /// Every field as a JSON object (field name -> value; nested params as
  /// objects, enums by name, vectors as arrays), as the reports print it.
  [[nodiscard]] std::string to_json() const;

  [[nodiscard]] SeedParams seed_params() const;
  [[nodiscard]] GrowParams grow_params() const;
  [[nodiscard]] AdjacencyParams adjacency_params() const;
  [[nodiscard]] SurfaceParams surface_params() const;
  [[nodiscard]] SharpParams sharp_params() const;
};

/// Wall-clock time of each stage [ms]. `total` is the whole call, from the
/// loaded cloud to the built mesh (no file reading or writing), as in
/// SegmentTiming.
struct LidarMeshTiming {
  double voxel = 0, normals = 0, seeds = 0, clustering = 0, adjacency = 0, triangulation = 0, sharp = 0, total = 0;
};

struct LidarMeshResult {
  /// Vertices at the supervoxel centres (vertex i = supervoxel i; copies made
  /// when splitting bow ties follow), vertex normals = supervoxel normals,
  /// colours red (sharp) / grey, vertex properties `supervoxel_id` (int32),
  /// `width` (float32, metres) and `sharp` (int32, 1 = sharp).
  TriangleMesh mesh;
  Supervoxels supervoxels;
  SharpResult sharp;
  DualTriangulation triangulation;  ///< figures of step 5 (faces also in mesh)
  /// Per point of the input cloud (its stored order): supervoxel id, or -1 for
  /// points in no supervoxel (unassigned voxel, non-finite position).
  std::vector<std::int32_t> point_supervoxel;
  std::vector<std::uint8_t> point_sharp;  ///< per point: 1 when its supervoxel is sharp

  /// Of `mesh` (mesh_topology): vertices (all supervoxels + split copies),
  /// referenced vertices, edges, faces, boundary and non-manifold edges
  /// (always 0), edge lengths (0 without faces). The supervoxel counts are
  /// in `supervoxels` (size(), unassigned_voxels, adjacency.isolated()) and
  /// `sharp` (sharp_count).
  MeshTopology topology;
  std::size_t points = 0;          ///< points of the cloud used (finite, beyond min_range)
  std::size_t invalid_points = 0;  ///< non-finite points and no-returns within min_range (skipped)
  std::size_t voxels = 0;
  std::size_t seeds = 0;
  LidarMeshTiming timing_ms;
};

/// Runs steps 1-6 on one frame. Points with a non-finite coordinate or within
/// min_range of the sensor are skipped (and get -1 / 0 per point). An empty
/// or tiny frame gives an empty, valid mesh. `progress` gets the fraction
/// done; returning false cancels (svkit::Cancelled). Parallel where it pays;
/// the result is identical for any thread count.
[[nodiscard]] LidarMeshResult reconstruct_lidar_frame(const PointCloud& cloud, const LidarMeshParams& params = {},
                                                      const ProgressCallback& progress = {});

}  // namespace svkit
