// svkit registration benchmarks:
//   svkit_register_lidar: `svkit register` defaults on the LiDAR pair
//                         (data/lidar/251371071.pcd -> 251370668.pcd)
//   svkit_register_chef:  chef.pcd in rs1.pcd (voxel 5 mm, normals 10 mm, FPFH
//                         25 mm, max distance 12.5 mm, 50,000 draws)
//   svkit_localize_pile:  a synthetic pile of 10 tees (synth_bin seed 1),
//                         ground-truth labels, voxel 2 mm, normals 6 mm, FPFH
//                         12 mm, default SAC-IA (20,000 draws) and ICP (50)
// Arg = threads (svkit::ThreadLimit). Loading and pile synthesis are not
// timed. Counters: rotation/translation error against the ground truth, or
// the parts within 2 mm / 5 degrees. Linked alone (bench_register) and, with
// -DSVKIT_BENCH_PCL=ON, with the PCL peers of pcl_peer_register.cpp in one
// binary (bench_pcl_register).
#include <benchmark/benchmark.h>

#include <fstream>
#include <utility>
#include <vector>

#include "svkit/io.h"
#include "svkit/parallel.h"
#include "svkit/registration.h"
#include "svkit/synth_bin.h"

// The inputs, loaded once (not timed); pcl_peer_register.cpp declares and
// uses the same functions.
namespace svkit::bench {


const std::pair<PointCloud, PointCloud>& lidar_pair() {
  static const std::pair<PointCloud, PointCloud> p{read_point_cloud(SVKIT_DATA_DIR "/lidar/251371071.pcd"),
                                                   read_point_cloud(SVKIT_DATA_DIR "/lidar/251370668.pcd")};
  return p;
}

const Eigen::Matrix4d& lidar_truth() {
  static const Eigen::Matrix4d m = [] {
    std::ifstream in(SVKIT_DATA_DIR "/lidar/T_251370668_from_251371071.txt");
    Eigen::Matrix4d t;
    for (int i = 0; i < 16; ++i) in >> t(i / 4, i % 4);
    return t;
  }();
  return m;
}

const std::pair<PointCloud, PointCloud>& chef_scene() {
  static const std::pair<PointCloud, PointCloud> p{read_point_cloud(SVKIT_DATA_DIR "/registration/chef.pcd"),
                                                   read_point_cloud(SVKIT_DATA_DIR "/registration/rs1.pcd")};
  return p;
}

const SynthBinScene& pile() {
  static const SynthBinScene s = [] {
    SynthBinParams p;
    p.seed = 1;
    p.parts = 10;
    return synth_bin(p);
  }();
  return s;
}

struct PileScore {
  int good_all = 0, good_visible = 0, visible = 0;
};
// Parts within 2 mm / 5 degrees (modulo symmetry): all, and those with more
// than 30 % of their surface seen.
PileScore score_pile(const SynthBinScene& s, const std::vector<Eigen::Matrix4d>& poses) {
  PileScore sc;
  for (std::size_t k = 0; k < s.poses.size(); ++k) {
    const PoseError e = pose_error(poses[k], s.poses[k], s.part_template.symmetries);
    const bool ok = e.translation <= 2.0 && e.rotation_deg <= 5.0;
    sc.good_all += ok;
    if (s.visible_fraction[k] > 0.3) {
      ++sc.visible;
      sc.good_visible += ok;
    }
  }
  return sc;
}

}  // namespace svkit::bench

namespace {

using namespace svkit::bench;

void svkit_register_lidar(benchmark::State& state) {
  const svkit::ThreadLimit limit(static_cast<int>(state.range(0)));
  const auto& [src, tgt] = lidar_pair();
  svkit::RegistrationResult r;
  for (auto _ : state) {
    r = svkit::register_clouds(src, tgt, svkit::RegistrationParams{});
    benchmark::DoNotOptimize(r.pose);
  }
  const svkit::PoseDifference d = svkit::pose_difference(r.pose, lidar_truth());
  state.counters["threads"] = static_cast<double>(state.range(0));
  state.counters["rot_deg"] = d.rotation_deg;
  state.counters["trans_m"] = d.translation;
  state.counters["voxel"] = r.voxel_size;
}

void svkit_register_chef(benchmark::State& state) {
  const svkit::ThreadLimit limit(static_cast<int>(state.range(0)));
  const auto& [src, tgt] = chef_scene();
  svkit::RegistrationParams p;
  p.voxel_size = 0.005;
  p.normal_radius = 0.01;
  p.feature_radius = 0.025;
  p.max_correspondence_distance = 0.0125;
  p.sac_ia.max_iterations = 50000;
  svkit::RegistrationResult r;
  for (auto _ : state) {
    r = svkit::register_clouds(src, tgt, p);
    benchmark::DoNotOptimize(r.pose);
  }
  state.counters["threads"] = static_cast<double>(state.range(0));
  state.counters["inlier_fraction"] = r.inlier_fraction;
}

void svkit_localize_pile(benchmark::State& state) {
  const svkit::ThreadLimit limit(static_cast<int>(state.range(0)));
  const svkit::SynthBinScene& s = pile();
  svkit::LocalizeParams p;
  p.viewpoint = Eigen::Vector3d(0.0, 0.0, 700.0);
  p.registration.voxel_size = 2.0;
  p.registration.normal_radius = 6.0;
  p.registration.feature_radius = 12.0;
  svkit::LocalizeResult r;
  for (auto _ : state) {
    r = svkit::localize_instances(s.cloud, s.cloud.labels, s.part_template.cloud, p);
    benchmark::DoNotOptimize(r.instances.data());
  }
  std::vector<Eigen::Matrix4d> poses(s.poses.size(), Eigen::Matrix4d::Identity());
  for (const auto& in : r.instances) poses[static_cast<std::size_t>(in.label - 1)] = in.pose;
  const PileScore sc = score_pile(s, poses);
  state.counters["threads"] = static_cast<double>(state.range(0));
  state.counters["parts"] = static_cast<double>(s.poses.size());
  state.counters["good_all"] = static_cast<double>(sc.good_all);
  state.counters["good_visible"] = static_cast<double>(sc.good_visible);
  state.counters["visible"] = static_cast<double>(sc.visible);
  state.counters["high_rate"] = r.high_registration_rate;
}

}  // namespace

BENCHMARK(svkit_register_lidar)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(svkit_register_chef)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(svkit_localize_pile)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();
