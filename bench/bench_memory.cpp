// Peak resident memory per stage of the `svkit mesh` and `svkit segment`
// pipelines on ten million points (target: under 200 bytes per input point;
// doc/robustness.md, "Memory"). A plain program, not Google Benchmark: memory, not speed.
//
//   bench_memory mesh    [--input FILE] [--write FILE] [--threads N]
//   bench_memory segment [--input FILE] [--write FILE] [--threads N] [--voxel V] [--seed S]
//
// Inputs, built in memory unless --input names a file (--write saves the
// built input, for `/usr/bin/time -v svkit mesh|segment FILE`):
//   mesh:    data/lidar/251370668.pcd without its no-returns, 157 copies on a
//            13 x 13 grid 400 m apart (10,056,792 points; doc/robustness.md).
//   segment: data/tabletop/test57.pcd's finite points, 60 copies on an 8 x 8
//            grid along the table plane (10,288,980 points), so that every
//            copy's table lies in one plane, as one large table.
//
// Two measurements of the same library call, in one process:
//   - per phase, exact: the kernel's high-water mark. Writing "5" to
//     /proc/self/clear_refs resets VmHWM to the current RSS (checked at start);
//     at each progress report of reconstruct_lidar_frame the bench reads VmHWM
//     and resets it, so each phase's peak is its own (mesh only: segment has
//     no progress callback).
//   - per stage, sampled: a thread reads the resident size every millisecond;
//     the stages' intervals come from the result's timing_ms (the stages run
//     one after the other in that order). Short spikes between two samples are
//     missed, so each table also gives the exact VmHWM of the whole call.
// "Above start" is the peak minus the resident size when the stage began (the
// input cloud and earlier stages' results included in neither); bytes per
// point divide by the input points. Linux only.
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <mutex>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include <unistd.h>

#include <Eigen/Geometry>

#include "svkit/io.h"
#include "svkit/lidar_mesh.h"
#include "svkit/parallel.h"
#include "svkit/plane.h"
#include "svkit/segment.h"

namespace {

using Clock = std::chrono::steady_clock;

// kB fields of /proc/self/status.
long status_kb(const char* field) {
  std::ifstream in("/proc/self/status");
  const std::string key = std::string(field) + ":";
  for (std::string line; std::getline(in, line);)
    if (line.rfind(key, 0) == 0) return std::atol(line.c_str() + key.size());
  return -1;
}
long rss_kb() { return status_kb("VmRSS"); }
long hwm_kb() { return status_kb("VmHWM"); }
bool reset_hwm() {
  std::ofstream out("/proc/self/clear_refs");
  out << "5";
  out.flush();
  return static_cast<bool>(out);
}

// Resident size every millisecond, from /proc/self/statm (pages).
class Sampler {
 public:
  Sampler() : page_kb_(sysconf(_SC_PAGESIZE) / 1024), thread_([this] { run(); }) {}
  ~Sampler() {
    stop_ = true;
    thread_.join();
  }
  // Largest sample in [a, b), and the last sample at or before a.
  [[nodiscard]] std::pair<long, long> peak_and_start(Clock::time_point a, Clock::time_point b) {
    const std::lock_guard lock(mutex_);
    long peak = 0, start = samples_.empty() ? 0 : samples_.front().second;
    for (const auto& [t, kb] : samples_) {
      if (t <= a) start = kb;
      if (t >= a && t < b) peak = std::max(peak, kb);
    }
    return {std::max(peak, start), start};
  }

