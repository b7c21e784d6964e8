// Per-frame mesh quality and time of `svkit mesh` against PCL's greedy
// projection triangulation (GP3) and PCL's supervoxel clustering (VCCS), in
// one run. A plain program printing the tables of doc/mesh.md.
//
//   mesh_frames_pcl [--reps N] [--shared DIR] [--set NAME=VALUE ...] [FRAME.pcd ...]
//
// Frames: the 20 nuScenes HDL-32E keyframes DIR/nuscenes_seq/clouds/0..19.pcd
// (DIR defaults to the shared data folder beside the project; they are read
// there, never copied) and the two shipped HDL-32E frames of data/lidar;
// or the files given. Groups: even nuScenes frames (methods and defaults were
// chosen on them), odd nuScenes frames (reported only), shipped frames.
//
// Per frame (all with svkit::mesh_quality, the code of `svkit stats`):
// coverage = share of the points 2.5-15 m from the sensor within 0.2 m of the
// mesh (point-to-triangle), overall and per 5 m band; faces; non-manifold
// edges; degenerate faces; longest edge; share of faces with 3D aspect ratio
// (longest edge / shortest altitude) > 10; vertex-to-cloud p95; time = median
// over --reps runs (default 5), the three methods interleaved in each
// repetition so that they see the same host load.
//   svkit: reconstruct_lidar_frame with default LidarMeshParams (or --set).
//   gp3:   pcl::VoxelGrid leaf 0.2 -> NormalEstimation (k = 16, viewpoint at
//          the sensor) -> GreedyProjectionTriangulation (search radius 0.6,
//          mu 2.5, 100 neighbours, max surface angle 45 deg, angles 10-120
//          deg), all timed; single-threaded.
//   vccs:  pcl::SupervoxelClustering<PointXYZ> (voxel 0.2, seed 1.0) extract()
//          only, single-threaded.
// svkit runs on one thread too (ThreadLimit 1), so all ratios compare one
// core with one core.
// Aids for choosing parameters (stderr / files, not in the tables):
// MESH_FRAMES_VERBOSE=1 prints svkit's triangulation counts per frame,
// MESH_FRAMES_WRITE=DIR writes svkit's meshes there, MESH_FRAMES_UNCOVERED=1
// prints the points 2.5-15 m farther than 0.2 m from svkit's mesh.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <functional>
#include <map>
#include <stdexcept>
#include <string>
#include <vector>

#include "svkit/io.h"
#include "svkit/lidar_mesh.h"
#include "svkit/metrics.h"
#include "svkit/parallel.h"
#include "svkit/topology.h"

#ifdef SVKIT_WITH_PCL_PEER
#include <pcl/PolygonMesh.h>
#include <pcl/common/io.h>
#include <pcl/conversions.h>
#include <pcl/features/normal_3d.h>
#include <pcl/filters/voxel_grid.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>
#include <pcl/search/kdtree.h>
#include <pcl/segmentation/supervoxel_clustering.h>
#include <pcl/surface/gp3.h>
#endif

namespace fs = std::filesystem;

