#pragma once
/// \file registration.h
/// Rigid registration: SAC-IA coarse alignment over FPFH correspondences,
/// ICP refinement (point-to-point or point-to-plane), the pairwise pipeline
/// `register_clouds` and the per-instance pipeline `localize_instances`
/// (segmented workpieces against a template, S2).
///
/// Conventions
/// - A pose is a 4x4 rigid transform (rotation orthonormal, det +1, last row
///   0 0 0 1) mapping source coordinates into the target frame: x_t = R x_s + t.
/// - Units are the input's; every length parameter is in input units, and
///   the pipelines' automatic values are multiples of the voxel size, which
///   itself follows the data's size. Squared quantities end in `_mse`/`_sq`.
/// - Far from the origin: all estimates work on coordinates relative to
///   centroids (double precision), so a cloud near 1e6 registers as well as
///   one near 0.
/// - fitness_mse (S2 Eq. 24): mean of |R p_i + t - q_i|^2 over the pairs of a
///   source point and its nearest target point within the correspondence
///   distance; inlier_rmse = sqrt(fitness_mse); inlier_fraction = pairs /
///   source points considered.
/// - "Found nothing" (no consensus, too few points) is data: success = false
///   with a message, never an exception. Exceptions: InvalidArgument for bad
///   parameters or mismatched array lengths.
/// - Seeded and deterministic: the same input and seed give the same pose
///   for any thread count (hypotheses are drawn sequentially from a local
///   std::mt19937_64 and scored in parallel, the best chosen by (error, draw
///   order)).
#include <cstddef>
#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "svkit/fpfh.h"
#include "svkit/mesh.h"
#include "svkit/neighbors.h"
#include "svkit/point_cloud.h"
#include "svkit/progress.h"

namespace svkit {

// ---------------------------------------------------------------------------
// Rigid transforms

/// The rigid transform minimising sum |R p_i + t - q_i|^2 (Kabsch/Umeyama
/// without scale, SVD of the cross-covariance about the centroids, with the
/// reflection fix so det R = +1). Fewer than 3 pairs or collinear points:
/// the rotation is the best proper one the SVD allows (may be non-unique).
[[nodiscard]] Eigen::Matrix4d rigid_transform(std::span<const Eigen::Vector3d> p, std::span<const Eigen::Vector3d> q);

/// The nearest proper rotation (SVD, det +1) in the upper-left block; the
/// last row set to 0 0 0 1.
[[nodiscard]] Eigen::Matrix4d orthonormalize(const Eigen::Matrix4d& pose);

/// Rotation angle [deg] of pose a^-1 b and the distance between their
/// translations.
struct PoseDifference {
  double rotation_deg = 0.0;
  double translation = 0.0;
};
[[nodiscard]] PoseDifference pose_difference(const Eigen::Matrix4d& a, const Eigen::Matrix4d& b);

/// Points of `points` moved by `pose`.
[[nodiscard]] std::vector<Eigen::Vector3d> transform_points(std::span<const Eigen::Vector3d> points,
                                                            const Eigen::Matrix4d& pose);

// ---------------------------------------------------------------------------
// Nearest point within a fixed distance

/// Exact nearest point within a fixed distance `max_distance` (SAC-IA
/// scoring, ICP pairs): a hashed uniform grid of cells of edge
/// max_distance / 2, each listing every point within max_distance + half a
/// cell diagonal of its centre, nearest to the centre first, so a query
/// scans the head of one short list (it stops once the triangle inequality
/// rules the rest out). Far from the origin: cells relative to the points' minimum
/// corner, distances from differences of the (nearby) double coordinates. Build O(N (R/h)^3 log N) with ~100
/// cells per point; query O(points within ~1.4 max_distance). Meant for the
/// downsampled clouds of the pipelines (a few points per cell); for dense
/// clouds NeighborIndex is the better choice. Thread-safe queries.
class NearestWithin {
 public:
  NearestWithin() = default;
  /// Throws InvalidArgument for a non-positive or non-finite distance, a
  /// cell_fraction outside [0.25, 1], or a grid wider than 2^21 cells along
  /// an axis. `cell_fraction`: the cell edge as a share of max_distance
  /// (0.5: ~100 cells a point; 1: ~27 cells a point, a 4x cheaper build
  /// for longer lists, for grids queried only a few times per point).
  NearestWithin(std::span<const Eigen::Vector3d> points, double max_distance, double cell_fraction = 0.5);
  [[nodiscard]] std::size_t size() const { return points_.size(); }
  [[nodiscard]] bool empty() const { return points_.empty(); }
  [[nodiscard]] double max_distance() const { return max_distance_; }
  [[nodiscard]] std::span<const Eigen::Vector3d> points() const { return points_; }
  /// The nearest point with |p - q| <= max_distance (ties: the lower index):
  /// true with its index and squared distance; false when there is none.
  bool nearest(const Eigen::Vector3d& q, std::uint32_t& index, double& dist_sq) const;

