// Sharp supervoxels, S1 Eq. 3: sequential sums in voxel order (deterministic).
#include "svkit/sharp.h"

#include <cmath>
#include <sstream>
#include <string>

#include "core/json_internal.h"
#include "svkit/error.h"

namespace svkit {

void SharpParams::validate() const {
  if (!(threshold >= 0.0 && threshold <= 1.0)) {
    std::ostringstream s;
    s << "sharp threshold must be in [0, 1], got " << threshold;
    throw InvalidArgument(s.str());
  }
  if (min_voxels < 1) throw InvalidArgument("sharp min_voxels must be >= 1, got " + std::to_string(min_voxels));
}

std::string SharpParams::to_json() const {
  return detail::json_text({
      {"threshold", threshold}, {"min_voxels", min_voxels}});
}

SharpResult detect_sharp(const Supervoxels& sv, std::span<const Eigen::Vector3f> voxel_normals,
                         const SharpParams& params, std::span<const std::uint8_t> normal_valid) {
  params.validate();
  if (voxel_normals.size() != sv.voxel_labels.size())
    throw InvalidArgument("detect_sharp: " + std::to_string(voxel_normals.size()) + " normals for " +
                          std::to_string(sv.voxel_labels.size()) + " voxels");
  if (!normal_valid.empty() && normal_valid.size() != voxel_normals.size())
    throw InvalidArgument("detect_sharp: " + std::to_string(normal_valid.size()) + " validity flags for " +
                          std::to_string(voxel_normals.size()) + " voxels");
  const std::size_t ns = sv.size();
  std::vector<Eigen::Vector3d> sum(ns, Eigen::Vector3d::Zero());
  std::vector<std::uint32_t> count(ns, 0);
  for (std::size_t v = 0; v < voxel_normals.size(); ++v) {
    const std::int32_t s = sv.voxel_labels[v];
    if (s < 0 || (!normal_valid.empty() && !normal_valid[v])) continue;
    if (static_cast<std::size_t>(s) >= ns)
      throw InvalidArgument("detect_sharp: voxel " + std::to_string(v) + " has label " + std::to_string(s) + " of " +
                            std::to_string(ns) + " supervoxels");
    sum[static_cast<std::size_t>(s)] += voxel_normals[v].cast<double>();
    ++count[static_cast<std::size_t>(s)];
  }
  SharpResult out;
  out.sharp.assign(ns, 0);
  out.alignment.assign(ns, 1.0f);
  out.judged.assign(ns, 0);
  for (std::size_t s = 0; s < ns; ++s) {
    if (count[s] == 0) continue;
    const double ratio = sum[s].norm() / double(count[s]);
    out.alignment[s] = static_cast<float>(std::min(1.0, ratio));
    if (count[s] < static_cast<std::uint32_t>(params.min_voxels)) continue;
    out.judged[s] = 1;
    ++out.judged_count;
    if (ratio < params.threshold) {
      out.sharp[s] = 1;
      ++out.sharp_count;
    }
  }
  return out;
}

}  // namespace svkit