namespace {

using Clock = std::chrono::steady_clock;

double ms_since(Clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
}

double median(std::vector<double> v) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

struct Figures {
  double coverage = 0, band[3] = {0, 0, 0};  // 2.5-15 m; bands 2.5-5, 5-10, 10-15 m
  std::size_t faces = 0, nonmanifold_edges = 0, degenerate_faces = 0;
  double longest_edge = 0, aspect_share = 0, vertex_p95 = 0, ms = 0;
  double faces_per_vertex = 0;
};

Figures figures_of(const svkit::TriangleMesh& mesh, const svkit::PointCloud& cloud) {
  Figures f;
  const svkit::MeshQuality q = svkit::mesh_quality(mesh, cloud.positions);
  f.coverage = q.coverage.share();
  for (int b = 0; b < 3; ++b)
    f.band[b] = static_cast<std::size_t>(b) < q.coverage.bands.size() ? q.coverage.bands[b].share() : 0.0;
  const svkit::MeshTopology t = svkit::mesh_topology(mesh);
  f.faces = t.faces;
  f.nonmanifold_edges = t.nonmanifold_edges;
  f.degenerate_faces = t.degenerate_faces;
  f.longest_edge = t.edge_length_max;
  f.faces_per_vertex = t.referenced_vertices ? double(t.faces) / double(t.referenced_vertices) : 0.0;
  f.aspect_share = q.aspect.share_above();
  f.vertex_p95 = q.vertex_distance.p95;
  return f;
}

#ifdef SVKIT_WITH_PCL_PEER
pcl::PointCloud<pcl::PointXYZ>::Ptr to_pcl(const svkit::PointCloud& c) {
  auto out = pcl::make_shared<pcl::PointCloud<pcl::PointXYZ>>();
  out->reserve(c.size());
  for (const auto& p : c.positions)
    if (p.allFinite())
      out->push_back(pcl::PointXYZ(static_cast<float>(p.x()), static_cast<float>(p.y()), static_cast<float>(p.z())));
  return out;
}

// Voxel grid + normals + GP3 as in the header; the mesh in svkit's type.
svkit::TriangleMesh pcl_gp3(const pcl::PointCloud<pcl::PointXYZ>::Ptr& cloud) {
  auto filtered = pcl::make_shared<pcl::PointCloud<pcl::PointXYZ>>();
  pcl::VoxelGrid<pcl::PointXYZ> grid;
  grid.setInputCloud(cloud);
  grid.setLeafSize(0.2f, 0.2f, 0.2f);
  grid.filter(*filtered);
  pcl::PointCloud<pcl::Normal> normals;
  pcl::NormalEstimation<pcl::PointXYZ, pcl::Normal> ne;
  ne.setInputCloud(filtered);
  ne.setSearchMethod(pcl::make_shared<pcl::search::KdTree<pcl::PointXYZ>>());
  ne.setKSearch(16);
  ne.setViewPoint(0.0f, 0.0f, 0.0f);
  ne.compute(normals);
  auto with_normals = pcl::make_shared<pcl::PointCloud<pcl::PointNormal>>();
  pcl::concatenateFields(*filtered, normals, *with_normals);
  auto finite = pcl::make_shared<pcl::PointCloud<pcl::PointNormal>>();
  finite->reserve(with_normals->size());
  for (const auto& p : with_normals->points)
    if (std::isfinite(p.normal_x) && std::isfinite(p.normal_y) && std::isfinite(p.normal_z)) finite->push_back(p);
  pcl::GreedyProjectionTriangulation<pcl::PointNormal> gp3;
  gp3.setSearchRadius(0.6);
  gp3.setMu(2.5);
  gp3.setMaximumNearestNeighbors(100);
  gp3.setMaximumSurfaceAngle(M_PI / 4);
  gp3.setMinimumAngle(M_PI / 18);
  gp3.setMaximumAngle(2 * M_PI / 3);
  gp3.setNormalConsistency(false);
  gp3.setInputCloud(finite);
  gp3.setSearchMethod(pcl::make_shared<pcl::search::KdTree<pcl::PointNormal>>());
  pcl::PolygonMesh mesh;
  gp3.reconstruct(mesh);
  svkit::TriangleMesh out;
  out.vertices.reserve(finite->size());
  for (const auto& p : finite->points) out.vertices.emplace_back(p.x, p.y, p.z);
  for (const auto& poly : mesh.polygons)
    if (poly.vertices.size() == 3)
      out.faces.push_back({static_cast<std::uint32_t>(poly.vertices[0]), static_cast<std::uint32_t>(poly.vertices[1]),
                           static_cast<std::uint32_t>(poly.vertices[2])});
  return out;
}

std::size_t pcl_vccs(const pcl::PointCloud<pcl::PointXYZ>::Ptr& cloud) {
  pcl::SupervoxelClustering<pcl::PointXYZ> vccs(0.2f, 1.0f);
  vccs.setInputCloud(cloud);
  std::map<std::uint32_t, pcl::Supervoxel<pcl::PointXYZ>::Ptr> sv;
  vccs.extract(sv);
  return sv.size();
}
#endif

// --set NAME=VALUE: the LidarMeshParams fields a tuning run may change.
void set_param(svkit::LidarMeshParams& p, const std::string& assignment) {
  const auto eq = assignment.find('=');
  if (eq == std::string::npos) throw std::invalid_argument("--set expects NAME=VALUE, got " + assignment);
  const std::string name = assignment.substr(0, eq);
  const double v = std::stod(assignment.substr(eq + 1));
  const std::map<std::string, std::function<void(double)>> fields = {
      {"reliable_factor", [&](double x) { p.adjacency.reliable_factor = x; }},
      {"max_edge", [&](double x) { p.surface.max_edge = x; }},
      {"max_normal_deviation_deg", [&](double x) { p.surface.max_normal_deviation_deg = x; }},
      {"plane_tolerance", [&](double x) { p.surface.plane_tolerance = x; }},
      {"plane_slope_deg", [&](double x) { p.surface.plane_slope_deg = x; }},
      {"scan_line_gap_deg", [&](double x) { p.surface.scan_line_gap_deg = x; }},
      {"max_aspect_ratio", [&](double x) { p.surface.max_aspect_ratio = x; }},
      {"flip_aspect_ratio", [&](double x) { p.surface.flip_aspect_ratio = x; }},
      {"max_gap_slope_deg", [&](double x) { p.adjacency.max_gap_slope_deg = x; }},
      {"min_fraction", [&](double x) { p.seeds.min_fraction = x; }},
      {"seed_size", [&](double x) { p.seeds.seed_size = x; }},
  };
  const auto it = fields.find(name);
  if (it == fields.end()) throw std::invalid_argument("--set: unknown parameter " + name);
  it->second(v);
}

struct Frame {
  std::string name, group;
  fs::path path;
};

struct Row {
  Frame frame;
  Figures svkit, gp3;
  double vccs_ms = 0;
};

void print_row(const Row& r, bool peers) {
  const Figures& s = r.svkit;
  std::printf("| %s | %s | %.3f | %.3f / %.3f / %.3f | %zu | %zu | %zu | %.2f | %.3f | %.2f | %.2f | %.1f |", r.frame.name.c_str(),
              r.frame.group.c_str(), s.coverage, s.band[0], s.band[1], s.band[2], s.faces, s.nonmanifold_edges,
              s.degenerate_faces, s.longest_edge, s.aspect_share, s.vertex_p95, s.faces_per_vertex, s.ms);
  if (peers) {
    const Figures& g = r.gp3;
    std::printf(" %.3f | %.3f / %.3f / %.3f | %zu | %zu | %.3f | %.2f | %.1f | %.1f | %.2f | %.1f |", g.coverage,
                g.band[0], g.band[1], g.band[2], g.faces, g.nonmanifold_edges, g.aspect_share, g.vertex_p95, g.ms,
                r.vccs_ms, r.vccs_ms > 0 ? s.ms / r.vccs_ms : 0.0, s.ms > 0 ? g.ms / s.ms : 0.0);
  }
  std::printf("\n");
}

}  // namespace

