// The accuracy tables of doc/segment.md: S2 Table 3's rows on
// synthetic piles (synth_bin, tee and elbow, 8 + (3 seed mod 7) parts, mm,
// voxel 2, seed 8) and on the mOSD scenes of data/tabletop (voxel 0.0075,
// seed 0.03), scored with score_segmentation. Not a timing benchmark.
//
//   segment_piles [first_seed last_seed]    (default 1 6)
//
// Per row: P = mean over the piles of the mean precision (min = worst pile),
// RR / RR+ pooled over all parts (RR worst pile), segs = predicted segments
// per pile, kept = labelled share of the supervoxel points; then the full
// method per pile (P / RR / RR+ / segs, and the same without the bridge and
// with the straight bridge only), and
// the mOSD scenes (P / RR / RR+ / segs).
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "svkit/eval.h"
#include "svkit/io.h"
#include "svkit/segment.h"
#include "svkit/synth_bin.h"

namespace {

using namespace svkit;

struct Row {
  const char* name;
  SegmentMethod method;
  bool mls;
  MergeMethod merge;
  bool rejoin;
  bool bridge;
  bool junctions = true;
};

SegmentParams row_params(const Row& row, double voxel, double seed) {
  SegmentParams p;
  p.voxel_size = voxel;
  p.seed_size = seed;
  p.method = row.method;
  p.mls.enabled = row.mls;
  p.merge.method = row.merge;
  p.rejoin = row.rejoin;
  p.bridge.enabled = row.bridge;
  p.bridge.junctions = row.junctions;
  return p;
}

std::string score_text(const SegmentationScore& s) {
  char b[96];
  std::snprintf(b, sizeof b, "%.3f / %.2f / %.2f / %zu", s.mean_precision, s.recognition_rate,
                s.recognition_rate_with_recall, s.pred_segments);
  return b;
}

}  // namespace

int main(int argc, char** argv) {
  const int first = argc > 2 ? std::atoi(argv[1]) : 1;
  const int last = argc > 2 ? std::atoi(argv[2]) : 6;
  const Row rows[] = {
      {"Euclidean clustering", SegmentMethod::Euclidean, true, MergeMethod::Fused, true, true},
      {"VCCS-style + LCCP", SegmentMethod::Supervoxels, false, MergeMethod::Lccp, true, true},
      {"VCCS-style + fused merging", SegmentMethod::Supervoxels, false, MergeMethod::Fused, true, true},
      {"MLS over-segmentation + LCCP", SegmentMethod::Supervoxels, true, MergeMethod::Lccp, true, true},
      {"full method, S2's dropping (--no-rejoin --no-bridge)", SegmentMethod::Supervoxels, true, MergeMethod::Fused, false, false},
      {"full method without the bridge (--no-bridge)", SegmentMethod::Supervoxels, true, MergeMethod::Fused, true, false},
      {"full method, straight bridge only (--no-junction)", SegmentMethod::Supervoxels, true, MergeMethod::Fused, true, true, false},
      {"full method (defaults)", SegmentMethod::Supervoxels, true, MergeMethod::Fused, true, true},
  };
  std::vector<SynthBinScene> piles;
  std::vector<std::string> names;
  for (const BinPart part : {BinPart::Tee, BinPart::Elbow})
    for (int s = first; s <= last; ++s) {
      SynthBinParams bp;
      bp.part = part;
      bp.seed = static_cast<std::uint64_t>(s);
      bp.parts = 8 + (3 * s) % 7;
      piles.push_back(synth_bin(bp));
      names.push_back(std::string(to_string(part)) + " " + std::to_string(s) + " (" + std::to_string(bp.parts) + ")");
    }
  std::printf("Piles seeds %d-%d (%zu piles)\n| method | P (min) | RR (worst pile) | RR+ | segs | kept |\n|---|---|---|---|---|---|\n",
              first, last, piles.size());
  std::vector<std::vector<std::string>> per_pile(piles.size());
  for (const Row& row : rows) {
    double psum = 0.0, pmin = 1.0, rrmin = 1.0, kept = 0.0;
    std::size_t parts = 0, rr = 0, rrp = 0, segs = 0;
    for (std::size_t i = 0; i < piles.size(); ++i) {
      const SegmentResult r = segment_instances(piles[i].cloud, row_params(row, 2.0, 8.0));
      const SegmentationScore s = score_segmentation(piles[i].cloud.labels, r.labels);
      const auto n = static_cast<double>(s.gt_instances);
      psum += s.mean_precision;
      pmin = std::min(pmin, s.mean_precision);
      rrmin = std::min(rrmin, s.recognition_rate);
      parts += s.gt_instances;
      rr += static_cast<std::size_t>(std::lround(s.recognition_rate * n));
      rrp += static_cast<std::size_t>(std::lround(s.recognition_rate_with_recall * n));
      segs += s.pred_segments;
      kept += r.kept_fraction();
      if (row.method == SegmentMethod::Supervoxels && row.mls && row.merge == MergeMethod::Fused && row.rejoin) per_pile[i].push_back(score_text(s));
    }
    const auto np = static_cast<double>(piles.size());
    std::printf("| %s | %.3f (%.3f) | %.3f (%.2f) | %.3f (%zu/%zu) | %.0f | %.3f |\n", row.name, psum / np, pmin,
                double(rr) / double(parts), rrmin, double(rrp) / double(parts), rrp, parts, double(segs) / np,
                kept / np);
    std::fflush(stdout);
  }
  std::printf("\nPer pile (P / RR / RR+ / segs)\n| pile (parts) | without the bridge | straight bridge only | full method |\n"
              "|---|---|---|---|\n");
  for (std::size_t i = 0; i < piles.size(); ++i)
    std::printf("| %s | %s | %s | %s |\n", names[i].c_str(), per_pile[i][0].c_str(), per_pile[i][1].c_str(),
                per_pile[i][2].c_str());
  std::printf("\nmOSD (P / RR / RR+ / segs)\n| method | test16 | test34 | test57 |\n|---|---|---|---|\n");
  std::vector<PointCloud> scenes;
  for (const int t : {16, 34, 57})
    scenes.push_back(read_point_cloud(std::string(SVKIT_DATA_DIR) + "/tabletop/test" + std::to_string(t) + ".pcd"));
  for (const Row& row : rows) {
    std::printf("| %s |", row.name);
    for (const PointCloud& c : scenes) {
      SegmentationScoreParams sp;
      sp.background_below = 10;
      const SegmentResult r = segment_instances(c, row_params(row, 0.0075, 0.03));
      std::printf(" %s |", score_text(score_segmentation(c.labels, r.labels, sp)).c_str());
    }
    std::printf("\n");
    std::fflush(stdout);
  }
  return 0;
}
