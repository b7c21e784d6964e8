#pragma once
/// \file segment.h
/// Instance segmentation of stacked, colourless objects seen by a depth camera
/// (S2: "An Improved Supervoxel Clustering Algorithm of 3D Point Clouds for the
/// Localization of Industrial Robots", 2022), as library stages plus the
/// pipeline `segment_instances` that `svkit segment` runs:
///
///   voxel_grid -> RANSAC plane removal -> statistical outliers (S2 Eq. 3)
///   -> PCA normals -> seed_vccs (Eq. 4-6) -> grow_vccs (Eq. 7-9)
///   -> refine_mls (Eq. 10-12) -> merge_patches (Eq. 13-20) -> rejoin of the
///   refinement's near-surface points (not in S2; SegmentParams::rejoin)
///   -> bridge_occlusions (not in S2; SegmentParams::bridge) -> labels.
///
/// Conventions
/// - Lengths in the input's units. Every threshold except the voxel and seed
///   sizes is relative to them (a ratio or an angle), so one default set serves
///   metre-scale tabletop scenes and millimetre-scale piles once the voxel and
///   seed sizes are given. Coordinates are recentred internally.
/// - Normals face the viewpoint (see SegmentParams::viewpoint), which the
///   convexity test needs.
/// - Labels: one per point of the input cloud; 0 = background (plane, outliers,
///   points dropped by the refinement and not rejoined, voxels no supervoxel reached), 1..n =
///   instances, numbered by their first point in cloud (= file) order.
/// - Deterministic: the same input and parameters give the same labels for any
///   thread count (per-supervoxel work writes its own slots; growth and merging
///   are sequential and ordered).
/// - Errors: parameters out of range throw svkit::InvalidArgument. An empty
///   cloud, a plane-only cloud or a cloud without any supervoxel is not an
///   error: it gives zero instances.
#include <cstddef>
#include <cstdint>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include <Eigen/Core>

#include "svkit/point_cloud.h"
#include "svkit/progress.h"
#include "svkit/voxel_grid.h"

