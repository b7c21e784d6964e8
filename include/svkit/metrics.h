#pragma once
/// \file metrics.h
/// How good a mesh is against the points it came from and against exact
/// ground truth:
/// - distances_to_mesh / mesh_coverage: the share of points within a
///   threshold of the mesh, overall and per range band around the sensor
///   (what `svkit mesh` reports as coverage);
/// - sample_mesh_surface / surface_accuracy: the distance from the mesh
///   surface (sampled uniformly by area, seeded) to a true surface given as
///   a distance function (synth.h has the overload for a SynthScene), as
///   quantiles;
/// - binary_scores: precision / recall of per-point flags (e.g. the sharp
///   flag against SynthLidarFrame::obstacle_flags()).
/// All results are deterministic and independent of the thread count.
#include <cstddef>
#include <cstdint>
#include <functional>
#include <span>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "svkit/mesh.h"

namespace svkit {

// ---- points to mesh ----------------------------------------------------------

/// Euclidean distance from each point to the nearest point of the mesh's
/// surface. Faces whose corners are exactly collinear count as the segment
/// they span (a point if they coincide). +infinity for every point when the
/// mesh has no face. Coordinates are recentred internally, so meshes far from
/// the origin keep their precision. O((F + N) log F), parallel over points.
/// Throws InvalidArgument when a face index is out of range.
[[nodiscard]] std::vector<double> distances_to_mesh(const TriangleMesh& mesh, std::span<const Eigen::Vector3d> points);

/// Share of `distances` that are <= threshold; 0 for no distances.
[[nodiscard]] double share_within(std::span<const double> distances, double threshold);

struct CoverageParams {
  double threshold = 0.2;       ///< a point is covered when within this distance of the mesh [m], >= 0
  double band_width = 5.0;      ///< width of the range bands [m], > 0
  double max_range = 0.0;       ///< points farther than this from the sensor are ignored [m], >= 0; 0 = none ignored
  /// Points closer than this to the sensor are ignored [m], >= 0 (returns
  /// from the vehicle carrying the sensor; no-returns at the sensor).
  double min_range = 0.0;
  Eigen::Vector3d sensor = Eigen::Vector3d::Zero();  ///< ranges are measured from here
  void validate() const;        ///< throws svkit::InvalidArgument
  /// Every field as a JSON object (field name -> value; nested params as
  /// objects, enums by name, vectors as arrays), as the reports print it.
  [[nodiscard]] std::string to_json() const;
};

/// Points and covered points in the range band [range_min, range_max).
struct RangeBand {
  double range_min = 0.0, range_max = 0.0;
  std::size_t points = 0, covered = 0;
  [[nodiscard]] double share() const { return points ? double(covered) / double(points) : 0.0; }
};

struct MeshCoverage {
  double threshold = 0.0;
  double min_range = 0.0, max_range = 0.0;  ///< the CoverageParams' [m]
  std::size_t points = 0;   ///< points considered (within [min_range, max_range])
  std::size_t covered = 0;  ///< of those, within threshold of the mesh
  /// Bands [0, w), [w, 2w), ... up to the farthest point considered; empty
  /// bands are kept, so bands[k] always starts at k * w.
  std::vector<RangeBand> bands;
  [[nodiscard]] double share() const { return points ? double(covered) / double(points) : 0.0; }
};

/// Coverage from precomputed distances (one per point, from distances_to_mesh).
/// Throws InvalidArgument when the sizes differ.
[[nodiscard]] MeshCoverage mesh_coverage(std::span<const Eigen::Vector3d> points, std::span<const double> distances,
                                         const CoverageParams& params = {});
/// distances_to_mesh followed by the above.
[[nodiscard]] MeshCoverage mesh_coverage(const TriangleMesh& mesh, std::span<const Eigen::Vector3d> points,
                                         const CoverageParams& params = {});

// ---- mesh quality: coverage, face shape, vertices off the cloud --------------

/// 3D aspect ratio of a triangle: longest edge / shortest altitude (the
/// altitude onto the longest edge). 2 / sqrt(3) ~ 1.155 for an equilateral
/// triangle, growing without bound for slivers; +infinity
/// for a degenerate (zero-area) triangle.
[[nodiscard]] double triangle_aspect_ratio(const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                                           const Eigen::Vector3d& c);

struct MeshQualityParams {
  /// Which points count and how: by default those 2.5-15 m from the sensor
  /// (the 2.5 m cut removes returns from the vehicle carrying the sensor),
  /// covered within 0.2 m, in 5 m bands.
  CoverageParams coverage{0.2, 5.0, 15.0, 2.5, Eigen::Vector3d::Zero()};
  double aspect_limit = 10.0;  ///< faces above this aspect ratio are counted [ratio], >= 1
  void validate() const;       ///< throws svkit::InvalidArgument
  /// Every field as a JSON object (field name -> value; nested params as
  /// objects, enums by name, vectors as arrays), as the reports print it.
  [[nodiscard]] std::string to_json() const;
};

/// Face-shape figures (triangle_aspect_ratio per face; degenerate faces count
/// as infinite and are above any limit).
struct AspectStats {
  std::size_t faces = 0;
  std::size_t above_limit = 0;  ///< faces with aspect ratio > limit
  double limit = 0.0;
  double p50 = 0.0, p95 = 0.0, max = 0.0;  ///< nearest-rank quantiles; 0 without faces
  [[nodiscard]] double share_above() const { return faces ? double(above_limit) / double(faces) : 0.0; }
};

/// Distance of the mesh's vertices (those used by a face) to the nearest
/// point of the cloud: large values are surface the points do not show.
struct VertexDistances {
  std::size_t vertices = 0;
  double p50 = 0.0, p95 = 0.0, max = 0.0;  ///< [m], nearest-rank; 0 without vertices or points
};

struct MeshQuality {
  MeshCoverage coverage;       ///< of the points within [min_range, max_range]
  AspectStats aspect;
  VertexDistances vertex_distance;
  /// All figures as one JSON object: tolerance, min_range, max_range,
  /// points, covered, share, bands [{range_min, range_max, points, covered,
  /// share}], aspect {faces, limit, above_limit, share_above, p50, p95, max},
  /// vertex_distance {vertices, p50, p95, max}.
  [[nodiscard]] std::string to_json() const;
};

/// Coverage, face shape and vertex distances of any mesh against the cloud
/// it was made from (`points`: the cloud, no-returns may be left in: they
/// fall below min_range). O((F + N) log F + V log N), parallel over points.
[[nodiscard]] MeshQuality mesh_quality(const TriangleMesh& mesh, std::span<const Eigen::Vector3d> points,
                                       const MeshQualityParams& params = {});

// ---- mesh surface to true surface -----------------------------------------

struct SurfaceSampleParams {
  std::uint64_t seed = 1;         ///< sampling seed
  /// Samples to keep within `radius`, >= 1. Draws beyond the radius are
  /// dropped and drawing goes on, up to 64 x samples draws (so a ball holding
  /// little of the candidate faces' area yields fewer samples).
  std::size_t samples = 100000;
  Eigen::Vector3d center = Eigen::Vector3d::Zero();  ///< e.g. the sensor
  double radius = 0.0;            ///< keep samples within this distance of center [m], >= 0; 0 = no limit
  void validate() const;          ///< throws svkit::InvalidArgument
  /// Every field as a JSON object (field name -> value; nested params as
  /// objects, enums by name, vectors as arrays), as the reports print it.
  [[nodiscard]] std::string to_json() const;
};

struct SurfaceSamples {
  std::vector<Eigen::Vector3d> points;  ///< uniform by area over the mesh surface within radius
  std::vector<std::uint32_t> faces;     ///< face of each sample
  double candidate_area = 0.0;          ///< area of the faces that may reach within radius [m^2]
  std::size_t drawn = 0;                ///< samples drawn on them (points.size() of them kept)
  /// Estimated mesh area within radius [m^2].
  [[nodiscard]] double area() const { return drawn ? candidate_area * double(points.size()) / double(drawn) : 0.0; }
};

/// Samples the mesh surface uniformly by area (seeded, deterministic),
/// restricted to the ball of `radius` around `center` (rejection sampling
/// over the faces that can reach the ball). Zero-area faces are never
/// sampled. An empty mesh gives no samples.
[[nodiscard]] SurfaceSamples sample_mesh_surface(const TriangleMesh& mesh, const SurfaceSampleParams& params = {});

struct SurfaceAccuracyParams {
  SurfaceSampleParams sampling;  ///< where and how densely to sample the mesh
  double tolerance = 0.05;       ///< share_within_tolerance uses this [m], >= 0
};

/// Distance quantiles of mesh-surface samples to a true surface. Quantiles
/// are nearest-rank: q-quantile = sorted[ceil(q n) - 1].
struct SurfaceAccuracy {
  std::size_t samples = 0;       ///< samples within the radius
  double area = 0.0;             ///< estimated mesh area within the radius [m^2]
  double mean = 0.0, p50 = 0.0, p95 = 0.0, max = 0.0;  ///< [m]; 0 when there are no samples
  double tolerance = 0.0;
  double share_within_tolerance = 0.0;  ///< share of samples within tolerance of the true surface
};

/// `distance` must be thread-safe (it is called in parallel).
[[nodiscard]] SurfaceAccuracy surface_accuracy(const TriangleMesh& mesh,
                                               const std::function<double(const Eigen::Vector3d&)>& distance,
                                               const SurfaceAccuracyParams& params = {});

/// Nearest-rank quantile of `values` (need not be sorted), q in [0, 1];
/// 0 for no values. Throws InvalidArgument for q outside [0, 1].
[[nodiscard]] double quantile(std::span<const double> values, double q);

// ---- per-point flags ---------------------------------------------------------

/// Confusion counts of predicted vs true flags (nonzero = positive).
struct BinaryScores {
  std::size_t true_positives = 0, false_positives = 0, false_negatives = 0, true_negatives = 0;
  std::size_t ignored = 0;
  /// TP / (TP + FP); 1 when nothing is predicted positive (no false alarm).
  [[nodiscard]] double precision() const {
    const auto p = true_positives + false_positives;
    return p ? double(true_positives) / double(p) : 1.0;
  }
  /// TP / (TP + FN); 1 when nothing is positive in the truth (nothing missed).
  [[nodiscard]] double recall() const {
    const auto t = true_positives + false_negatives;
    return t ? double(true_positives) / double(t) : 1.0;
  }
  [[nodiscard]] double f1() const {
    const double p = precision(), r = recall();
    return p + r > 0.0 ? 2.0 * p * r / (p + r) : 0.0;
  }
};

/// Counts per point; points with ignore[i] != 0 (when `ignore` is not empty)
/// are left out. Throws InvalidArgument when the sizes differ.
[[nodiscard]] BinaryScores binary_scores(std::span<const std::uint8_t> predicted, std::span<const std::uint8_t> truth,
                                         std::span<const std::uint8_t> ignore = {});

}  // namespace svkit
