#pragma once
/// \file outliers.h
/// Outlier filters. Both return the kept and the removed indices (ascending),
/// so callers can map results back to the input.
#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include <Eigen/Core>

namespace svkit {

class NeighborIndex;

struct FilterResult {
  std::vector<std::uint32_t> kept;
  std::vector<std::uint32_t> removed;
};

struct StatisticalOutlierParams {
  int k = 6;             ///< neighbours [count] (the point itself excluded), 1..256
  double std_mul = 1.0;  ///< threshold = mean + std_mul * stddev of the mean neighbour distances, >= 0
  void validate() const;
  /// Every field as a JSON object (field name -> value; nested params as
  /// objects, enums by name, vectors as arrays), as the reports print it.
  [[nodiscard]] std::string to_json() const;
};

/// Statistical outlier removal (S2 Eq. 3): a point is removed when the mean
/// distance to its k nearest neighbours exceeds mean + std_mul * stddev over
/// all points. O(N k log N).
[[nodiscard]] FilterResult remove_statistical_outliers(std::span<const Eigen::Vector3d> points,
                                                       const StatisticalOutlierParams& params = {});
[[nodiscard]] FilterResult remove_statistical_outliers(const NeighborIndex& index,
                                                       const StatisticalOutlierParams& params = {});

struct RadiusOutlierParams {
  double radius = 0.0;    ///< search radius [input units], > 0
  int min_neighbors = 2;  ///< neighbours needed within radius (the point itself excluded), 1..256
  void validate() const;
  /// Every field as a JSON object (field name -> value; nested params as
  /// objects, enums by name, vectors as arrays), as the reports print it.
  [[nodiscard]] std::string to_json() const;
};

/// Removes points with fewer than min_neighbors other points within radius.
[[nodiscard]] FilterResult remove_radius_outliers(std::span<const Eigen::Vector3d> points,
                                                  const RadiusOutlierParams& params);
[[nodiscard]] FilterResult remove_radius_outliers(const NeighborIndex& index, const RadiusOutlierParams& params);

}  // namespace svkit
