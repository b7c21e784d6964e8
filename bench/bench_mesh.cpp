// `svkit mesh` (svkit::reconstruct_lidar_frame, voxels -> mesh, S1) on
//   svkit_mesh_real:     data/lidar/251370668.pcd (69,088 points)
//   svkit_mesh_real_b:   data/lidar/251371071.pcd, the other frame of merged10
//                        (the linear-growth baseline is 5 x real + 5 x real_b)
//   svkit_mesh_synth:    a synthetic HDL-32E frame (synth_lidar_frame, scene seed 1)
//   svkit_mesh_merged10: ten frames merged for the linear-growth check: the two
//                        real frames, each under five rigid motions (rotation
//                        about z + translation far enough apart that the copies
//                        never share a voxel), concatenated (~10x the points)
//   *_cold:              the same with the cores' private caches emptied before
//                        each run (a 32 MB buffer written, not timed): the
//                        input and the pipeline's arrays then come from L3 /
//                        memory, as a new frame from a sensor does. The warm
//                        cases rerun one frame whose whole working set (about
//                        1 MB) can stay in a core's L2, which the ten merged
//                        frames (about 50 MB) cannot.
//   svkit_mesh_growth_triples: real (a), real_b (b) and merged10 timed back to
//                        back in each iteration; counters merged10 / a and
//                        merged10 / (5 a + 5 b), medians over the iterations
// Arg = threads (svkit::ThreadLimit). Loading and merging are not timed. The
// counters give the points, the mesh figures and the mean timing_ms per stage.
// Linked alone (bench_mesh) and, with -DSVKIT_BENCH_PCL=ON, with the PCL peers
// of pcl_peer_mesh.cpp in one binary (bench_pcl_mesh).
#include <benchmark/benchmark.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <numbers>
#include <vector>

#include <Eigen/Geometry>

#include "svkit/io.h"
#include "svkit/lidar_mesh.h"
#include "svkit/parallel.h"
#include "svkit/synth.h"

namespace {

const svkit::PointCloud& real_frame() {
  static const svkit::PointCloud c = svkit::read_point_cloud(SVKIT_DATA_DIR "/lidar/251370668.pcd");
  return c;
}

const svkit::PointCloud& real_frame_b() {
  static const svkit::PointCloud c = svkit::read_point_cloud(SVKIT_DATA_DIR "/lidar/251371071.pcd");
  return c;
}

const svkit::PointCloud& synth_frame() {
  static const svkit::PointCloud c = [] {
    svkit::SynthSceneParams sp;
    sp.seed = 1;
    svkit::SynthLidarParams lp;
    lp.seed = 1;
    return svkit::synth_lidar_frame(sp, lp).cloud;
  }();
  return c;
}

const svkit::PointCloud& merged10() {
  static const svkit::PointCloud c = [] {
    const svkit::PointCloud a = svkit::read_point_cloud(SVKIT_DATA_DIR "/lidar/251370668.pcd");
    const svkit::PointCloud b = svkit::read_point_cloud(SVKIT_DATA_DIR "/lidar/251371071.pcd");
    svkit::PointCloud out;
    out.positions.reserve(5 * (a.size() + b.size()));
    for (int k = 0; k < 5; ++k)
      for (const svkit::PointCloud* f : {&a, &b}) {
        const int copy = 2 * k + (f == &b ? 1 : 0);
        const Eigen::Matrix3d rot =
            Eigen::AngleAxisd(0.6 * copy, Eigen::Vector3d::UnitZ()).toRotationMatrix();
        // 400 m apart along x: the frames (< 200 m across) never overlap.
        const Eigen::Vector3d shift(400.0 * copy, 0.0, 0.0);
        for (const auto& p : f->positions) {
          if (!p.allFinite() || p.squaredNorm() < 0.01) continue;  // no-returns stay out
          out.positions.push_back(rot * p + shift);
        }
      }
    return out;
  }();
  return c;
}

// Writes a 32 MB buffer (several times a core's L2), one byte per cache line,
// so that the data of the previous run leaves the private caches.
void evict_private_caches() {
  static std::vector<unsigned char> buffer(32u << 20);
  static unsigned char round = 0;
  ++round;
  for (std::size_t i = 0; i < buffer.size(); i += 64) buffer[i] = round;
  benchmark::DoNotOptimize(buffer.data());
  benchmark::ClobberMemory();
}

void run_mesh(benchmark::State& state, const svkit::PointCloud& cloud, bool cold = false) {
  const int threads = static_cast<int>(state.range(0));
  const svkit::ThreadLimit limit(threads);
  svkit::LidarMeshTiming sum;
  std::size_t faces = 0, supervoxels = 0, voxels = 0;
  double runs = 0;
  for (auto _ : state) {
    if (cold) {
      state.PauseTiming();
      evict_private_caches();
      state.ResumeTiming();
    }
    const svkit::LidarMeshResult r = svkit::reconstruct_lidar_frame(cloud);
    benchmark::DoNotOptimize(r.mesh.faces.data());
    faces = r.topology.faces;
    supervoxels = r.supervoxels.size();
    voxels = r.voxels;
    const auto& t = r.timing_ms;
    sum.voxel += t.voxel;
    sum.normals += t.normals;
    sum.seeds += t.seeds;
    sum.clustering += t.clustering;
    sum.adjacency += t.adjacency;
    sum.triangulation += t.triangulation;
    sum.sharp += t.sharp;
    sum.total += t.total;
    runs += 1;
  }
  state.counters["points"] = static_cast<double>(cloud.size());
  state.counters["threads"] = threads;
  state.counters["voxels"] = static_cast<double>(voxels);
  state.counters["supervoxels"] = static_cast<double>(supervoxels);
  state.counters["faces"] = static_cast<double>(faces);
  if (runs > 0) {
    state.counters["ms_voxel"] = sum.voxel / runs;
    state.counters["ms_normals"] = sum.normals / runs;
    state.counters["ms_seeds"] = sum.seeds / runs;
    state.counters["ms_cluster"] = sum.clustering / runs;
    state.counters["ms_adjacency"] = sum.adjacency / runs;
    state.counters["ms_triang"] = sum.triangulation / runs;
    state.counters["ms_sharp"] = sum.sharp / runs;
  }
}

double median_of(std::vector<double> v) {
  if (v.empty()) return 0.0;
  const auto mid = v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2);
  std::nth_element(v.begin(), mid, v.end());
  if (v.size() % 2 == 1) return *mid;
  return 0.5 * (*mid + *std::max_element(v.begin(), mid));
}

