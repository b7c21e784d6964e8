// segment_instances: the S2 pipeline composed of the stages of segment.h.
// Coordinates are recentred on the bounding-box centre first; all stages work
// on voxel centroids except the refinement (points) and the final labels.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <numeric>
#include <string>

#include "core/json_internal.h"
#include "core/text_internal.h"
#include "segment/segment_internal.h"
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

// The stages' working frame: the cloud moved so that its bounding-box centre
// is the origin, and the viewpoint with it.
struct Recentred {
  BoundingBox box;
  Eigen::Vector3d centre;
  std::vector<Eigen::Vector3d> points;
  Eigen::Vector3d viewpoint;
};

Recentred recentre(const PointCloud& cloud, const Eigen::Vector3d& viewpoint) {
  Recentred r;
  r.box = bounding_box(cloud.positions);
  r.centre = 0.5 * (r.box.min + r.box.max);
  r.points.resize(cloud.size());
  for (std::size_t i = 0; i < cloud.size(); ++i) r.points[i] = cloud.positions[i] - r.centre;
  r.viewpoint = viewpoint - r.centre;
  return r;
}

// The voxel size: `voxel_size`, or 5 x the median point spacing when it is 0
// (then 0 when all points coincide).
double choose_voxel_size(const std::vector<Eigen::Vector3d>& pts, double voxel_size) {
  if (voxel_size != 0.0) return voxel_size;
  const NeighborIndex index(pts);
  return 5.0 * median_spacing(index);
}

// Removes the dominant plane (the table) from the voxel centroids; returns 1
// per voxel off the plane. The plane is oriented towards the viewpoint, or,
// when the viewpoint lies in it (within the seed size: table coordinates),
// towards the side holding more voxels, and the viewpoint moves high above
// that side. Records the plane in input coordinates in `out`.
std::vector<char> remove_plane(const Voxels& voxels, const SegmentParams& params, double voxel, double seed,
                               Recentred& frame, SegmentResult& out) {
  std::vector<char> fg(voxels.size(), 1);
  if (voxels.size() < 3) return fg;
  PlaneParams pp;
  pp.distance_threshold = params.plane_threshold * voxel;
  pp.max_iterations = params.plane_iterations;
  pp.min_inlier_fraction = params.plane_min_fraction;
  pp.seed = params.plane_seed;
  const PlaneResult plane = fit_plane_ransac(voxels.centroids, pp);
  if (!plane.success) return fg;
  out.plane_found = true;
  Eigen::Vector4d c = plane.coefficients;
  const double dv = c.head<3>().dot(frame.viewpoint) + c(3);
  if (std::abs(dv) <= seed) {
    std::size_t pos = 0, neg = 0;
    for (const auto& p : voxels.centroids) {
      const double d = c.head<3>().dot(p) + c(3);
      if (d > pp.distance_threshold) ++pos;
      if (d < -pp.distance_threshold) ++neg;
    }
    if (neg > pos) c = -c;
    const double diag = (frame.box.max - frame.box.min).norm();
    const Eigen::Vector3d foot = -c.head<3>() * c(3);  // the plane's point nearest the (recentred) origin
    frame.viewpoint = foot + c.head<3>() * diag;
  } else if (dv < 0.0) {
    c = -c;
  }
  // Back to input coordinates: n . (p - centre) + d = n . p + (d - n . centre).
  out.plane = c;
  out.plane(3) = c(3) - c.head<3>().dot(frame.centre);
  for (const std::uint32_t i : plane.inliers) fg[i] = 0;
  out.plane_voxels = plane.inliers.size();
  return fg;
}

std::vector<Eigen::Vector3d> centroids_of(const Voxels& voxels, const std::vector<std::uint32_t>& ids) {
  std::vector<Eigen::Vector3d> out(ids.size());
  for (std::size_t i = 0; i < ids.size(); ++i) out[i] = voxels.centroids[ids[i]];
  return out;
}

