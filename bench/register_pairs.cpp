// `register_clouds` on a LiDAR sequence with per-frame sensor poses: every
// pair of frames 1, 2 (and optionally 3) apart, the source the later frame,
// the target the earlier one. Prints per pair the translation [cm] and
// rotation [deg] error against the ground truth, the time [ms], the fitness
// (share of fine-scale source points with a target point within the fine
// correspondence distance) and the fine RMSE; then medians per group.
// Groups: consecutive pairs starting at an even frame (0-1, 2-3, ...: the
// pairs the method and its defaults were chosen on), consecutive pairs
// starting at an odd frame (1-2, 3-4, ...: reported only), all consecutive,
// and the pairs two (three) frames apart.
//
// Layout of the sequence folder: clouds/I.pcd and poses/I.txt (12 numbers,
// the top three rows of the sensor's 4x4 world pose, row-major); the pose
// mapping frame J into frame I is inverse(P_I) * P_J.
//
//   build/bench/register_pairs [--data DIR] [--frames N] [--max-gap G] [--threads T]
//                              [--voxel V] [--fine-voxel F] [--fine-points N] [--fine-scales S]
//                              [--fine-iterations I] [--kernel tukey|huber|gm|none] [--min-range R]
//                              [--iterations N] [--no-fine]
//   (DIR defaults to ../shared/data/nuscenes_seq, relative to the working directory)
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <map>
#include <string>
#include <vector>

#include <Eigen/LU>

#include "svkit/io.h"
#include "svkit/parallel.h"
#include "svkit/registration.h"

namespace {

using namespace svkit;

Eigen::Matrix4d read_pose(const std::string& path) {
  std::ifstream in(path);
  if (!in) {
    std::fprintf(stderr, "register_pairs: cannot read %s\n", path.c_str());
    std::exit(2);
  }
  Eigen::Matrix4d p = Eigen::Matrix4d::Identity();
  for (int i = 0; i < 12; ++i) in >> p(i / 4, i % 4);
  return p;
}

double median(std::vector<double> v) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

struct PairResult {
  int i = 0, j = 0;
  double cm = 0, deg = 0, ms = 0, fitness = 0, rmse = 0, horizontal_cm = 0;
  bool success = false;
};

}  // namespace

int main(int argc, char** argv) {
  std::string dir = "../shared/data/nuscenes_seq";
  int frames = 20, max_gap = 2, threads = 2;
  RegistrationParams params;
  for (int a = 1; a < argc; ++a) {
    const std::string k = argv[a];
    const auto next = [&]() -> std::string {
      if (a + 1 >= argc) {
        std::fprintf(stderr, "register_pairs: %s needs a value\n", k.c_str());
        std::exit(2);
      }
      return argv[++a];
    };
    if (k == "--data") dir = next();
    else if (k == "--frames") frames = std::stoi(next());
    else if (k == "--max-gap") max_gap = std::stoi(next());
    else if (k == "--threads") threads = std::stoi(next());
    else if (k == "--voxel") params.voxel_size = std::stod(next());
    else if (k == "--fine-voxel") params.fine_voxel_size = std::stod(next());
    else if (k == "--min-range") params.min_range = std::stod(next());
    else if (k == "--no-fine") params.fine_scales = 0;
    else if (k == "--kernel") {
      const std::string v = next();
      params.fine_kernel = v == "none" ? RobustKernel::None : v == "huber" ? RobustKernel::Huber
                           : v == "gm" ? RobustKernel::GemanMcClure : RobustKernel::Tukey;
    } else if (k == "--fine-points") params.fine_voxel_points = std::stoul(next());
    else if (k == "--fine-iterations") params.fine_iterations = std::stoi(next());
    else if (k == "--fine-scales") params.fine_scales = std::stoi(next());
    else if (k == "--iterations") params.sac_ia.max_iterations = std::stoi(next());
    else {
      std::fprintf(stderr, "register_pairs: unknown option %s\n", k.c_str());
      return 2;
    }
  }
  const ThreadLimit limit(threads);
  std::vector<PointCloud> clouds;
  std::vector<Eigen::Matrix4d> poses;
  for (int f = 0; f < frames; ++f) {
    clouds.push_back(read_point_cloud(dir + "/clouds/" + std::to_string(f) + ".pcd"));
    poses.push_back(read_pose(dir + "/poses/" + std::to_string(f) + ".txt"));
  }
  std::printf("pair   gap  trans_cm  rot_deg      ms  fitness  overlap  rmse_cm   ex_cm  ey_cm  ez_cm  voxel   fine\n");
  std::map<std::string, std::vector<PairResult>> groups;
  std::vector<double> all_ms;
  for (int gap = 1; gap <= max_gap; ++gap)
    for (int i = 0; i + gap < frames; ++i) {
      const int j = i + gap;
      const Eigen::Matrix4d truth = poses[i].inverse() * poses[j];
      const auto t0 = std::chrono::steady_clock::now();
      const RegistrationResult r = register_clouds(clouds[j], clouds[i], params);
      const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
      const PoseDifference d = pose_difference(r.pose, truth);
      // The error in the target sensor's frame: truth^-1 * estimate.
      const Eigen::Vector3d e = 100.0 * (truth.inverse() * r.pose).topRightCorner<3, 1>();
      PairResult pr{i, j, 100.0 * d.translation, d.rotation_deg, ms, r.inlier_fraction, 100.0 * std::sqrt(r.fitness_mse),
                    e.head<2>().norm(), r.success};
      std::printf("%2d-%-2d  %3d  %8.2f  %7.3f  %6.0f  %7.3f  %7.3f  %7.2f  %6.2f %6.2f %6.2f  %5.3f  %5.3f%s\n", i, j, gap,
                  pr.cm, pr.deg, ms, pr.fitness, r.overlap, pr.rmse, e.x(), e.y(), e.z(), r.voxel_size,
                  r.fine_voxel_size, r.success ? "" : "  (no pose)");
      all_ms.push_back(ms);
      if (gap == 1) {
        groups[i % 2 == 0 ? "consecutive, even start (tuned)" : "consecutive, odd start (reported)"].push_back(pr);
        groups["consecutive, all"].push_back(pr);
      } else {
        groups["gap " + std::to_string(gap)].push_back(pr);
      }
    }
  std::printf("\ngroup                                pairs  median_cm  max_cm  median_deg  max_deg  median_xy_cm  median_ms\n");
  for (const auto& [name, v] : groups) {
    std::vector<double> cm, deg, ms, xy;
    for (const auto& p : v) {
      cm.push_back(p.cm);
      deg.push_back(p.deg);
      ms.push_back(p.ms);
      xy.push_back(p.horizontal_cm);
    }
    std::printf("%-36s %5zu  %9.2f  %6.2f  %10.3f  %7.3f  %12.2f  %9.0f\n", name.c_str(), v.size(), median(cm),
                *std::max_element(cm.begin(), cm.end()), median(deg), *std::max_element(deg.begin(), deg.end()),
                median(xy), median(ms));
  }
  return 0;
}
