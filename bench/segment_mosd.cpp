// `svkit segment` on a folder of mOSD scenes (learnN.pcd / testN.pcd, per-point
// instance labels, labels < 10 background), scored like `svkit eval`: mean
// precision (S2 Eq. 22) and recognition with recall (precision > 0.95 and
// recall > 0.5). Every scene is run with the mOSD sizes (--voxel 0.0075
// --seed 0.03) and with the automatic ones (voxel and seed derived from the
// point spacing), and, in the PCL build (segment_mosd_pcl), with PCL's
// RANSAC + VCCS + LCCP (pcl_lccp.h) in the same run, 1 thread against 1.
// The first scene is run once by each method, untimed, before the table.
// The scenes are split into the even-numbered ones (rules and parameters are
// chosen on these) and the odd-numbered ones (only reported).
//
//   segment_mosd DIR [--prefix learn] [--variant NAME] [--threads N]
//                [--plane-threshold T] [--merge-threshold T]
//
// --variant runs one ablation of the defaults instead (doc/segment.md):
// default, no-rejoin, no-bridge, refine-none, merge-lccp, and the merging
// options off by default: convex-pass, border-vote (0.3), and both.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include "svkit/eval.h"
#include "svkit/io.h"
#include "svkit/parallel.h"
#include "svkit/segment.h"

#ifdef SVKIT_SEGMENT_MOSD_PCL
#include "pcl_lccp.h"
#endif

namespace {

// The mOSD categories by scene number (README of the database): learn 0-16
// boxes, 17-24 stacked boxes, 25-32 occluded, 33-44 cylindrical; test 0-15,
// 16-23, 24-30, 31-42, then 43-54 mixed and 55-65 complex.
std::string category(const std::string& prefix, int id) {
  if (prefix == "test") {
    if (id <= 15) return "boxes";
    if (id <= 23) return "stacked";
    if (id <= 30) return "occluded";
    if (id <= 42) return "cylindrical";
    if (id <= 54) return "mixed";
    return "complex";
  }
  if (id <= 16) return "boxes";
  if (id <= 24) return "stacked";
  if (id <= 32) return "occluded";
  return "cylindrical";
}

struct Figures {
  double precision = 0, recognition = 0, ms = 0;
  std::size_t segments = 0;
};

struct Row {
  int id = 0;
  std::string category;
  std::size_t points = 0;
  std::vector<Figures> runs;  // per method, in the order of `methods`
};

Figures score(const svkit::PointCloud& cloud, const std::vector<std::int32_t>& labels, double ms,
              std::size_t segments) {
  svkit::SegmentationScoreParams sp;
  sp.background_below = 10;
  const svkit::SegmentationScore s = svkit::score_segmentation(cloud.labels, labels, sp);
  return {s.mean_precision, s.recognition_rate_with_recall, ms, segments};
}

double elapsed_ms(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}

svkit::SegmentParams variant_params(const std::string& variant) {
  svkit::SegmentParams p;
  if (variant == "default") return p;
  if (variant == "no-rejoin") p.rejoin = false;
  else if (variant == "no-bridge") p.bridge.enabled = false;
  else if (variant == "refine-none") p.mls.enabled = false;
  else if (variant == "merge-lccp") p.merge.method = svkit::MergeMethod::Lccp;
  else if (variant == "convex-pass") p.merge.convex_passes = true;
  else if (variant == "border-vote") p.merge.border_vote = 0.3;
  else if (variant == "convex-pass-border-vote") {
    p.merge.convex_passes = true;
    p.merge.border_vote = 0.3;
  }
  else {
    std::fprintf(stderr, "segment_mosd: unknown variant '%s'\n", variant.c_str());
    std::exit(1);
  }
  return p;
}

Figures run_svkit(const svkit::PointCloud& cloud, svkit::SegmentParams p) {
  const auto t0 = std::chrono::steady_clock::now();
  const svkit::SegmentResult r = svkit::segment_instances(cloud, p);
  return score(cloud, r.labels, elapsed_ms(t0), r.instances);
}

void print_means(const std::vector<Row>& rows, const std::vector<std::string>& methods, const char* title,
                 int parity) {
  std::map<std::string, std::vector<const Row*>> by_category;
  std::vector<const Row*> all;
  for (const Row& r : rows)
    if (parity < 0 || r.id % 2 == parity) {
      by_category[r.category].push_back(&r);
      all.push_back(&r);
    }
  if (all.empty()) return;
  std::printf("\n%s (%zu scenes): mean precision / recognition, median ms\n\n| category | scenes |", title, all.size());
  for (const auto& m : methods) std::printf(" %s |", m.c_str());
  std::printf("\n|---|---|");
  for (std::size_t i = 0; i < methods.size(); ++i) std::printf("---|");
  std::printf("\n");
  auto line = [&](const std::string& name, const std::vector<const Row*>& group) {
    std::printf("| %s | %zu |", name.c_str(), group.size());
    for (std::size_t m = 0; m < methods.size(); ++m) {
      double p = 0, rr = 0;
      std::vector<double> ms;
      for (const Row* r : group) {
        p += r->runs[m].precision;
        rr += r->runs[m].recognition;
        ms.push_back(r->runs[m].ms);
      }
      std::sort(ms.begin(), ms.end());
      const double n = static_cast<double>(group.size());
      std::printf(" %.3f / %.3f, %.0f ms |", p / n, rr / n, ms[ms.size() / 2]);
    }
    std::printf("\n");
  };
  for (const char* c : {"boxes", "stacked", "occluded", "cylindrical", "mixed", "complex"})
    if (by_category.count(c)) line(c, by_category[c]);
  line("all", all);
  // Scenes under the per-scene floors (precision 0.90, recognition 0.75).
  for (std::size_t m = 0; m < methods.size(); ++m) {
    std::printf("%s below P 0.90 or RR 0.75:", methods[m].c_str());
    int n = 0;
    for (const Row* r : all)
      if (r->runs[m].precision < 0.90 || r->runs[m].recognition < 0.75) {
        std::printf(" %d (%.2f/%.2f)", r->id, r->runs[m].precision, r->runs[m].recognition);
        ++n;
      }
    std::printf(n ? "\n" : " none\n");
  }
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) {
    std::fprintf(stderr, "usage: segment_mosd DIR [--prefix learn|test] [--variant NAME] [--threads N]\n");
    return 1;
  }
  const std::filesystem::path dir = argv[1];
  std::string prefix = "learn", variant = "default";
  int threads = 1;
  double plane_threshold = 0.0, merge_threshold = 0.0;  // 0: the defaults
  for (int i = 2; i + 1 < argc; i += 2) {
    const std::string a = argv[i];
    if (a == "--prefix") prefix = argv[i + 1];
    else if (a == "--variant") variant = argv[i + 1];
    else if (a == "--threads") threads = std::atoi(argv[i + 1]);
    else if (a == "--plane-threshold") plane_threshold = std::atof(argv[i + 1]);
    else if (a == "--merge-threshold") merge_threshold = std::atof(argv[i + 1]);
    else {
      std::fprintf(stderr, "segment_mosd: unknown option %s\n", a.c_str());
      return 1;
    }
  }
  const svkit::ThreadLimit limit(threads);
  std::vector<std::string> methods = {"svkit mOSD sizes", "svkit automatic sizes"};
#ifdef SVKIT_SEGMENT_MOSD_PCL
  methods.push_back("PCL LCCP");
#endif