 private:
  Eigen::Vector3d origin_ = Eigen::Vector3d::Zero();
  double max_distance_ = 0.0, cell_ = 1.0, inv_cell_ = 1.0;
  std::vector<Eigen::Vector3d> points_;      ///< a copy of the input (differences of nearby doubles are exact)
  std::vector<std::uint64_t> slot_key_;      ///< open-addressing table (kEmpty = free)
  std::vector<std::uint32_t> slot_begin_, slot_end_;  ///< ranges into list_
  std::vector<std::uint32_t> list_;          ///< point indices per cell, by distance to the cell centre
  std::vector<double> rho_;                  ///< those distances
  std::uint64_t mask_ = 0;
};

// ---------------------------------------------------------------------------
// A cloud prepared for registration

/// Downsampled points with normals, keypoints and their FPFH, and the
/// neighbour index over the points. A target also carries the descriptor
/// index (FeatureIndex over `features`).
struct PreparedCloud {
  std::vector<Eigen::Vector3d> points;      ///< voxel centroids
  std::vector<Eigen::Vector3f> normals;     ///< one unit normal per point
  std::vector<std::uint32_t> keypoints;     ///< indices into points, ascending
  std::vector<Fpfh> features;               ///< one per keypoint
  NeighborIndex index;                      ///< over points
  FeatureIndex feature_index;               ///< over features (targets only; empty otherwise)
  NearestWithin nearest;                    ///< over points (targets with PrepareParams::nearest_distance > 0)
  double voxel_size = 0.0;
};

struct PrepareParams {
  double voxel_size = 0.005;      ///< voxel edge [units], > 0
  double normal_radius = 0.015;   ///< normals over the neighbours within this distance [units], > 0
  int normal_k = 24;              ///< ... and at most this many neighbours, >= 3
  double feature_radius = 0.03;   ///< FPFH radius [units], > 0
  double keypoint_spacing = 0.0;  ///< one keypoint per cube of this edge [units], >= 0; 0 = every point
  Eigen::Vector3d viewpoint = Eigen::Vector3d::Zero();  ///< computed normals face it (unless outward)
  bool outward_normals = false;   ///< computed normals point away from the centroid (closed models)
  bool use_input_normals = true;  ///< keep the cloud's own normals (averaged per voxel) when it has them
  bool build_feature_index = false;  ///< also build the FeatureIndex (a target)
  /// > 0: also build the NearestWithin grid over the points for this
  /// distance (a target; SAC-IA and ICP use it when it covers their
  /// correspondence distance) [units], >= 0.
  double nearest_distance = 0.0;
  void validate() const;          ///< throws svkit::InvalidArgument
  /// Every field as a JSON object (field name -> value; nested params as
  /// objects, enums by name, vectors as arrays), as the reports print it.
  [[nodiscard]] std::string to_json() const;
};

/// Voxel downsampling, normals (the cloud's own, averaged per voxel, or PCA
/// normals oriented as asked), keypoints (the point nearest to each
/// keypoint-cube centroid) and their FPFH. O(N log N + K m log N).
[[nodiscard]] PreparedCloud prepare_cloud(const PointCloud& cloud, const PrepareParams& params);

// ---------------------------------------------------------------------------
// SAC-IA

enum class RobustLoss {
  Huber,      ///< d^2 / 2 up to the threshold, linear beyond (PCL's SAC-IA default)
  Truncated,  ///< min(d, threshold)^2
};

struct SacIaParams {
  std::uint64_t seed = 1;
  int samples = 3;                    ///< correspondences per hypothesis, >= 3
  int correspondence_k = 5;           ///< random choice among the k most similar target features, >= 1
  /// Min distance between the sample's source points [units], >= 0; 0 = none
  /// (register_clouds and localize_instances use the feature radius for 0).
  double min_sample_distance = 0.0;
  /// Truncated by default: with partial overlap (a model against one view)
  /// the Huber tail of the unseen points can outweigh the seen ones.
  RobustLoss loss = RobustLoss::Truncated;
  int max_iterations = 20000;         ///< samples drawn, >= 1 (cheap: most are pre-rejected)
  /// Pre-rejection: a sample is scored only if every distance between two of
  /// its source points and the distance between their target matches agree
  /// within this ratio (shorter / longer), in [0, 1); 0 = score every sample.
  double edge_similarity = 0.9;
  /// Early stop once the best hypothesis has this share of inliers, in (0, 1].
  double stop_inlier_fraction = 0.95;
  std::size_t max_score_points = 400;  ///< source points scored (evenly strided), >= 3
  /// Distinct best hypotheses returned (poses closer than 10 degrees and 2 x
  /// the correspondence distance count as one), for the pipelines to refine
  /// each and keep the best (near-symmetric parts: tubes), >= 1.
  int candidates = 4;
  void validate() const;               ///< throws svkit::InvalidArgument
  /// Every field as a JSON object (field name -> value; nested params as
  /// objects, enums by name, vectors as arrays), as the reports print it.
  [[nodiscard]] std::string to_json() const;
};

struct SacIaResult {
  bool success = false;                              ///< a hypothesis was scored
  Eigen::Matrix4d pose = Eigen::Matrix4d::Identity();  ///< source -> target
  double error = 0.0;            ///< mean robust loss over the scored points
  double fitness_mse = 0.0;      ///< over the scored points' inlier pairs
  std::size_t inliers = 0;       ///< scored points within max_correspondence_distance
  std::size_t scored_points = 0;
  int iterations = 0;            ///< samples drawn
  int hypotheses = 0;            ///< samples scored (passed pre-rejection)
  std::string message;           ///< why success = false
  std::vector<Eigen::Matrix4d> candidates;  ///< distinct best poses, best (= pose) first
  [[nodiscard]] double inlier_fraction() const { return scored_points ? double(inliers) / double(scored_points) : 0.0; }
};

/// Coarse alignment of `source` into `target` (target.feature_index built).
/// `max_correspondence_distance` [units], > 0, is the inlier distance and
/// the robust loss's threshold.
/// With candidates > 1 the pruning bound is the worst of the kept
/// candidates (so they are all scored completely).
/// Correspondences: each source keypoint with a valid descriptor and its
/// correspondence_k nearest target descriptors. O(K log K_t + I s log N_t)
/// for I hypotheses scored on s points; parallel and deterministic.
[[nodiscard]] SacIaResult sac_ia(const PreparedCloud& source, const PreparedCloud& target,
                                 double max_correspondence_distance, const SacIaParams& params = {});

// ---------------------------------------------------------------------------
// ICP

enum class IcpMethod { PointToPoint, PointToPlane };

/// The weight of a pair in ICP as a function of its residual r (the
/// point-to-plane distance, or the point distance for point-to-point) and
/// the kernel scale c (iteratively reweighted least squares):
enum class RobustKernel {
  None,          ///< w = 1 (plain least squares)
  Huber,         ///< w = 1 for |r| <= c, c / |r| beyond
  Tukey,         ///< w = (1 - (r/c)^2)^2 for |r| < c, 0 beyond
  GemanMcClure,  ///< w = (c^2 / (c^2 + r^2))^2
};

struct IcpParams {
  IcpMethod method = IcpMethod::PointToPlane;  ///< point-to-plane needs target normals
  int max_iterations = 50;                     ///< >= 1
  RobustKernel kernel = RobustKernel::None;    ///< pair weights (see RobustKernel)
  /// Kernel scale c [units], >= 0; 0 = a third of the correspondence distance.
  double kernel_scale = 0.0;
  /// Converged when the fitness MSE changes by less than this share between
  /// two iterations, or the increment moves no point of the source's extent
  /// by more than this share of that extent; in (0, 1).
  double relative_tolerance = 1e-6;
  void validate() const;  ///< throws svkit::InvalidArgument
  /// Every field as a JSON object (field name -> value; nested params as
  /// objects, enums by name, vectors as arrays), as the reports print it.
  [[nodiscard]] std::string to_json() const;
};

struct IcpResult {
  Eigen::Matrix4d pose = Eigen::Matrix4d::Identity();  ///< source -> target
  double fitness_mse = 0.0;   ///< at the final pose
  double inlier_rmse = 0.0;   ///< sqrt(fitness_mse)
  std::size_t inliers = 0;    ///< pairs within the correspondence distance at the final pose
  double inlier_fraction = 0.0;
  int iterations = 0;
  bool converged = false;
  std::string message;        ///< why not converged (too few pairs, ...)
};

/// ICP of `source` onto the points of `target` from `initial`; pairs
/// farther apart than `max_correspondence_distance` [units], > 0, are
/// ignored. Target normals (one per target point) are needed for
/// point-to-plane (empty: point-to-point is used). O(iterations x N log M),
/// parallel, deterministic.
[[nodiscard]] IcpResult icp(std::span<const Eigen::Vector3d> source, const NeighborIndex& target,
                            std::span<const Eigen::Vector3f> target_normals, const Eigen::Matrix4d& initial,
                            double max_correspondence_distance, const IcpParams& params = {});
/// The same with the pairs from a NearestWithin grid over the target points
/// (its max_distance >= max_correspondence_distance, else InvalidArgument);
/// the same result up to rounding, several times faster on downsampled
/// clouds.
[[nodiscard]] IcpResult icp(std::span<const Eigen::Vector3d> source, const NearestWithin& target,
                            std::span<const Eigen::Vector3f> target_normals, const Eigen::Matrix4d& initial,
                            double max_correspondence_distance, const IcpParams& params = {});

/// fitness_mse, inliers and inlier_fraction of `source` moved by `pose`
/// against `target`, with the given correspondence distance.
struct Fitness {
  double fitness_mse = 0.0;
  std::size_t inliers = 0;
  double inlier_fraction = 0.0;
};
[[nodiscard]] Fitness evaluate_fitness(std::span<const Eigen::Vector3d> source, const NeighborIndex& target,
                                       const Eigen::Matrix4d& pose, double max_correspondence_distance);
[[nodiscard]] Fitness evaluate_fitness(std::span<const Eigen::Vector3d> source, const NearestWithin& target,
                                       const Eigen::Matrix4d& pose, double max_correspondence_distance);

// ---------------------------------------------------------------------------
// Pipeline: voxel -> normals -> keypoints -> FPFH -> SAC-IA -> ICP

struct RegistrationParams {
  /// Voxel edge [units], >= 0; 0 = automatic: the smallest of the sizes
  /// diag/2000 * sqrt(2)^j that leaves at most `auto_voxel_points` source
  /// voxels (diag = source bounding-box diagonal), and at least twice the
  /// source's median point spacing.
  double voxel_size = 0.0;
  std::size_t auto_voxel_points = 2500;  ///< >= 100
  double normal_radius = 0.0;     ///< [units], >= 0; 0 = 3 x voxel
  double feature_radius = 0.0;    ///< [units], >= 0; 0 = 6 x voxel
  double keypoint_spacing = 0.0;  ///< source keypoints [units], >= 0; 0 = 2 x voxel
  double max_correspondence_distance = 0.0;  ///< SAC-IA inliers and ICP pairs [units], >= 0; 0 = 2 x voxel
  double icp_voxel_size = 0.0;    ///< ICP on clouds downsampled at this edge [units], >= 0; 0 = the voxel
  /// Fine alignment after the ICP at the voxel: `fine_scales` robust
  /// point-to-plane ICP stages on both clouds downsampled at voxels going
  /// geometrically from the voxel down to `fine_voxel_size` (the last
  /// stage at it), target normals estimated on each fine cloud (radius 3 x
  /// the stage's voxel), pairs within 2 x the stage's voxel, weights by
  /// `fine_kernel` with c = fine_kernel_scale x the stage's voxel. 0 stages = off (the pose is
  /// the ICP at the voxel, as before). >= 0, <= 8.
  int fine_scales = 1;
  /// [units], >= 0; 0 = automatic: auto_voxel_size with at most
  /// `fine_voxel_points` source voxels (so never below twice the median
  /// point spacing), and at most half the ICP voxel.
  double fine_voxel_size = 0.0;
  std::size_t fine_voxel_points = 12000;  ///< >= 100
  RobustKernel fine_kernel = RobustKernel::Tukey;
  double fine_kernel_scale = 0.5;  ///< the kernel's scale c as a share of the stage's voxel, > 0
  int fine_iterations = 30;       ///< ICP iterations per fine stage, >= 1
  /// Points within this distance of the cloud's own viewpoint (the sensor:
  /// source_viewpoint, target_viewpoint) are dropped before everything
  /// (returns from the vehicle carrying the sensor move with it and pull
  /// the pose to the identity), >= 0; 0 = keep all.
  double min_range = 0.0;
  Eigen::Vector3d source_viewpoint = Eigen::Vector3d::Zero();  ///< computed source normals face it
  Eigen::Vector3d target_viewpoint = Eigen::Vector3d::Zero();  ///< computed target normals face it
  bool icp_only = false;          ///< skip FPFH and SAC-IA: ICP from `initial`
  Eigen::Matrix4d initial = Eigen::Matrix4d::Identity();
  /// SAC-IA and ICP take max_correspondence_distance above (as resolved);
  /// sac_ia.min_sample_distance 0 means the feature radius.
  SacIaParams sac_ia;
  IcpParams icp;
  void validate() const;          ///< throws svkit::InvalidArgument
  /// Every field as a JSON object (field name -> value; nested params as
  /// objects, enums by name, vectors as arrays), as the reports print it.
  [[nodiscard]] std::string to_json() const;
};

struct RegistrationTiming {
  double prepare = 0.0, sac_ia = 0.0, icp = 0.0, fine = 0.0, total = 0.0;  ///< [ms]
};

struct RegistrationResult {
  bool success = false;            ///< a coarse pose was found (or icp_only) and ICP ran
  Eigen::Matrix4d pose = Eigen::Matrix4d::Identity();  ///< source -> target
  SacIaResult coarse;
  IcpResult fine;
  double fitness_mse = 0.0;        ///< = fine.fitness_mse (ICP clouds; the finest stage's clouds with fine_scales > 0)
  double inlier_fraction = 0.0;    ///< = fine.inlier_fraction (the fitness: share of source points paired)
  /// Share of the target's points (the same clouds as inlier_fraction) with
  /// a moved source point within the correspondence distance: with
  /// inlier_fraction, how much of each cloud the other one covers.
  double overlap = 0.0;
  double fine_voxel_size = 0.0;    ///< the last fine stage's voxel (0: no fine stage)
  std::size_t dropped_near_points = 0;  ///< source + target points within min_range
  // The settings the pipeline used (automatic ones resolved).
  double voxel_size = 0.0, normal_radius = 0.0, feature_radius = 0.0, keypoint_spacing = 0.0,
         max_correspondence_distance = 0.0, icp_voxel_size = 0.0;
  std::size_t source_points = 0, target_points = 0;        ///< after downsampling
  std::size_t source_keypoints = 0, target_keypoints = 0;
  RegistrationTiming timing_ms;
  std::vector<std::string> warnings;  ///< e.g. sizes that suggest mismatched units
  std::string message;                ///< why success = false
};

/// ICP from each SAC-IA candidate: a short screening ICP (15 iterations on
/// the source keypoints), the best by (inliers, fitness), then the full ICP
/// from it. Used by register_clouds and localize_instances. `target` is the
/// NearestWithin grid over the ICP target points (max_distance >=
/// max_correspondence_distance).
[[nodiscard]] IcpResult refine_candidates(const PreparedCloud& source, std::span<const Eigen::Vector3d> icp_source,
                                          const NearestWithin& target, std::span<const Eigen::Vector3f> target_normals,
                                          const SacIaResult& coarse, double max_correspondence_distance,
                                          const IcpParams& params = {});

/// Registers `source` into `target`'s frame. `progress` gets the fraction
/// done after the preparation, SAC-IA and ICP; returning false cancels
/// (svkit::Cancelled).
[[nodiscard]] RegistrationResult register_clouds(const PointCloud& source, const PointCloud& target,
                                                 const RegistrationParams& params = {},
                                                 const ProgressCallback& progress = {});

/// The automatic voxel size of RegistrationParams (see voxel_size).
/// O(N log N) per tried size (5 tries), plus one neighbour index.
[[nodiscard]] double auto_voxel_size(std::span<const Eigen::Vector3d> points, std::size_t max_voxels);

/// A warning text when the two clouds' bounding-box diagonals differ by more
/// than `max_ratio` (mismatched units, e.g. mm against m), else empty.
[[nodiscard]] std::string size_mismatch_warning(std::span<const Eigen::Vector3d> a, std::span<const Eigen::Vector3d> b,
                                                double max_ratio, const std::string& what_a, const std::string& what_b);

// ---------------------------------------------------------------------------
// Localisation of segmented instances against a template

/// A template cloud from a mesh: `samples` points uniform by area (seeded,
/// metrics.h sample_mesh_surface), each with its face's unit normal
/// (counter-clockwise faces: outward for a closed, consistently oriented
/// mesh). Throws InvalidArgument for samples = 0 or a mesh without area.
[[nodiscard]] PointCloud sample_mesh_points(const TriangleMesh& mesh, std::size_t samples, std::uint64_t seed = 1);

/// How localize_instances orients the normals it estimates on a segment.
enum class SegmentNormals {
  Viewpoint,  ///< towards LocalizeParams::viewpoint (the sensor)
  /// Away from the segment's centroid: no viewpoint needed. Right for the
  /// convex outside of a part seen from any side (the centroid of the seen
  /// surface lies behind it), e.g. a PLY that stores no sensor position.
  Outward,
};

struct LocalizeParams {
  /// Voxel size etc. as in register_clouds, the automatic voxel (0) taken
  /// from the template (auto_voxel_size over its points). Each segment is
  /// the source, the template the target (prepared once); the pose reported
  /// is the inverse (template -> scene). Not used here: source_viewpoint
  /// and target_viewpoint (see viewpoint), icp_voxel_size, icp_only, initial.
  RegistrationParams registration;
  Eigen::Vector3d viewpoint = Eigen::Vector3d::Zero();  ///< the scene's sensor: segment normals face it (Viewpoint)
  SegmentNormals segment_normals = SegmentNormals::Viewpoint;
  double high_match_mse = 1.2;        ///< fitness below this is a high match [units^2] (S2: 1.2 mm^2), > 0
  std::size_t min_points = 30;        ///< segments with fewer points are not registered, >= 3
  void validate() const;              ///< throws svkit::InvalidArgument
  /// Every field as a JSON object (field name -> value; nested params as
  /// objects, enums by name, vectors as arrays), as the reports print it.
  [[nodiscard]] std::string to_json() const;
};

struct InstancePose {
  std::int32_t label = 0;
  std::size_t points = 0;              ///< points of the segment
  bool success = false;                ///< registered (false: see message)
  Eigen::Matrix4d pose = Eigen::Matrix4d::Identity();  ///< template -> scene
  double fitness_mse = 0.0;            ///< segment points (full resolution) against the template points
  double inlier_fraction = 0.0;        ///< share of segment points with a template point within the distance
  bool high_match = false;             ///< fitness_mse < high_match_mse
  bool converged = false;              ///< ICP converged
  double ms = 0.0;                     ///< time for this instance
  std::string message;
  std::string rejection;               ///< why a registered pose is not a high match (verify_instance_pose); empty if it is
};

struct LocalizeResult {
  std::vector<InstancePose> instances;  ///< ascending label
  double high_registration_rate = 0.0;  ///< share of instances with a high match
  double prepare_template_ms = 0.0;
  double total_ms = 0.0;
  double voxel_size = 0.0;
  std::vector<std::string> warnings;
};

/// The verification of one instance's pose, as localize_instances scores
/// it: the segment's points moved by the inverse of `pose` (template ->
/// scene) against the template's points; a high match when some point
/// pairs and fitness_mse < params.high_match_mse. A wrong pose (e.g. the
/// template turned half a turn about an axis that is no symmetry of it)
/// leaves the segment's points off the template surface and is rejected
/// with the reason.
struct PoseVerification {
  double fitness_mse = 0.0;      ///< over the segment points with a template point within the distance
  double inlier_fraction = 0.0;  ///< share of the segment points with one
  bool high_match = false;
  std::string reason;            ///< why not a high match; empty when it is
};
[[nodiscard]] PoseVerification verify_instance_pose(std::span<const Eigen::Vector3d> segment, const NeighborIndex& part,
                                                    const Eigen::Matrix4d& pose, double max_correspondence_distance,
                                                    const LocalizeParams& params);

/// Registers every labelled segment of `scene` (labels[i] per point; labels
/// <= 0 are background) to `part`, in parallel across instances. A template
/// without normals gets outward PCA normals. Deterministic for any thread
/// count. `progress` gets the share of instances done.
[[nodiscard]] LocalizeResult localize_instances(const PointCloud& scene, std::span<const std::int32_t> labels,
                                                const PointCloud& part, const LocalizeParams& params = {},
                                                const ProgressCallback& progress = {});

}  // namespace svkit
