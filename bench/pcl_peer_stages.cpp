// PCL 1.13 peers of bench_stages.cpp, linked into the same binary
// (bench_pcl_peer) so that svkit and PCL run in one process, interleaved.
// The frame is read with svkit's reader and converted once (not timed).
//   pcl_voxel_grid:        pcl::VoxelGrid<PointXYZ>, leaf 0.2 m
//   pcl_normals:           pcl::NormalEstimation, search::KdTree (FLANN), k = 16 (single-threaded)
//   pcl_normals_omp:       pcl::NormalEstimationOMP, same, Arg = OpenMP threads
// Both normal estimators build their kd-tree inside compute(), as
// svkit::estimate_normals(points) builds its index.
#include <benchmark/benchmark.h>

#include <pcl/features/normal_3d.h>
#include <pcl/features/normal_3d_omp.h>
#include <pcl/filters/voxel_grid.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>
#include <pcl/search/kdtree.h>

#include "pcl_frame.h"
#include "svkit/io.h"
#include "svkit/parallel.h"

namespace {

using svkit::bench::pcl_frame;

void pcl_voxel_grid(benchmark::State& state) {
  const auto cloud = pcl_frame();
  std::size_t voxels = 0;
  for (auto _ : state) {
    pcl::VoxelGrid<pcl::PointXYZ> grid;
    grid.setInputCloud(cloud);
    grid.setLeafSize(0.2f, 0.2f, 0.2f);
    pcl::PointCloud<pcl::PointXYZ> out;
    grid.filter(out);
    voxels = out.size();
    benchmark::DoNotOptimize(out.data());
  }
  state.counters["points"] = static_cast<double>(cloud->size());
  state.counters["threads"] = 1;
  state.counters["voxels"] = static_cast<double>(voxels);
}

template <class Estimator>
void run_normals(benchmark::State& state, Estimator& ne, double threads) {
  const auto cloud = pcl_frame();
  for (auto _ : state) {
    ne.setInputCloud(cloud);
    ne.setSearchMethod(pcl::make_shared<pcl::search::KdTree<pcl::PointXYZ>>());
    ne.setKSearch(16);
    ne.setViewPoint(0.0f, 0.0f, 0.0f);
    pcl::PointCloud<pcl::Normal> out;
    ne.compute(out);
    benchmark::DoNotOptimize(out.data());
  }
  state.counters["points"] = static_cast<double>(cloud->size());
  state.counters["threads"] = threads;
}

void pcl_normals(benchmark::State& state) {
  pcl::NormalEstimation<pcl::PointXYZ, pcl::Normal> ne;
  run_normals(state, ne, 1);
}

void pcl_normals_omp(benchmark::State& state) {
  const auto threads = static_cast<unsigned>(state.range(0) == 0 ? svkit::hardware_threads() : state.range(0));
  pcl::NormalEstimationOMP<pcl::PointXYZ, pcl::Normal> ne(threads);
  run_normals(state, ne, threads);
}

}  // namespace

BENCHMARK(pcl_voxel_grid)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(pcl_normals)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(pcl_normals_omp)->ArgName("threads")->Arg(1)->Arg(0)->Unit(benchmark::kMillisecond)->UseRealTime();
