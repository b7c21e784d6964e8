// svkit's preprocessing stages on a real HDL-32E frame (69,088 points):
// voxel_grid at 0.2 m and estimate_normals with k = 16 on the raw points
// (index build included, as PCL's NormalEstimation builds its tree in
// compute()), PCA and jet, with 1 thread and with all hardware threads.
// Run through scripts/bench.sh, which also prints the table.
#include <benchmark/benchmark.h>

#include "svkit/io.h"
#include "svkit/neighbors.h"
#include "svkit/normals.h"
#include "svkit/parallel.h"
#include "svkit/voxel_grid.h"

namespace {

const svkit::PointCloud& frame() {
  static const svkit::PointCloud cloud = svkit::read_point_cloud(SVKIT_DATA_DIR "/lidar/251370668.pcd");
  return cloud;
}

void set_counters(benchmark::State& state, std::size_t threads) {
  state.counters["points"] = static_cast<double>(frame().size());
  state.counters["threads"] = static_cast<double>(threads);
}

std::size_t threads_of(const benchmark::State& state) {
  return state.range(0) == 0 ? static_cast<std::size_t>(svkit::hardware_threads())
                             : static_cast<std::size_t>(state.range(0));
}

void svkit_voxel_grid(benchmark::State& state) {
  const auto& pts = frame().positions;
  svkit::ThreadLimit limit(static_cast<int>(state.range(0)));
  std::size_t voxels = 0;
  for (auto _ : state) {
    const svkit::Voxels v = svkit::voxel_grid(pts, {0.2});
    voxels = v.size();
    benchmark::DoNotOptimize(v.centroids.data());
  }
  set_counters(state, threads_of(state));
  state.counters["voxels"] = static_cast<double>(voxels);
}

void svkit_normals(benchmark::State& state, svkit::NormalMethod method) {
  const auto& pts = frame().positions;
  svkit::ThreadLimit limit(static_cast<int>(state.range(0)));
  svkit::NormalParams p;
  p.k = 16;
  p.method = method;
  for (auto _ : state) {
    auto n = svkit::estimate_normals(pts, p);
    benchmark::DoNotOptimize(n.data());
  }
  set_counters(state, threads_of(state));
}

void svkit_normals_pca(benchmark::State& state) { svkit_normals(state, svkit::NormalMethod::Pca); }
void svkit_normals_jet(benchmark::State& state) { svkit_normals(state, svkit::NormalMethod::Jet); }

// The two parts of the PCA stage: the index build, and the normals over a
// prebuilt index.
void svkit_neighbor_index_build(benchmark::State& state) {
  const auto& pts = frame().positions;
  for (auto _ : state) {
    svkit::NeighborIndex index(pts);
    benchmark::DoNotOptimize(&index);
  }
  set_counters(state, 1);
}

void svkit_normals_pca_prebuilt(benchmark::State& state) {
  const svkit::NeighborIndex index(frame().positions);
  svkit::ThreadLimit limit(static_cast<int>(state.range(0)));
  for (auto _ : state) {
    auto n = svkit::estimate_normals(index, {});
    benchmark::DoNotOptimize(n.data());
  }
  set_counters(state, threads_of(state));
}

}  // namespace

// Arg = threads (0 = all hardware threads).
BENCHMARK(svkit_voxel_grid)->ArgName("threads")->Arg(1)->Arg(0)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(svkit_normals_pca)->ArgName("threads")->Arg(1)->Arg(0)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(svkit_normals_jet)->ArgName("threads")->Arg(1)->Arg(0)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(svkit_neighbor_index_build)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(svkit_normals_pca_prebuilt)->ArgName("threads")->Arg(1)->Arg(0)->Unit(benchmark::kMillisecond)->UseRealTime();
