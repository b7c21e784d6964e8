// PCL 1.13 peer of bench_segment.cpp, linked into the same binary
// (bench_pcl_segment): RANSAC plane (SACSegmentation, SACMODEL_PLANE, distance
// 0.0075 m = svkit's default of one voxel, 1000 iterations, refit) ->
// ExtractIndices (plane removed) -> SupervoxelClustering (voxel 0.0075 m,
// seed 0.03 m, colour 0, spatial 1, normal 4, no single-camera transform:
// the parameters of PCL's LCCP example) -> LCCPSegmentation (concavity
// tolerance 10 deg, sanity criterion, smoothness check 0.1, no k-factor, no
// minimum segment size) -> relabelled cloud. All of it timed; the finite
// points are converted once, outside the loop. Single-threaded (PCL's
// stages are). The labels are scored like svkit's (counters).
#include <benchmark/benchmark.h>

#include <cmath>
#include <map>
#include <string>
#include <vector>

#include "pcl_lccp.h"

#include "svkit/eval.h"
#include "svkit/io.h"

namespace {

struct PclScene {
  svkit::PointCloud svk;
  pcl::PointCloud<pcl::PointXYZ>::Ptr cloud;
};

const PclScene& pcl_scene(int id) {
  static std::map<int, PclScene> cache;
  auto it = cache.find(id);
  if (it != cache.end()) return it->second;
  PclScene s;
  s.svk = svkit::read_point_cloud(std::string(SVKIT_DATA_DIR) + "/tabletop/test" + std::to_string(id) + ".pcd");
  s.cloud = svkit_bench::to_pcl_xyz(s.svk);
  return cache.emplace(id, std::move(s)).first->second;
}

void pcl_segment(benchmark::State& state) {
  const PclScene& s = pcl_scene(static_cast<int>(state.range(0)));
  std::vector<std::int32_t> labels;
  std::size_t segments = 0;
  for (auto _ : state) {
    labels = svkit_bench::pcl_segment_cloud(s.cloud, segments);
    benchmark::DoNotOptimize(labels.data());
  }
  svkit::SegmentationScoreParams sp;
  sp.background_below = 10;
  const svkit::SegmentationScore score = svkit::score_segmentation(s.svk.labels, labels, sp);
  state.counters["points"] = static_cast<double>(s.cloud->size());
  state.counters["threads"] = 1;
  state.counters["instances"] = static_cast<double>(segments);
  state.counters["precision"] = score.mean_precision;
  state.counters["recognition"] = score.recognition_rate_with_recall;
}

}  // namespace

BENCHMARK(pcl_segment)->Arg(16)->Arg(34)->Arg(57)->ArgName("scene")->Unit(benchmark::kMillisecond)->UseRealTime();
