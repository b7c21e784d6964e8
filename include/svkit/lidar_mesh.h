#pragma once
/// \file lidar_mesh.h
/// One sparse LiDAR frame -> variable-scale supervoxels -> dual Delaunay
/// surface mesh with sharp (obstacle) supervoxels: the whole method of
/// Zhang & Nakamura 2015 ("Surface Reconstruction with Sparse Point Clouds of
/// Velodyne Sensor") as one library call, composed of the stages in
/// voxel_grid.h, supervoxels.h, sharp.h and surface.h, plus the ground and
/// obstacle classes of ground.h. `svkit mesh` runs
/// exactly this. See doc/mesh.md for the method, the parameters and figures.
///
/// \code
///   svkit::PointCloud frame = svkit::read_point_cloud("251370668.pcd");
///   svkit::LidarMeshResult r = svkit::reconstruct_lidar_frame(frame);
///   svkit::write_mesh("frame.ply", r.mesh);  // grey = ground, red = obstacle
/// \endcode
#include <cstddef>
#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "svkit/ground.h"
#include "svkit/mesh.h"
#include "svkit/point_cloud.h"
#include "svkit/progress.h"
#include "svkit/sharp.h"
#include "svkit/supervoxels.h"
#include "svkit/surface.h"
#include "svkit/topology.h"

namespace svkit {

/// All parameters: the quantities every stage shares (the sensor, the voxel
/// grid) once, then each stage's own params. Lengths are in the cloud's units
/// (metres for LiDAR); the defaults are S1's for an HDL-32E.
struct LidarMeshParams {
  /// Sensor position [m]: ranges are measured from it, normals and faces
  /// face it, the spherical domain is centred on it.
  Eigen::Vector3d sensor = Eigen::Vector3d::Zero();
  /// Points closer than this to the sensor are no-returns and skipped [m],
  /// >= 0 (HDL-32E frames store a missing return as 0,0,0, the sensor itself).
  double min_range = 0.1;
  // Step 1: space dividing.
  double voxel_size = 0.2;  ///< voxel edge [m], > 0 (S1: 0.2)
  int normal_k = 16;        ///< voxel centres in a normal's PCA neighbourhood, the voxel included [count], [3, 256]
  SeedParams seeds;            ///< step 2; seeds.seed_size >= voxel_size
  GrowParams growth;           ///< step 3; growth.k_max <= 255
  /// Step 4; discontinuous pairs are searched up to the smaller of
  /// adjacency.max_distance and surface.max_edge.
  AdjacencyParams adjacency;
  SurfaceParams surface;       ///< step 5
  SharpParams sharp;           ///< step 6
  GroundParams ground;         ///< step 7: ground and obstacle classes

  void validate() const;  ///< throws svkit::InvalidArgument naming the field
  /// Every field as a JSON object (field name -> value; nested params as
  /// objects, enums by name, vectors as arrays), as the reports print it.
  [[nodiscard]] std::string to_json() const;
};

/// Wall-clock time of each stage [ms]. `total` is the whole call, from the
/// loaded cloud to the built mesh (no file reading or writing), as in
/// SegmentTiming.
struct LidarMeshTiming {
  double voxel = 0, normals = 0, seeds = 0, clustering = 0, adjacency = 0, triangulation = 0, sharp = 0, classes = 0,
         total = 0;
};

struct LidarMeshResult {
  /// Vertices at the supervoxel centres (vertex i = supervoxel i; copies made
  /// when splitting bow ties follow), vertex normals = supervoxel normals,
  /// colours grey (ground) / red (obstacle), vertex properties
  /// `supervoxel_id` (int32), `width` (float32, metres), `class` (int32,
  /// GroundClass: 1 ground, 2 obstacle) and `sharp` (int32, 1 = sharp).
  TriangleMesh mesh;
  Supervoxels supervoxels;
  SharpResult sharp;
  GroundResult ground;  ///< per supervoxel and per point of the input cloud (Unknown for skipped points)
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
