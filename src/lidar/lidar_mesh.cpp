// reconstruct_lidar_frame: S1 steps 1-6 composed of the library stages.
//
// One kd-tree over the voxel centroids serves the whole pipeline: its
// k-nearest lists are computed once (in parallel) and feed both the normals
// (PCA over the first normal_k - 1 neighbours plus the voxel) and the growth
// (incremental K up to k_max), so the frame is searched once; each normal is
// computed right after its list is filled. Everything else
// is sequential over small arrays or writes per-index slots: identical
// results for any thread count. The largest working buffers live in a
// LidarMeshWorkspace: the caller's, the calling thread's cache (plain calls
// on frames up to lidar_mesh_cache_points()), or one for the call.
#include "svkit/lidar_mesh.h"

#include <algorithm>
#include <array>
#include <atomic>
#include <chrono>
#include <cmath>
#include <limits>
#include <string>

#include <Eigen/Eigenvalues>

#include "svkit/error.h"
#include "svkit/voxel_grid.h"
#include "core/parallel_internal.h"
#include "core/text_internal.h"
#include "lidar/workspace_internal.h"

namespace svkit {
namespace {

using detail::Clock;
double ms_between(Clock::time_point a, Clock::time_point b) {
  return std::chrono::duration<double, std::milli>(b - a).count();
}

std::string num(double v) { return detail::format_number(v, 10); }

// A neighbourhood is degenerate (coincident or collinear voxels) when its
// middle eigenvalue is below this share of the largest; same rule as normals.h.
constexpr double kDegenerate = 1e-12;

// A neighbourhood is linear (a single scan line: its normal is a guess)
// when its middle eigenvalue is below this share of the largest. Measured on
// the synthetic HDL-32E frames: a ring alone gives ratios below 1e-3 (noise /
// extent), ground spanning two rings 0.05 and more.
constexpr double kLinear = 0.01;

struct VoxelNormals {
  std::vector<Eigen::Vector3f> normals;
  std::vector<std::uint8_t> planar;  // 1 = the neighbourhood spans a surface (not a line)
};

// PCA normal of point i over itself and the first `others` entries of its
// neighbour row, oriented towards `viewpoint`; degenerate neighbourhoods get
// the direction towards the viewpoint (as estimate_normals does). Writes
// slot i of `out` only.
void pca_normal(std::size_t i, std::span<const Eigen::Vector3d> pts, std::span<const std::uint32_t> row,
                std::size_t others, const Eigen::Vector3d& viewpoint, VoxelNormals& out) {
  const Eigen::Vector3d& p = pts[i];
  const Eigen::Vector3d to_view = viewpoint - p;
  Eigen::Vector3d nrm = to_view.squaredNorm() > 0.0 ? Eigen::Vector3d(to_view.normalized()) : Eigen::Vector3d::UnitZ();
  // Local coordinates relative to the point (precision far from the origin),
  // kept for the covariance pass (others <= 255, LidarMeshParams::validate).
  std::array<Eigen::Vector3d, 256> local;
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  std::size_t count = 1;
  for (std::size_t j = 0; j < others; ++j) {
    if (row[j] == i) break;  // padding: no more neighbours
    local[j] = pts[row[j]] - p;
    mean += local[j];
    ++count;
  }
  if (count >= 3) {
    mean /= double(count);
    // Only the lower triangle: the eigen solver reads no other entries. Its
    // six sums stay in registers (a Vector3d temporary per neighbour went
    // through the stack: a store-forwarding stall on each, 40 % of this
    // function's time on one frame, perf annotate).
    double s00 = 0.0, s10 = 0.0, s20 = 0.0, s11 = 0.0, s21 = 0.0, s22 = 0.0;
    const auto add_outer = [&](double x, double y, double z) {
      s00 += x * x;
      s10 += y * x;
      s20 += z * x;
      s11 += y * y;
      s21 += z * y;
      s22 += z * z;
    };
    add_outer(mean.x(), mean.y(), mean.z());  // the point itself, at local 0
    for (std::size_t j = 0; j + 1 < count; ++j)
      add_outer(local[j].x() - mean.x(), local[j].y() - mean.y(), local[j].z() - mean.z());
    const double n = double(count);
    Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
    cov(0, 0) = s00 / n;
    cov(1, 0) = s10 / n;
    cov(2, 0) = s20 / n;
    cov(1, 1) = s11 / n;
    cov(2, 1) = s21 / n;
    cov(2, 2) = s22 / n;
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es;
    es.computeDirect(cov);
    const Eigen::Vector3d ev = es.eigenvalues();
    if (ev(2) > 0.0 && ev(1) > kDegenerate * ev(2)) {
      const Eigen::Vector3d e = es.eigenvectors().col(0).normalized();
      if (e.allFinite()) nrm = e.dot(to_view) < 0.0 ? Eigen::Vector3d(-e) : e;
      out.planar[i] = ev(1) >= kLinear * ev(2);
    }
  }
  out.normals[i] = nrm.cast<float>();
}

}  // namespace

struct LidarMeshWorkspace::Impl {
  std::vector<std::uint32_t> finite;  // usable point -> cloud index (when some are not)
  std::vector<Eigen::Vector3d> kept;  // the usable points (when some are not)
  Voxels voxels;
  detail::VoxelGridScratch voxel_scratch;
  detail::KnnScratch knn;
  NeighborLists lists;
  VoxelNormals vn;
  detail::GrowScratch grow;
  detail::AdjacencyScratch adjacency;

