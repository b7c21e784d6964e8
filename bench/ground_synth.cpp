// Ground and obstacle classes of reconstruct_lidar_frame against the plane
// rule a user would try first (one RANSAC plane over the frame, 0.15 m
// inliers; more than 0.3 m above it is an obstacle), on synthetic frames with
// per-point truth: random street scenes (synth.h: ground, walls, boxes,
// poles, people; walls and objects are obstacles) seen by an HDL-32E at
// 1.84 m and by a 64-beam sensor at 1.73 m. Points 2.5-30 m from the sensor;
// svkit's unknown points (in no supervoxel) are left out of its scores and
// counted. Seeds 1-5 are the ones the method and its defaults were chosen on,
// 6-10 are reported only.
//
//   build/bench/ground_synth          # prints the table of doc/mesh.md
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "svkit/lidar_mesh.h"
#include "svkit/plane.h"
#include "svkit/synth.h"

namespace {

using namespace svkit;

// Obstacle is the positive class; ground IoU = correct ground / (ground in
// truth or prediction).
struct Score {
  double tp = 0, fp = 0, fn = 0, tn = 0;
  std::size_t unknown = 0;
  void add(bool truth_obstacle, bool obstacle) {
    (truth_obstacle ? (obstacle ? tp : fn) : (obstacle ? fp : tn)) += 1;
  }
  void add(const Score& o) {
    tp += o.tp, fp += o.fp, fn += o.fn, tn += o.tn;
    unknown += o.unknown;
  }
  [[nodiscard]] double precision() const { return tp / std::max(1.0, tp + fp); }
  [[nodiscard]] double recall() const { return tp / std::max(1.0, tp + fn); }
  [[nodiscard]] double ground_iou() const { return tn / std::max(1.0, tn + fp + fn); }
};

// The 64 elevations of an HDL-64E-like sensor [deg]: an upper block of 32
// lasers at 1/3 degree from +2 down, a lower block of 32 at 1/2 degree.
std::vector<double> elevations_64() {
  std::vector<double> e;
  for (int i = 0; i < 32; ++i) e.push_back(-24.33 + 0.5 * i);
  for (int i = 0; i < 32; ++i) e.push_back(-8.33 + (10.33 / 31.0) * i);
  std::sort(e.begin(), e.end());
  return e;
}

struct Model {
  const char* name;
  double sensor_height;
  std::vector<double> elevations;  // empty: HDL-32E
  int azimuth_steps;
};

struct SeedResult {
  Score svkit, plane;
  double classes_ms = 0, total_ms = 0;
};

SeedResult run_seed(const Model& m, std::uint64_t seed) {
  SynthSceneParams sp;
  sp.seed = seed;
  sp.sensor_height = m.sensor_height;
  SynthLidarParams lp;
  lp.seed = seed;
  lp.elevations_deg = m.elevations;
  lp.azimuth_steps = m.azimuth_steps;
  const SynthLidarFrame f = synth_lidar_frame(sp, lp);
  const LidarMeshResult r = reconstruct_lidar_frame(f.cloud);
  PlaneParams pp;
  pp.distance_threshold = 0.15;
  const PlaneResult plane = fit_plane_ransac(f.cloud.positions, pp);
  Eigen::Vector4d c = plane.coefficients;
  if (c.z() < 0.0) c = -c;
  SeedResult out;
  out.classes_ms = r.timing_ms.classes;
  out.total_ms = r.timing_ms.total;
  for (std::size_t i = 0; i < f.cloud.size(); ++i) {
    const Eigen::Vector3d& p = f.cloud.positions[i];
    const double d = std::hypot(p.x(), p.y());
    if (d < 2.5 || d > 30.0) continue;
    const bool truth = f.object_class[static_cast<std::size_t>(f.cloud.labels[i])] != SynthClass::Ground;
    const GroundClass g = r.ground.point_class[i];
    if (g == GroundClass::Unknown)
      ++out.svkit.unknown;
    else
      out.svkit.add(truth, g == GroundClass::Obstacle);
    out.plane.add(truth, plane.success && c.head<3>().dot(p) + c.w() > 0.3);
  }
  return out;
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.empty() ? 0.0 : v[v.size() / 2];
}

}  // namespace

int main() {
  const Model models[] = {{"HDL-32E at 1.84 m", 1.84, {}, 2170}, {"64 beams at 1.73 m", 1.73, elevations_64(), 2083}};
  std::printf("| sensor | seeds | svkit P / R / ground IoU | plane rule P / R / ground IoU | svkit ahead of the plane "
              "rule (ground IoU) | unknown points | classes / pipeline [ms, median] |\n");
  std::printf("|---|---|---|---|---|---|---|\n");
  for (const Model& m : models)
    for (const auto& [first, last, split] : {std::tuple{1, 5, "1-5 (tuned on)"}, std::tuple{6, 10, "6-10 (reported)"}}) {
      Score s, q;
      int ahead = 0;
      std::vector<double> cls, tot;
      for (int seed = first; seed <= last; ++seed) {
        const SeedResult r = run_seed(m, static_cast<std::uint64_t>(seed));
        s.add(r.svkit);
        q.add(r.plane);
        ahead += r.svkit.ground_iou() > r.plane.ground_iou();
        cls.push_back(r.classes_ms);
        tot.push_back(r.total_ms);
      }
      std::printf("| %s | %s | %.3f / %.3f / %.3f | %.3f / %.3f / %.3f | %d of %d | %zu | %.1f / %.1f |\n", m.name, split,
                  s.precision(), s.recall(), s.ground_iou(), q.precision(), q.recall(), q.ground_iou(), ahead,
                  last - first + 1, s.unknown, median(cls), median(tot));
    }
  return 0;
}
