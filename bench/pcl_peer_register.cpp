// PCL 1.13 peers of bench_register.cpp, linked into the same binary
// (bench_pcl_register) so that svkit and PCL run in one process. The same
// voxel size and radii as svkit's runs: pcl::VoxelGrid ->
// pcl::NormalEstimationOMP (radius, viewpoint as svkit) ->
// pcl::FPFHEstimationOMP (radius) -> pcl::SampleConsensusInitialAlignment
// (3 samples, correspondence randomness 5, min sample distance = FPFH
// radius, max correspondence distance as svkit) ->
// pcl::IterativeClosestPoint (same distance, 50 iterations). OMP threads =
// the benchmark's Arg. Inputs are converted once (not timed).
//   pcl_register_lidar: voxel 0.5855 m (svkit's automatic voxel), normals
//                       3x, FPFH 6x, distance 2x, 500 SAC-IA iterations
//   pcl_localize_pile:  svkit's pile settings: voxel 2 mm, normals 6 mm, FPFH
//                       12 mm, distance 4 mm, 500 iterations, ICP 50; the
//                       template prepared once per pile (timed), each segment
//                       registered to it as in svkit, the pose inverted.
#include <benchmark/benchmark.h>

#include <pcl/features/fpfh_omp.h>
#include <pcl/features/normal_3d_omp.h>
#include <pcl/filters/voxel_grid.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>
#include <pcl/registration/ia_ransac.h>
#include <pcl/registration/icp.h>
#include <pcl/search/kdtree.h>

#include "svkit/io.h"
#include "svkit/registration.h"
#include "svkit/synth_bin.h"

namespace svkit::bench {
// Defined in bench_register.cpp.
const std::pair<PointCloud, PointCloud>& lidar_pair();
const Eigen::Matrix4d& lidar_truth();
const SynthBinScene& pile();
struct PileScore {
  int good_all = 0, good_visible = 0, visible = 0;
};
PileScore score_pile(const SynthBinScene& s, const std::vector<Eigen::Matrix4d>& poses);
}  // namespace svkit::bench

