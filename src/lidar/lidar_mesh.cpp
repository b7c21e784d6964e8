// reconstruct_lidar_frame: S1 steps 1-6 composed of the library stages.
//
// One kd-tree over the voxel centroids serves the whole pipeline: its
// k-nearest lists are computed once (in parallel) and feed both the normals
// (PCA over the first normal_k - 1 neighbours plus the voxel) and the growth
// (incremental K up to k_max), so the frame is searched once; each normal is
// computed right after its list is filled. Everything else is sequential
// over small arrays or writes per-index slots: identical results for any
// thread count.
#include "svkit/lidar_mesh.h"

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <string>

#include "core/json_internal.h"
#include "core/normals_internal.h"
#include "core/text_internal.h"
#include "svkit/error.h"
#include "svkit/neighbors.h"
#include "svkit/topology.h"
#include "svkit/voxel_grid.h"

namespace svkit {
namespace {

using detail::Clock;
double ms_between(Clock::time_point a, Clock::time_point b) {
  return std::chrono::duration<double, std::milli>(b - a).count();
}


// The voxel normals and whether each voxel's neighbourhood spans a surface.
struct VoxelNormals {
  std::vector<Eigen::Vector3f> normals;
  std::vector<std::uint8_t> planar;  // 1 = the neighbourhood spans a surface (not a line)
};

// PCA normal of voxel i over itself and the first `others` entries of its
// neighbour row, oriented towards `viewpoint`; degenerate neighbourhoods get
// the direction towards the viewpoint (as estimate_normals does). Writes
// slot i of `out` only.
void voxel_normal(std::size_t i, std::span<const Eigen::Vector3d> pts, std::span<const std::uint32_t> row,
                  std::size_t others, const Eigen::Vector3d& viewpoint, VoxelNormals& out) {
  const Eigen::Vector3d& p = pts[i];
  const Eigen::Vector3d to_view = viewpoint - p;
  Eigen::Vector3d nrm = to_view.squaredNorm() > 0.0 ? Eigen::Vector3d(to_view.normalized()) : Eigen::Vector3d::UnitZ();
  // Coordinates relative to the voxel (precision far from the origin), the
  // voxel itself first (others <= 255, LidarMeshParams::validate).
  std::array<Eigen::Vector3d, 256> local;
  local[0] = Eigen::Vector3d::Zero();
  std::size_t count = 1;
  for (std::size_t j = 0; j < others; ++j) {
    if (row[j] == i) break;  // padding: no more neighbours
    local[count++] = pts[row[j]] - p;
  }
  const detail::PcaNormal fit = detail::pca_normal(std::span<const Eigen::Vector3d>(local.data(), count));
  if (fit.defined) {
    if (fit.normal.allFinite()) nrm = fit.normal.dot(to_view) < 0.0 ? Eigen::Vector3d(-fit.normal) : fit.normal;
    out.planar[i] = fit.planar;
  }
  out.normals[i] = nrm.cast<float>();
}

// Per supervoxel: 1 when most of its member voxels have a surface (not a
// scan-line) neighbourhood, so that its normal is measured, not guessed.
std::vector<std::uint8_t> surface_normals(const Supervoxels& sv, const VoxelNormals& vn) {
  std::vector<std::uint32_t> planar(sv.size(), 0);
  for (std::size_t v = 0; v < sv.voxel_labels.size(); ++v) {
    const std::int32_t s = sv.voxel_labels[v];
    if (s >= 0 && vn.planar[v]) ++planar[static_cast<std::size_t>(s)];
  }
  std::vector<std::uint8_t> out(sv.size());
  for (std::size_t s = 0; s < sv.size(); ++s) out[s] = 2 * planar[s] >= sv.voxel_counts[s] ? 1 : 0;
  return out;
}

}  // namespace

void LidarMeshParams::validate() const {
  const auto fail = [](const std::string& m) { throw InvalidArgument(m); };
  if (!sensor.allFinite()) fail("sensor position must be finite");
  if (!(min_range >= 0.0) || !std::isfinite(min_range)) fail("min range must be finite and >= 0, got " +
      detail::format_number(min_range, 10));
  if (!(voxel_size > 0.0) || !std::isfinite(voxel_size)) fail("voxel size must be finite and > 0, got " +
      detail::format_number(voxel_size, 10));
  if (normal_k < 3) fail("normal_k must be >= 3, got " + std::to_string(normal_k));
  if (normal_k > 256) fail("normal_k must be <= 256, got " + std::to_string(normal_k));
  seeds.validate();
  if (!(seeds.seed_size >= voxel_size))
    fail("seed size must be >= the voxel size " + detail::format_number(voxel_size, 10) + ", got " +
        detail::format_number(seeds.seed_size, 10));
  growth.validate();
  if (growth.k_max > 255) fail("k_max must be <= 255, got " + std::to_string(growth.k_max));
  adjacency.validate();
  surface.validate();
  sharp.validate();
  ground.validate();
}

std::string LidarMeshParams::to_json() const {
  return detail::json_text({{"sensor", detail::json_value(sensor)}, {"min_range", min_range},
                            {"voxel_size", voxel_size}, {"normal_k", normal_k},
                            {"seeds", detail::json_object(seeds.to_json())},
                            {"growth", detail::json_object(growth.to_json())},
                            {"adjacency", detail::json_object(adjacency.to_json())},
                            {"surface", detail::json_object(surface.to_json())},
                            {"sharp", detail::json_object(sharp.to_json())},
                            {"ground", detail::json_object(ground.to_json())}});
}

namespace {

// The points the pipeline uses: finite and beyond min_range of the sensor
// (no-returns sit at the sensor). `index` maps them to the cloud's points;
// both vectors stay empty when every point is usable (the cloud's own
// positions are used then).
struct UsablePoints {
  std::vector<std::uint32_t> index;
  std::vector<Eigen::Vector3d> kept;
  bool all = true;
};

UsablePoints usable_points(const PointCloud& cloud, const LidarMeshParams& params) {
  const double min_range_sq = params.min_range * params.min_range;
  const auto usable = [&](const Eigen::Vector3d& p) {
    return p.allFinite() && (p - params.sensor).squaredNorm() >= min_range_sq;
  };
  UsablePoints u;
  const std::size_t n = cloud.size();
  std::size_t first_bad = 0;
  while (first_bad < n && usable(cloud.positions[first_bad])) ++first_bad;
  if (first_bad == n) return u;
  // Some point is unusable: the usable ones are copied out, in cloud order.
  u.all = false;
  u.index.reserve(n);
  u.kept.reserve(n);
  for (std::size_t i = 0; i < n; ++i)
    if (i < first_bad || usable(cloud.positions[i])) {
      u.index.push_back(static_cast<std::uint32_t>(i));
      u.kept.push_back(cloud.positions[i]);
    }
  return u;
}

// One kd-tree over the voxel centroids: each voxel's k-nearest list serves
// both its PCA normal (computed as soon as the row is filled, while it is in
// the cache) and the growth's incremental K.
NeighborLists voxel_neighbours(const Voxels& voxels, const LidarMeshParams& params, VoxelNormals& vn) {
  const std::size_t list_k = std::max<std::size_t>(static_cast<std::size_t>(params.growth.k_max),
                                                   static_cast<std::size_t>(params.normal_k - 1));
  vn.normals.resize(voxels.size());  // every slot written below
  vn.planar.assign(voxels.size(), 0);
  const std::size_t others = std::min(static_cast<std::size_t>(params.normal_k) - 1, list_k);
  return neighbor_lists(NeighborIndex(voxels.centroids), list_k,
                        [&](std::size_t i, std::span<const std::uint32_t> row) {
                          voxel_normal(i, voxels.centroids, row, others, params.sensor, vn);
                        });
}

// The mesh: vertex i at supervoxel i's centre (bow-tie copies after them),
// with its normal, colour (grey = ground, red = obstacle) and the
// supervoxel_id, width, class and sharp properties.
TriangleMesh supervoxel_mesh(const Supervoxels& sv, const DualTriangulation& tri, const SharpResult& sharp,
                             const GroundResult& ground) {
  const std::size_t ns = sv.size();
  const auto& split = tri.split_sources;
  TriangleMesh mesh;
  const std::size_t nv = ns + split.size();
  mesh.vertices.resize(nv);
  mesh.vertex_normals.resize(nv);
  mesh.vertex_colors.resize(nv);
  VertexProperty id_prop{"supervoxel_id", VertexProperty::Type::Int32, std::vector<double>(nv)};
  VertexProperty width_prop{"width", VertexProperty::Type::Float32, std::vector<double>(nv)};
  VertexProperty class_prop{"class", VertexProperty::Type::Int32, std::vector<double>(nv)};
  VertexProperty sharp_prop{"sharp", VertexProperty::Type::Int32, std::vector<double>(nv)};
  constexpr Rgb kObstacle{255, 0, 0}, kGround{160, 160, 160};
  for (std::size_t v = 0; v < nv; ++v) {
    const std::size_t s = v < ns ? v : split[v - ns];
    mesh.vertices[v] = sv.centres[s];
    mesh.vertex_normals[v] = sv.normals[s];
    const GroundClass c = ground.supervoxel_class[s];
    mesh.vertex_colors[v] = c == GroundClass::Ground ? kGround : kObstacle;
    id_prop.values[v] = double(s);
    width_prop.values[v] = double(sv.widths[s]);
    class_prop.values[v] = double(static_cast<int>(c));
    sharp_prop.values[v] = double(sharp.sharp[s]);
  }
  mesh.vertex_properties.push_back(std::move(id_prop));
  mesh.vertex_properties.push_back(std::move(width_prop));
  mesh.vertex_properties.push_back(std::move(class_prop));
  mesh.vertex_properties.push_back(std::move(sharp_prop));
  mesh.faces = tri.faces;
  return mesh;
}

// Per point of the cloud (its stored order): supervoxel id and sharp flag.
void label_points(const PointCloud& cloud, const UsablePoints& usable, const Voxels& voxels, LidarMeshResult& out) {
  out.point_supervoxel.assign(cloud.size(), -1);
  out.point_sharp.assign(cloud.size(), 0);
  const std::size_t n = voxels.point_to_voxel.size();
  for (std::size_t i = 0; i < n; ++i) {
    const std::int32_t s = out.supervoxels.voxel_labels[voxels.point_to_voxel[i]];
    const std::size_t at = usable.all ? i : usable.index[i];
    out.point_supervoxel[at] = s;
    out.point_sharp[at] = s >= 0 ? out.sharp.sharp[static_cast<std::size_t>(s)] : 0;
  }
}

}  // namespace

LidarMeshResult reconstruct_lidar_frame(const PointCloud& cloud, const LidarMeshParams& params,
                                        const ProgressCallback& progress) {
  params.validate();
  const auto report = [&](double f) {
    if (progress && !progress(f)) throw Cancelled();
  };
  const Clock::time_point t0 = Clock::now();
  LidarMeshResult out;
  LidarMeshTiming& tm = out.timing_ms;

  // Step 1: voxels of the usable points, and their normals.
  const UsablePoints usable = usable_points(cloud, params);
  const std::span<const Eigen::Vector3d> pts = usable.all ? std::span<const Eigen::Vector3d>(cloud.positions)
                                                          : std::span<const Eigen::Vector3d>(usable.kept);
  out.points = pts.size();
  out.invalid_points = cloud.size() - pts.size();
  VoxelGridParams vp;
  vp.voxel_size = params.voxel_size;
  const Voxels voxels = voxel_grid(pts, vp);
  Clock::time_point t1 = Clock::now();
  tm.voxel = ms_between(t0, t1);
  out.voxels = voxels.size();
  report(0.1);

  VoxelNormals vn;
  const NeighborLists lists = voxel_neighbours(voxels, params, vn);
  const std::vector<Eigen::Vector3f>& normals = vn.normals;
  Clock::time_point t2 = Clock::now();
  tm.normals = ms_between(t1, t2);
  report(0.4);

  // Step 2: seeds.
  const SupervoxelSeeds seeds = seed_variable_scale(voxels, normals, params.sensor, params.seeds);
  Clock::time_point t3 = Clock::now();
  tm.seeds = ms_between(t2, t3);
  out.seeds = seeds.size();

  // Step 3: growth.
  const ProgressCallback grow_progress = progress ? ProgressCallback([&](double f) { return progress(0.45 +
      0.3 * f); })
                                                  : ProgressCallback();
  out.supervoxels = grow_supervoxels(voxels, normals, lists, seeds, params.growth, grow_progress);
  Supervoxels& sv = out.supervoxels;
  Clock::time_point t4 = Clock::now();
  tm.clustering = ms_between(t3, t4);

  // Step 4: adjacency.
  AdjacencyParams adjacency = params.adjacency;
  adjacency.max_distance = std::min(adjacency.max_distance, params.surface.max_edge);
  sv.adjacency = supervoxel_adjacency(voxels, sv, adjacency);
  Clock::time_point t5 = Clock::now();
  tm.adjacency = ms_between(t4, t5);
  report(0.8);

  // Step 5: dual Delaunay mesh.
  out.triangulation =
      triangulate_dual(sv.centres, sv.adjacency, params.sensor, params.surface, sv.normals, surface_normals(sv, vn));
  Clock::time_point t6 = Clock::now();
  tm.triangulation = ms_between(t5, t6);

  // Step 6: sharp supervoxels.
  out.sharp = detect_sharp(sv, normals, params.sharp, vn.planar);
  Clock::time_point t7 = Clock::now();
  tm.sharp = ms_between(t6, t7);

  label_points(cloud, usable, voxels, out);

  // Step 7: ground and obstacle classes (points skipped above stay Unknown).
  out.ground = classify_ground(sv, cloud.positions, out.point_supervoxel, params.sensor, params.ground);
  Clock::time_point t8 = Clock::now();
  tm.classes = ms_between(t7, t8);

  out.mesh = supervoxel_mesh(sv, out.triangulation, out.sharp, out.ground);
  out.topology = mesh_topology(out.mesh);
  tm.total = ms_between(t0, Clock::now());
  report(1.0);
  return out;
}

}  // namespace svkit