  std::vector<Row> rows;
  bool warm = false;  // one untimed run of each method first (thread pool, allocator, caches)
  for (int id = 0; id < 100; ++id) {
    const std::filesystem::path file = dir / (prefix + std::to_string(id) + ".pcd");
    if (!std::filesystem::exists(file)) continue;
    const svkit::PointCloud cloud = svkit::read_point_cloud(file.string());
    if (!warm) {
      warm = true;
      svkit::SegmentParams w = variant_params(variant);
      (void)run_svkit(cloud, w);
#ifdef SVKIT_SEGMENT_MOSD_PCL
      std::size_t n = 0;
      (void)svkit_bench::pcl_segment_cloud(svkit_bench::to_pcl_xyz(cloud), n);
#endif
    }
    Row row;
    row.id = id;
    row.category = category(prefix, id);
    row.points = cloud.size();
    svkit::SegmentParams p = variant_params(variant);
    if (plane_threshold > 0.0) p.plane_threshold = plane_threshold;
    if (merge_threshold > 0.0) p.merge.threshold = merge_threshold;
    p.voxel_size = 0.0075;
    p.seed_size = 0.03;
    row.runs.push_back(run_svkit(cloud, p));
    p.voxel_size = 0.0;
    p.seed_size = 0.0;
    row.runs.push_back(run_svkit(cloud, p));
#ifdef SVKIT_SEGMENT_MOSD_PCL
    const auto xyz = svkit_bench::to_pcl_xyz(cloud);
    std::size_t segments = 0;
    const auto t0 = std::chrono::steady_clock::now();
    const std::vector<std::int32_t> labels = svkit_bench::pcl_segment_cloud(xyz, segments);
    row.runs.push_back(score(cloud, labels, elapsed_ms(t0), segments));
#endif
    rows.push_back(row);
  }
  if (rows.empty()) {
    std::fprintf(stderr, "segment_mosd: no %sN.pcd in %s\n", prefix.c_str(), dir.string().c_str());
    return 2;
  }

  std::printf("variant %s, %d thread(s)\n\n| scene | category | points |", variant.c_str(), threads);
  for (const auto& m : methods) std::printf(" %s P / RR / segs / ms |", m.c_str());
  std::printf("\n|---|---|---|");
  for (std::size_t i = 0; i < methods.size(); ++i) std::printf("---|");
  std::printf("\n");
  for (const Row& r : rows) {
    std::printf("| %s%d | %s | %zu |", prefix.c_str(), r.id, r.category.c_str(), r.points);
    for (const Figures& f : r.runs)
      std::printf(" %.3f / %.3f / %zu / %.0f |", f.precision, f.recognition, f.segments, f.ms);
    std::printf("\n");
  }
  print_means(rows, methods, "even-numbered scenes (tuned on)", 0);
  print_means(rows, methods, "odd-numbered scenes (reported only)", 1);
  print_means(rows, methods, "all scenes", -1);
  return 0;
}
