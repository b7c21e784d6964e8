// `svkit segment` (segment_instances) on the mOSD scenes of data/tabletop,
// with the mOSD evaluation's sizes (--voxel 0.0075 --seed 0.03, every other
// parameter at its default). Arg(0) = scene (16, 34, 57), Arg(1) = threads. The scene is
// read once outside the timed loop; the counters give the accuracy of the
// timed result (score_segmentation, ground-truth labels >= 10 are instances).
#include <benchmark/benchmark.h>

#include <map>
#include <string>

#include "svkit/eval.h"
#include "svkit/io.h"
#include "svkit/parallel.h"
#include "svkit/segment.h"

namespace {

const svkit::PointCloud& scene(int id) {
  static std::map<int, svkit::PointCloud> cache;
  auto it = cache.find(id);
  if (it == cache.end())
    it = cache.emplace(id, svkit::read_point_cloud(std::string(SVKIT_DATA_DIR) + "/tabletop/test" + std::to_string(id) + ".pcd"))
             .first;
  return it->second;
}

void run(benchmark::State& state, bool bridge) {
  const svkit::PointCloud& cloud = scene(static_cast<int>(state.range(0)));
  const svkit::ThreadLimit threads(static_cast<int>(state.range(1)));
  svkit::SegmentParams p;
  p.voxel_size = 0.0075;
  p.seed_size = 0.03;
  p.bridge.enabled = bridge;
  svkit::SegmentResult r;
  for (auto _ : state) {
    r = svkit::segment_instances(cloud, p);
    benchmark::DoNotOptimize(r.labels.data());
  }
  svkit::SegmentationScoreParams sp;
  sp.background_below = 10;
  const svkit::SegmentationScore s = svkit::score_segmentation(cloud.labels, r.labels, sp);
  state.counters["points"] = static_cast<double>(cloud.size());
  state.counters["threads"] = static_cast<double>(state.range(1));
  state.counters["instances"] = static_cast<double>(r.instances);
  state.counters["precision"] = s.mean_precision;
  state.counters["recognition"] = s.recognition_rate_with_recall;
}

void svkit_segment(benchmark::State& state) { run(state, true); }
// The same without the occlusion bridge (SegmentParams::bridge, not in S2):
// what the bridge costs, measured in the same run.
void svkit_segment_no_bridge(benchmark::State& state) { run(state, false); }

}  // namespace

BENCHMARK(svkit_segment)
    ->ArgsProduct({{16, 34, 57}, {1, 2}})
    ->ArgNames({"scene", "threads"})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();
BENCHMARK(svkit_segment_no_bridge)
    ->ArgsProduct({{16, 34, 57}, {1}})
    ->ArgNames({"scene", "threads"})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();
