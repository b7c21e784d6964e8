#pragma once
/// \file supervoxels.h
/// Variable-scale supervoxels of a sparse LiDAR frame (Zhang & Nakamura 2015,
/// steps 2-4): seeds from cubes whose minimum voxel count follows the range,
/// k-means-style growth with an incremental neighbourhood size K, widths, and
/// the adjacency that the dual mesh uses (touching voxels, plus discontinuous
/// neighbours within the reliable distance). See doc/mesh.md.
///
/// All stages are deterministic: the same voxels give the same supervoxels for
/// any thread count, and ids follow the seeds' cube order.
#include <cstddef>
#include <cstdint>
#include <functional>
#include <limits>
#include <span>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "svkit/neighbors.h"
#include "svkit/progress.h"
#include "svkit/voxel_grid.h"

namespace svkit {

// --------------------------------------------------------------------------
// Step 2: variable-scale seeding.

struct SeedParams {
  double seed_size = 1.0;     ///< seed cube edge [m], > 0 and >= the voxel size (S1: 1.0)
  /// A cube seeds when it holds at least min_fraction x the reference count,
  /// the median voxel count of the `range_window` occupied cubes nearest to it
  /// in range from the sensor: what a surface at that range holds. [0, 1]
  double min_fraction = 0.3;
  int min_voxels = 2;         ///< a cube with fewer voxels never seeds [count], >= 1
  int range_window = 64;      ///< cubes in the range window [count], >= 1
  /// Variable scale where the data are dense: a cell is halved (octree) up to
  /// this many times [count], in [0, 8], never below 2 voxels of edge.
  int seed_levels = 1;
  /// A cell is halved when at least two of its octants hold split_fill x
  /// (octant edge / voxel size)^2 voxels, i.e. a surface at that share of full
  /// density [ratio], >= 0. The octants then seed with the minimum count
  /// scaled by their area (1/4 per level).
  double split_fill = 0.3;
  void validate() const;      ///< throws svkit::InvalidArgument
  /// Every field as a JSON object (field name -> value; nested params as
  /// objects, enums by name, vectors as arrays), as the reports print it.
  [[nodiscard]] std::string to_json() const;
};

struct SupervoxelSeeds {
  std::vector<std::uint32_t> voxels;     ///< seed voxel (nearest to its cube's centre), cube key order
  std::vector<Eigen::Vector3f> normals;  ///< mean normal of the seed's cube (unit)
  std::vector<float> sizes;              ///< edge of the seed's cell [m]: seed_size / 2^level
  std::size_t cubes = 0;                 ///< occupied cubes
  std::size_t dropped_cubes = 0;         ///< occupied cubes below their minimum count
  double seed_size = 0.0;                ///< [m], carried to the growth (R_seed of S1 Eq. 2)
  [[nodiscard]] std::size_t size() const { return voxels.size(); }
};

/// Seeds at the cubes of `seed_size` (aligned with the voxel grid's origin, so
/// a translation of the input moves them along). `normals` has one unit normal
/// per voxel; `sensor` [m] is the point the ranges are measured from.
/// O(V log V).
[[nodiscard]] SupervoxelSeeds seed_variable_scale(const Voxels& voxels, std::span<const Eigen::Vector3f> normals,
                                                  const Eigen::Vector3d& sensor, const SeedParams& params = {});

// --------------------------------------------------------------------------
// Step 3: growth with incremental K.

struct GrowParams {
  /// Weight mu of the spatial term of D = sqrt(mu Ds^2 / (3 R^2) + theta Dn^2)
  /// (S1 Eq. 1-2), R = the seed size. >= 0, mu + theta > 0.
  double spatial_weight = 1.0;
  double normal_weight = 1.0;  ///< weight theta of Dn = 1 - n_s . n_v, >= 0
  /// A voxel joins a supervoxel only within reach_factor x seed size of its
  /// centre [ratio], > 0. Bounds the supervoxel's size where no other seed
  /// competes (a lone wall, the far end of a ring).
  double reach_factor = 1.0;
  int k_initial = 4;       ///< K of the first expansion [count], >= 1
  int k_step = 4;          ///< K grows by this per expansion [count], >= 0
  int k_max = 16;          ///< K never exceeds this, <= the neighbour lists' k [count], >= k_initial
  int max_expansions = 64; ///< hard cap on expansions [count], >= 1
  void validate() const;   ///< throws svkit::InvalidArgument
  /// Every field as a JSON object (field name -> value; nested params as
  /// objects, enums by name, vectors as arrays), as the reports print it.
  [[nodiscard]] std::string to_json() const;
};

/// Sorted symmetric adjacency (CSR): the neighbours of supervoxel s are
/// `neighbors[offsets[s] .. offsets[s+1])`, ascending, and b is a neighbour of
/// a exactly when a is one of b. `touching[j]` is 1 when the pair has 26-
/// neighbouring voxels, 0 when it was accepted within the reliable distance.
struct SupervoxelAdjacency {
  std::vector<std::uint32_t> offsets;    ///< supervoxels + 1 entries (empty: no supervoxels)
  std::vector<std::uint32_t> neighbors;
  std::vector<std::uint8_t> touching;
  std::size_t touching_pairs = 0;        ///< undirected pairs with touching voxels
  std::size_t reliable_pairs = 0;        ///< undirected pairs accepted by distance only

