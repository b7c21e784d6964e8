// segment_instances: the S2 pipeline composed of the stages of segment.h.
// Coordinates are recentred on the bounding-box centre first; all stages work
// on voxel centroids except the refinement (points) and the final labels.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <numeric>
#include <string>

#include "core/text_internal.h"
#include "svkit/error.h"
#include "svkit/neighbors.h"
#include "svkit/normals.h"
#include "svkit/outliers.h"
#include "svkit/plane.h"
#include "svkit/segment.h"

namespace svkit {
namespace {

using detail::Clock;
using detail::ms_since;

using detail::format_number;

// Connected components of the voxel graph (the Euclidean baseline), ids by
// lowest node.
std::vector<std::int32_t> graph_components(const VoxelGraph& g, std::size_t& count) {
  std::vector<std::int32_t> comp(g.size(), -1);
  std::vector<std::uint32_t> stack;
  count = 0;
  for (std::size_t i = 0; i < g.size(); ++i) {
    if (comp[i] >= 0) continue;
    const auto id = static_cast<std::int32_t>(count++);
    comp[i] = id;
    stack.assign(1, static_cast<std::uint32_t>(i));
    while (!stack.empty()) {
      const std::uint32_t v = stack.back();
      stack.pop_back();
      for (const std::uint32_t u : g.of(v))
        if (comp[u] < 0) {
          comp[u] = id;
          stack.push_back(u);
        }
    }
  }
  return comp;
}

// The instance of each graph node: that of its labelled points when they all
// agree, kNoInstance without any, kMixedInstances when they disagree.
constexpr std::int32_t kNoInstance = -1, kMixedInstances = -2;
std::vector<std::int32_t> node_instances(const VoxelGraph& graph, const Voxels& voxels,
                                         const std::vector<std::int32_t>& voxel_node,
                                         const std::vector<std::int32_t>& point_instance) {
  std::vector<std::int32_t> node_inst(graph.size(), kNoInstance);
  for (std::size_t i = 0; i < point_instance.size(); ++i) {
    if (point_instance[i] < 0) continue;
    const std::int32_t q = voxel_node[voxels.point_to_voxel[i]];
    if (q < 0) continue;
    std::int32_t& v = node_inst[static_cast<std::size_t>(q)];
    v = v == kNoInstance || v == point_instance[i] ? point_instance[i] : kMixedInstances;
  }
  return node_inst;
}

}  // namespace

void SegmentParams::validate() const {
  if (!(voxel_size >= 0.0) || !std::isfinite(voxel_size))
    throw InvalidArgument("segment: voxel size must be finite and >= 0 (0 = from the point spacing), got " +
                          format_number(voxel_size, 12));
  if (!(seed_size >= 0.0) || !std::isfinite(seed_size))
    throw InvalidArgument("segment: seed size must be finite and >= 0 (0 = 4 x the voxel size), got " +
                          format_number(seed_size, 12));
  if (voxel_size > 0.0 && seed_size > 0.0 && seed_size < voxel_size)
    throw InvalidArgument("segment: seed size " + format_number(seed_size, 12) + " must be >= the voxel size " +
                          format_number(voxel_size, 12));
  if (!(plane_threshold > 0.0) || !std::isfinite(plane_threshold))
    throw InvalidArgument("segment: plane threshold must be finite and > 0 [x voxel size], got " +
                          format_number(plane_threshold, 12));
  if (plane_iterations < 1)
    throw InvalidArgument("segment: plane iterations must be >= 1, got " + std::to_string(plane_iterations));
  if (!(plane_min_fraction >= 0.0 && plane_min_fraction <= 1.0))
    throw InvalidArgument("segment: plane min fraction must be in [0, 1], got " +
                          format_number(plane_min_fraction, 12));
  if (outlier_k < 0) throw InvalidArgument("segment: outlier k must be >= 0 (0 = off), got " + std::to_string(outlier_k));
  if (!(outlier_std_mul >= 0.0) || !std::isfinite(outlier_std_mul))
    throw InvalidArgument("segment: outlier std multiplier must be finite and >= 0, got " +
                          format_number(outlier_std_mul, 12));
  if (normal_k < 3) throw InvalidArgument("segment: normal k must be >= 3, got " + std::to_string(normal_k));
  if (!(normal_radius > 0.0) || !std::isfinite(normal_radius))
    throw InvalidArgument("segment: normal radius must be finite and > 0 [x voxel size], got " +
                          format_number(normal_radius, 12));
  if (!viewpoint.allFinite()) throw InvalidArgument("segment: the viewpoint is not finite");
  VccsParams v = vccs;
  v.seed_size = 1.0;  // checked against the voxel size at run time
  v.validate();
  mls.validate();
  merge.validate();
  bridge.validate();
}

SegmentResult segment_instances(const PointCloud& cloud, const SegmentParams& params) {
  params.validate();
  const auto t_total = Clock::now();
  SegmentResult out;
  const std::size_t n = cloud.size();
  out.points = n;
  out.labels.assign(n, 0);
  if (n == 0) return out;

  // Recentre.
  auto t = Clock::now();
  const BoundingBox box = bounding_box(cloud.positions);
  const Eigen::Vector3d centre = 0.5 * (box.min + box.max);
  std::vector<Eigen::Vector3d> pts(n);
  for (std::size_t i = 0; i < n; ++i) pts[i] = cloud.positions[i] - centre;
  Eigen::Vector3d viewpoint = params.viewpoint - centre;

  double voxel = params.voxel_size;
  if (voxel == 0.0) {
    const NeighborIndex index(pts);
    voxel = 5.0 * median_spacing(index);
    if (!(voxel > 0.0)) return out;  // all points coincide: nothing to segment
  }
  const double seed = params.seed_size > 0.0 ? params.seed_size : 4.0 * voxel;
  if (seed < voxel)
    throw InvalidArgument("segment: seed size " + format_number(seed, 12) + " must be >= the voxel size " +
                          format_number(voxel, 12));
  out.voxel_size = voxel;
  out.seed_size = seed;
  VccsParams vccs = params.vccs;
  vccs.seed_size = seed;

  const Voxels voxels = voxel_grid(pts, VoxelGridParams{voxel});
  out.voxels = voxels.size();
  out.timing_ms.voxel = ms_since(t);

  // Plane removal on the voxel centroids.
  t = Clock::now();
  std::vector<char> fg(voxels.size(), 1);
  PlaneParams pp;
  pp.distance_threshold = params.plane_threshold * voxel;
  pp.max_iterations = params.plane_iterations;
  pp.min_inlier_fraction = params.plane_min_fraction;
  pp.seed = params.plane_seed;
  if (voxels.size() >= 3) {
    const PlaneResult plane = fit_plane_ransac(voxels.centroids, pp);
    if (plane.success) {
      out.plane_found = true;
      Eigen::Vector4d c = plane.coefficients;
      const double dv = c.head<3>().dot(viewpoint) + c(3);
      if (std::abs(dv) <= seed) {
        // The viewpoint lies in the plane (table coordinates): orient the plane
        // towards the side holding more voxels and look from high above it.
        std::size_t pos = 0, neg = 0;
        for (const auto& p : voxels.centroids) {
          const double d = c.head<3>().dot(p) + c(3);
          if (d > pp.distance_threshold) ++pos;
          if (d < -pp.distance_threshold) ++neg;
        }
        if (neg > pos) c = -c;
        const double diag = (box.max - box.min).norm();
        const Eigen::Vector3d foot = -c.head<3>() * c(3);  // the plane's point nearest the (recentred) origin
        viewpoint = foot + c.head<3>() * diag;
      } else if (dv < 0.0) {
        c = -c;
      }
      // Back to input coordinates: n . (p - centre) + d = n . p + (d - n . centre).
      out.plane = c;
      out.plane(3) = c(3) - c.head<3>().dot(centre);
      for (const std::uint32_t i : plane.inliers) fg[i] = 0;
      out.plane_voxels = plane.inliers.size();
    }
  }
  out.timing_ms.plane = ms_since(t);

  // Statistical outliers among the remaining voxels.
  t = Clock::now();
  std::vector<std::uint32_t> kept;
  std::vector<Eigen::Vector3d> kept_pts;
  for (std::size_t i = 0; i < voxels.size(); ++i)
    if (fg[i]) kept.push_back(static_cast<std::uint32_t>(i));
  if (params.outlier_k > 0 && kept.size() > static_cast<std::size_t>(params.outlier_k)) {
    kept_pts.resize(kept.size());
    for (std::size_t i = 0; i < kept.size(); ++i) kept_pts[i] = voxels.centroids[kept[i]];
    const FilterResult f =
        remove_statistical_outliers(NeighborIndex(kept_pts), StatisticalOutlierParams{params.outlier_k, params.outlier_std_mul});
    std::vector<std::uint32_t> k2;
    k2.reserve(f.kept.size());
    for (const std::uint32_t j : f.kept) k2.push_back(kept[j]);
    out.outlier_voxels = f.removed.size();
    kept.swap(k2);
  }
  out.foreground_voxels = kept.size();
  kept_pts.resize(kept.size());
  for (std::size_t i = 0; i < kept.size(); ++i) kept_pts[i] = voxels.centroids[kept[i]];
  out.timing_ms.outliers = ms_since(t);
  if (kept.empty()) {
    out.timing_ms.total = ms_since(t_total);
    return out;
  }

  // Normals over the foreground voxel centroids.
  t = Clock::now();
  NormalParams np;
  np.k = params.normal_k;
  np.radius = params.normal_radius * voxel;
  np.viewpoint = viewpoint;
  const std::vector<Eigen::Vector3f> normals = estimate_normals(NeighborIndex(kept_pts), np);
  const VoxelGraph graph = voxel_graph(voxels, kept, normals);
  out.timing_ms.normals = ms_since(t);

  std::vector<std::int32_t> point_instance(n, -1);  // instance per point before renumbering
  if (params.merge.method == MergeMethod::Euclidean) {
    t = Clock::now();
    std::size_t count = 0;
    const std::vector<std::int32_t> comp = graph_components(graph, count);
    std::vector<std::int32_t> voxel_comp(voxels.size(), -1);
    for (std::size_t i = 0; i < graph.size(); ++i) voxel_comp[graph.voxel[i]] = comp[i];
    for (std::size_t i = 0; i < n; ++i) point_instance[i] = voxel_comp[voxels.point_to_voxel[i]];
    out.merge.instances = count;
    out.timing_ms.merge = ms_since(t);
  } else {
    t = Clock::now();
    const std::vector<std::uint32_t> seeds = seed_vccs(graph, vccs);
    const VccsSupervoxels sv = grow_vccs(graph, seeds, vccs);
    out.seeds = seeds.size();
    out.supervoxels = sv.size();
    out.timing_ms.supervoxels = ms_since(t);

    t = Clock::now();
    const Patches patches = refine_mls(pts, voxels.point_to_voxel, graph, sv, viewpoint, vccs, params.mls);
    out.supervoxel_points = patches.input_points;
    out.kept_points = patches.kept_points;
    out.timing_ms.refine = ms_since(t);

    t = Clock::now();
    out.merge = merge_patches(patches, seed, params.merge);
    for (std::size_t i = 0; i < n; ++i) {
      const std::int32_t s = patches.point_patch[i];
      if (s >= 0) point_instance[i] = out.merge.patch_instance[static_cast<std::size_t>(s)];
    }
    // Candidates (points the fit dropped near their patch's surface) rejoin
    // their patch's instance when the kept points in their voxel and its
    // 26-neighbours (the voxel graph) all have that instance, and there is at
    // least one: the mixed points at a contact have kept points of the other
    // object near them and stay out. Reads only the kept points' labels, so
    // the candidates' order does not matter.
    std::vector<std::int32_t> voxel_node(voxels.size(), -1);
    for (std::size_t q = 0; q < graph.size(); ++q) voxel_node[graph.voxel[q]] = static_cast<std::int32_t>(q);
    if (params.rejoin) {
      const std::vector<std::int32_t> node_inst = node_instances(graph, voxels, voxel_node, point_instance);
      std::vector<std::int32_t> rejoined(n, -1);
      for (std::size_t i = 0; i < n; ++i) {
        const std::int32_t c = patches.point_candidate[i];
        if (c < 0 || point_instance[i] >= 0) continue;
        const std::int32_t q = voxel_node[voxels.point_to_voxel[i]];
        if (q < 0) continue;
        const std::int32_t inst = out.merge.patch_instance[static_cast<std::size_t>(c)];
        bool any = false, agree = inst >= 0;
        auto visit = [&](std::uint32_t u) {
          const std::int32_t v = node_inst[u];
          if (v == kNoInstance) return;
          any = true;
          agree = agree && v == inst;
        };
        visit(static_cast<std::uint32_t>(q));
        for (const std::uint32_t u : graph.of(static_cast<std::size_t>(q))) visit(u);
        if (any && agree) rejoined[i] = inst;
      }
      for (std::size_t i = 0; i < n; ++i)
        if (rejoined[i] >= 0) {
          point_instance[i] = rejoined[i];
          ++out.kept_points;
        }
    }
    // Pieces of one occluded cylinder (fused merging, the full method).
    if (params.bridge.enabled && params.merge.method == MergeMethod::Fused && out.merge.instances >= 2) {
      const std::vector<std::int32_t> node_inst = node_instances(graph, voxels, voxel_node, point_instance);
      const BridgeResult br = bridge_occlusions(pts, point_instance, out.merge.instances, graph, node_inst, viewpoint,
                                                seed, params.bridge);
      for (std::int32_t& c : point_instance)
        if (c >= 0) c = br.instance_map[static_cast<std::size_t>(c)];
      out.bridged_pairs = br.bridged_pairs;  // ids < br.instances <= merge.instances: renumbered below
      out.junction_pairs = br.junction_pairs;
    }
    out.timing_ms.merge = ms_since(t);
  }

  // Labels renumbered 1..n by first point (cloud order = file order).
  t = Clock::now();
  std::vector<std::int32_t> renum(out.merge.instances, 0);
  std::int32_t next = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const std::int32_t c = point_instance[i];
    if (c < 0) continue;
    auto& r = renum[static_cast<std::size_t>(c)];
    if (r == 0) r = ++next;
    out.labels[i] = r;
    ++out.labelled_points;
  }
  out.instances = static_cast<std::size_t>(next);
  out.timing_ms.labels = ms_since(t);
  out.timing_ms.total = ms_since(t_total);
  return out;
}

}  // namespace svkit
