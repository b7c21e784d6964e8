// S2 merging (Eq. 13-20) and the LCCP baseline: per adjacent pair of
// non-empty patches a dissimilarity (fused) or a convexity verdict (LCCP),
// then union-find over the accepted pairs. Pairs are visited in ascending
// (s, t) order and the means of Eq. 20 are summed in that order, so the
// result is deterministic.
#include <algorithm>
#include <cmath>
#include <numbers>
#include <numeric>
#include <sstream>
#include <string>

#include <Eigen/Geometry>

#include "svkit/error.h"
#include "svkit/segment.h"

namespace svkit {
namespace {

std::string num(double v) {
  std::ostringstream s;
  s.precision(12);
  s << v;
  return s.str();
}

double angle_deg(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  const double na = a.norm(), nb = b.norm();
  if (na == 0.0 || nb == 0.0) return 0.0;
  const double c = std::clamp(a.dot(b) / (na * nb), -1.0, 1.0);
  return std::acos(c) * 180.0 / std::numbers::pi;
}

struct UnionFind {
  std::vector<std::uint32_t> parent;
  explicit UnionFind(std::size_t n) : parent(n) { std::iota(parent.begin(), parent.end(), 0u); }
  std::uint32_t find(std::uint32_t x) {
    while (parent[x] != x) x = parent[x] = parent[parent[x]];
    return x;
  }
  void unite(std::uint32_t a, std::uint32_t b) {
    a = find(a);
    b = find(b);
    if (a == b) return;
    if (a < b) parent[b] = a; else parent[a] = b;  // the root is the lowest id
  }
};

}  // namespace

std::string_view to_string(MergeMethod method) {
  switch (method) {
    case MergeMethod::Fused: return "fused";
    case MergeMethod::Lccp: return "lccp";
    case MergeMethod::Euclidean: return "euclidean";
  }
  return "?";
}

MergeMethod parse_merge_method(std::string_view name) {
  if (name == "fused") return MergeMethod::Fused;
  if (name == "lccp") return MergeMethod::Lccp;
  if (name == "euclidean") return MergeMethod::Euclidean;
  throw InvalidArgument("segment: unknown merge method '" + std::string(name) + "' (fused, lccp or euclidean)");
}

void MergeParams::validate() const {
  if (method != MergeMethod::Fused && method != MergeMethod::Lccp && method != MergeMethod::Euclidean)
    throw InvalidArgument("segment: unknown merge method " + std::to_string(static_cast<int>(method)));
  if (!(threshold > 0.0) || !std::isfinite(threshold))
    throw InvalidArgument("segment: merge threshold must be finite and > 0, got " + num(threshold));
  if (!(concavity_tolerance_deg >= 0.0 && concavity_tolerance_deg <= 90.0))
    throw InvalidArgument("segment: concavity tolerance must be in [0, 90] degrees, got " + num(concavity_tolerance_deg));
}

bool is_convex(const Eigen::Vector3d& xs, const Eigen::Vector3f& ns_f, const Eigen::Vector3d& xt,
               const Eigen::Vector3f& nt_f, double concavity_tolerance_deg, bool sanity_criterion) {
  const Eigen::Vector3d ns = ns_f.cast<double>(), nt = nt_f.cast<double>();
  const Eigen::Vector3d d = xs - xt;  // target -> source
  const double normal_angle = angle_deg(ns, nt);
  if (d.squaredNorm() == 0.0) return normal_angle < concavity_tolerance_deg;
  if (sanity_criterion) {
    // A connection nearly along the intersection line of the two tangent
    // planes is singular: its convexity is not observable (LCCP, Stein 2014).
    const Eigen::Vector3d line = ns.cross(nt);
    if (line.squaredNorm() > 0.0) {
      const double a = angle_deg(line, d);
      const double min_a = std::min(a, 180.0 - a);
      const double thr = 60.0 / (1.0 + std::exp(-0.25 * (normal_angle - 25.0)));
      if (min_a < thr) return false;
    }
  }
  if (angle_deg(d, ns) - angle_deg(d, nt) <= 0.0) return true;  // normals open away from each other
  return normal_angle < concavity_tolerance_deg;
}

MergeResult merge_patches(const Patches& patches, double seed_size, const MergeParams& params) {
  params.validate();
  if (params.method == MergeMethod::Euclidean)
    throw InvalidArgument("segment: Euclidean clustering works on voxels, not patches (segment_instances runs it)");
  if (!(seed_size > 0.0) || !std::isfinite(seed_size))
    throw InvalidArgument("segment: seed size must be finite and > 0, got " + num(seed_size));
  const std::size_t k = patches.size();
  if (patches.adjacency.offsets.size() != k + 1 && !(k == 0 && patches.adjacency.offsets.empty()))
    throw InvalidArgument("segment: patch adjacency does not match the patches");
  MergeResult out;
  struct Pair {
    std::uint32_t s, t;
    double dg, dd;
    bool convex;
  };
  std::vector<Pair> pairs;
  for (std::size_t s = 0; s < k; ++s) {
    if (patches.points[s] == 0) continue;
    for (const std::uint32_t t : patches.adjacency.of(s)) {
      if (t <= s || patches.points[t] == 0) continue;
      const Eigen::Vector3d& xs = patches.centroids[s];
      const Eigen::Vector3d& xt = patches.centroids[t];
      const Eigen::Vector3d ns = patches.normals[s].cast<double>(), nt = patches.normals[t].cast<double>();
      const Eigen::Vector3d c = xt - xs;
      const double len = c.norm();
      const Eigen::Vector3d cu = len > 0.0 ? Eigen::Vector3d(c / len) : Eigen::Vector3d::Zero();
      Pair p{static_cast<std::uint32_t>(s), t, 0.0, len / seed_size, false};
      p.convex = is_convex(xs, patches.normals[s], xt, patches.normals[t], params.concavity_tolerance_deg,
                           params.sanity_criterion);
      p.dg = (ns.cross(nt).norm() + std::abs(ns.dot(cu)) + std::abs(nt.dot(cu))) / 3.0;  // Eq. 13-15
      if (p.convex) p.dg *= 0.5;                                                          // Eq. 16
      pairs.push_back(p);
    }
  }
  out.pairs = pairs.size();
  double mu_g = 0.0, mu_d = 0.0;
  for (const Pair& p : pairs) {
    mu_g += p.dg;
    mu_d += p.dd;
    out.convex_pairs += p.convex ? 1 : 0;
  }
  if (!pairs.empty()) {
    mu_g /= static_cast<double>(pairs.size());
    mu_d /= static_cast<double>(pairs.size());
  }
  out.lambda = mu_g + mu_d > 0.0 ? mu_g / (mu_d + mu_g) : 0.5;  // Eq. 20
  UnionFind uf(k);
  for (const Pair& p : pairs) {
    bool merge = false;
    if (params.method == MergeMethod::Lccp) {
      merge = p.convex;
    } else {
      const double delta = (1.0 - out.lambda) * p.dg + out.lambda * p.dd;  // Eq. 17
      merge = delta < params.threshold;
    }
    if (merge) {
      uf.unite(p.s, p.t);
      ++out.merged_pairs;
    }
  }
  out.patch_instance.assign(k, -1);
  std::vector<std::int32_t> root_id(k, -1);
  for (std::size_t s = 0; s < k; ++s) {
    if (patches.points[s] == 0) continue;
    const std::uint32_t r = uf.find(static_cast<std::uint32_t>(s));
    if (root_id[r] < 0) root_id[r] = static_cast<std::int32_t>(out.instances++);
    out.patch_instance[s] = root_id[r];
  }
  return out;
}

}  // namespace svkit
