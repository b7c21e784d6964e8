// PCL 1.13 peers of bench_mesh.cpp, linked into the same binary
// (bench_pcl_mesh) so that svkit and PCL run in one process. The frame is
// read with svkit's reader and converted once (not timed). Single-threaded.
//   pcl_vccs: pcl::SupervoxelClustering<PointXYZ>, voxel 0.2 m, seed 1.0 m,
//             default weights (colour 0.1, spatial 0.4, normal 1.0), default
//             camera transform (off for an unorganised cloud); extract() only.
//   pcl_gp3:  pcl::VoxelGrid (leaf 0.2 m) -> pcl::NormalEstimation (kd-tree,
//             k = 16, viewpoint at the sensor) -> pcl::GreedyProjectionTriangulation
//             (search radius 2.0 m = svkit's max_edge, mu 2.5, 100 nearest
//             neighbours, max surface angle 45 deg, angles 10-120 deg), all timed.
#include <benchmark/benchmark.h>

#include <cmath>
#include <map>

#include <pcl/common/io.h>
#include <pcl/features/normal_3d.h>
#include <pcl/filters/voxel_grid.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>
#include <pcl/PolygonMesh.h>
#include <pcl/search/kdtree.h>
#include <pcl/segmentation/supervoxel_clustering.h>
#include <pcl/surface/gp3.h>

#include "pcl_frame.h"
#include "svkit/io.h"

namespace {

using svkit::bench::pcl_frame;

void pcl_vccs(benchmark::State& state) {
  const auto cloud = pcl_frame();
  std::size_t clusters = 0;
  for (auto _ : state) {
    pcl::SupervoxelClustering<pcl::PointXYZ> vccs(0.2f, 1.0f);
    vccs.setInputCloud(cloud);
    std::map<std::uint32_t, pcl::Supervoxel<pcl::PointXYZ>::Ptr> sv;
    vccs.extract(sv);
    clusters = sv.size();
    benchmark::DoNotOptimize(clusters);
  }
  state.counters["points"] = static_cast<double>(cloud->size());
  state.counters["threads"] = 1;
  state.counters["supervoxels"] = static_cast<double>(clusters);
}

void pcl_gp3(benchmark::State& state) {
  const auto cloud = pcl_frame();
  std::size_t faces = 0, voxels = 0;
  for (auto _ : state) {
    auto filtered = pcl::make_shared<pcl::PointCloud<pcl::PointXYZ>>();
    pcl::VoxelGrid<pcl::PointXYZ> grid;
    grid.setInputCloud(cloud);
    grid.setLeafSize(0.2f, 0.2f, 0.2f);
    grid.filter(*filtered);
    voxels = filtered->size();

    pcl::NormalEstimation<pcl::PointXYZ, pcl::Normal> ne;
    ne.setInputCloud(filtered);
    ne.setSearchMethod(pcl::make_shared<pcl::search::KdTree<pcl::PointXYZ>>());
    ne.setKSearch(16);
    ne.setViewPoint(0.0f, 0.0f, 0.0f);
    pcl::PointCloud<pcl::Normal> normals;
    ne.compute(normals);

    auto with_normals = pcl::make_shared<pcl::PointCloud<pcl::PointNormal>>();
    pcl::concatenateFields(*filtered, normals, *with_normals);
    // NaN normals (too few neighbours) would stall GP3's kd-tree.
    pcl::PointCloud<pcl::PointNormal>::Ptr finite = pcl::make_shared<pcl::PointCloud<pcl::PointNormal>>();
    finite->reserve(with_normals->size());
    for (const auto& p : with_normals->points)
      if (std::isfinite(p.normal_x) && std::isfinite(p.normal_y) && std::isfinite(p.normal_z)) finite->push_back(p);

    pcl::GreedyProjectionTriangulation<pcl::PointNormal> gp3;
    gp3.setSearchRadius(2.0);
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
    faces = mesh.polygons.size();
    benchmark::DoNotOptimize(mesh.polygons.data());
  }
  state.counters["points"] = static_cast<double>(cloud->size());
  state.counters["threads"] = 1;
  state.counters["voxels"] = static_cast<double>(voxels);
  state.counters["faces"] = static_cast<double>(faces);
}

}  // namespace

BENCHMARK(pcl_vccs)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(pcl_gp3)->Unit(benchmark::kMillisecond)->UseRealTime();
