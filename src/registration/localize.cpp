// localize_instances (registration.h): every labelled segment of a scene
// against one template. The template is prepared once (voxel grid, normals,
// FPFH at every voxel, descriptor index) and each segment as a source
// (keypoints + FPFH), all in one parallel loop; then each segment is aligned
// by SAC-IA, refined by ICP, and scored on its full-resolution points
// against the template's points (S2 Eq. 24), in parallel across segments.
// The pose is the inverse of the segment -> template transform. Each job
// writes its own slot and every instance is deterministic, so the output is
// the same for any thread count (apart from the timings).
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <map>
#include <mutex>
#include <sstream>
#include <string>

#include <Eigen/Geometry>
#include <Eigen/LU>

#include "core/json_internal.h"
#include "core/parallel_internal.h"
#include "core/text_internal.h"
#include "registration/registration_internal.h"
#include "svkit/error.h"
#include "svkit/registration.h"
#include "svkit/voxel_grid.h"

namespace svkit {
namespace {

using detail::Clock;
using detail::ms_since;

using detail::format_number;

double diagonal(std::span<const Eigen::Vector3d> pts) {
  const BoundingBox b = bounding_box(pts);
  return b.empty ? 0.0 : (b.max - b.min).norm();
}

Eigen::Matrix4d rigid_inverse(const Eigen::Matrix4d& m) {
  Eigen::Matrix4d out = Eigen::Matrix4d::Identity();
  const Eigen::Matrix3d rt = m.topLeftCorner<3, 3>().transpose();
  out.topLeftCorner<3, 3>() = rt;
  out.topRightCorner<3, 1>() = -rt * m.topRightCorner<3, 1>();
  return out;
}

const char* params_segment_normals_name(SegmentNormals n) {
  return n == SegmentNormals::Outward ? "outward" : "viewpoint";
}

}  // namespace

void LocalizeParams::validate() const {
  if (segment_normals != SegmentNormals::Viewpoint && segment_normals != SegmentNormals::Outward)
    throw InvalidArgument("localize: unknown segment_normals " + std::to_string(static_cast<int>(segment_normals)));
  registration.validate();
  if (!viewpoint.allFinite()) throw InvalidArgument("localize: the viewpoint is not finite");
  if (!(high_match_mse > 0.0) || !std::isfinite(high_match_mse))
    throw InvalidArgument("localize: high_match_mse must be finite and > 0, got " + format_number(high_match_mse, 6));
  if (min_points < 3) throw InvalidArgument("localize: min_points must be >= 3, got " + std::to_string(min_points));
}

std::string LocalizeParams::to_json() const {
  return detail::json_text({
      {"registration", detail::json_object(registration.to_json())}, {"viewpoint", detail::json_value(viewpoint)},
      {"segment_normals", params_segment_normals_name(segment_normals)},
      {"high_match_mse", high_match_mse}, {"min_points", min_points}});
}

PoseVerification verify_instance_pose(std::span<const Eigen::Vector3d> segment, const NeighborIndex& part,
                                      const Eigen::Matrix4d& pose, double max_correspondence_distance,
                                      const LocalizeParams& params) {
  const Fitness f = evaluate_fitness(segment, part, rigid_inverse(pose), max_correspondence_distance);
  PoseVerification v;
  v.fitness_mse = f.fitness_mse;
  v.inlier_fraction = f.inlier_fraction;
  if (f.inliers == 0)
    v.reason = "no segment point within " + format_number(max_correspondence_distance, 6) + " of the template";
  else if (!(f.fitness_mse < params.high_match_mse))
    v.reason = "fitness_mse " + format_number(f.fitness_mse, 4) + " >= high_match_mse " +
               format_number(params.high_match_mse, 4) + " (" + format_number(100.0 * f.inlier_fraction, 3) +
               " % of the segment points within " + format_number(max_correspondence_distance, 6) + ")";
  v.high_match = v.reason.empty();
  return v;
}

LocalizeResult localize_instances(const PointCloud& scene, std::span<const std::int32_t> labels, const PointCloud& part,
                                  const LocalizeParams& params, const ProgressCallback& progress) {
  params.validate();
  const auto start = Clock::now();
  if (labels.size() != scene.size())
    throw InvalidArgument("localize: " + std::to_string(labels.size()) + " labels for " + std::to_string(scene.size()) +
                          " scene points (one label per point is needed)");
  if (part.size() < 3)
    throw InvalidArgument("localize: the template has " + std::to_string(part.size()) +
                          " points; at least 3 are needed");
  LocalizeResult res;
  const RegistrationParams& rp = params.registration;

  // Segments, ascending label.
  std::map<std::int32_t, std::vector<std::uint32_t>> segments;
  for (std::size_t i = 0; i < labels.size(); ++i)
    if (labels[i] > 0) segments[labels[i]].push_back(static_cast<std::uint32_t>(i));

  // Units: a segment much larger than the template, or all much smaller.
  const double tdiag = diagonal(part.positions);
  double max_seg = 0.0;
  for (const auto& [label, idx] : segments) {
    std::vector<Eigen::Vector3d> p;
    p.reserve(idx.size());
    for (const auto i : idx) p.push_back(scene.positions[i]);
    max_seg = std::max(max_seg, diagonal(p));
  }
  if (tdiag > 0.0 && max_seg > 0.0 && (max_seg > 5.0 * tdiag || max_seg < tdiag / 50.0))
    res.warnings.push_back("the largest segment is " + format_number(max_seg / tdiag, 6) +
                           " times the size of the template (bounding-box diagonals " + format_number(max_seg, 6) +
                           " and " + format_number(tdiag, 6) + "): mismatched units (e.g. mm and m)?");

  // The template, once.
  auto t0 = Clock::now();
  const detail::RegistrationSizes sizes = detail::resolve_sizes(
      rp, rp.voxel_size > 0.0 ? rp.voxel_size : auto_voxel_size(part.positions, rp.auto_voxel_points));
  const double voxel = sizes.voxel;
  res.voxel_size = voxel;
  const double corr = sizes.max_correspondence_distance;
  PrepareParams tp;
  tp.voxel_size = voxel;
  tp.normal_radius = sizes.normal_radius;
  tp.feature_radius = sizes.feature_radius;
  tp.keypoint_spacing = 0.0;
  tp.outward_normals = true;  // used only when the template has no normals
  tp.build_feature_index = true;
  tp.nearest_distance = corr;
  const SacIaParams sp = detail::resolved_sac_ia(rp, sizes);

  res.instances.resize(segments.size());
  std::vector<const std::vector<std::uint32_t>*> members;
  std::size_t slot = 0;
  for (const auto& [label, idx] : segments) {
    res.instances[slot].label = label;
    res.instances[slot].points = idx.size();
    members.push_back(&idx);
    ++slot;
  }
  // 1. The template and every segment with enough points prepared in one
  //    parallel loop (a segment's preparation does not need the template;
  //    job 0, the template, is the largest and itself parallel).
  PrepareParams sp_prep = tp;
  sp_prep.keypoint_spacing = sizes.keypoint_spacing;
  sp_prep.outward_normals = params.segment_normals == SegmentNormals::Outward;
  sp_prep.viewpoint = params.viewpoint;
  sp_prep.build_feature_index = false;
  sp_prep.nearest_distance = 0.0;
  PreparedCloud tmpl;
  NeighborIndex full_template;
  std::vector<PointCloud> segs(members.size());
  std::vector<PreparedCloud> sources(members.size());
  // Scheduling only (each job writes its own slots): a loop body takes the
  // next job of a shared counter, the largest segments first, so that no
  // large one is left for the end. Job 0 is the template.
  std::vector<std::size_t> largest_first(members.size());
  for (std::size_t i = 0; i < largest_first.size(); ++i) largest_first[i] = i;
  std::stable_sort(largest_first.begin(), largest_first.end(),
                   [&](std::size_t a, std::size_t b) { return members[a]->size() > members[b]->size(); });
  std::atomic<std::size_t> next_prep{0};
  detail::parallel_for(detail::Range<std::size_t>(0, members.size() + 1, 1), [&](const detail::Range<std::size_t>& rg) {
    for (std::size_t n = rg.begin(); n != rg.end(); ++n) {
      const std::size_t taken = next_prep++;
      const std::size_t j = taken == 0 ? 0 : largest_first[taken - 1] + 1;
      if (j == 0) {
        detail::parallel_invoke([&] { tmpl = prepare_cloud(part, tp); },
                                [&] { full_template = NeighborIndex(part.positions); });
        res.prepare_template_ms = ms_since(t0);
        continue;
      }
      const auto t_prep = Clock::now();
      InstancePose& out = res.instances[j - 1];
      if (out.points < params.min_points) continue;
      segs[j - 1] = select(scene, *members[j - 1]);
      sources[j - 1] = prepare_cloud(segs[j - 1], sp_prep);
      out.ms = ms_since(t_prep);
    }
  });

  // 2. SAC-IA, ICP and the fitness of every segment.
  std::atomic<std::size_t> done{0};
  std::atomic<bool> cancelled{false};
  std::mutex progress_mutex;
  std::atomic<std::size_t> next_align{0};
  detail::parallel_for(detail::Range<std::size_t>(0, members.size(), 1), [&](const detail::Range<std::size_t>& rg) {
    for (std::size_t n = rg.begin(); n != rg.end(); ++n) {
      const std::size_t s = largest_first[next_align++];
      if (cancelled) return;
      const auto t_inst = Clock::now();
      InstancePose& out = res.instances[s];
      if (out.points < params.min_points) {
        out.message = "segment " + std::to_string(out.label) + " has " + std::to_string(out.points) +
                      " points (fewer than " + std::to_string(params.min_points) + "): not registered";
      } else {
        const PointCloud& seg = segs[s];
        const PreparedCloud& src = sources[s];
        const SacIaResult coarse = sac_ia(src, tmpl, corr, sp);
        if (!coarse.success) {
          out.message = "segment " + std::to_string(out.label) + ": " + coarse.message;
        } else {
          const IcpResult fine = refine_candidates(src, src.points, tmpl.nearest, tmpl.normals, coarse, corr, rp.icp);
          out.success = fine.inliers >= 3;
          out.pose = rigid_inverse(fine.pose);
          const PoseVerification v = verify_instance_pose(seg.positions, full_template, out.pose, corr, params);
          out.fitness_mse = v.fitness_mse;
          out.inlier_fraction = v.inlier_fraction;
          out.converged = fine.converged;
          out.high_match = out.success && v.high_match;
          if (out.success) out.rejection = v.reason;
          if (!out.success) out.message = "segment " + std::to_string(out.label) + ": " + fine.message;
        }
      }
      out.ms += ms_since(t_inst);  // preparation + alignment
      const std::size_t d = ++done;
      if (progress) {
        const std::lock_guard<std::mutex> lock(progress_mutex);
        if (!progress(static_cast<double>(d) / static_cast<double>(members.size()))) cancelled = true;
      }
    }
  });
  if (cancelled) throw Cancelled();
  std::size_t high = 0;
  for (const auto& in : res.instances) high += in.high_match ? 1 : 0;
  res.high_registration_rate = res.instances.empty() ? 0.0 : static_cast<double>(high) / static_cast<double>(res.instances.size());
  res.total_ms = ms_since(start);
  return res;
}

}  // namespace svkit