// The voxels off the plane (fg) that are not statistical outliers among
// them, ascending.
std::vector<std::uint32_t> drop_outliers(const Voxels& voxels, const std::vector<char>& fg, const SegmentParams& params,
                                         SegmentResult& out) {
  std::vector<std::uint32_t> kept;
  for (std::size_t i = 0; i < voxels.size(); ++i)
    if (fg[i]) kept.push_back(static_cast<std::uint32_t>(i));
  if (params.outlier_k <= 0 || kept.size() <= static_cast<std::size_t>(params.outlier_k)) return kept;
  const FilterResult f = remove_statistical_outliers(
      NeighborIndex(centroids_of(voxels, kept)), StatisticalOutlierParams{params.outlier_k, params.outlier_std_mul});
  std::vector<std::uint32_t> k2;
  k2.reserve(f.kept.size());
  for (const std::uint32_t j : f.kept) k2.push_back(kept[j]);
  out.outlier_voxels = f.removed.size();
  return k2;
}

// The voxel graph of the foreground voxels, with normals over their centroids.
VoxelGraph foreground_graph(const Voxels& voxels, const std::vector<std::uint32_t>& kept,
                            const Eigen::Vector3d& viewpoint, double voxel, const SegmentParams& params) {
  NormalParams np;
  np.k = params.normal_k;
  np.radius = params.normal_radius * voxel;
  np.viewpoint = viewpoint;
  const std::vector<Eigen::Vector3f> normals = estimate_normals(NeighborIndex(centroids_of(voxels, kept)), np);
  return voxel_graph(voxels, kept, normals);
}

// The Euclidean baseline: one instance per connected component of the voxel
// graph. Returns the instance of every point (-1: none).
std::vector<std::int32_t> component_instances(const VoxelGraph& graph, const Voxels& voxels, SegmentResult& out) {
  std::size_t count = 0;
  const std::vector<std::int32_t> comp = graph_components(graph, count);
  std::vector<std::int32_t> voxel_comp(voxels.size(), -1);
  for (std::size_t i = 0; i < graph.size(); ++i) voxel_comp[graph.voxel[i]] = comp[i];
  std::vector<std::int32_t> point_instance(voxels.point_to_voxel.size(), -1);
  for (std::size_t i = 0; i < point_instance.size(); ++i) point_instance[i] = voxel_comp[voxels.point_to_voxel[i]];
  out.merge.instances = count;
  return point_instance;
}

