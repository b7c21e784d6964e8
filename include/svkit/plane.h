#pragma once
/// \file plane.h
/// RANSAC plane fitting (seeded, deterministic).
#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include <Eigen/Core>

namespace svkit {

struct PlaneParams {
  double distance_threshold = 0.01;  ///< inlier distance [input units], > 0 (S2: 2 mm)
  int max_iterations = 1000;         ///< RANSAC iterations, >= 1
  double confidence = 0.999;         ///< stop early once this probability of success is reached, in (0, 1)
  double min_inlier_fraction = 0.05; ///< success needs at least this share of the points, in [0, 1]
  std::uint64_t seed = 1;            ///< random seed
  bool refine = true;                ///< least-squares refit on the inliers
  void validate() const;
  /// Every field as a JSON object (field name -> value; nested params as
  /// objects, enums by name, vectors as arrays), as the reports print it.
  [[nodiscard]] std::string to_json() const;
};

struct PlaneResult {
  bool success = false;  ///< false: no plane with enough support
  /// Unit normal (a, b, c) and offset d with a x + b y + c z + d = 0.
  Eigen::Vector4d coefficients = Eigen::Vector4d::Zero();
  std::vector<std::uint32_t> inliers;  ///< ascending
  double rms = 0.0;                    ///< RMS distance of the inliers to the plane
  int iterations = 0;
};

[[nodiscard]] PlaneResult fit_plane_ransac(std::span<const Eigen::Vector3d> points, const PlaneParams& params = {});

}  // namespace svkit
