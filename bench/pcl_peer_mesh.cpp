// PCL 1.13 peers of bench_mesh.cpp, linked into the same binary
// (bench_pcl_mesh) so that svkit and PCL run in one process. The frame is
// read with svkit's reader and converted once (not timed).
//   pcl_vccs: pcl::SupervoxelClustering<PointXYZ>, voxel 0.2 m, seed 1.0 m,
//             default weights (colour 0.1, spatial 0.4, normal 1.0), default
//             camera transform (off for an unorganised cloud); extract() only.
//   pcl_gp3:  pcl::VoxelGrid (leaf 0.2 m) -> pcl::NormalEstimation (kd-tree,
//             k = 16, viewpoint at the sensor) -> pcl::GreedyProjectionTriangulation
//             (search radius 2.0 m = svkit's max_edge, mu 2.5, 100 nearest
//             neighbours, max surface angle 45 deg, angles 10-120 deg), all timed.
//             pcl_gp3/1 is single-threaded throughout; pcl_gp3/N computes the
//             normals with pcl::NormalEstimationOMP on N threads (the voxel
//             grid and GP3 have no parallel version in PCL 1.13), so svkit
//             and PCL can be compared on the same number of cores.
#include <benchmark/benchmark.h>

#include <cmath>
#include <map>

#include <pcl/common/io.h>
#include <pcl/features/normal_3d.h>
#include <pcl/features/normal_3d_omp.h>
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

// k = 16 nearest voxel centres, viewpoint at the sensor.
template <class Estimator>
void estimate(Estimator& ne, const pcl::PointCloud<pcl::PointXYZ>::Ptr& cloud, pcl::PointCloud<pcl::Normal>& out) {
  ne.setInputCloud(cloud);
  ne.setSearchMethod(pcl::make_shared<pcl::search::KdTree<pcl::PointXYZ>>());
  ne.setKSearch(16);
  ne.setViewPoint(0.0f, 0.0f, 0.0f);
  ne.compute(out);
}

void pcl_gp3(benchmark::State& state) {
  const auto cloud = pcl_frame();
  const auto threads = static_cast<int>(state.range(0));
  std::size_t faces = 0, voxels = 0;
  for (auto _ : state) {
    auto filtered = pcl::make_shared<pcl::PointCloud<pcl::PointXYZ>>();
    pcl::VoxelGrid<pcl::PointXYZ> grid;
    grid.setInputCloud(cloud);
    grid.setLeafSize(0.2f, 0.2f, 0.2f);
    grid.filter(*filtered);
    voxels = filtered->size();

    pcl::PointCloud<pcl::Normal> normals;
    if (threads == 1) {
      pcl::NormalEstimation<pcl::PointXYZ, pcl::Normal> ne;
      estimate(ne, filtered, normals);
    } else {
      pcl::NormalEstimationOMP<pcl::PointXYZ, pcl::Normal> ne(static_cast<unsigned>(threads));
      estimate(ne, filtered, normals);
    }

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
  state.counters["threads"] = threads;
  state.counters["voxels"] = static_cast<double>(voxels);
  state.counters["faces"] = static_cast<double>(faces);
}

}  // namespace

BENCHMARK(pcl_vccs)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(pcl_gp3)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();
