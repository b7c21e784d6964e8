#pragma once
/// \file voxel_grid.h
/// Voxelization: one centroid per occupied cubic voxel, and the point -> voxel
/// map. Voxel keys are 64-bit (21 bits per axis, relative to the cloud's
/// minimum corner), so a 1 km cloud at 1 mm does not overflow; a grid that
/// would need more than 2^21 cells along an axis is an InvalidArgument, never a
/// silent wrong result. Output order is ascending key (x fastest), independent
/// of the input order and of the thread count.
#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "svkit/point_cloud.h"

namespace svkit {

struct VoxelGridParams {
  double voxel_size = 0.2;  ///< voxel edge length [input units], > 0 and finite
  void validate() const;    ///< throws svkit::InvalidArgument
  /// Every field as a JSON object (field name -> value; nested params as
  /// objects, enums by name, vectors as arrays), as the reports print it.
  [[nodiscard]] std::string to_json() const;
};

struct Voxels {
  double voxel_size = 0.0;
  Eigen::Vector3d origin = Eigen::Vector3d::Zero();  ///< minimum corner of voxel (0,0,0)
  std::vector<Eigen::Vector3d> centroids;            ///< mean of the member points
  std::vector<Eigen::Vector3i> coords;               ///< integer voxel coordinates
  std::vector<std::uint64_t> keys;                   ///< ascending; key = x | y << 21 | z << 42
  std::vector<std::uint32_t> counts;                 ///< member points per voxel
  std::vector<std::uint32_t> point_to_voxel;         ///< one per input point

  [[nodiscard]] std::size_t size() const { return centroids.size(); }
  /// Voxel index with the given coordinates, or -1 when not occupied (binary search).
  [[nodiscard]] std::int64_t find(const Eigen::Vector3i& c) const;
};

/// Voxelizes `points`. O(N log N) time, O(N) memory.
[[nodiscard]] Voxels voxel_grid(std::span<const Eigen::Vector3d> points, const VoxelGridParams& params = {});

/// The voxel centroids as a cloud, with attributes averaged over the members
/// (normals renormalised, colours and intensity averaged, ring and label taken
/// from the member that comes first in the input). The file mapping is dropped.
[[nodiscard]] PointCloud downsample(const PointCloud& cloud, const Voxels& voxels);

}  // namespace svkit