  [[nodiscard]] std::size_t capacity_bytes() const {
    using detail::capacity_bytes;
    return capacity_bytes(finite) + capacity_bytes(kept) + capacity_bytes(voxels.centroids) +
           capacity_bytes(voxels.coords) + capacity_bytes(voxels.keys) + capacity_bytes(voxels.counts) +
           capacity_bytes(voxels.point_to_voxel) + voxel_scratch.capacity_bytes() + knn.capacity_bytes() +
           capacity_bytes(lists.indices) + capacity_bytes(vn.normals) + capacity_bytes(vn.planar) +
           grow.capacity_bytes() + adjacency.capacity_bytes();
  }
};

LidarMeshWorkspace::LidarMeshWorkspace() : impl_(std::make_unique<Impl>()) {}
LidarMeshWorkspace::~LidarMeshWorkspace() = default;
LidarMeshWorkspace::LidarMeshWorkspace(LidarMeshWorkspace&&) noexcept = default;
LidarMeshWorkspace& LidarMeshWorkspace::operator=(LidarMeshWorkspace&&) noexcept = default;

std::size_t LidarMeshWorkspace::capacity_bytes() const { return impl_ ? impl_->capacity_bytes() : 0; }

void LidarMeshWorkspace::release() { impl_ = std::make_unique<Impl>(); }

void LidarMeshParams::validate() const {
  const auto fail = [](const std::string& m) { throw InvalidArgument(m); };
  if (!(voxel_size > 0.0) || !std::isfinite(voxel_size)) fail("voxel size must be finite and > 0, got " + num(voxel_size));
  if (normal_k < 3) fail("normal_k must be >= 3, got " + std::to_string(normal_k));
  if (normal_k > 256) fail("normal_k must be <= 256, got " + std::to_string(normal_k));
  if (!sensor.allFinite()) fail("sensor position must be finite");
  if (!(min_range >= 0.0) || !std::isfinite(min_range)) fail("min range must be finite and >= 0, got " + num(min_range));
  if (!(seed_size >= voxel_size) || !std::isfinite(seed_size))
    fail("seed size must be finite and >= the voxel size " + num(voxel_size) + ", got " + num(seed_size));
  seed_params().validate();
  grow_params().validate();
  if (!(max_edge > 0.0) || !std::isfinite(max_edge)) fail("max edge must be finite and > 0, got " + num(max_edge));
  if (k_max > 255) fail("k_max must be <= 255, got " + std::to_string(k_max));
  adjacency_params().validate();
  surface_params().validate();
  sharp_params().validate();
}

SeedParams LidarMeshParams::seed_params() const {
  SeedParams p;
  p.seed_size = seed_size;
  p.min_fraction = seed_min_fraction;
  p.min_voxels = seed_min_voxels;
  p.range_window = seed_range_window;
  p.seed_levels = seed_levels;
  p.split_fill = seed_split_fill;
  p.sensor = sensor;
  return p;
}

GrowParams LidarMeshParams::grow_params() const {
  GrowParams p;
  p.spatial_weight = spatial_weight;
  p.normal_weight = normal_weight;
  p.reach_factor = reach_factor;
  p.k_initial = k_initial;
  p.k_step = k_step;
  p.k_max = k_max;
  p.max_expansions = max_expansions;
  return p;
}

AdjacencyParams LidarMeshParams::adjacency_params() const {
  AdjacencyParams p;
  p.reliable_factor = reliable_factor;
  p.max_gap_slope_deg = max_gap_slope_deg;
  p.max_distance = max_edge;
  return p;
}

SurfaceParams LidarMeshParams::surface_params() const {
  SurfaceParams p;
  p.projection = projection;
  p.max_edge = max_edge;
  p.sensor = sensor;
  p.split_nonmanifold_vertices = split_nonmanifold_vertices;
  p.max_normal_deviation_deg = max_normal_deviation_deg;
  return p;
}

SharpParams LidarMeshParams::sharp_params() const {
  SharpParams p;
  p.threshold = sharp_threshold;
  p.min_voxels = sharp_min_voxels;
  return p;
}

namespace {

// The pipeline. `transient`: ws lives for this call only, so the voxel grid's
// and the kd-tree's buffers are freed as soon as their stage is done (the
// later stages then allocate into their memory, as with plain locals).
LidarMeshResult run_pipeline(const PointCloud& cloud, const LidarMeshParams& params, LidarMeshWorkspace::Impl& ws,
                             bool transient, const ProgressCallback& progress) {
  params.validate();
  const auto report = [&](double f) {
    if (progress && !progress(f)) throw Cancelled();
  };
  const Clock::time_point t0 = Clock::now();
  LidarMeshResult out;
  LidarMeshTiming& tm = out.timing_ms;

  // Step 1: voxels (finite points only), normals.
  // Usable points: finite and beyond min_range (no-returns sit at the sensor).
  const double min_range_sq = params.min_range * params.min_range;
  const auto usable = [&](const Eigen::Vector3d& p) {
    return p.allFinite() && (p - params.sensor).squaredNorm() >= min_range_sq;
  };
  // The usable points and their bounding box, which the voxel grid then
  // takes instead of making its own pass over them (on ten merged frames,
  // 644 k points, a pass over the input is about 1.4 ms).
  struct Scan {
    detail::PointBounds box;
    std::size_t usable = 0;
  };
  const std::size_t n_in = cloud.size();
  std::vector<std::uint32_t>& finite = ws.finite;
  finite.clear();
  std::vector<Eigen::Vector3d>& kept = ws.kept;
  kept.clear();
  const auto keep = [&](std::size_t i) {
    finite.push_back(static_cast<std::uint32_t>(i));
    kept.push_back(cloud.positions[i]);
  };
  Scan found;
  bool all_finite = true;
  if (n_in < detail::kParallelPoints || detail::available_workers() < 2) {
    // One pass; from the first unusable point on, the usable ones are copied
    // out as they come (the ones before it, all usable, at once).
    for (std::size_t i = 0; i < n_in; ++i) {
      const Eigen::Vector3d& p = cloud.positions[i];
      if (usable(p)) {
        ++found.usable;
        found.box.add(p);
        if (!all_finite) keep(i);
      } else if (all_finite) {
        all_finite = false;
        finite.reserve(n_in);
        kept.reserve(n_in);
        for (std::size_t j = 0; j < i; ++j) keep(j);
      }
    }
  } else {
    found = detail::parallel_reduce(
        detail::Range<std::size_t>(0, n_in, detail::kPointGrain), Scan{},
        [&](const detail::Range<std::size_t>& r, Scan acc) {
          for (std::size_t i = r.begin(); i != r.end(); ++i)
            if (usable(cloud.positions[i])) {
              ++acc.usable;
              acc.box.add(cloud.positions[i]);
            }
          return acc;
        },
        [](Scan x, const Scan& y) {
          x.box.merge(y.box);
          x.usable += y.usable;
          return x;
        });
    all_finite = found.usable == n_in;
    if (!all_finite) {
      finite.reserve(found.usable);
      kept.reserve(found.usable);
      for (std::size_t i = 0; i < n_in; ++i)
        if (usable(cloud.positions[i])) keep(i);
    }
  }
  const std::span<const Eigen::Vector3d> pts = all_finite ? std::span<const Eigen::Vector3d>(cloud.positions) : kept;
  out.points = pts.size();
  out.invalid_points = cloud.size() - pts.size();

  VoxelGridParams vp;
  vp.voxel_size = params.voxel_size;
  ws.voxel_scratch.keep = !transient;
  // found.box bounds the usable points: pts.
  detail::voxel_grid(pts, vp, ws.voxels, ws.voxel_scratch, pts.empty() ? nullptr : &found.box);
  const Voxels& voxels = ws.voxels;
  if (transient) ws.voxel_scratch = {};
  Clock::time_point t1 = Clock::now();
  tm.voxel = ms_between(t0, t1);
  out.voxels = voxels.size();
  report(0.1);

  const std::size_t list_k = std::max<std::size_t>(static_cast<std::size_t>(params.k_max),
                                                   static_cast<std::size_t>(params.normal_k - 1));
  // Each voxel's normal is computed as soon as its row is filled, while the
  // row is still in the cache (a separate pass over the rows in voxel order
  // measured the same on one and on ten frames).
  VoxelNormals& vn = ws.vn;
  vn.normals.resize(voxels.size());  // every slot written below
  vn.planar.assign(voxels.size(), 0);
  const std::size_t others = std::min(static_cast<std::size_t>(params.normal_k) - 1, list_k);
  // The same lists as neighbor_lists(NeighborIndex(centroids), ...), bit for
  // bit, with the tree in the workspace (and no copies of the centres).
  detail::neighbor_lists(voxels.centroids, list_k, [&](std::size_t i, std::span<const std::uint32_t> row) {
    pca_normal(i, voxels.centroids, row, others, params.sensor, vn);
  }, ws.lists, ws.knn);
  const NeighborLists& lists = ws.lists;
  if (transient) ws.knn = {};
  const std::vector<Eigen::Vector3f>& normals = vn.normals;
  Clock::time_point t2 = Clock::now();
  tm.normals = ms_between(t1, t2);
  report(0.4);

  // Step 2: seeds.
  const SupervoxelSeeds seeds = seed_variable_scale(voxels, normals, params.seed_params());
  Clock::time_point t3 = Clock::now();
  tm.seeds = ms_between(t2, t3);
  out.seeds = seeds.size();

  // Step 3: growth.
  const ProgressCallback grow_progress = progress ? ProgressCallback([&](double f) { return progress(0.45 + 0.3 * f); })
                                                  : ProgressCallback();
  out.supervoxels = detail::grow_supervoxels(voxels, normals, lists, seeds, params.grow_params(), grow_progress, ws.grow);
  if (transient) ws.grow = {};
  Supervoxels& sv = out.supervoxels;
  Clock::time_point t4 = Clock::now();
  tm.clustering = ms_between(t3, t4);

  // Step 4: adjacency.
  sv.adjacency = detail::supervoxel_adjacency(voxels, sv, params.adjacency_params(), ws.adjacency);
  if (transient) ws.adjacency = {};
  Clock::time_point t5 = Clock::now();
  tm.adjacency = ms_between(t4, t5);
  report(0.8);

  // Step 5: dual Delaunay mesh.
  out.triangulation = triangulate_dual(sv.centres, sv.adjacency, params.surface_params(), sv.normals);
  Clock::time_point t6 = Clock::now();
  tm.triangulation = ms_between(t5, t6);

  // Step 6: sharp supervoxels.
  out.sharp = detect_sharp(sv, normals, params.sharp_params(), vn.planar);
  Clock::time_point t7 = Clock::now();
  tm.sharp = ms_between(t6, t7);

  // The mesh.
  const std::size_t ns = sv.size();
  const auto& split = out.triangulation.split_sources;
  TriangleMesh& mesh = out.mesh;
  const std::size_t nv = ns + split.size();
  mesh.vertices.resize(nv);
  mesh.vertex_normals.resize(nv);
  mesh.vertex_colors.resize(nv);
  VertexProperty id_prop{"supervoxel_id", VertexProperty::Type::Int32, std::vector<double>(nv)};
  VertexProperty width_prop{"width", VertexProperty::Type::Float32, std::vector<double>(nv)};
  constexpr Rgb kSharp{255, 0, 0}, kPlain{160, 160, 160};
  for (std::size_t v = 0; v < nv; ++v) {
    const std::size_t s = v < ns ? v : split[v - ns];
    mesh.vertices[v] = sv.centres[s];
    mesh.vertex_normals[v] = sv.normals[s];
    mesh.vertex_colors[v] = out.sharp.sharp[s] ? kSharp : kPlain;
    id_prop.values[v] = double(s);
    width_prop.values[v] = double(sv.widths[s]);
  }
  mesh.vertex_properties.push_back(std::move(id_prop));
  mesh.vertex_properties.push_back(std::move(width_prop));
  mesh.faces = out.triangulation.faces;

  // Per point: supervoxel id and sharp flag (stored order of the cloud).
  out.point_supervoxel.assign(cloud.size(), -1);
  out.point_sharp.assign(cloud.size(), 0);
  for (std::size_t i = 0; i < pts.size(); ++i) {
    const std::int32_t s = sv.voxel_labels[voxels.point_to_voxel[i]];
    const std::size_t at = all_finite ? i : finite[i];
    out.point_supervoxel[at] = s;
    out.point_sharp[at] = s >= 0 ? out.sharp.sharp[static_cast<std::size_t>(s)] : 0;
  }

  // Figures.
  out.supervoxels_count = ns;
  out.sharp_supervoxels = out.sharp.sharp_count;
  out.isolated_supervoxels = sv.adjacency.isolated();
  out.unassigned_voxels = sv.unassigned_voxels;
  out.vertices = nv;
  out.faces = mesh.faces.size();
  {
    std::vector<std::uint64_t> edges;
    edges.reserve(3 * mesh.faces.size());
    std::vector<std::uint8_t> used(nv, 0);
    for (const auto& f : mesh.faces)
      for (int e = 0; e < 3; ++e) {
        const std::uint64_t a = f[e], b = f[(e + 1) % 3];
        edges.push_back(std::min(a, b) << 32 | std::max(a, b));
        used[f[e]] = 1;
        out.max_edge = std::max(out.max_edge, (mesh.vertices[a] - mesh.vertices[b]).norm());
      }
    std::sort(edges.begin(), edges.end());
    for (std::size_t i = 0; i < edges.size();) {
      std::size_t j = i;
      while (j < edges.size() && edges[j] == edges[i]) ++j;
      ++out.edges;
      out.boundary_edges += j - i == 1;
      out.nonmanifold_edges += j - i > 2;
      i = j;
    }
    for (const auto u : used) out.referenced_vertices += u;
  }
  tm.pipeline = ms_between(t0, Clock::now());
  report(1.0);
  return out;
}

}  // namespace

namespace {

std::atomic<std::size_t> cache_points{kLidarMeshCachePoints};

// The plain call's buffers for this thread, and whether a call is using them
// (a call from a progress callback, or a frame of another caller that TBB
// runs on this thread while the first one waits, must not share them).
struct ThreadCache {
  LidarMeshWorkspace ws;
  bool busy = false;
};

ThreadCache& thread_cache() {
  thread_local ThreadCache cache;
  return cache;
}

}  // namespace

std::size_t lidar_mesh_cache_points() { return cache_points.load(std::memory_order_relaxed); }
void set_lidar_mesh_cache_points(std::size_t points) { cache_points.store(points, std::memory_order_relaxed); }
std::size_t lidar_mesh_cache_bytes() { return thread_cache().ws.capacity_bytes(); }
void release_lidar_mesh_cache() {
  ThreadCache& c = thread_cache();
  if (!c.busy) c.ws.release();
}

// Why a cache: glibc keeps a small frame's freed memory in its heap, so a
// repeated call on it touches no fresh page, but gives a large frame's back
// to the system (above its trim threshold), so that each call faults all of
// it in again. On ten merged HDL-32E frames (644 k points, 37 MB of working
// buffers at 6fdeb08) that was about 8,000 page faults per call on a 2-vCPU VM, and the
// call took 261 ms against 190 ms with a workspace: time grew 14.9x for 10x
// the points (doc/benchmarks.md, session 9).
LidarMeshResult reconstruct_lidar_frame(const PointCloud& cloud, const LidarMeshParams& params,
                                        const ProgressCallback& progress) {
  ThreadCache& c = thread_cache();
  if (c.busy || cloud.size() > lidar_mesh_cache_points()) {
    LidarMeshWorkspace::Impl ws;
    return run_pipeline(cloud, params, ws, true, progress);
  }
  c.busy = true;
  struct Free {
    ThreadCache& c;
    ~Free() { c.busy = false; }
  } free_on_exit{c};
  return reconstruct_lidar_frame(cloud, params, c.ws, progress);
}

LidarMeshResult reconstruct_lidar_frame(const PointCloud& cloud, const LidarMeshParams& params,
                                        LidarMeshWorkspace& workspace, const ProgressCallback& progress) {
  if (!workspace.impl_) workspace.impl_ = std::make_unique<LidarMeshWorkspace::Impl>();  // moved from
  return run_pipeline(cloud, params, *workspace.impl_, false, progress);
}

}  // namespace svkit