  [[nodiscard]] std::span<const std::uint32_t> of(std::size_t s) const {
    return {neighbors.data() + offsets[s], offsets[s + 1] - offsets[s]};
  }
  /// True when a and b are neighbours (binary search).
  [[nodiscard]] bool contains(std::uint32_t a, std::uint32_t b) const;
  /// Supervoxels without any neighbour.
  [[nodiscard]] std::size_t isolated() const;
};

struct Supervoxels {
  static constexpr std::int32_t kUnassigned = -1;
  std::vector<std::int32_t> voxel_labels;      ///< per voxel: supervoxel id or kUnassigned
  std::vector<Eigen::Vector3d> centres;        ///< mean of the member voxel centroids [m]
  std::vector<Eigen::Vector3f> normals;        ///< normalised mean of the member normals
  /// Width [m]: the variance-equivalent length of the members along their
  /// principal axis, sqrt(12 lambda_1) of the covariance of the member
  /// centroids (the length of a ring segment, the side of a square patch), at
  /// least the voxel size. Kept as running sums updated per expansion.
  std::vector<float> widths;
  std::vector<std::uint32_t> voxel_counts;     ///< member voxels
  std::vector<std::uint32_t> point_counts;     ///< member points
  std::vector<std::uint32_t> seed_voxels;      ///< the voxel each supervoxel grew from
  std::size_t unassigned_voxels = 0;           ///< voxels no supervoxel reached
  int expansions = 0;                          ///< expansions run
  double voxel_size = 0.0;                     ///< [m], from the voxels
  SupervoxelAdjacency adjacency;               ///< filled by supervoxel_adjacency()

  [[nodiscard]] std::size_t size() const { return centres.size(); }
};

/// Grows all seeds at the same rate: in expansion t every open member of a
/// supervoxel looks at its K_t = min(k_max, k_initial + (t-1) k_step) nearest
/// voxels; an unassigned voxel goes to the supervoxel with the smallest D
/// (ties: smaller id); centres, normals and widths are updated after each
/// expansion; growth stops after two expansions that add nothing. Each voxel
/// ends in exactly one supervoxel or is counted in unassigned_voxels.
/// `lists` are neighbour lists over the voxel centroids with k >= k_max.
/// O(V k_max) work. The adjacency is left empty.
[[nodiscard]] Supervoxels grow_supervoxels(const Voxels& voxels, std::span<const Eigen::Vector3f> normals,
                                           const NeighborLists& lists, const SupervoxelSeeds& seeds,
                                           const GrowParams& params = {}, const ProgressCallback& progress = {});

// --------------------------------------------------------------------------
// Step 4: adjacency.

struct AdjacencyParams {
  /// Reliable distance = reliable_factor x the pair's mean width. A pair
  /// without touching voxels is adjacent when its centres are closer. >= 0.
  /// S1 uses 2 with its own width; with the width defined here (about the
  /// length of a ring segment) 2 leaves the ring gaps of 8-12 m unbridged,
  /// 4 was chosen by measurement (doc/mesh.md). The mesh's max_edge and the
  /// corner-normal test then bound what is actually triangulated.
  double reliable_factor = 4.0;
  /// A discontinuous pair must also lie on one surface: the line between the
  /// centres makes at most this angle with both supervoxels' tangent planes
  /// [degrees], in [0, 90]; 90 disables the test. Keeps depth jumps (a pole
  /// in front of a wall) apart while ring gaps on a surface are bridged.
  double max_gap_slope_deg = 90.0;
  /// Discontinuous pairs farther apart than this are never adjacent [m], > 0
  /// (infinity: no limit). reconstruct_lidar_frame uses the smaller of this
  /// and the mesh's max_edge: a longer pair could never become a mesh edge,
  /// and the bound keeps the search local.
  double max_distance = std::numeric_limits<double>::infinity();
  void validate() const;  ///< throws svkit::InvalidArgument
  /// Every field as a JSON object (field name -> value; nested params as
  /// objects, enums by name, vectors as arrays), as the reports print it.
  [[nodiscard]] std::string to_json() const;
};

/// Touching pairs (voxels 26-neighbours in voxel coordinates) and reliable
/// discontinuous pairs. O(V + S log S).
[[nodiscard]] SupervoxelAdjacency supervoxel_adjacency(const Voxels& voxels, const Supervoxels& supervoxels,
                                                       const AdjacencyParams& params = {});

}  // namespace svkit