 private:
  void run() {
    while (!stop_) {
      std::ifstream in("/proc/self/statm");
      long size = 0, resident = 0;
      in >> size >> resident;
      {
        const std::lock_guard lock(mutex_);
        samples_.emplace_back(Clock::now(), resident * page_kb_);
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
    }
  }
  long page_kb_;
  std::atomic<bool> stop_{false};
  std::mutex mutex_;
  std::vector<std::pair<Clock::time_point, long>> samples_;
  std::thread thread_;
};

void print_row(const std::string& stage, double ms, long peak_kb, long start_kb, std::size_t points) {
  const double above = static_cast<double>(peak_kb - start_kb) * 1024.0;
  std::printf("| %-34s | %9.0f | %10ld | %10ld | %9.1f | %9.1f |\n", stage.c_str(), ms, start_kb, peak_kb,
              above / static_cast<double>(points), static_cast<double>(peak_kb) * 1024.0 / static_cast<double>(points));
}
void print_header(const char* what) {
  std::printf("\n%s\n| %-34s | %9s | %10s | %10s | %9s | %9s |\n|---|---:|---:|---:|---:|---:|\n", what, "stage",
              "ms", "start kB", "peak kB", "B/pt above", "B/pt peak");
}

// Sampled peaks of consecutive stages whose durations (ms) are `stages`,
// starting at `t0`; the remainder up to `t_end` is "rest".
void print_sampled(Sampler& sampler, Clock::time_point t0, Clock::time_point t_end,
                   const std::vector<std::pair<std::string, double>>& stages, std::size_t points) {
  print_header("Sampled every ms, per stage of timing_ms:");
  Clock::time_point a = t0;
  for (const auto& [name, ms] : stages) {
    const auto b = a + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double, std::milli>(ms));
    const auto [peak, start] = sampler.peak_and_start(a, b);
    print_row(name, ms, peak, start, points);
    a = b;
  }
  const auto [peak, start] = sampler.peak_and_start(a, t_end);
  print_row("rest (result assembly)", std::chrono::duration<double, std::milli>(t_end - a).count(), peak,
            start, points);
}

svkit::PointCloud tiled(const svkit::PointCloud& base, int copies, int columns, const Eigen::Vector3d& du,
                        const Eigen::Vector3d& dv) {
  svkit::PointCloud out;
  out.positions.reserve(base.size() * static_cast<std::size_t>(copies));
  const bool intensity = base.has_intensity();
  if (intensity) out.intensity.reserve(out.positions.capacity());
  for (int k = 0; k < copies; ++k) {
    const Eigen::Vector3d offset = double(k % columns) * du + double(k / columns) * dv;
    for (std::size_t i = 0; i < base.size(); ++i) {
      out.positions.push_back(base.positions[i] + offset);
      if (intensity) out.intensity.push_back(base.intensity[i]);
    }
  }
  return out;
}

svkit::PointCloud mesh_input() {
  const svkit::PointCloud frame = svkit::read_point_cloud(std::string(SVKIT_DATA_DIR) + "/lidar/251370668.pcd");
  std::vector<std::uint32_t> returns;
  for (std::size_t i = 0; i < frame.size(); ++i)
    if (frame.positions[i].norm() > 0.1) returns.push_back(static_cast<std::uint32_t>(i));
  const svkit::PointCloud base = svkit::select(frame, returns);
  return tiled(base, 157, 13, {400.0, 0.0, 0.0}, {0.0, 400.0, 0.0});
}

svkit::PointCloud segment_input() {
  const svkit::PointCloud scene = svkit::read_point_cloud(std::string(SVKIT_DATA_DIR) + "/tabletop/test57.pcd");
  svkit::PointCloud base;
  base.positions = scene.positions;  // the reader keeps finite points only
  // The table plane's two in-plane directions: copies side by side on it.
  svkit::PlaneParams pp;
  pp.distance_threshold = 0.01;
  const svkit::PlaneResult plane = svkit::fit_plane_ransac(base.positions, pp);
  const Eigen::Vector3d n = plane.coefficients.head<3>();
  const Eigen::Vector3d u = n.unitOrthogonal(), v = n.cross(u).normalized();
  const svkit::BoundingBox box = svkit::bounding_box(base.positions);
  const double step = 1.5 * (box.max - box.min).norm();
  return tiled(base, 60, 8, step * u, step * v);
}

void run_mesh(const svkit::PointCloud& cloud) {
  Sampler sampler;
  // Per phase between progress reports: exact VmHWM.
  struct Phase {
    double fraction;
    long start_kb, peak_kb;
    Clock::time_point end;
  };
  std::vector<Phase> phases;
  reset_hwm();
  const long before = rss_kb();
  long phase_start = before;
  const auto t0 = Clock::now();
  const svkit::LidarMeshResult r = svkit::reconstruct_lidar_frame(cloud, {}, [&](double f) {
    phases.push_back({f, phase_start, hwm_kb(), Clock::now()});
    phase_start = rss_kb();
    reset_hwm();
    return true;
  });
  const auto t1 = Clock::now();
  const std::size_t n = cloud.size();
  std::printf("mesh: %zu points, %zu voxels, %zu supervoxels, %zu faces, %.0f ms\n", n, r.voxels,
              r.supervoxels.size(), r.topology.faces, r.timing_ms.total);

  print_header("Exact VmHWM per phase between progress reports (reset at each report):");
  // Group: <= 0.1 voxel grid, <= 0.4 normals, (0.4, 0.8) seeds + growth, 0.8 sharp + adjacency, 1.0 the rest.
  const std::vector<std::pair<double, std::string>> groups = {{0.1, "voxel grid + Morton order"},
                                                              {0.4, "kNN lists + normals"},
                                                              {0.79, "seeds + growth"},
                                                              {0.8, "growth end + sharp + adjacency"},
                                                              {1.0, "triangulation + mesh"}};
  std::size_t p = 0;
  Clock::time_point a = t0;
  for (const auto& [upto, name] : groups) {
    if (p >= phases.size()) break;
    const long start = phases[p].start_kb;
    long peak = 0;
    Clock::time_point end = a;
    for (; p < phases.size() && phases[p].fraction <= upto; ++p) {
      peak = std::max(peak, phases[p].peak_kb);
      end = phases[p].end;
    }
    print_row(name, std::chrono::duration<double, std::milli>(end - a).count(), peak, start, n);
    a = end;
  }
  long all = 0;
  for (const Phase& ph : phases) all = std::max(all, ph.peak_kb);
  print_row("whole reconstruct_lidar_frame", r.timing_ms.total, all, before, n);

  const auto& tm = r.timing_ms;
  print_sampled(sampler, t0, t1,
                {{"voxel grid + Morton order", tm.voxel},
                 {"kNN lists + normals", tm.normals},
                 {"seeds", tm.seeds},
                 {"growth", tm.clustering},
                 {"sharp", tm.sharp},
                 {"adjacency (+ labels to key order)", tm.adjacency},
                 {"triangulation", tm.triangulation}},
                n);
}

void run_segment(const svkit::PointCloud& cloud, double voxel, double seed) {
  svkit::SegmentParams params;
  params.voxel_size = voxel;
  params.seed_size = seed;
  Sampler sampler;
  reset_hwm();
  const long before = rss_kb();
  const auto t0 = Clock::now();
  const svkit::SegmentResult r = svkit::segment_instances(cloud, params);
  const auto t1 = Clock::now();
  const long whole = hwm_kb();
  const std::size_t n = cloud.size();
  std::printf("segment: %zu points, voxel %g, seed %g: %zu voxels, %zu supervoxels, %zu instances, %.0f ms\n", n,
              r.voxel_size, r.seed_size, r.voxels, r.supervoxels, r.instances, r.timing_ms.total);
  const auto& tm = r.timing_ms;
  print_sampled(sampler, t0, t1,
                {{"recentre + voxel grid", tm.voxel},
                 {"plane (RANSAC)", tm.plane},
                 {"statistical outliers", tm.outliers},
                 {"normals + voxel graph", tm.normals},
                 {"supervoxels (VCCS seeds + growth)", tm.supervoxels},
                 {"MLS refinement", tm.refine},
                 {"merging", tm.merge},
                 {"labels", tm.labels}},
                n);
  print_header("Exact VmHWM of the whole call:");
  print_row("whole segment_instances", tm.total, whole, before, n);
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2 || (std::string(argv[1]) != "mesh" && std::string(argv[1]) != "segment")) {
    std::fprintf(stderr, "usage: %s mesh|segment [--input FILE] [--write FILE] [--threads N] [--voxel V] [--seed S]\n",
                 argv[0]);
    return 1;
  }
  const bool mesh = std::string(argv[1]) == "mesh";
  std::string input, write;
  int threads = 2;
  double voxel = 0.0075, seed = 0.03;  // the mOSD parameters (metres)
  for (int i = 2; i + 1 < argc; i += 2) {
    const std::string a = argv[i], v = argv[i + 1];
    if (a == "--input") input = v;
    else if (a == "--write") write = v;
    else if (a == "--threads") threads = std::atoi(v.c_str());
    else if (a == "--voxel") voxel = std::atof(v.c_str());
    else if (a == "--seed") seed = std::atof(v.c_str());
    else {
      std::fprintf(stderr, "unknown option %s\n", a.c_str());
      return 1;
    }
  }
  // The reset must work, or the per-phase figures mean nothing.
  {
    std::vector<char> spike(256u << 20, 1);
    const long high = hwm_kb();
    spike.clear();
    spike.shrink_to_fit();
    if (!reset_hwm() || hwm_kb() >= high - (200 << 10)) {
      std::fprintf(stderr, "writing 5 to /proc/self/clear_refs does not reset VmHWM here (%ld kB)\n", hwm_kb());
      return 1;
    }
    std::printf("clear_refs reset checked: VmHWM %ld kB after a 256 MiB spike, %ld kB after the reset\n", high,
                hwm_kb());
  }
  const svkit::ThreadLimit limit(threads);
  const long start = rss_kb();
  const svkit::PointCloud cloud =
      !input.empty() ? svkit::read_point_cloud(input) : (mesh ? mesh_input() : segment_input());
  const long loaded = rss_kb();
  std::printf("input: %zu points, RSS %ld kB before, %ld kB with the cloud (%.1f B/point), threads %d\n",
              cloud.size(), start, loaded, double(loaded - start) * 1024.0 / double(cloud.size()), threads);
  if (!write.empty()) svkit::write_point_cloud(write, cloud);
  if (mesh)
    run_mesh(cloud);
  else
    run_segment(cloud, voxel, seed);
  return 0;
}