// Candidates (points the fit dropped near their patch's surface) rejoin their
// patch's instance when the kept points in their voxel and its 26-neighbours
// (the voxel graph) all have that instance, and there is at least one: the
// mixed points at a contact have kept points of the other object near them
// and stay out. Reads only the kept points' labels, so the candidates' order
// does not matter. Returns how many rejoined.
std::size_t rejoin_candidates(const Patches& patches, const std::vector<std::int32_t>& patch_instance,
                              const Voxels& voxels, const VoxelGraph& graph,
                              const std::vector<std::int32_t>& voxel_node, std::vector<std::int32_t>& point_instance) {
  const std::size_t n = point_instance.size();
  const std::vector<std::int32_t> node_inst = node_instances(graph, voxels, voxel_node, point_instance);
  std::vector<std::int32_t> rejoined(n, -1);
  for (std::size_t i = 0; i < n; ++i) {
    const std::int32_t c = patches.point_candidate[i];
    if (c < 0 || point_instance[i] >= 0) continue;
    const std::int32_t q = voxel_node[voxels.point_to_voxel[i]];
    if (q < 0) continue;
    const std::int32_t inst = patch_instance[static_cast<std::size_t>(c)];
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
  std::size_t count = 0;
  for (std::size_t i = 0; i < n; ++i)
    if (rejoined[i] >= 0) {
      point_instance[i] = rejoined[i];
      ++count;
    }
  return count;
}

// Joins the pieces of one occluded cylinder (bridge_occlusions) in
// point_instance; instance ids stay below out.merge.instances.
void bridge_pieces(const Recentred& frame, const Voxels& voxels, const VoxelGraph& graph,
                   const std::vector<std::int32_t>& voxel_node, double seed, const BridgeParams& params,
                   std::vector<std::int32_t>& point_instance, SegmentResult& out) {
  const std::vector<std::int32_t> node_inst = node_instances(graph, voxels, voxel_node, point_instance);
  const BridgeResult br = bridge_occlusions(frame.points, point_instance, out.merge.instances, graph, node_inst,
                                            frame.viewpoint, seed, params);
  for (std::int32_t& c : point_instance)
    if (c >= 0) c = br.instance_map[static_cast<std::size_t>(c)];
  out.bridged_pairs = br.bridged_pairs;  // ids < br.instances <= merge.instances: renumbered later
  out.junction_pairs = br.junction_pairs;
}

// The supervoxel methods (fused merging, LCCP): supervoxels, the MLS
// refinement into patches, merging, then the candidates' rejoin and the
// occlusion bridge. Returns the instance of every point (-1: none); times its
// stages in `out`.
std::vector<std::int32_t> patch_instances(const Recentred& frame, const Voxels& voxels, const VoxelGraph& graph,
                                          double seed, const SegmentParams& params, SegmentResult& out) {
  auto t = Clock::now();
  const std::vector<std::uint32_t> seeds = seed_vccs(graph, seed, params.vccs);
  const VccsSupervoxels sv = grow_vccs(graph, seeds, seed, params.vccs);
  out.seeds = seeds.size();
  out.supervoxels = sv.size();
  out.timing_ms.supervoxels = ms_since(t);

  t = Clock::now();
  const Patches patches = refine_mls(frame.points, voxels.point_to_voxel, graph, sv, frame.viewpoint, seed, params.mls);
  out.supervoxel_points = patches.input_points;
  out.kept_points = patches.kept_points;
  out.timing_ms.refine = ms_since(t);

  t = Clock::now();
  out.merge = merge_patches(patches, seed, params.merge);
  std::vector<std::int32_t> point_instance(frame.points.size(), -1);
  for (std::size_t i = 0; i < point_instance.size(); ++i) {
    const std::int32_t s = patches.point_patch[i];
    if (s >= 0) point_instance[i] = out.merge.patch_instance[static_cast<std::size_t>(s)];
  }
  std::vector<std::int32_t> voxel_node(voxels.size(), -1);
  for (std::size_t q = 0; q < graph.size(); ++q) voxel_node[graph.voxel[q]] = static_cast<std::int32_t>(q);
  if (params.rejoin)
    out.kept_points += rejoin_candidates(patches, out.merge.patch_instance, voxels, graph, voxel_node, point_instance);
  if (params.bridge.enabled && params.merge.method == MergeMethod::Fused && out.merge.instances >= 2)
    bridge_pieces(frame, voxels, graph, voxel_node, seed, params.bridge, point_instance, out);
  out.timing_ms.merge = ms_since(t);
  return point_instance;
}

// Labels 1..k numbered by first point (cloud order = file order); 0 where a
// point has no instance.
void renumber_labels(const std::vector<std::int32_t>& point_instance, SegmentResult& out) {
  std::vector<std::int32_t> renum(out.merge.instances, 0);
  std::int32_t next = 0;
  for (std::size_t i = 0; i < point_instance.size(); ++i) {
    const std::int32_t c = point_instance[i];
    if (c < 0) continue;
    auto& r = renum[static_cast<std::size_t>(c)];
    if (r == 0) r = ++next;
    out.labels[i] = r;
    ++out.labelled_points;
  }
  out.instances = static_cast<std::size_t>(next);
}

}  // namespace

std::string_view to_string(SegmentMethod method) {
  return method == SegmentMethod::Euclidean ? "euclidean" : "supervoxels";
}