// The linear-growth ratio measured in triples: each iteration times frame a,
// frame b and the ten merged frames back to back (the order reversed every
// other iteration), so the three see nearly the same host speed, which
// can drift over seconds on a shared machine; separate cases see it at
// different times. The counters are the medians over the iterations of
// merged10 / a and of merged10 / (5 a + 5 b), and of the three times.
void svkit_mesh_growth_triples(benchmark::State& state) {
  const svkit::ThreadLimit limit(static_cast<int>(state.range(0)));
  const svkit::PointCloud* const clouds[3] = {&real_frame(), &real_frame_b(), &merged10()};
  std::vector<double> times[3], over_a, over_ab;
  bool reverse = false;
  for (auto _ : state) {
    double t[3] = {};
    for (int j = 0; j < 3; ++j) {
      const int c = reverse ? 2 - j : j;
      const auto start = std::chrono::steady_clock::now();
      {
        const svkit::LidarMeshResult r = svkit::reconstruct_lidar_frame(*clouds[c]);
        benchmark::DoNotOptimize(r.mesh.faces.data());
      }
      t[c] = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
    }
    reverse = !reverse;
    for (int c = 0; c < 3; ++c) times[c].push_back(t[c]);
    over_a.push_back(t[2] / t[0]);
    over_ab.push_back(t[2] / (5.0 * t[0] + 5.0 * t[1]));
  }
  state.counters["threads"] = static_cast<double>(state.range(0));
  state.counters["triples"] = static_cast<double>(over_a.size());
  state.counters["ms_a"] = median_of(times[0]);
  state.counters["ms_b"] = median_of(times[1]);
  state.counters["ms_merged10"] = median_of(times[2]);
  state.counters["merged10_over_a"] = median_of(over_a);
  state.counters["merged10_over_5a5b"] = median_of(over_ab);
}

void svkit_mesh_real(benchmark::State& state) { run_mesh(state, real_frame()); }
void svkit_mesh_real_b(benchmark::State& state) { run_mesh(state, real_frame_b()); }
void svkit_mesh_synth(benchmark::State& state) { run_mesh(state, synth_frame()); }
void svkit_mesh_merged10(benchmark::State& state) { run_mesh(state, merged10()); }
void svkit_mesh_real_cold(benchmark::State& state) { run_mesh(state, real_frame(), true); }
void svkit_mesh_real_b_cold(benchmark::State& state) { run_mesh(state, real_frame_b(), true); }
void svkit_mesh_merged10_cold(benchmark::State& state) { run_mesh(state, merged10(), true); }

}  // namespace

BENCHMARK(svkit_mesh_real)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(svkit_mesh_real_b)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(svkit_mesh_synth)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(svkit_mesh_merged10)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(svkit_mesh_real_cold)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(svkit_mesh_real_b_cold)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(svkit_mesh_merged10_cold)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();
// A triple takes 0.2-0.45 s: 6 s gives 15-50 triples per repetition.
BENCHMARK(svkit_mesh_growth_triples)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime()->MinTime(6.0);