namespace svkit {

// --------------------------------------------------------------------------
// The voxel graph the over-segmentation works on.

/// Selected voxels of a grid with their normals and 26-adjacency (CSR,
/// ascending, symmetric). Node i is voxel `voxel[i]` of the grid.
struct VoxelGraph {
  double voxel_size = 0.0;
  Eigen::Vector3d origin = Eigen::Vector3d::Zero();  ///< the grid's origin (seed cells align with it)
  std::vector<Eigen::Vector3i> coords;        ///< integer voxel coordinates of each node
  std::vector<std::uint32_t> voxel;           ///< grid voxel of each node, ascending
  std::vector<Eigen::Vector3d> centroids;     ///< node positions
  std::vector<Eigen::Vector3f> normals;       ///< unit normals facing the viewpoint
  std::vector<std::uint32_t> offsets;         ///< size() + 1 entries
  std::vector<std::uint32_t> neighbors;       ///< 26-neighbours among the nodes
  [[nodiscard]] std::size_t size() const { return voxel.size(); }
  [[nodiscard]] std::span<const std::uint32_t> of(std::size_t i) const {
    return {neighbors.data() + offsets[i], offsets[i + 1] - offsets[i]};
  }
};

/// The graph over `selected` voxels (ascending grid indices) of `voxels`, with
/// one normal per selected voxel. O(V log V).
[[nodiscard]] VoxelGraph voxel_graph(const Voxels& voxels, std::span<const std::uint32_t> selected,
                                     std::span<const Eigen::Vector3f> normals);

// --------------------------------------------------------------------------
// Over-segmentation (S2 Eq. 4-9).

/// The seed size R_seed [input units] is no field here: it is a scale the
/// whole pipeline shares (seeding, growth, refinement, merging, bridging), so
/// each stage takes it as an argument, > 0 and >= the graph's voxel size.
struct VccsParams {
  /// A seed candidate (the node nearest the centre of its R_seed cell) is kept
  /// when more than min_n = pi R_search^2 / (density_divisor R_voxel^2) nodes
  /// lie within R_search = R_seed / 2 (S2 Eq. 4-6: divisor 20). > 0
  double density_divisor = 20.0;
  double spatial_weight = 1.0;  ///< lambda of D = sqrt(lambda Ds^2 / (3 R_seed^2) + mu Dn^2), >= 0
  double normal_weight = 10.0;  ///< mu, Dn = 1 - |N_i . N_j|, >= 0; lambda + mu > 0 (10: measured, doc/segment.md)
  /// Nodes farther than reach_factor x R_seed from a centre never join it
  /// (S2: sqrt(3)). > 0
  double reach_factor = 1.7320508075688772;
  int max_iterations = 5;       ///< regrowths after centre updates, >= 1
  /// Stop when no centre moved more than this share of the voxel size. >= 0
  double centre_tolerance = 0.1;
  void validate() const;        ///< throws svkit::InvalidArgument
  /// Every field as a JSON object (field name -> value; nested params as
  /// objects, enums by name, vectors as arrays), as the reports print it.
  [[nodiscard]] std::string to_json() const;
};

/// Seeds (S2 Eq. 4-6): graph nodes, ascending R_seed cell order, cells of
/// edge `seed_size` aligned with the graph's origin.
[[nodiscard]] std::vector<std::uint32_t> seed_vccs(const VoxelGraph& graph, double seed_size,
                                                   const VccsParams& params = {});

/// Supervoxel adjacency (CSR, ascending, symmetric): s and t are adjacent when
/// a node of s is a 26-neighbour of a node of t.
struct PatchAdjacency {
  std::vector<std::uint32_t> offsets;
  std::vector<std::uint32_t> neighbors;
  [[nodiscard]] std::span<const std::uint32_t> of(std::size_t s) const {
    return {neighbors.data() + offsets[s], offsets[s + 1] - offsets[s]};
  }
  [[nodiscard]] std::size_t pairs() const { return neighbors.size() / 2; }
};

struct VccsSupervoxels {
  static constexpr std::int32_t kUnassigned = -1;
  std::vector<std::int32_t> node_labels;    ///< per graph node: supervoxel or kUnassigned
  std::vector<Eigen::Vector3d> centres;     ///< mean member position
  std::vector<Eigen::Vector3f> normals;     ///< normalised mean member normal (facing the viewpoint)
  std::vector<std::uint32_t> node_counts;   ///< member nodes
  PatchAdjacency adjacency;
  std::size_t seeds = 0;                    ///< seeds kept (supervoxels before empty ones were dropped)
  std::size_t unassigned = 0;               ///< nodes no supervoxel reached
  int iterations = 0;                       ///< growths run
  [[nodiscard]] std::size_t size() const { return centres.size(); }
};

/// Grows all seeds at once, layer by layer through the 26-adjacency: a node
/// reached in a layer joins the reaching supervoxel of smallest D (ties:
/// smaller id) when within reach; then centres are updated, each supervoxel
/// reseeded at its member nearest the centre, and the growth redone, until
/// the centres are stable or max_iterations. Supervoxels that end empty are
/// dropped; ids follow the seed order. O(iterations x V x 26).
[[nodiscard]] VccsSupervoxels grow_vccs(const VoxelGraph& graph, std::span<const std::uint32_t> seeds,
                                        double seed_size, const VccsParams& params = {});

// --------------------------------------------------------------------------
// Refinement (S2 Eq. 10-12).

struct MlsParams {
  bool enabled = true;           ///< false: patches are the supervoxels as grown (all points kept)
  /// Radius outlier removal inside each supervoxel: a point needs
  /// min_neighbors other points of its supervoxel within
  /// radius_factor x R_voxel. radius_factor > 0, min_neighbors >= 0 (0: off).
  double radius_factor = 1.0;
  int min_neighbors = 3;
  /// Gaussian weight width h of the MLS fit = bandwidth_factor x R_seed, > 0.
  double bandwidth_factor = 1.0;
  /// A point is dropped when its distance to the fitted quadratic exceeds
  /// max(residual_sigma x robust sigma of the patch, residual_floor x R_voxel).
  double residual_sigma = 1.5;   ///< >= 0 (1.5: measured, doc/segment.md)
  double residual_floor = 0.25;  ///< >= 0
  int robust_iterations = 2;     ///< fit, drop, and refit-and-drop this many more times, >= 0
  /// Candidates: points the fit dropped that lie within max(member_sigma x
  /// sigma, member_floor x R_voxel) of the fitted surface (sigma of the last
  /// fit). segment_instances gives a candidate its patch's instance when the
  /// kept points around it agree (SegmentParams::rejoin). Both >= 0;
  /// 0 and 0 = no candidates (S2: dropped points stay dropped).
  double member_sigma = 5.0;
  /// Radius outliers near the surface are candidates too (at supervoxel
  /// borders and in sparse, grazing regions a point has few neighbours of its
  /// own supervoxel: measured, 13-17 % of the points of the synthetic piles).
  bool member_radius_outliers = true;
  /// Patches with fewer points (after the radius test) are not fitted: their
  /// centroid is the mean point, their normal the supervoxel's mean voxel
  /// normal (a quadratic has 6 unknowns; fitted to a dozen noisy points its
  /// gradient is arbitrary). >= 0; values below 6 mean 6. Their radius
  /// outliers within member_floor x R_voxel of the plane through the mean
  /// point (normal: the patch normal) are candidates (member_radius_outliers).
  int min_fit_points = 12;
  double member_floor = 1.0;
  void validate() const;
  /// Every field as a JSON object (field name -> value; nested params as
  /// objects, enums by name, vectors as arrays), as the reports print it.
  [[nodiscard]] std::string to_json() const;
};

/// Points -> patches: the refined supervoxels.
struct Patches {
  static constexpr std::int32_t kNone = -1;
  std::vector<std::int32_t> point_patch;   ///< per input point: patch (= supervoxel id) or kNone (background, dropped)
  std::vector<std::int32_t> point_candidate;  ///< per input point: the patch of a dropped point near its surface, or kNone
  std::vector<Eigen::Vector3d> centroids;  ///< per patch: mean of the kept points on the fitted surface
  std::vector<Eigen::Vector3f> normals;    ///< per patch: surface normal at the centroid, facing the viewpoint
  std::vector<std::uint32_t> points;       ///< kept points per patch (0: the patch is empty, it never merges)
  PatchAdjacency adjacency;                ///< of the supervoxels
  std::size_t input_points = 0;            ///< points in supervoxels before refinement
  std::size_t kept_points = 0;             ///< points kept in a patch
  std::size_t radius_outliers = 0;         ///< of the dropped, removed by the radius test
  [[nodiscard]] double kept_fraction() const {
    return input_points ? static_cast<double>(kept_points) / static_cast<double>(input_points) : 0.0;
  }
  [[nodiscard]] std::size_t size() const { return centroids.size(); }
};

/// Refines every supervoxel (parallel over supervoxels): radius outliers
/// (patches with fewer than MlsParams::min_fit_points points left keep them
/// all, with the mean point and the supervoxel normal), then
/// a weighted least-squares quadratic f(x,y) = [1 x y x^2 xy y^2] alpha in the
/// supervoxel's PCA frame, weights exp(-d^2 / h^2) by the distance d to the
/// centroid (S2 Eq. 10-12), refitted robustly; points off the surface are
/// dropped, the kept ones projected onto it for the centroid, and the normal
/// taken at the centroid (bandwidth and seed-scale thresholds relative to
/// `seed_size`, the R_seed of the supervoxels). `points` are the cloud's positions, `point_voxel`
/// their grid voxel (Voxels::point_to_voxel). With params.enabled false the
/// patches are the supervoxels as they are (centroid = mean point, normal =
/// the supervoxel's normal). `viewpoint` orients the normals; a patch whose
/// plane contains the viewpoint (seen edge-on, |n . (viewpoint - mean)| <=
/// 1e-9 |viewpoint - mean|) takes the side of the supervoxel's normal.
[[nodiscard]] Patches refine_mls(std::span<const Eigen::Vector3d> points, std::span<const std::uint32_t> point_voxel,
                                 const VoxelGraph& graph, const VccsSupervoxels& supervoxels,
                                 const Eigen::Vector3d& viewpoint, double seed_size, const MlsParams& params = {});

// --------------------------------------------------------------------------
// Merging (S2 Eq. 13-20) and the baselines.

enum class MergeMethod : std::uint8_t {
  Fused,  ///< S2: delta = (1 - lambda) delta_G + lambda delta_D < threshold, convex pairs halved (+ MergeParams::convex_passes, border_vote)
  Lccp,   ///< LCCP: merge convex-connected patches (convexity + sanity criterion)
};
[[nodiscard]] std::string_view to_string(MergeMethod method);        ///< "fused", "lccp"
[[nodiscard]] MergeMethod parse_merge_method(std::string_view name);  ///< throws InvalidArgument

struct MergeParams {
  MergeMethod method = MergeMethod::Fused;
  double threshold = 0.35;           ///< a pair passes when delta < threshold (S2: 0.25-0.35; 0.35 measured), > 0
  /// Fused: a pair meeting at a convex crease passes too, whatever its
  /// delta: normals at least concavity_tolerance_deg apart and opening away
  /// from each other along the connection (is_convex without the
  /// tolerance; a step between near-parallel surfaces is no crease). The
  /// faces of one convex object meet at such edges (a box's top and front
  /// face), where delta_G is large. Off by default: with border_vote it lifts
  /// both halves of the mOSD learn split, but joins objects touching at a
  /// convex crease in a cluttered scene (test57: P 0.99 / RR+ 1.00 -> 0.95 /
  /// 0.90; doc/segment.md).
  bool convex_passes = false;
  /// Fused: passing pairs are taken in ascending delta and join their two
  /// regions only when at least this share of all adjacent pairs between the
  /// regions pass, [0, 1]: two objects touching along a contact have many
  /// failing pairs there, and one or two passing ones (noise, a singular
  /// connection) do not join them. 0 (default): every passing pair joins,
  /// S2's union-find (doc/segment.md: measured both ways).
  double border_vote = 0.0;
  /// LCCP: a concave pair still counts as convex when its normals differ by
  /// less than this [deg], [0, 90] (LCCP default 10).
  double concavity_tolerance_deg = 10.0;
  bool sanity_criterion = true;      ///< LCCP's sanity test (singular connections are not convex)
  void validate() const;
  /// Every field as a JSON object (field name -> value; nested params as
  /// objects, enums by name, vectors as arrays), as the reports print it.
  [[nodiscard]] std::string to_json() const;
};

/// Is the connection of patches s -> t convex (LCCP convexity test, plus the
/// sanity criterion when asked)? Positions and unit normals facing the viewer.
[[nodiscard]] bool is_convex(const Eigen::Vector3d& xs, const Eigen::Vector3f& ns, const Eigen::Vector3d& xt,
                             const Eigen::Vector3f& nt, double concavity_tolerance_deg, bool sanity_criterion);

struct MergeResult {
  std::vector<std::int32_t> patch_instance;  ///< per patch: instance 0..n-1, or -1 for empty patches
  std::size_t instances = 0;
  std::size_t pairs = 0;          ///< adjacent pairs of non-empty patches
  std::size_t merged_pairs = 0;   ///< pairs below the threshold / convex
  std::size_t convex_pairs = 0;
  double lambda = 0.0;            ///< the adaptive weight of Eq. 20 (fused)
};

/// Merges adjacent patches into instances, each a connected set of patches.
/// delta_D is measured in units of R_seed (`seed_size`), so the threshold does
/// not depend on the input's units. Instance ids follow the lowest patch id.
/// O(P log P).
[[nodiscard]] MergeResult merge_patches(const Patches& patches, double seed_size, const MergeParams& params = {});

// --------------------------------------------------------------------------
// Bridging occlusions (not in S2).

/// An object partly hidden behind another one is seen in separate pieces,
/// which no merge of adjacent patches can join. bridge_occlusions joins two
/// instances when (1) each is a cylinder piece (axis from the normals: the
/// direction they are all perpendicular to; circle fit across it, normals
/// radial), (2) the pieces are coaxial with equal radii and one cylinder fits
/// their union about as well as each piece alone, (3) they follow each other
/// along the axis with a hidden section between them (a gap, not an overlap),
/// and (4) along that section the hypothesised cylinder surface is hidden
/// from the viewpoint: the depth image has nearer points there (the
/// occluder), not the table or some other surface seen through or at the
/// cylinder's depth. No knowledge of the parts: only the line of sight.
/// With `junctions`, two pieces that are no coaxial pair are also joined as
/// the run and the branch of one tee with a hidden junction: perpendicular
/// axes (within max_junction_angle_deg) that meet (closest distance <= half
/// the branch radius) at a point X on the run's axis beyond the end of the
/// branch piece, the branch at most max_radius_ratio x thicker than the run
/// and at least half as thick, the junction hidden (the branch's end at least
/// one voxel short of the run's surface, or X +- the branch radius beyond the
/// run piece: a branch seen reaching a run seen across the junction, the
/// contact of two different parts end to side, is never joined), and the
/// hypothesised surfaces hidden as in (4): the branch from its end to the
/// run's surface, and the run from its end through the junction where that
/// lies beyond the run piece, each hidden section at most max_gap radii of
/// its tube long.
struct BridgeParams {
  bool enabled = true;
  bool junctions = true;             ///< also join tee junctions (above); false: straight cylinders only
  int min_nodes = 20;                ///< voxels of a piece (fewer: no reliable cylinder), >= 6
  double max_fit_rms = 0.35;         ///< circle-fit rms of a piece and of the union [x R_voxel], > 0
  double max_union_rms_ratio = 1.5;  ///< union rms <= this x the larger piece's rms + 0.1 R_voxel, >= 1
  double min_radial = 0.8;           ///< mean cosine between the normals and the radial direction, (0, 1]
  double max_axis_angle_deg = 12.0;  ///< between the pieces' axes, [0, 90]
  /// Junctions: between the run's and the branch's axes and 90 degrees, [0, 90]
  /// (5: the pieces' axes are good to a few degrees, measured on seeds 1-6)
  double max_junction_angle_deg = 5.0;
  double max_radius_ratio = 1.25;    ///< larger / smaller radius of the pieces and the union, >= 1
  double min_radius = 0.5;           ///< cylinder radius [x R_seed], > 0
  double max_radius = 8.0;           ///< [x R_seed], >= min_radius (the hidden section scales with it)
  double max_gap = 3.0;              ///< hidden length along the axis [x the cylinder's radius], > 0
  double min_occluded = 0.6;         ///< share of the hidden section's samples behind nearer points, [0, 1]
  double max_conflict = 0.1;         ///< share seen through, or on another instance at the cylinder's depth, [0, 1]
  void validate() const;             ///< throws svkit::InvalidArgument
  /// Every field as a JSON object (field name -> value; nested params as
  /// objects, enums by name, vectors as arrays), as the reports print it.
  [[nodiscard]] std::string to_json() const;
};

struct BridgeResult {
  std::vector<std::int32_t> instance_map;  ///< old instance -> new instance (0..instances-1, by lowest old id)
  std::size_t instances = 0;
  std::size_t cylinders = 0;               ///< instances that passed the cylinder test
  std::size_t bridged_pairs = 0;           ///< pairs joined (junctions included)
  std::size_t junction_pairs = 0;          ///< of them, joined as a tee junction
};

/// Joins the instances that are pieces of one occluded cylinder (see
/// BridgeParams). `points` are all points of the cloud (the depth image is
/// built from them, plane and background included), `point_instance` their
/// instance or < 0, `node_instance` the instance of each node of `graph`
/// (< 0: none or mixed); the pieces' cylinders are fitted to those nodes'
/// centroids and normals. `viewpoint` is the camera. Pairs are tested in
/// ascending order and joined by union-find: deterministic, sequential.
/// O(N + P + I^2 V) for N points, I instances over V voxels and P pixels of
/// the depth image (8 bytes each; it spans the labelled points' extent at one
/// pixel per voxel size at the scene's depth, at most 4097 x 4097, and is
/// built only when some pair reaches the line-of-sight test).
[[nodiscard]] BridgeResult bridge_occlusions(std::span<const Eigen::Vector3d> points,
                                             std::span<const std::int32_t> point_instance, std::size_t instances,
                                             const VoxelGraph& graph, std::span<const std::int32_t> node_instance,
                                             const Eigen::Vector3d& viewpoint, double seed_size,
                                             const BridgeParams& params = {});

// --------------------------------------------------------------------------
// The pipeline.

/// What segment_instances clusters into instances.
enum class SegmentMethod : std::uint8_t {
  Supervoxels,  ///< S2: supervoxels, refinement, merging (SegmentParams::merge), rejoin, bridge
  Euclidean,    ///< baseline: connected components of the plane-free voxels (26-adjacency)
};
[[nodiscard]] std::string_view to_string(SegmentMethod method);          ///< "supervoxels", "euclidean"
[[nodiscard]] SegmentMethod parse_segment_method(std::string_view name);  ///< throws InvalidArgument

struct SegmentParams {
  SegmentMethod method = SegmentMethod::Supervoxels;
  /// R_voxel [input units], >= 0; 0 = 5 x the median point spacing.
  double voxel_size = 0.0;
  /// R_seed [input units], >= 0; 0 = 4 x the voxel size. Must be >= the voxel size.
  double seed_size = 0.0;
  /// RANSAC plane inlier distance [x R_voxel], > 0 (S2: 2 mm at 2 mm voxels).
  double plane_threshold = 1.0;
  int plane_iterations = 1000;        ///< >= 1
  /// The plane is removed only when it holds at least this share of the voxels, [0, 1].
  double plane_min_fraction = 0.05;
  std::uint64_t plane_seed = 1;       ///< RANSAC random seed
  int outlier_k = 6;                  ///< statistical outliers k (S2 Eq. 3); 0 = off
  double outlier_std_mul = 1.0;       ///< >= 0
  int normal_k = 8;                   ///< PCA normal neighbours over voxel centroids, >= 3
  double normal_radius = 1.5;         ///< neighbour cap [x R_voxel], > 0
  /// Normals face this point. The default, the origin, is the camera of a
  /// depth image in its own frame; when the origin lies within one seed size
  /// of the removed plane (a scene in table coordinates, e.g. `svkit synth
  /// bin`), a point high above the plane on the objects' side is used instead.
  Eigen::Vector3d viewpoint = Eigen::Vector3d::Zero();
  /// After the merging, a point the refinement dropped but found near its
  /// patch's surface (MlsParams::member_sigma, member_floor) rejoins the
  /// patch's instance when the kept points in its voxel and the voxel's
  /// 26-neighbours all belong to that instance (and there is one). false:
  /// dropped points stay background, as in S2. (doc/segment.md: measured.)
  bool rejoin = true;
  // The stages of SegmentMethod::Supervoxels (Euclidean uses none of them).
  VccsParams vccs;
  MlsParams mls;
  MergeParams merge;
  /// After the rejoin, instances that are pieces of one occluded cylinder are
  /// joined (bridge_occlusions; fused merging only). enabled = false: S2.
  BridgeParams bridge;
  void validate() const;              ///< throws svkit::InvalidArgument
  /// Every field as a JSON object (field name -> value; nested params as
  /// objects, enums by name, vectors as arrays), as the reports print it.
  [[nodiscard]] std::string to_json() const;
};

struct SegmentTiming {
  double voxel = 0, plane = 0, outliers = 0, normals = 0, supervoxels = 0, refine = 0, merge = 0, labels = 0, total = 0;
};

struct SegmentResult {
  std::vector<std::int32_t> labels;  ///< per point of the input cloud, 0 = background
  std::size_t instances = 0;
  std::size_t points = 0;
  std::size_t voxels = 0;
  std::size_t plane_voxels = 0;      ///< removed as the plane
  std::size_t outlier_voxels = 0;    ///< removed by the statistical test
  std::size_t foreground_voxels = 0;
  std::size_t seeds = 0;
  std::size_t supervoxels = 0;
  std::size_t supervoxel_points = 0; ///< points in supervoxels (before refinement)
  std::size_t kept_points = 0;       ///< after the refinement, rejoined points included
  std::size_t labelled_points = 0;   ///< points with a label >= 1
  bool plane_found = false;
  Eigen::Vector4d plane = Eigen::Vector4d::Zero();  ///< a x + b y + c z + d = 0, unit normal towards the objects
  double voxel_size = 0.0;           ///< as used (derived or given)
  double seed_size = 0.0;
  MergeResult merge;
  std::size_t bridged_pairs = 0;     ///< instance pairs joined across an occlusion (bridge_occlusions)
  std::size_t junction_pairs = 0;    ///< of them, joined as a tee junction (BridgeParams::junctions)
  SegmentTiming timing_ms;
  [[nodiscard]] double kept_fraction() const {
    return supervoxel_points ? static_cast<double>(kept_points) / static_cast<double>(supervoxel_points) : 0.0;
  }
};

/// The whole method on `cloud`. O(N log N). `progress` gets the fraction
/// done after each stage; returning false cancels (svkit::Cancelled).
[[nodiscard]] SegmentResult segment_instances(const PointCloud& cloud, const SegmentParams& params = {},
                                              const ProgressCallback& progress = {});

}  // namespace svkit