int main(int argc, char** argv) {
  try {
    int reps = 5;
    fs::path shared = fs::path(SVKIT_DATA_DIR) / ".." / ".." / "shared" / "data";
    svkit::LidarMeshParams params;
    std::vector<Frame> frames;
    for (int i = 1; i < argc; ++i) {
      const std::string a = argv[i];
      if (a == "--reps" && i + 1 < argc) {
        reps = std::max(1, std::atoi(argv[++i]));
      } else if (a == "--shared" && i + 1 < argc) {
        shared = argv[++i];
      } else if (a == "--set" && i + 1 < argc) {
        set_param(params, argv[++i]);
      } else {
        frames.push_back({fs::path(a).stem().string(), "given", a});
      }
    }
    params.validate();
    if (frames.empty()) {
      const fs::path seq = shared / "nuscenes_seq" / "clouds";
      for (int k = 0; k < 20; ++k)
        frames.push_back({"nuscenes " + std::to_string(k), k % 2 ? "odd" : "even", seq / (std::to_string(k) + ".pcd")});
      for (const char* f : {"251370668", "251371071"})
        frames.push_back({f, "shipped", fs::path(SVKIT_DATA_DIR) / "lidar" / (std::string(f) + ".pcd")});
    }
#ifdef SVKIT_WITH_PCL_PEER
    const bool peers = true;
#else
    const bool peers = false;
#endif
    const svkit::ThreadLimit one_thread(1);
    std::printf("| frame | group | svkit cov 2.5-15 m | bands 2.5-5 / 5-10 / 10-15 | faces | non-manifold edges | "
                "degenerate | longest edge [m] | aspect > 10 | vertex p95 [m] | F/V | ms |");
    if (peers)
      std::printf(" GP3 cov | GP3 bands | GP3 faces | GP3 non-manifold | GP3 aspect > 10 | GP3 vertex p95 | GP3 ms | "
                  "VCCS ms | svkit / VCCS | GP3 / svkit |");
    std::printf("\n");
    std::vector<Row> rows;
    for (const Frame& fr : frames) {
      const svkit::PointCloud cloud = svkit::read_point_cloud(fr.path);
      Row row{fr, {}, {}, 0};
      std::vector<double> t_svkit, t_gp3, t_vccs;
      svkit::TriangleMesh mesh, gp3_mesh;
#ifdef SVKIT_WITH_PCL_PEER
      const auto pcl_cloud = to_pcl(cloud);
#endif
      for (int r = 0; r < reps; ++r) {
        auto t0 = Clock::now();
        svkit::LidarMeshResult res = svkit::reconstruct_lidar_frame(cloud, params);
        t_svkit.push_back(ms_since(t0));
        if (r == 0) {
          const auto& t = res.triangulation;
          if (std::getenv("MESH_FRAMES_VERBOSE"))
            std::fprintf(stderr, "%s: delaunay %zu flips %zu not_adjacent %zu long %zu degenerate %zu normal %zu aspect %zu plane_edges %zu\n",
                         fr.name.c_str(), t.delaunay_faces, t.flips, t.rejected_not_adjacent, t.rejected_long_edge,
                         t.rejected_degenerate, t.rejected_normal, t.rejected_aspect, t.plane_edges);
          if (const char* dir = std::getenv("MESH_FRAMES_WRITE"))
            svkit::write_mesh(fs::path(dir) / (fs::path(fr.path).stem().string() + ".ply"), res.mesh);
          mesh = std::move(res.mesh);
        }
#ifdef SVKIT_WITH_PCL_PEER
        t0 = Clock::now();
        svkit::TriangleMesh g = pcl_gp3(pcl_cloud);
        t_gp3.push_back(ms_since(t0));
        if (r == 0) gp3_mesh = std::move(g);
        t0 = Clock::now();
        const std::size_t n = pcl_vccs(pcl_cloud);
        t_vccs.push_back(ms_since(t0));
        (void)n;
#endif
      }
      if (std::getenv("MESH_FRAMES_UNCOVERED")) {  // debugging aid: points 2.5-15 m not covered
        const std::vector<double> d = svkit::distances_to_mesh(mesh, cloud.positions);
        for (std::size_t i = 0; i < d.size(); ++i) {
          const double r = cloud.positions[i].norm();
          if (r >= 2.5 && r <= 15.0 && d[i] > 0.2)
            std::fprintf(stderr, "U %.3f %.3f %.3f %.3f\n", cloud.positions[i].x(), cloud.positions[i].y(),
                         cloud.positions[i].z(), d[i]);
        }
      }
      row.svkit = figures_of(mesh, cloud);
      row.svkit.ms = median(t_svkit);
      if (peers) {
        row.gp3 = figures_of(gp3_mesh, cloud);
        row.gp3.ms = median(t_gp3);
        row.vccs_ms = median(t_vccs);
      }
      print_row(row, peers);
      std::fflush(stdout);
      rows.push_back(std::move(row));
    }
    // Per group: how many frames meet each target, and the worst figures.
    std::printf("\n| group | frames | svkit cov >= GP3 | 10-15 m >= 0.93 | min cov svkit / GP3 | min 10-15 m svkit / GP3 | "
                "max aspect > 10 | max non-manifold | max svkit / VCCS | min GP3 / svkit |\n");
    for (const char* g : {"even", "odd", "shipped", "given"}) {
      std::size_t n = 0, ahead = 0, band_ok = 0, nm = 0;
      double min_cov = 1, min_cov_g = 1, min_band = 1, min_band_g = 1, max_aspect = 0, max_ratio = 0, min_speedup = 1e9;
      for (const Row& r : rows) {
        if (r.frame.group != g) continue;
        ++n;
        ahead += r.svkit.coverage >= r.gp3.coverage;
        band_ok += r.svkit.band[2] >= 0.93;
        min_cov = std::min(min_cov, r.svkit.coverage);
        min_cov_g = std::min(min_cov_g, r.gp3.coverage);
        min_band = std::min(min_band, r.svkit.band[2]);
        min_band_g = std::min(min_band_g, r.gp3.band[2]);
        max_aspect = std::max(max_aspect, r.svkit.aspect_share);
        nm = std::max(nm, r.svkit.nonmanifold_edges);
        if (r.vccs_ms > 0) max_ratio = std::max(max_ratio, r.svkit.ms / r.vccs_ms);
        if (r.svkit.ms > 0 && r.gp3.ms > 0) min_speedup = std::min(min_speedup, r.gp3.ms / r.svkit.ms);
      }
      if (n == 0) continue;
      std::printf("| %s | %zu | %zu | %zu | %.3f / %.3f | %.3f / %.3f | %.3f | %zu | %.2f | %.1f |\n", g, n, ahead,
                  band_ok, min_cov, min_cov_g, min_band, min_band_g, max_aspect, nm, max_ratio,
                  min_speedup > 1e8 ? 0.0 : min_speedup);
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "mesh_frames: %s\n", e.what());
    return 1;
  }
  return 0;
}
