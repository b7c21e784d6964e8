// The pairwise registration pipeline (registration.h): prepare_cloud
// (voxel grid -> normals -> keypoints -> FPFH), register_clouds (SAC-IA then
// ICP), the automatic voxel size and the unit-mismatch check.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <optional>
#include <sstream>
#include <string>

#include <Eigen/Geometry>
#include <Eigen/LU>

#include "core/json_internal.h"
#include "core/parallel_internal.h"
#include "core/text_internal.h"
#include "registration/registration_internal.h"
#include "svkit/error.h"
#include "svkit/metrics.h"
#include "svkit/normals.h"
#include "svkit/registration.h"
#include "svkit/voxel_grid.h"

namespace svkit {
namespace {

using detail::Clock;
using detail::ms_since;

using detail::format_number;

void check_length(double v, const char* name, bool zero_ok) {
  if (!std::isfinite(v) || v < 0.0 || (!zero_ok && v == 0.0))
    throw InvalidArgument(std::string("registration: ") + name +
                          (zero_ok ? " must be finite and >= 0" : " must be finite and > 0") + ", got " +
                          format_number(v, 6));
}

double diagonal(std::span<const Eigen::Vector3d> pts) {
  const BoundingBox b = bounding_box(pts);
  return b.empty ? 0.0 : (b.max - b.min).norm();
}

// Keypoints: per cube of edge `spacing`, the member nearest to the cube's centroid.
std::vector<std::uint32_t> pick_keypoints(const std::vector<Eigen::Vector3d>& pts, double spacing) {
  std::vector<std::uint32_t> out;
  if (!(spacing > 0.0)) {
    out.resize(pts.size());
    for (std::size_t i = 0; i < pts.size(); ++i) out[i] = static_cast<std::uint32_t>(i);
    return out;
  }
  const Voxels v = voxel_grid(pts, VoxelGridParams{spacing});
  std::vector<double> best(v.size(), std::numeric_limits<double>::infinity());
  std::vector<std::uint32_t> who(v.size(), 0);
  for (std::size_t i = 0; i < pts.size(); ++i) {
    const std::uint32_t c = v.point_to_voxel[i];
    const double d = (pts[i] - v.centroids[c]).squaredNorm();
    if (d < best[c]) {  // strict: the first point wins ties
      best[c] = d;
      who[c] = static_cast<std::uint32_t>(i);
    }
  }
  out = who;
  std::sort(out.begin(), out.end());
  return out;
}

}  // namespace

void PrepareParams::validate() const {
  check_length(voxel_size, "voxel_size", false);
  check_length(normal_radius, "normal_radius", false);
  if (normal_k < 3) throw InvalidArgument("registration: normal_k must be >= 3, got " + std::to_string(normal_k));
  check_length(feature_radius, "feature_radius", false);
  check_length(keypoint_spacing, "keypoint_spacing", true);
  check_length(nearest_distance, "nearest_distance", true);
  if (!viewpoint.allFinite()) throw InvalidArgument("registration: the viewpoint is not finite");
}

std::string PrepareParams::to_json() const {
  return detail::json_text({
      {"voxel_size", voxel_size}, {"normal_radius", normal_radius}, {"normal_k", normal_k},
      {"feature_radius", feature_radius}, {"keypoint_spacing", keypoint_spacing},
      {"viewpoint", detail::json_value(viewpoint)}, {"outward_normals", outward_normals},
      {"use_input_normals", use_input_normals}, {"build_feature_index", build_feature_index},
      {"nearest_distance", nearest_distance}});
}

PreparedCloud prepare_cloud(const PointCloud& cloud, const PrepareParams& params) {
  params.validate();
  PreparedCloud pc;
  pc.voxel_size = params.voxel_size;
  if (cloud.empty()) return pc;
  const Voxels vox = voxel_grid(cloud.positions, VoxelGridParams{params.voxel_size});
  PointCloud ds = downsample(cloud, vox);
  pc.points = std::move(ds.positions);
  pc.index = NeighborIndex(pc.points);
  bool own = params.use_input_normals && ds.has_normals();
  if (own)  // a zero average (opposite normals in one voxel) is no normal
    own = std::all_of(ds.normals.begin(), ds.normals.end(), [](const Eigen::Vector3f& n) { return n.allFinite() && n.squaredNorm() > 0.5f; });
  if (own) {
    pc.normals = std::move(ds.normals);
  } else {
    NormalParams np;
    np.k = params.normal_k;
    np.radius = params.normal_radius;
    Eigen::Vector3d centre = Eigen::Vector3d::Zero();
    if (params.outward_normals) {
      for (const auto& p : pc.points) centre += p - pc.points[0];
      centre = pc.points[0] + centre / static_cast<double>(pc.points.size());
      np.viewpoint = centre;
    } else {
      np.viewpoint = params.viewpoint;
    }
    pc.normals = estimate_normals(pc.index, np);
    if (params.outward_normals)
      for (auto& n : pc.normals) n = -n;  // they faced the centre
  }
  pc.keypoints = pick_keypoints(pc.points, params.keypoint_spacing > params.voxel_size ? params.keypoint_spacing : 0.0);
  // The NearestWithin grid (a sequential build) alongside the descriptors.
  detail::parallel_invoke(
      [&] {
        pc.features = fpfh(pc.index, pc.normals, pc.keypoints, FpfhParams{params.feature_radius});
        if (params.build_feature_index) pc.feature_index = FeatureIndex(pc.features);
      },
      [&] {
        if (params.nearest_distance > 0.0) pc.nearest = NearestWithin(pc.points, params.nearest_distance);
      });
  return pc;
}

void RegistrationParams::validate() const {
  check_length(voxel_size, "voxel_size", true);
  if (auto_voxel_points < 100)
    throw InvalidArgument("registration: auto_voxel_points must be >= 100, got " + std::to_string(auto_voxel_points));
  check_length(normal_radius, "normal_radius", true);
  check_length(feature_radius, "feature_radius", true);
  check_length(keypoint_spacing, "keypoint_spacing", true);
  check_length(max_correspondence_distance, "max_correspondence_distance", true);
  check_length(icp_voxel_size, "icp_voxel_size", true);
  if (fine_scales < 0 || fine_scales > 8)
    throw InvalidArgument("registration: fine_scales must be in [0, 8], got " + std::to_string(fine_scales));
  check_length(fine_voxel_size, "fine_voxel_size", true);
  if (fine_voxel_points < 100)
    throw InvalidArgument("registration: fine_voxel_points must be >= 100, got " + std::to_string(fine_voxel_points));
  check_length(fine_kernel_scale, "fine_kernel_scale", false);
  if (fine_iterations < 1)
    throw InvalidArgument("registration: fine_iterations must be >= 1, got " + std::to_string(fine_iterations));
  check_length(min_range, "min_range", true);
  {
    IcpParams k = icp;
    k.kernel = fine_kernel;
    k.validate();
  }
  if (!source_viewpoint.allFinite() || !target_viewpoint.allFinite())
    throw InvalidArgument("registration: a viewpoint is not finite");
  if (!initial.allFinite()) throw InvalidArgument("registration: the initial pose is not finite");
  sac_ia.validate();
  icp.validate();
}

std::string RegistrationParams::to_json() const {
  return detail::json_text({
      {"voxel_size", voxel_size}, {"auto_voxel_points", auto_voxel_points}, {"normal_radius", normal_radius},
      {"feature_radius", feature_radius}, {"keypoint_spacing", keypoint_spacing},
      {"max_correspondence_distance", max_correspondence_distance}, {"icp_voxel_size", icp_voxel_size},
      {"fine_scales", fine_scales}, {"fine_voxel_size", fine_voxel_size}, {"fine_voxel_points", fine_voxel_points},
      {"fine_kernel", detail::kernel_name(fine_kernel)},
      {"fine_kernel_scale", fine_kernel_scale}, {"fine_iterations", fine_iterations}, {"min_range", min_range},
      {"source_viewpoint", detail::json_value(source_viewpoint)},
      {"target_viewpoint", detail::json_value(target_viewpoint)}, {"icp_only", icp_only},
      {"initial", detail::json_value(initial)}, {"sac_ia", detail::json_object(sac_ia.to_json())},
      {"icp", detail::json_object(icp.to_json())}});
}

namespace {

constexpr std::size_t kSpacingSamples = 2000;  // median_spacing's samples for the voxel floor

// True when median_spacing(points, kSpacingSamples) <= r for sure: more than
// half of its samples (the same stride) share a cube of diagonal < r with
// another point. One voxel grid instead of a kd-tree over all points.
bool median_spacing_at_most(std::span<const Eigen::Vector3d> points, double r) {
  const std::size_t n = points.size();
  if (n < 2) return true;  // median_spacing is 0
  const Voxels v = voxel_grid(points, VoxelGridParams{r / std::sqrt(3.0) * (1.0 - 1e-9)});
  const std::size_t stride = (n + kSpacingSamples - 1) / kSpacingSamples;
  const std::size_t m = (n + stride - 1) / stride;
  std::size_t close = 0;
  for (std::size_t s = 0; s < m; ++s) close += v.counts[v.point_to_voxel[s * stride]] >= 2 ? 1 : 0;
  return close >= m / 2 + 1;  // then the middle sample(s) of the sorted spacings are <= r
}

}  // namespace

double auto_voxel_size(std::span<const Eigen::Vector3d> points, std::size_t max_voxels) {
  const double diag = diagonal(points);
  if (!(diag > 0.0)) return 1.0;  // one distinct point: any size gives one voxel
  // Sizes diag/2000 * sqrt(2)^j, j = 0..22 (up to ~diag); voxel counts fall
  // as j grows: binary search for the smallest j within max_voxels.
  const auto size_at = [&](int j) { return diag / 2000.0 * std::pow(std::sqrt(2.0), j); };
  const auto fits = [&](int j) { return voxel_grid(points, VoxelGridParams{size_at(j)}).size() <= max_voxels; };
  int lo = 0, hi = 22;
  int pick = 0;
  if (!fits(lo)) {
    while (hi - lo > 1) {
      const int mid = (lo + hi) / 2;
      if (fits(mid)) hi = mid;
      else lo = mid;
    }
    pick = hi;
  }
  // Never below twice the median point spacing: a voxel finer than the
  // sampling leaves the radii (multiples of it) without neighbours. The
  // kd-tree for the exact median only when the cheap test cannot decide.
  const double size = size_at(pick);
  if (median_spacing_at_most(points, 0.5 * size)) return size;
  return std::max(size, 2.0 * median_spacing(NeighborIndex(points), kSpacingSamples));
}

std::string size_mismatch_warning(std::span<const Eigen::Vector3d> a, std::span<const Eigen::Vector3d> b,
                                  double max_ratio, const std::string& what_a, const std::string& what_b) {
  const double da = diagonal(a), db = diagonal(b);
  if (!(da > 0.0) || !(db > 0.0)) return {};
  const double ratio = std::max(da, db) / std::min(da, db);
  if (ratio <= max_ratio) return {};
  return "the " + what_a + " is " + format_number(da / db, 6) + " times the size of the " + what_b +
         " (bounding-box diagonals " + format_number(da, 6) + " and " + format_number(db, 6) +
         "): mismatched units (e.g. mm and m)?";
}

IcpResult refine_candidates(const PreparedCloud& source, std::span<const Eigen::Vector3d> icp_source,
                            const NearestWithin& target, std::span<const Eigen::Vector3f> target_normals,
                            const SacIaResult& coarse, double max_correspondence_distance,
                            const IcpParams& params) {
  const double dist = max_correspondence_distance;
  std::vector<Eigen::Matrix4d> starts = coarse.candidates;
  if (starts.empty()) starts.push_back(coarse.pose);
  if (starts.size() == 1) return icp(icp_source, target, target_normals, starts[0], dist, params);
  std::vector<Eigen::Vector3d> keys;
  keys.reserve(source.keypoints.size());
  for (const auto k : source.keypoints) keys.push_back(source.points[k]);
  if (keys.size() < 3) keys.assign(icp_source.begin(), icp_source.end());
  IcpParams screen = params;
  screen.max_iterations = std::min(15, params.max_iterations);
  std::size_t best = 0;
  IcpResult best_fit;
  for (std::size_t c = 0; c < starts.size(); ++c) {
    IcpResult r = icp(keys, target, target_normals, starts[c], dist, screen);
    if (c == 0 || r.inliers > best_fit.inliers ||
        (r.inliers == best_fit.inliers && r.fitness_mse < best_fit.fitness_mse)) {
      best = c;
      best_fit = std::move(r);
    }
  }
  (void)best;
  return icp(icp_source, target, target_normals, best_fit.pose, dist, params);
}

namespace detail {

RegistrationSizes resolve_sizes(const RegistrationParams& params, double voxel) {
  const auto or_default = [](double v, double dflt) { return v > 0.0 ? v : dflt; };
  RegistrationSizes s;
  s.voxel = voxel;
  s.normal_radius = or_default(params.normal_radius, 3.0 * voxel);
  s.feature_radius = or_default(params.feature_radius, 6.0 * voxel);
  s.keypoint_spacing = or_default(params.keypoint_spacing, 2.0 * voxel);
  s.max_correspondence_distance = or_default(params.max_correspondence_distance, 2.0 * voxel);
  s.icp_voxel_size = or_default(params.icp_voxel_size, voxel);
  return s;
}

SacIaParams resolved_sac_ia(const RegistrationParams& params, const RegistrationSizes& sizes) {
  SacIaParams sp = params.sac_ia;
  if (sp.min_sample_distance == 0.0) sp.min_sample_distance = sizes.feature_radius;
  return sp;
}

}  // namespace detail

namespace {

// Source and target voxelised, with normals, keypoints and FPFH; the target
// with its feature index and the nearest-point grid at the correspondence
// distance.
struct PreparedPair {
  PreparedCloud source, target;
};

PreparedPair prepare_pair(const PointCloud& source, const PointCloud& target, const RegistrationParams& params,
                          const detail::RegistrationSizes& sizes, const PrepareParams& pp) {
  PreparedPair out;
  out.source = prepare_cloud(source, pp);
  PrepareParams tp = pp;
  tp.keypoint_spacing = 0.0;  // every target point is a candidate
  tp.viewpoint = params.target_viewpoint;
  tp.build_feature_index = true;
  tp.nearest_distance = sizes.max_correspondence_distance;
  out.target = prepare_cloud(target, tp);
  return out;
}

// The clouds ICP runs on: the prepared ones when the ICP voxel is the
// feature voxel, else both clouds downsampled at the ICP voxel (target
// normals from the file or estimated). `grid` is set when SAC-IA ran (its
// candidates are refined on the grid), `tree` otherwise.
struct IcpClouds {
  std::vector<Eigen::Vector3d> source;
  const NeighborIndex* tree = nullptr;
  const NearestWithin* grid = nullptr;
  std::span<const Eigen::Vector3f> normals;
  // Storage when the prepared clouds are not reused.
  NeighborIndex own_tree;
  NearestWithin own_grid;
  std::vector<Eigen::Vector3f> own_normals;
};

void icp_clouds(const PointCloud& source, const PointCloud& target, const PreparedPair* prepared,
                const RegistrationParams& params, const detail::RegistrationSizes& sizes, int normal_k,
                IcpClouds& out) {
  if (prepared && sizes.icp_voxel_size == sizes.voxel) {
    out.source = prepared->source.points;
    out.grid = &prepared->target.nearest;
    out.normals = prepared->target.normals;
    return;
  }
  const double v = sizes.icp_voxel_size;
  out.source = downsample(source, voxel_grid(source.positions, VoxelGridParams{v})).positions;
  PointCloud t = downsample(target, voxel_grid(target.positions, VoxelGridParams{v}));
  out.own_tree = NeighborIndex(t.positions);
  if (t.has_normals()) {
    out.own_normals = std::move(t.normals);
  } else {
    NormalParams np;
    np.k = normal_k;
    np.radius = 3.0 * v;
    np.viewpoint = params.target_viewpoint;
    out.own_normals = estimate_normals(out.own_tree, np);
  }
  out.tree = &out.own_tree;
  if (prepared) {
    out.own_grid = NearestWithin(t.positions, sizes.max_correspondence_distance);
    out.grid = &out.own_grid;
  }
  out.normals = out.own_normals;
}

// The points of `cloud` at least `min_range` from `viewpoint` (all of them
// for min_range 0).
PointCloud beyond_range(const PointCloud& cloud, const Eigen::Vector3d& viewpoint, double min_range,
                        std::size_t& dropped) {
  std::vector<std::uint32_t> keep;
  keep.reserve(cloud.size());
  const double r2 = min_range * min_range;
  for (std::size_t i = 0; i < cloud.size(); ++i)
    if (!((cloud.positions[i] - viewpoint).squaredNorm() < r2)) keep.push_back(static_cast<std::uint32_t>(i));
  dropped += cloud.size() - keep.size();
  return select(cloud, keep);
}

// Share of the target points with a source point moved by `pose` within `dist`.
double overlap_of(std::span<const Eigen::Vector3d> source, std::span<const Eigen::Vector3d> target,
                  const Eigen::Matrix4d& pose, double dist) {
  if (source.empty() || target.empty()) return 0.0;
  const std::vector<Eigen::Vector3d> moved = transform_points(source, pose);
  return evaluate_fitness(target, NeighborIndex(moved), Eigen::Matrix4d::Identity(), dist).inlier_fraction;
}

// The fine stages of RegistrationParams::fine_scales from `pose`: robust
// point-to-plane ICP on both clouds downsampled at voxels from the coarse
// voxel down to `fine`, target normals estimated per stage. A stage that
// fails (too few pairs) keeps the pose it started from.
void fine_stages(const PointCloud& source, const PointCloud& target, const RegistrationParams& params,
                 double voxel, double fine, int normal_k, RegistrationResult& res) {
  const int stages = params.fine_scales;
  Eigen::Matrix4d pose = res.pose;
  std::vector<Eigen::Vector3d> src, tgt;
  double dist = 0.0;
  for (int k = 1; k <= stages; ++k) {
    const double s = fine >= voxel ? fine : voxel * std::pow(fine / voxel, static_cast<double>(k) / stages);
    src = downsample(source, voxel_grid(source.positions, VoxelGridParams{s})).positions;
    tgt = downsample(target, voxel_grid(target.positions, VoxelGridParams{s})).positions;
    dist = 2.0 * s;
    const NeighborIndex tree(tgt);
    NormalParams np;
    np.k = normal_k;
    np.radius = 3.0 * s;
    np.viewpoint = params.target_viewpoint;
    const std::vector<Eigen::Vector3f> normals = estimate_normals(tree, np);
    const NearestWithin grid(tgt, dist, 1.0);  // queried ~fine_iterations times a point: the cheaper build
    IcpParams ip = params.icp;
    ip.method = IcpMethod::PointToPlane;
    ip.kernel = params.fine_kernel;
    ip.kernel_scale = params.fine_kernel_scale * s;
    ip.max_iterations = params.fine_iterations;
    IcpResult r = icp(src, grid, normals, pose, dist, ip);
    if (r.inliers >= 6) {
      pose = r.pose;
      res.fine = std::move(r);
    }
    res.fine_voxel_size = s;
    if (fine >= voxel) break;
  }
  res.pose = pose;
  res.fitness_mse = res.fine.fitness_mse;
  res.inlier_fraction = res.fine.inlier_fraction;
  res.overlap = overlap_of(src, tgt, pose, dist);
}

void record_sizes(const detail::RegistrationSizes& s, RegistrationResult& res) {
  res.voxel_size = s.voxel;
  res.normal_radius = s.normal_radius;
  res.feature_radius = s.feature_radius;
  res.keypoint_spacing = s.keypoint_spacing;
  res.max_correspondence_distance = s.max_correspondence_distance;
  res.icp_voxel_size = s.icp_voxel_size;
}

}  // namespace

RegistrationResult register_clouds(const PointCloud& source_in, const PointCloud& target_in,
                                   const RegistrationParams& params, const ProgressCallback& progress) {
  params.validate();
  std::size_t dropped = 0;
  std::optional<PointCloud> near_src, near_tgt;
  if (params.min_range > 0.0) {
    near_src = beyond_range(source_in, params.source_viewpoint, params.min_range, dropped);
    near_tgt = beyond_range(target_in, params.target_viewpoint, params.min_range, dropped);
  }
  const PointCloud& source = near_src ? *near_src : source_in;
  const PointCloud& target = near_tgt ? *near_tgt : target_in;
  const auto report = [&](double f) {
    if (progress && !progress(f)) throw Cancelled();
  };
  const auto start = Clock::now();
  RegistrationResult res;
  res.dropped_near_points = dropped;
  if (source.size() < 3 || target.size() < 3) {
    res.message = "registration: the source has " + std::to_string(source.size()) + " and the target " +
                  std::to_string(target.size()) + " points; at least 3 each are needed";
    return res;
  }
  if (auto w = size_mismatch_warning(source.positions, target.positions, 100.0, "source", "target"); !w.empty())
    res.warnings.push_back(std::move(w));
  const detail::RegistrationSizes sizes = detail::resolve_sizes(
      params, params.voxel_size > 0.0 ? params.voxel_size : auto_voxel_size(source.positions, params.auto_voxel_points));
  record_sizes(sizes, res);

  // 1. Features (skipped for ICP alone).
  auto t0 = Clock::now();
  PrepareParams pp;
  pp.voxel_size = sizes.voxel;
  pp.normal_radius = sizes.normal_radius;
  pp.feature_radius = sizes.feature_radius;
  pp.keypoint_spacing = sizes.keypoint_spacing;
  pp.viewpoint = params.source_viewpoint;
  std::optional<PreparedPair> prepared;
  if (!params.icp_only) {
    prepared = prepare_pair(source, target, params, sizes, pp);
    res.source_points = prepared->source.points.size();
    res.target_points = prepared->target.points.size();
    res.source_keypoints = prepared->source.keypoints.size();
    res.target_keypoints = prepared->target.keypoints.size();
  }
  res.timing_ms.prepare = ms_since(t0);
  report(0.3);

  // 2. Coarse pose candidates.
  if (prepared) {
    t0 = Clock::now();
    res.coarse = sac_ia(prepared->source, prepared->target, sizes.max_correspondence_distance,
                        detail::resolved_sac_ia(params, sizes));
    res.timing_ms.sac_ia = ms_since(t0);
    if (!res.coarse.success) {
      res.message = res.coarse.message;
      res.timing_ms.total = ms_since(start);
      return res;
    }
    report(0.7);
  }

  // 3. ICP: from the best candidate, or from params.initial.
  t0 = Clock::now();
  IcpClouds ic;
  icp_clouds(source, target, prepared ? &*prepared : nullptr, params, sizes, pp.normal_k, ic);
  const double dist = sizes.max_correspondence_distance;
  res.fine = prepared ? refine_candidates(prepared->source, ic.source, *ic.grid, ic.normals, res.coarse, dist, params.icp)
                      : icp(ic.source, *ic.tree, ic.normals, params.initial, dist, params.icp);
  res.timing_ms.icp = ms_since(t0);
  res.pose = res.fine.pose;
  res.fitness_mse = res.fine.fitness_mse;
  res.inlier_fraction = res.fine.inlier_fraction;
  res.success = res.fine.inliers >= 3;
  if (!res.success) res.message = res.fine.message;
  if (res.success && params.fine_scales > 0) {
    t0 = Clock::now();
    double fine = params.fine_voxel_size;
    if (!(fine > 0.0))
      fine = std::min(0.5 * sizes.icp_voxel_size, auto_voxel_size(source.positions, params.fine_voxel_points));
    fine_stages(source, target, params, sizes.icp_voxel_size, fine, pp.normal_k, res);
    res.timing_ms.fine = ms_since(t0);
  } else if (res.success) {
    const auto tpts = ic.grid ? ic.grid->points() : ic.tree->points();
    res.overlap = overlap_of(ic.source, tpts, res.pose, dist);
  }
  res.timing_ms.total = ms_since(start);
  report(1.0);
  return res;
}

PointCloud sample_mesh_points(const TriangleMesh& mesh, std::size_t samples, std::uint64_t seed) {
  if (samples == 0) throw InvalidArgument("sample_mesh_points: samples must be >= 1");
  mesh.validate();
  SurfaceSampleParams sp;
  sp.seed = seed;
  sp.samples = samples;
  const SurfaceSamples s = sample_mesh_surface(mesh, sp);
  if (s.points.empty())
    throw InvalidArgument("sample_mesh_points: the mesh (" + std::to_string(mesh.num_vertices()) + " vertices, " +
                          std::to_string(mesh.num_faces()) + " faces) has no area to sample");
  PointCloud out;
  out.positions = s.points;
  out.normals.reserve(s.points.size());
  for (const std::uint32_t f : s.faces) {
    const auto& tri = mesh.faces[f];
    const Eigen::Vector3d& a = mesh.vertices[tri[0]];
    const Eigen::Vector3d n = (mesh.vertices[tri[1]] - a).cross(mesh.vertices[tri[2]] - a).normalized();
    out.normals.push_back(n.cast<float>());
  }
  return out;
}

}  // namespace svkit
