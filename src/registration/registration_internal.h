#pragma once
// Private helpers shared by register_clouds and localize_instances
// (src/registration only; not installed).
#include "svkit/registration.h"

namespace svkit::detail {

/// The lengths a registration runs with: each RegistrationParams length, or
/// for 0 its default multiple of the voxel size.
struct RegistrationSizes {
  double voxel = 0.0;
  double normal_radius = 0.0;                ///< 0: 3 x voxel
  double feature_radius = 0.0;               ///< 0: 6 x voxel
  double keypoint_spacing = 0.0;             ///< 0: 2 x voxel
  double max_correspondence_distance = 0.0;  ///< 0: 2 x voxel
  double icp_voxel_size = 0.0;               ///< 0: the voxel
};
[[nodiscard]] RegistrationSizes resolve_sizes(const RegistrationParams& params, double voxel);

/// The kernel's name as the reports print it ("none", "huber", "tukey",
/// "geman-mcclure").
[[nodiscard]] const char* kernel_name(RobustKernel kernel);

/// params.sac_ia with min_sample_distance 0 resolved to the feature radius.
[[nodiscard]] SacIaParams resolved_sac_ia(const RegistrationParams& params, const RegistrationSizes& sizes);

}  // namespace svkit::detail
