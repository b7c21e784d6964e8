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

#include <pcl/ModelCoefficients.h>
#include <pcl/PointIndices.h>
#include <pcl/filters/extract_indices.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>
#include <pcl/sample_consensus/method_types.h>
#include <pcl/sample_consensus/model_types.h>
#include <pcl/segmentation/lccp_segmentation.h>
#include <pcl/segmentation/sac_segmentation.h>
#include <pcl/segmentation/supervoxel_clustering.h>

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
  s.cloud = pcl::make_shared<pcl::PointCloud<pcl::PointXYZ>>();
  s.cloud->reserve(s.svk.size());
  for (const auto& p : s.svk.positions)  // float32 in the file: exact
    s.cloud->push_back(pcl::PointXYZ(static_cast<float>(p.x()), static_cast<float>(p.y()), static_cast<float>(p.z())));
  return cache.emplace(id, std::move(s)).first->second;
}

// PCL's pipeline; labels per point of `cloud` (0 = plane / none).
std::vector<std::int32_t> pcl_segment_cloud(const pcl::PointCloud<pcl::PointXYZ>::Ptr& cloud, std::size_t& segments) {
  const float voxel = 0.0075f, seed = 0.03f;
  pcl::SACSegmentation<pcl::PointXYZ> sac;
  sac.setOptimizeCoefficients(true);
  sac.setModelType(pcl::SACMODEL_PLANE);
  sac.setMethodType(pcl::SAC_RANSAC);
  sac.setDistanceThreshold(voxel);
  sac.setMaxIterations(1000);
  sac.setInputCloud(cloud);
  pcl::PointIndices::Ptr plane = pcl::make_shared<pcl::PointIndices>();
  pcl::ModelCoefficients coefficients;
  sac.segment(*plane, coefficients);

  // Remaining points, and their index in `cloud`.
  std::vector<char> is_plane(cloud->size(), 0);
  for (const int i : plane->indices) is_plane[static_cast<std::size_t>(i)] = 1;
  auto rest = pcl::make_shared<pcl::PointCloud<pcl::PointXYZ>>();
  pcl::ExtractIndices<pcl::PointXYZ> extract;
  extract.setInputCloud(cloud);
  extract.setIndices(plane);
  extract.setNegative(true);
  extract.filter(*rest);
  std::vector<std::uint32_t> rest_index;
  rest_index.reserve(rest->size());
  for (std::size_t i = 0; i < cloud->size(); ++i)
    if (!is_plane[i]) rest_index.push_back(static_cast<std::uint32_t>(i));

  pcl::SupervoxelClustering<pcl::PointXYZ> vccs(voxel, seed);
  vccs.setUseSingleCameraTransform(false);
  vccs.setInputCloud(rest);
  vccs.setColorImportance(0.0f);
  vccs.setSpatialImportance(1.0f);
  vccs.setNormalImportance(4.0f);
  std::map<std::uint32_t, pcl::Supervoxel<pcl::PointXYZ>::Ptr> clusters;
  vccs.extract(clusters);
  std::multimap<std::uint32_t, std::uint32_t> adjacency;
  vccs.getSupervoxelAdjacency(adjacency);

  pcl::LCCPSegmentation<pcl::PointXYZ> lccp;
  lccp.setConcavityToleranceThreshold(10.0f);
  lccp.setSanityCheck(true);
  lccp.setSmoothnessCheck(true, voxel, seed, 0.1f);
  lccp.setKFactor(0);
  lccp.setMinSegmentSize(0);
  lccp.setInputSupervoxels(clusters, adjacency);
  lccp.segment();
  pcl::PointCloud<pcl::PointXYZL>::Ptr labelled = vccs.getLabeledCloud();
  lccp.relabelCloud(*labelled);

  std::vector<std::int32_t> labels(cloud->size(), 0);
  std::map<std::uint32_t, int> seen;
  for (std::size_t i = 0; i < labelled->size() && i < rest_index.size(); ++i) {
    const std::uint32_t l = labelled->points[i].label;
    labels[rest_index[i]] = static_cast<std::int32_t>(l);
    if (l) seen[l] = 1;
  }
  segments = seen.size();
  return labels;
}

void pcl_segment(benchmark::State& state) {
  const PclScene& s = pcl_scene(static_cast<int>(state.range(0)));
  std::vector<std::int32_t> labels;
  std::size_t segments = 0;
  for (auto _ : state) {
    labels = pcl_segment_cloud(s.cloud, segments);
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
