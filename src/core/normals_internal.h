#pragma once
// Private: the PCA normal of one neighbourhood, shared by estimate_normals
// (normals.h) and the LiDAR pipeline's voxel normals (lidar_mesh.h).
#include <span>

#include <Eigen/Core>

namespace svkit::detail {

/// A neighbourhood is degenerate (coincident or collinear points: the normal
/// is undefined) when its middle eigenvalue is below this share of the largest.
inline constexpr double kPcaDegenerate = 1e-12;

/// A neighbourhood is linear (a single scan line: its normal is a guess) when
/// its middle eigenvalue is below this share of the largest. On synthetic
/// HDL-32E frames a ring alone gives ratios below 1e-3 (noise / extent),
/// ground spanning two rings 0.05 and more.
inline constexpr double kPcaLinear = 0.01;

struct PcaNormal {
  /// Unit, unoriented; meaningful only when `defined` (and then finite for
  /// any finite input; callers still check, as a NaN must never escape).
  Eigen::Vector3d normal = Eigen::Vector3d::Zero();
  bool defined = false;  ///< >= 3 points and not degenerate (kPcaDegenerate)
  bool planar = false;   ///< defined, and not linear (kPcaLinear)
};

/// PCA over `local`: the neighbourhood's points relative to the query point
/// (small numbers, full precision far from the origin), in the caller's order.
/// The normal is the eigenvector of the covariance's smallest eigenvalue.
/// Eigen's closed-form 3x3 solver resolves a double eigenvalue only to about
/// sqrt(eps) (collinear points give middle eigenvalues near 1e-8 of the
/// largest), so below 1e-6 of the largest the iterative solver (accurate to
/// about eps) decides.
[[nodiscard]] PcaNormal pca_normal(std::span<const Eigen::Vector3d> local);

}  // namespace svkit::detail
