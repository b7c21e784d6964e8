// SAC-IA (registration.h): sample consensus over FPFH correspondences
// (Rusu et al. 2009, as PCL's SampleConsensusInitialAlignment), with two
// speed-ups that do not change which hypothesis wins among those scored:
//  - pre-rejection of samples whose source and target edge lengths disagree
//    (a rigid motion keeps distances), before any scoring;
//  - scoring that stops as soon as a hypothesis' partial error exceeds the
//    worst of the kept candidates of the previous blocks (errors only grow,
//    so such a hypothesis could not have been kept).
// Hypotheses are drawn sequentially from a local std::mt19937_64 (svkit's own
// integer conversion, not std::uniform_int_distribution, so the draws are the
// same with any standard library), collected in blocks, scored in parallel,
// and the best `candidates` distinct ones kept by (error, draw order): the
// result does not depend on the thread count. The early stop is checked
// after each block.
#include <algorithm>
#include <cmath>
#include <limits>
#include <random>
#include <sstream>
#include <string>

#include <Eigen/Geometry>
#include <Eigen/LU>

#include "core/json_internal.h"
#include "core/parallel_internal.h"
#include "core/text_internal.h"
#include "svkit/error.h"
#include "svkit/registration.h"

namespace svkit {
namespace {

constexpr std::size_t kBlock = 32;            // hypotheses scored per parallel block
constexpr int kSampleAttempts = 100;          // per sample point, to meet min_sample_distance
constexpr double kCollinear = 1e-3;           // |cross| / (|a||b|) below this: degenerate sample

using detail::format_number;

// Uniform integer in [0, n) from 64 random bits (multiply-shift; bias < n / 2^64).
inline std::size_t draw(std::mt19937_64& rng, std::size_t n) {
  return static_cast<std::size_t>((static_cast<unsigned __int128>(rng()) * n) >> 64);
}

inline double loss(double d2, double thr, RobustLoss kind) {
  if (kind == RobustLoss::Truncated) return 0.5 * std::min(d2, thr * thr);
  if (d2 <= thr * thr) return 0.5 * d2;
  return thr * (std::sqrt(d2) - 0.5 * thr);
}

struct Hypothesis {
  Eigen::Matrix4d pose;
  int draw_index = 0;
  bool complete = false;
  double error_sum = 0.0;
  double inlier_d2 = 0.0;
  std::size_t inliers = 0;
};

}  // namespace

void SacIaParams::validate() const {
  if (samples < 3) throw InvalidArgument("sac_ia: samples must be >= 3, got " + std::to_string(samples));
  if (correspondence_k < 1)
    throw InvalidArgument("sac_ia: correspondence_k must be >= 1, got " + std::to_string(correspondence_k));
  if (!(min_sample_distance >= 0.0) || !std::isfinite(min_sample_distance))
    throw InvalidArgument("sac_ia: min_sample_distance must be finite and >= 0, got " + format_number(min_sample_distance));
  if (loss != RobustLoss::Huber && loss != RobustLoss::Truncated)
    throw InvalidArgument("sac_ia: unknown loss " + std::to_string(static_cast<int>(loss)));
  if (max_iterations < 1)
    throw InvalidArgument("sac_ia: max_iterations must be >= 1, got " + std::to_string(max_iterations));
  if (!(edge_similarity >= 0.0 && edge_similarity < 1.0))
    throw InvalidArgument("sac_ia: edge_similarity must be in [0, 1), got " + format_number(edge_similarity));
  if (!(stop_inlier_fraction > 0.0 && stop_inlier_fraction <= 1.0))
    throw InvalidArgument("sac_ia: stop_inlier_fraction must be in (0, 1], got " + format_number(stop_inlier_fraction));
  if (candidates < 1) throw InvalidArgument("sac_ia: candidates must be >= 1, got " + std::to_string(candidates));
  if (max_score_points < 3)
    throw InvalidArgument("sac_ia: max_score_points must be >= 3, got " + std::to_string(max_score_points));
}

std::string SacIaParams::to_json() const {
  return detail::json_text({
      {"seed", seed}, {"samples", samples}, {"correspondence_k", correspondence_k},
      {"min_sample_distance", min_sample_distance},
      {"loss", loss == RobustLoss::Huber ? "huber" : "truncated"}, {"max_iterations", max_iterations},
      {"edge_similarity", edge_similarity}, {"stop_inlier_fraction", stop_inlier_fraction},
      {"max_score_points", max_score_points}, {"candidates", candidates}});
}

SacIaResult sac_ia(const PreparedCloud& source, const PreparedCloud& target, double max_correspondence_distance,
                   const SacIaParams& params) {
  params.validate();
  if (!(max_correspondence_distance > 0.0) || !std::isfinite(max_correspondence_distance))
    throw InvalidArgument("sac_ia: max_correspondence_distance must be finite and > 0, got " +
                          format_number(max_correspondence_distance));
  if (source.features.size() != source.keypoints.size())
    throw InvalidArgument("sac_ia: " + std::to_string(source.features.size()) + " source descriptors for " +
                          std::to_string(source.keypoints.size()) + " keypoints");
  if (target.features.size() != target.keypoints.size() || target.feature_index.size() != target.features.size())
    throw InvalidArgument("sac_ia: the target needs one descriptor per keypoint and its FeatureIndex "
                          "(PrepareParams::build_feature_index)");
  SacIaResult res;
  const auto ns = static_cast<std::size_t>(params.samples);
  std::vector<std::uint32_t> valid;  // source keypoint slots with a descriptor
  for (std::size_t k = 0; k < source.keypoints.size(); ++k)
    if (is_valid(source.features[k])) valid.push_back(static_cast<std::uint32_t>(k));
  if (valid.size() < ns || target.feature_index.size() < 1 || target.index.size() < 3) {
    res.message = "sac_ia: " + std::to_string(valid.size()) + " source keypoints with a descriptor and " +
                  std::to_string(target.feature_index.size()) + " target descriptors; at least " +
                  std::to_string(ns) + " and 1 are needed (too few points, or the feature radius holds no "
                  "neighbours)";
    return res;
  }

  // Candidate target keypoints of every valid source keypoint.
  const auto kc = static_cast<std::size_t>(params.correspondence_k);
  std::vector<std::vector<std::uint32_t>> cand(valid.size());
  detail::parallel_for(detail::Range<std::size_t>(0, valid.size(), 32), [&](const detail::Range<std::size_t>& rg) {
    std::vector<float> d;
    for (std::size_t v = rg.begin(); v != rg.end(); ++v) target.feature_index.knn(source.features[valid[v]], kc, cand[v], d);
  });

  // Points scored: an even stride over the source, in a seeded shuffled order
  // (so that a partial error is representative and bad hypotheses stop early).
  std::mt19937_64 rng(params.seed);
  std::vector<Eigen::Vector3d> score;
  {
    const std::size_t n = source.points.size();
    const std::size_t stride = std::max<std::size_t>(1, (n + params.max_score_points - 1) / params.max_score_points);
    for (std::size_t i = 0; i < n; i += stride) score.push_back(source.points[i]);
    for (std::size_t i = score.size(); i > 1; --i) std::swap(score[i - 1], score[draw(rng, i)]);
  }
  res.scored_points = score.size();

  const auto& sp = source.points;
  const auto tp = target.index.points();
  const double thr = max_correspondence_distance;
  const double thr2 = thr * thr;
  const double min_d2 = params.min_sample_distance * params.min_sample_distance;
  const double sim = params.edge_similarity;
  const int max_it = params.max_iterations;
  // The grid gives the nearest target point within its reach; beyond it the
  // truncated loss is constant and Huber asks the kd-tree.
  const bool grid = !target.nearest.empty() && target.nearest.max_distance() >= thr &&
                    target.nearest.size() == target.index.size();
  const bool truncated = params.loss == RobustLoss::Truncated;

  // The best distinct hypotheses, ascending (error, draw order).
  const auto keep = static_cast<std::size_t>(params.candidates);
  std::vector<Hypothesis> top;
  const auto better = [](const Hypothesis& a, const Hypothesis& b) {
    return a.error_sum < b.error_sum || (a.error_sum == b.error_sum && a.draw_index < b.draw_index);
  };
  const double same_t = 2.0 * max_correspondence_distance;
  const auto offer = [&](const Hypothesis& h) {
    for (std::size_t i = 0; i < top.size(); ++i) {
      const PoseDifference d = pose_difference(top[i].pose, h.pose);
      if (d.rotation_deg < 10.0 && d.translation < same_t) {  // the same pose: keep the better one
        if (better(h, top[i])) {
          top.erase(top.begin() + static_cast<std::ptrdiff_t>(i));
          break;
        }
        return;
      }
    }
    top.insert(std::upper_bound(top.begin(), top.end(), h, better), h);
    if (top.size() > keep) top.pop_back();
  };
  std::vector<Hypothesis> block;
  std::vector<std::size_t> pick(ns);
  std::vector<Eigen::Vector3d> ps(ns), qs(ns);
  int drawn = 0;
  while (drawn < max_it) {
    block.clear();
    while (block.size() < kBlock && drawn < max_it) {
      ++drawn;
      // Sample source keypoints at least min_sample_distance apart.
      bool ok = true;
      for (std::size_t s = 0; s < ns && ok; ++s) {
        bool placed = false;
        for (int a = 0; a < kSampleAttempts && !placed; ++a) {
          const std::size_t c = draw(rng, valid.size());
          const Eigen::Vector3d& p = sp[source.keypoints[valid[c]]];
          placed = true;
          for (std::size_t t = 0; t < s && placed; ++t)
            if (pick[t] == c || (sp[source.keypoints[valid[pick[t]]]] - p).squaredNorm() < min_d2) placed = false;
          if (placed) pick[s] = c;
        }
        ok = placed;
      }
      if (!ok) continue;
      for (std::size_t s = 0; s < ns; ++s) {
        const auto& cs = cand[pick[s]];
        const std::uint32_t tk = cs[draw(rng, cs.size())];
        ps[s] = sp[source.keypoints[valid[pick[s]]]];
        qs[s] = tp[target.keypoints[tk]];
      }
      // Pre-rejection on edge lengths.
      if (sim > 0.0) {
        for (std::size_t a = 0; a < ns && ok; ++a)
          for (std::size_t b = a + 1; b < ns && ok; ++b) {
            const double ds = (ps[a] - ps[b]).norm(), dt = (qs[a] - qs[b]).norm();
            const double hi = std::max(ds, dt);
            if (!(hi > 0.0) || std::min(ds, dt) < sim * hi) ok = false;
          }
        if (!ok) continue;
      }
      // Degenerate (collinear) source samples give no rotation.
      const Eigen::Vector3d e1 = ps[1] - ps[0], e2 = ps[2] - ps[0];
      if (!(e1.cross(e2).norm() > kCollinear * e1.norm() * e2.norm())) continue;
      Hypothesis h;
      h.pose = rigid_transform(ps, qs);
      h.draw_index = drawn;
      block.push_back(h);
    }
    if (block.empty()) continue;
    // Snapshot: the same for every thread count.
    const double bound = top.size() < keep ? std::numeric_limits<double>::infinity() : top.back().error_sum;
    detail::parallel_for(detail::Range<std::size_t>(0, block.size(), 1), [&](const detail::Range<std::size_t>& rg) {
      std::vector<std::uint32_t> idx;
      std::vector<double> dd;
      for (std::size_t b = rg.begin(); b != rg.end(); ++b) {
        Hypothesis& h = block[b];
        const Eigen::Matrix3d r = h.pose.topLeftCorner<3, 3>();
        const Eigen::Vector3d t = h.pose.topRightCorner<3, 1>();
        double sum = 0.0, in_d2 = 0.0;
        std::size_t in = 0;
        bool aborted = false;
        for (const auto& p : score) {
          const Eigen::Vector3d q = r * p + t;
          double d2 = 0.0;
          std::uint32_t j = 0;
          if (grid && target.nearest.nearest(q, j, d2)) {
            // the exact nearest (within the grid's reach >= thr)
          } else if (grid && truncated) {
            d2 = std::numeric_limits<double>::infinity();  // beyond thr: its value does not matter
          } else {
            target.index.knn(q, 1, idx, dd);
            d2 = dd[0];
          }
          sum += loss(d2, thr, params.loss);
          if (d2 <= thr2) {
            ++in;
            in_d2 += d2;
          }
          if (sum > bound) {
            aborted = true;
            break;
          }
        }
        h.complete = !aborted;
        h.error_sum = sum;
        h.inliers = in;
        h.inlier_d2 = in_d2;
      }
    });
    res.hypotheses += static_cast<int>(block.size());
    for (const auto& h : block)
      if (h.complete) offer(h);
    if (!top.empty() && static_cast<double>(top.front().inliers) >= params.stop_inlier_fraction * static_cast<double>(score.size()))
      break;
  }
  res.iterations = drawn;
  if (top.empty()) {
    res.message = "sac_ia: no hypothesis in " + std::to_string(drawn) +
                  " samples passed the edge-length pre-rejection (no consistent correspondences)";
    return res;
  }
  const Hypothesis& best = top.front();
  res.success = true;
  res.pose = best.pose;
  for (const auto& h : top) res.candidates.push_back(h.pose);
  res.error = best.error_sum / static_cast<double>(score.size());
  res.inliers = best.inliers;
  res.fitness_mse = best.inliers ? best.inlier_d2 / static_cast<double>(best.inliers) : 0.0;
  return res;
}

}  // namespace svkit