SegmentMethod parse_segment_method(std::string_view name) {
  if (name == "supervoxels") return SegmentMethod::Supervoxels;
  if (name == "euclidean") return SegmentMethod::Euclidean;
  throw InvalidArgument("segment: unknown method '" + std::string(name) + "' (supervoxels or euclidean)");
}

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
  if (method != SegmentMethod::Supervoxels && method != SegmentMethod::Euclidean)
    throw InvalidArgument("segment: unknown method " + std::to_string(static_cast<int>(method)));
  vccs.validate();
  mls.validate();
  merge.validate();
  bridge.validate();
}

std::string SegmentParams::to_json() const {
  return detail::json_text({
      {"method", std::string(to_string(method))}, {"voxel_size", voxel_size}, {"seed_size", seed_size}, {"plane_threshold", plane_threshold},
      {"plane_iterations", plane_iterations}, {"plane_min_fraction", plane_min_fraction}, {"plane_seed", plane_seed},
      {"outlier_k", outlier_k}, {"outlier_std_mul", outlier_std_mul}, {"normal_k", normal_k},
      {"normal_radius", normal_radius}, {"viewpoint", detail::json_value(viewpoint)}, {"rejoin", rejoin},
      {"vccs", detail::json_object(vccs.to_json())}, {"mls", detail::json_object(mls.to_json())},
      {"merge", detail::json_object(merge.to_json())}, {"bridge", detail::json_object(bridge.to_json())}});
}

SegmentResult segment_instances(const PointCloud& cloud, const SegmentParams& params,
                                const ProgressCallback& progress) {
  params.validate();
  const auto report = [&](double f) {
    if (progress && !progress(f)) throw Cancelled();
  };
  const auto t_total = Clock::now();
  SegmentResult out;
  const std::size_t n = cloud.size();
  out.points = n;
  out.labels.assign(n, 0);
  if (n == 0) return out;

  auto t = Clock::now();
  Recentred frame = recentre(cloud, params.viewpoint);
  const double voxel = choose_voxel_size(frame.points, params.voxel_size);
  if (!(voxel > 0.0)) return out;  // all points coincide: nothing to segment
  const double seed = params.seed_size > 0.0 ? params.seed_size : 4.0 * voxel;
  if (seed < voxel)
    throw InvalidArgument("segment: seed size " + format_number(seed, 12) + " must be >= the voxel size " +
                          format_number(voxel, 12));
  out.voxel_size = voxel;
  out.seed_size = seed;
  const Voxels voxels = voxel_grid(frame.points, VoxelGridParams{voxel});
  out.voxels = voxels.size();
  out.timing_ms.voxel = ms_since(t);
  report(0.1);

  t = Clock::now();
  const std::vector<char> fg = remove_plane(voxels, params, voxel, seed, frame, out);
  out.timing_ms.plane = ms_since(t);
  report(0.2);

  t = Clock::now();
  const std::vector<std::uint32_t> kept = drop_outliers(voxels, fg, params, out);
  out.foreground_voxels = kept.size();
  out.timing_ms.outliers = ms_since(t);
  if (kept.empty()) {
    out.timing_ms.total = ms_since(t_total);
    report(1.0);
    return out;
  }
  report(0.3);

  t = Clock::now();
  const VoxelGraph graph = foreground_graph(voxels, kept, frame.viewpoint, voxel, params);
  out.timing_ms.normals = ms_since(t);
  report(0.4);

  std::vector<std::int32_t> point_instance;  // instance per point before renumbering, -1 = none
  if (params.method == SegmentMethod::Euclidean) {
    t = Clock::now();
    point_instance = component_instances(graph, voxels, out);
    out.timing_ms.merge = ms_since(t);
  } else {
    point_instance = patch_instances(frame, voxels, graph, seed, params, out);
  }
  report(0.9);

  t = Clock::now();
  renumber_labels(point_instance, out);
  out.timing_ms.labels = ms_since(t);
  out.timing_ms.total = ms_since(t_total);
  report(1.0);
  return out;
}

}  // namespace svkit
