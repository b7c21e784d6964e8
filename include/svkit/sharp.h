#pragma once
/// \file sharp.h
/// Sharp supervoxels (S1 Eq. 3): the member normals of a supervoxel on a flat
/// surface agree, so |sum of the member normals| = Ln is close to the member
/// count N; on an obstacle (box edge, pole, person) they spread and Ln < t N.
/// Supervoxels with too few members are not judged (their Ln/N says more
/// about noise than about shape). See doc/mesh.md for how t was chosen.
#include <cstddef>
#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "svkit/supervoxels.h"

namespace svkit {

struct SharpParams {
  /// A judged supervoxel is sharp when Ln < threshold x N [ratio], in [0, 1].
  /// 0 marks nothing, 1 marks nearly everything. Default chosen by measured
  /// obstacle precision/recall (doc/mesh.md).
  double threshold = 0.99;
  int min_voxels = 4;     ///< supervoxels with fewer member voxels are not judged [count], >= 1
  void validate() const;  ///< throws svkit::InvalidArgument
  /// Every field as a JSON object (field name -> value; nested params as
  /// objects, enums by name, vectors as arrays), as the reports print it.
  [[nodiscard]] std::string to_json() const;
};

struct SharpResult {
  std::vector<std::uint8_t> sharp;  ///< per supervoxel: 1 = sharp
  std::vector<float> alignment;     ///< per supervoxel: Ln / N in [0, 1] (1 for unjudged ones)
  std::vector<std::uint8_t> judged; ///< per supervoxel: 1 = had >= min_voxels (valid) members
  std::size_t sharp_count = 0;
  std::size_t judged_count = 0;
};

/// Ln / N from the voxel normals of each supervoxel's members. When
/// `normal_valid` is given (one flag per voxel), only voxels flagged 1 count
/// (e.g. voxels whose neighbourhood is a surface, not a single scan line,
/// whose normal is a guess); N is then their number. O(V).
[[nodiscard]] SharpResult detect_sharp(const Supervoxels& supervoxels, std::span<const Eigen::Vector3f> voxel_normals,
                                       const SharpParams& params = {},
                                       std::span<const std::uint8_t> normal_valid = {});

}  // namespace svkit
