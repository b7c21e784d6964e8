// The synthetic-pile localisation figures of doc/registration.md:
// synth_bin piles (tee and elbow, 10 parts, mm), each segmented by svkit's own
// segment_instances (voxel 2, seed 8, as `svkit localize --segment
// --segment-voxel 2 --segment-seed 8`) and, for comparison, with the
// ground-truth labels; every instance registered to the part's template
// (localize_instances: voxel 2, normals 6, FPFH 12 mm, viewpoint 0,0,700, as
// the CLI with `--voxel 2 --normal-radius 6 --feature-radius 12 --viewpoint
// 0,0,700`). A part with more than 30 % of its surface seen counts as found
// when some registered instance's pose is within 2 mm / 5 degrees of its true
// pose, modulo the part's symmetries (pose_error). Not a timing benchmark: the
// milliseconds are one run's wall time.
//
//   localize_piles [first_seed last_seed [outward]]    (default 1 3)
//
// With `outward`, the segment normals point away from each segment's
// centroid instead of facing the camera (SegmentNormals::Outward, what
// `svkit localize` does for a file that stores no viewpoint).
//
// Per pile and labels source: found / parts with > 30 % seen, all parts
// found, instances, high registration rate (share of the instances with
// fitness MSE < 1.2 mm^2), segmentation and localisation ms.
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "svkit/registration.h"
#include "svkit/segment.h"
#include "svkit/synth_bin.h"

namespace {

using namespace svkit;
using Clock = std::chrono::steady_clock;

double ms_between(Clock::time_point a, Clock::time_point b) {
  return std::chrono::duration<double, std::milli>(b - a).count();
}

struct Found {
  std::size_t visible = 0, visible_found = 0, all_found = 0;
};

Found score(const SynthBinScene& pile, const LocalizeResult& r) {
  Found f;
  for (std::size_t k = 0; k < pile.poses.size(); ++k) {
    bool found = false;
    for (const InstancePose& in : r.instances) {
      if (!in.success) continue;
      const PoseError e = pose_error(in.pose, pile.poses[k], pile.part_template.symmetries);
      if (e.translation <= 2.0 && e.rotation_deg <= 5.0) {
        found = true;
        break;
      }
    }
    const bool visible = pile.visible_fraction[k] > 0.3;
    f.visible += visible;
    f.visible_found += visible && found;
    f.all_found += found;
  }
  return f;
}

}  // namespace

int main(int argc, char** argv) {
  const int first = argc > 2 ? std::atoi(argv[1]) : 1;
  const int last = argc > 2 ? std::atoi(argv[2]) : 3;
  LocalizeParams lp;
  lp.registration.voxel_size = 2.0;
  lp.registration.normal_radius = 6.0;
  lp.registration.feature_radius = 12.0;
  lp.viewpoint = Eigen::Vector3d(0.0, 0.0, 700.0);
  if (argc > 3 && std::string(argv[3]) == "outward") lp.segment_normals = SegmentNormals::Outward;
  SegmentParams sp;
  sp.voxel_size = 2.0;
  sp.seed_size = 8.0;
  std::printf("| pile | labels | found (> 30 %% seen) | found (all) | instances | high rate | segment ms | localize ms |\n"
              "|---|---|---|---|---|---|---|---|\n");
  Found sum_seg, sum_gt;
  for (const BinPart part : {BinPart::Tee, BinPart::Elbow})
    for (int s = first; s <= last; ++s) {
      SynthBinParams bp;
      bp.part = part;
      bp.seed = static_cast<std::uint64_t>(s);
      bp.parts = 10;
      const SynthBinScene pile = synth_bin(bp);
      const auto t0 = Clock::now();
      const SegmentResult seg = segment_instances(pile.cloud, sp);
      const auto t1 = Clock::now();
      for (const bool own : {true, false}) {
        const auto t2 = Clock::now();
        const LocalizeResult r = localize_instances(pile.cloud, own ? seg.labels : pile.cloud.labels,
                                                    pile.part_template.cloud, lp);
        const auto t3 = Clock::now();
        const Found f = score(pile, r);
        Found& sum = own ? sum_seg : sum_gt;
        sum.visible += f.visible;
        sum.visible_found += f.visible_found;
        sum.all_found += f.all_found;
        std::printf("| %s %d | %s | %zu / %zu | %zu / %zu | %zu | %.2f | %s | %.0f |\n", std::string(to_string(part)).c_str(),
                    s, own ? "svkit segment" : "ground truth", f.visible_found, f.visible, f.all_found,
                    pile.poses.size(), r.instances.size(), r.high_registration_rate,
                    own ? std::to_string(static_cast<long>(ms_between(t0, t1))).c_str() : "-", ms_between(t2, t3));
        std::fflush(stdout);
      }
    }
  std::printf("\nAll piles: svkit segment %zu / %zu parts with > 30 %% seen found (%zu in all); ground truth %zu / %zu "
              "(%zu in all)\n",
              sum_seg.visible_found, sum_seg.visible, sum_seg.all_found, sum_gt.visible_found, sum_gt.visible,
              sum_gt.all_found);
  return 0;
}