namespace {

using Cloud = pcl::PointCloud<pcl::PointXYZ>;
using Normals = pcl::PointCloud<pcl::Normal>;
using Features = pcl::PointCloud<pcl::FPFHSignature33>;

// Coordinates relative to `origin` (PCL works in float).
Cloud::Ptr to_pcl(const std::vector<Eigen::Vector3d>& p, const Eigen::Vector3d& origin) {
  auto c = pcl::make_shared<Cloud>();
  c->reserve(p.size());
  for (const auto& x : p) {
    const Eigen::Vector3d y = x - origin;
    c->push_back(pcl::PointXYZ(static_cast<float>(y.x()), static_cast<float>(y.y()), static_cast<float>(y.z())));
  }
  return c;
}

struct Prepared {
  Cloud::Ptr points;
  Features::Ptr features;
};

Prepared prepare(const Cloud::Ptr& in, double voxel, double normal_r, double feature_r, const Eigen::Vector3f& vp,
                 int threads) {
  Prepared out;
  out.points = pcl::make_shared<Cloud>();
  pcl::VoxelGrid<pcl::PointXYZ> grid;
  grid.setInputCloud(in);
  grid.setLeafSize(static_cast<float>(voxel), static_cast<float>(voxel), static_cast<float>(voxel));
  grid.filter(*out.points);
  auto tree = pcl::make_shared<pcl::search::KdTree<pcl::PointXYZ>>();
  auto normals = pcl::make_shared<Normals>();
  pcl::NormalEstimationOMP<pcl::PointXYZ, pcl::Normal> ne(threads);
  ne.setInputCloud(out.points);
  ne.setSearchMethod(tree);
  ne.setRadiusSearch(normal_r);
  ne.setViewPoint(vp.x(), vp.y(), vp.z());
  ne.compute(*normals);
  out.features = pcl::make_shared<Features>();
  pcl::FPFHEstimationOMP<pcl::PointXYZ, pcl::Normal, pcl::FPFHSignature33> fe(threads);
  fe.setInputCloud(out.points);
  fe.setInputNormals(normals);
  fe.setSearchMethod(tree);
  fe.setRadiusSearch(feature_r);
  fe.compute(*out.features);
  return out;
}

Eigen::Matrix4f align(const Prepared& src, const Prepared& tgt, double feature_r, double dist, int iterations) {
  pcl::SampleConsensusInitialAlignment<pcl::PointXYZ, pcl::PointXYZ, pcl::FPFHSignature33> ia;
  ia.setInputSource(src.points);
  ia.setSourceFeatures(src.features);
  ia.setInputTarget(tgt.points);
  ia.setTargetFeatures(tgt.features);
  ia.setMinSampleDistance(static_cast<float>(feature_r));
  ia.setMaxCorrespondenceDistance(dist);
  ia.setMaximumIterations(iterations);
  ia.setNumberOfSamples(3);
  ia.setCorrespondenceRandomness(5);
  Cloud coarse;
  ia.align(coarse);
  pcl::IterativeClosestPoint<pcl::PointXYZ, pcl::PointXYZ> icp;
  icp.setInputSource(src.points);
  icp.setInputTarget(tgt.points);
  icp.setMaxCorrespondenceDistance(dist);
  icp.setMaximumIterations(50);
  Cloud fine;
  icp.align(fine, ia.getFinalTransformation());
  return icp.getFinalTransformation();
}

// A pose found in coordinates relative to `o_src` (source) and `o_tgt` (target).
Eigen::Matrix4d to_world(const Eigen::Matrix4f& m, const Eigen::Vector3d& o_src, const Eigen::Vector3d& o_tgt) {
  Eigen::Matrix4d d = m.cast<double>();
  Eigen::Matrix4d a = Eigen::Matrix4d::Identity(), b = Eigen::Matrix4d::Identity();
  a.topRightCorner<3, 1>() = -o_src;
  b.topRightCorner<3, 1>() = o_tgt;
  return b * d * a;
}

void pcl_register_lidar(benchmark::State& state) {
  const int threads = static_cast<int>(state.range(0));
  const auto& [s, t] = svkit::bench::lidar_pair();
  const Eigen::Vector3d o = Eigen::Vector3d::Zero();  // sensor frames: near the origin
  const auto src = to_pcl(s.positions, o), tgt = to_pcl(t.positions, o);
  const double v = 0.5854846496560949;  // svkit's automatic voxel on this pair
  Eigen::Matrix4d pose = Eigen::Matrix4d::Identity();
  for (auto _ : state) {
    const Prepared a = prepare(src, v, 3 * v, 6 * v, Eigen::Vector3f::Zero(), threads);
    const Prepared b = prepare(tgt, v, 3 * v, 6 * v, Eigen::Vector3f::Zero(), threads);
    pose = to_world(align(a, b, 6 * v, 2 * v, 500), o, o);
    benchmark::DoNotOptimize(pose);
  }
  const svkit::PoseDifference d = svkit::pose_difference(pose, svkit::bench::lidar_truth());
  state.counters["threads"] = threads;
  state.counters["rot_deg"] = d.rotation_deg;
  state.counters["trans_m"] = d.translation;
}

void pcl_localize_pile(benchmark::State& state) {
  const int threads = static_cast<int>(state.range(0));
  const svkit::SynthBinScene& s = svkit::bench::pile();
  // Segments (ground-truth labels), each relative to its own centroid.
  const std::size_t parts = s.poses.size();
  std::vector<std::vector<Eigen::Vector3d>> seg(parts);
  for (std::size_t i = 0; i < s.cloud.size(); ++i)
    if (s.cloud.labels[i] > 0) seg[static_cast<std::size_t>(s.cloud.labels[i] - 1)].push_back(s.cloud.positions[i]);
  std::vector<Eigen::Vector3d> origin(parts, Eigen::Vector3d::Zero());
  std::vector<Cloud::Ptr> seg_pcl(parts);
  for (std::size_t k = 0; k < parts; ++k) {
    for (const auto& p : seg[k]) origin[k] += p / static_cast<double>(seg[k].size());
    seg_pcl[k] = to_pcl(seg[k], origin[k]);
  }
  const auto tmpl = to_pcl(s.part_template.cloud.positions, Eigen::Vector3d::Zero());
  const Eigen::Vector3f outside(0.0f, 0.0f, 1e4f);  // template normals: no viewpoint fits a closed model; PCL flips towards this one
  std::vector<Eigen::Matrix4d> poses(parts, Eigen::Matrix4d::Identity());
  for (auto _ : state) {
    const Prepared t = prepare(tmpl, 2.0, 6.0, 12.0, outside, threads);
    for (std::size_t k = 0; k < parts; ++k) {
      if (seg[k].size() < 30) continue;
      const Eigen::Vector3d cam = Eigen::Vector3d(0.0, 0.0, 700.0) - origin[k];
      const Prepared a = prepare(seg_pcl[k], 2.0, 6.0, 12.0, cam.cast<float>(), threads);
      const Eigen::Matrix4d seg_to_tmpl = to_world(align(a, t, 12.0, 4.0, 500), origin[k], Eigen::Vector3d::Zero());
      poses[k] = seg_to_tmpl.inverse();
    }
    benchmark::DoNotOptimize(poses.data());
  }
  const svkit::bench::PileScore sc = svkit::bench::score_pile(s, poses);
  state.counters["threads"] = threads;
  state.counters["parts"] = static_cast<double>(parts);
  state.counters["good_all"] = sc.good_all;
  state.counters["good_visible"] = sc.good_visible;
  state.counters["visible"] = sc.visible;
}

}  // namespace

BENCHMARK(pcl_register_lidar)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(pcl_localize_pile)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(1);
