// S2 merging (Eq. 13-20) and the LCCP baseline: per adjacent pair of
// non-empty patches a dissimilarity (fused) or a convexity verdict (LCCP),
// then union-find over the accepted pairs. Pairs are visited in ascending
// (s, t) order and the means of Eq. 20 are summed in that order, so the
// result is deterministic. Then the occlusion bridge (not in S2): pieces of
// one cylinder on both sides of a nearer occluder are joined.
#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <numbers>
#include <numeric>
#include <optional>
#include <string>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>

#include "core/json_internal.h"
#include "core/text_internal.h"
#include "segment/segment_internal.h"
#include "core/union_find.h"
#include "svkit/error.h"
#include "svkit/segment.h"

namespace svkit {
namespace {

using detail::format_number;

double angle_deg(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  const double na = a.norm(), nb = b.norm();
  if (na == 0.0 || nb == 0.0) return 0.0;
  const double c = std::clamp(a.dot(b) / (na * nb), -1.0, 1.0);
  return std::acos(c) * 180.0 / std::numbers::pi;
}

using UnionFind = detail::UnionFind<std::uint32_t>;

// A cylinder fitted to voxel centroids and normals: the axis is the direction
// the normals are perpendicular to (smallest eigenvector of sum n n^T), the
// radius and axis position a circle fit (Kasa) of the centroids projected
// across the axis.
struct Cylinder {
  bool ok = false;
  Eigen::Vector3d axis = Eigen::Vector3d::UnitZ();
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();  ///< on the axis, at the points' mean
  double radius = 0.0, rms = 0.0, radial = 0.0;
  double t0 = 0.0, t1 = 0.0;                         ///< extent along the axis, relative to centre
};

Cylinder fit_cylinder(std::span<const Eigen::Vector3d> c, std::span<const Eigen::Vector3f> n,
                      const Eigen::Vector3d* axis_hint = nullptr) {
  Cylinder out;
  const std::size_t m = c.size();
  if (m < 6) return out;
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  Eigen::Matrix3d nn = Eigen::Matrix3d::Zero();
  for (std::size_t i = 0; i < m; ++i) {
    mean += c[i];
    const Eigen::Vector3d ni = n[i].cast<double>();
    nn.noalias() += ni * ni.transpose();
  }
  mean /= static_cast<double>(m);
  nn /= static_cast<double>(m);
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(nn);
  // Normals that all point one way (a plane) or in all directions (a sphere)
  // do not define an axis.
  if (es.eigenvalues()(1) < 0.03 || es.eigenvalues()(0) > 0.25 * es.eigenvalues()(1)) return out;
  Eigen::Vector3d axis = es.eigenvectors().col(0);
  if (axis_hint && axis.dot(*axis_hint) < 0.0) axis = -axis;
  const Eigen::Vector3d e1 = axis.unitOrthogonal(), e2 = axis.cross(e1);
  Eigen::Matrix3d ata = Eigen::Matrix3d::Zero();
  Eigen::Vector3d atb = Eigen::Vector3d::Zero();
  for (std::size_t i = 0; i < m; ++i) {
    const Eigen::Vector3d d = c[i] - mean;
    const Eigen::Vector3d a(d.dot(e1), d.dot(e2), 1.0);
    ata.noalias() += a * a.transpose();
    atb -= a * (a.x() * a.x() + a.y() * a.y());
  }
  const Eigen::LDLT<Eigen::Matrix3d> ldlt(ata);
  if (ldlt.info() != Eigen::Success) return out;
  const Eigen::Vector3d sol = ldlt.solve(atb);
  const double cx = -0.5 * sol(0), cy = -0.5 * sol(1);
  const double r2 = cx * cx + cy * cy - sol(2);
  if (!sol.allFinite() || !(r2 > 0.0)) return out;
  out.radius = std::sqrt(r2);
  double ss = 0.0, radial = 0.0;
  out.centre = mean + e1 * cx + e2 * cy;
  out.t0 = std::numeric_limits<double>::infinity();
  out.t1 = -out.t0;
  for (std::size_t i = 0; i < m; ++i) {
    const Eigen::Vector3d d = c[i] - out.centre;
    const double t = d.dot(axis);
    const Eigen::Vector3d rad = d - t * axis;
    const double dist = rad.norm();
    ss += (dist - out.radius) * (dist - out.radius);
    if (dist > 0.0) radial += n[i].cast<double>().dot(rad) / dist;
    out.t0 = std::min(out.t0, t);
    out.t1 = std::max(out.t1, t);
  }
  out.rms = std::sqrt(ss / static_cast<double>(m));
  out.radial = radial / static_cast<double>(m);
  out.axis = axis;
  out.ok = true;
  return out;
}

// The depth image of all points seen from the viewpoint: perspective, one
// pixel per voxel size at the depth of the scene's centre; each pixel keeps
// its nearest point's depth and instance.
struct DepthImage {
  Eigen::Vector3d eye, dir, e1, e2;
  double focal = 1.0;  // [pixels per unit of lateral offset per unit depth]
  std::int64_t u0 = 0, v0 = 0, w = 0, h = 0;
  std::vector<float> depth;
  std::vector<std::int32_t> owner;
  bool project(const Eigen::Vector3d& p, std::int64_t& u, std::int64_t& v, double& z) const {
    const Eigen::Vector3d q = p - eye;
    z = q.dot(dir);
    if (!(z > 0.0)) return false;
    const double fu = std::floor(focal * q.dot(e1) / z), fv = std::floor(focal * q.dot(e2) / z);
    if (!(std::abs(fu) < 1e9 && std::abs(fv) < 1e9)) return false;  // far outside any image (and no overflow)
    u = static_cast<std::int64_t>(fu);
    v = static_cast<std::int64_t>(fv);
    return true;
  }
  [[nodiscard]] std::int64_t at(std::int64_t u, std::int64_t v) const {
    u -= u0;
    v -= v0;
    return u < 0 || v < 0 || u >= w || v >= h ? -1 : v * w + u;
  }
};

DepthImage depth_image(std::span<const Eigen::Vector3d> points, std::span<const std::int32_t> point_instance,
                       const Eigen::Vector3d& eye, const Eigen::Vector3d& target, double pixel) {
  DepthImage img;
  img.eye = eye;
  img.dir = (target - eye).normalized();
  img.e1 = img.dir.unitOrthogonal();
  img.e2 = img.dir.cross(img.e1);
  img.focal = (target - eye).norm() / pixel;
  // The image covers the labelled points (the samples lie between instances),
  // at most kCap pixels from the centre each way.
  constexpr std::int64_t kCap = 1 << 11;
  auto inside = [&](const Eigen::Vector3d& p, std::int64_t& u, std::int64_t& v, double& z) {
    return p.allFinite() && img.project(p, u, v, z) && std::abs(u) <= kCap && std::abs(v) <= kCap;
  };
  // Two passes (bounds, then depths) instead of storing every projection.
  std::int64_t umin = kCap + 1, vmin = kCap + 1, umax = -kCap - 1, vmax = -kCap - 1;
  for (std::size_t i = 0; i < points.size(); ++i) {
    std::int64_t u = 0, v = 0;
    double z = 0.0;
    if (point_instance[i] < 0 || !inside(points[i], u, v, z)) continue;
    umin = std::min(umin, u);
    umax = std::max(umax, u);
    vmin = std::min(vmin, v);
    vmax = std::max(vmax, v);
  }
  if (umin > umax) return img;
  img.u0 = umin;
  img.v0 = vmin;
  img.w = umax - umin + 1;
  img.h = vmax - vmin + 1;
  img.depth.assign(static_cast<std::size_t>(img.w * img.h), std::numeric_limits<float>::infinity());
  img.owner.assign(img.depth.size(), -1);
  for (std::size_t i = 0; i < points.size(); ++i) {
    std::int64_t u = 0, v = 0;
    double z = 0.0;
    if (!inside(points[i], u, v, z)) continue;
    const std::int64_t at = img.at(u, v);
    if (at < 0) continue;
    const auto k = static_cast<std::size_t>(at);
    if (static_cast<float>(z) < img.depth[k]) {
      img.depth[k] = static_cast<float>(z);
      img.owner[k] = point_instance[i];
    }
  }
  return img;
}

bool piece_ok(const Cylinder& c, double voxel, double seed, const BridgeParams& p) {
  return c.ok && c.rms <= p.max_fit_rms * voxel && c.radial >= p.min_radial && c.radius >= p.min_radius * seed &&
         c.radius <= p.max_radius * seed;
}

// A hypothesised straight tube section: the cylinder about `axis` through
// `centre` of `radius`, between stations t0 and t1 along the axis.
struct Section {
  Eigen::Vector3d centre, axis;
  double t0 = 0.0, t1 = 0.0, radius = 0.0;
};

// Line-of-sight samples of hypothesised surfaces: how many lie behind a
// nearer point (occluded), and how many see the table or another surface
// behind them, or another instance than a or b at their depth (conflict).
struct Sight {
  std::size_t total = 0, occluded = 0, conflict = 0;
  [[nodiscard]] bool hidden(const BridgeParams& p) const {
    return total > 0 && double(occluded) >= p.min_occluded * double(total) &&
           double(conflict) <= p.max_conflict * double(total);
  }
};

// Samples the section every voxel / 2 on three lines of its surface facing the
// viewpoint (-45, 0, +45 degrees around the axis).
void look_at(const DepthImage& img, const Section& s, const Eigen::Vector3d& viewpoint, double voxel, std::int32_t a,
             std::int32_t b, Sight& sight) {
  const double tol = std::max(2.0 * voxel, 0.25 * s.radius);
  for (double t = s.t0 + 0.5 * voxel; t <= s.t1 - 0.5 * voxel; t += 0.5 * voxel) {
    const Eigen::Vector3d on_axis = s.centre + t * s.axis;
    Eigen::Vector3d up = viewpoint - on_axis;
    up -= up.dot(s.axis) * s.axis;
    if (up.squaredNorm() == 0.0) continue;
    up.normalize();
    const Eigen::Vector3d side = s.axis.cross(up);
    for (const double phi : {-0.25 * std::numbers::pi, 0.0, 0.25 * std::numbers::pi}) {
      const Eigen::Vector3d p = on_axis + s.radius * (std::cos(phi) * up + std::sin(phi) * side);
      std::int64_t u = 0, v = 0;
      double z = 0.0;
      ++sight.total;
      if (!img.project(p, u, v, z)) continue;
      const std::int64_t k = img.at(u, v);
      if (k < 0) continue;
      const double zp = img.depth[static_cast<std::size_t>(k)];
      if (!std::isfinite(zp)) continue;  // no return: unknown
      const std::int32_t o = img.owner[static_cast<std::size_t>(k)];
      if (zp < z - tol) ++sight.occluded;
      else if (zp > z + tol) ++sight.conflict;
      else if (o >= 0 && o != a && o != b) ++sight.conflict;
    }
  }
}

// The hidden sections of a tee junction of `run` and `branch`, or nothing
// when the two pieces do not form one: the axes are perpendicular (within
// max_junction_angle_deg) and meet (closest distance <= half the branch
// radius) at a junction X on the run's axis, outside the branch's extent; the
// branch is at most max_radius_ratio x thicker than the run and at least half
// as thick. The sections: the branch from its end to the run's surface, and
// the run from its end to the far side of the junction (X +- the branch
// radius) when the junction lies beyond the run piece; each at most max_gap
// radii of its tube long (as the straight bridge's hidden section). The
// junction must be hidden: the branch ends at least one voxel short of the
// run's surface, or the junction lies beyond the run piece.
std::optional<std::vector<Section>> junction(const Cylinder& run, const Cylinder& branch, double voxel,
                                             const BridgeParams& p) {
  if (branch.radius > p.max_radius_ratio * run.radius || 2.0 * branch.radius < run.radius) return std::nullopt;
  const double cos_ab = run.axis.dot(branch.axis);
  if (std::abs(cos_ab) > std::sin(p.max_junction_angle_deg * std::numbers::pi / 180.0)) return std::nullopt;
  // Closest points of the two axis lines.
  const Eigen::Vector3d w = run.centre - branch.centre;
  const double d = run.axis.dot(w), e = branch.axis.dot(w), den = 1.0 - cos_ab * cos_ab;
  const double s = (cos_ab * e - d) / den, tb = (e - cos_ab * d) / den;
  const Eigen::Vector3d x = run.centre + s * run.axis;
  if ((x - (branch.centre + tb * branch.axis)).norm() > 0.5 * branch.radius) return std::nullopt;
  std::vector<Section> out;
  // The branch: X beyond one of its ends; its hidden part ends at the run's surface.
  const double sign = tb > branch.t1 ? 1.0 : tb < branch.t0 ? -1.0 : 0.0;
  if (sign == 0.0) return std::nullopt;
  const double end = sign > 0.0 ? branch.t1 : branch.t0;
  // The branch's surface meets the run's no nearer to the run's axis than
  // sqrt(r_run^2 - r_branch^2) (its top and bottom lines): a branch piece
  // reaching farther is no branch of this run.
  const double reach = std::abs(tb - end);
  if (reach < std::sqrt(std::max(0.0, run.radius * run.radius - branch.radius * branch.radius)) - voxel)
    return std::nullopt;
  const double hidden = reach - run.radius;
  if (hidden > 0.0) out.push_back({branch.centre, branch.axis * sign, sign * end, sign * end + hidden, branch.radius});
  // The run: the junction spans s +- the branch radius; what of it lies
  // beyond the run piece is hidden too.
  const double j0 = s - branch.radius, j1 = s + branch.radius;
  if (j1 > run.t1) out.push_back({run.centre, run.axis, run.t1, j1, run.radius});
  if (j0 < run.t0) out.push_back({run.centre, run.axis, j0, run.t0, run.radius});
  // The junction itself must be hidden: a branch seen reaching a run seen
  // across the junction (two parts touching end to side) is never joined.
  if (hidden < voxel && j0 >= run.t0 && j1 <= run.t1) return std::nullopt;
  for (const Section& c : out)
    if (c.t1 - c.t0 > p.max_gap * c.radius) return std::nullopt;
  return out;
}

}  // namespace

std::string_view to_string(MergeMethod method) {
  switch (method) {
    case MergeMethod::Fused: return "fused";
    case MergeMethod::Lccp: return "lccp";
  }
  return "?";
}

MergeMethod parse_merge_method(std::string_view name) {
  if (name == "fused") return MergeMethod::Fused;
  if (name == "lccp") return MergeMethod::Lccp;
  throw InvalidArgument("segment: unknown merge method '" + std::string(name) + "' (fused or lccp)");
}

void MergeParams::validate() const {
  if (method != MergeMethod::Fused && method != MergeMethod::Lccp)
    throw InvalidArgument("segment: unknown merge method " + std::to_string(static_cast<int>(method)));
  if (!(threshold > 0.0) || !std::isfinite(threshold))
    throw InvalidArgument("segment: merge threshold must be finite and > 0, got " + format_number(threshold, 12));
  if (!(border_vote >= 0.0 && border_vote <= 1.0))
    throw InvalidArgument("segment: merge border vote must be in [0, 1], got " + format_number(border_vote, 12));
  if (!(concavity_tolerance_deg >= 0.0 && concavity_tolerance_deg <= 90.0))
    throw InvalidArgument("segment: concavity tolerance must be in [0, 90] degrees, got " +
                          format_number(concavity_tolerance_deg, 12));
}

std::string MergeParams::to_json() const {
  return detail::json_text({
      {"method", std::string(to_string(method))}, {"threshold", threshold},
      {"convex_passes", convex_passes}, {"border_vote", border_vote},
      {"concavity_tolerance_deg", concavity_tolerance_deg}, {"sanity_criterion", sanity_criterion}});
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
  detail::check_seed_size(seed_size);
  const std::size_t k = patches.size();
  if (patches.adjacency.offsets.size() != k + 1 && !(k == 0 && patches.adjacency.offsets.empty()))
    throw InvalidArgument("segment: patch adjacency does not match the patches");
  MergeResult out;
  struct Pair {
    std::uint32_t s, t;
    double dg, dd;
    bool convex;
    // A convex crease: normals at least the concavity tolerance apart and
    // opening away from each other (is_convex without its tolerance). Two
    // near-parallel surfaces offset along their normals (a step between two
    // boxes' tops) are "convex" to LCCP by the tolerance, but no crease.
    bool crease = false;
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
      p.crease = angle_deg(ns, nt) >= params.concavity_tolerance_deg &&
                 is_convex(xs, patches.normals[s], xt, patches.normals[t], 0.0, params.sanity_criterion);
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
  // A pair passes when its fused distance is below the threshold (S2), or,
  // with convex_passes, when it is a convex crease; LCCP: when it is convex.
  std::vector<char> pass(pairs.size(), 0);
  std::vector<double> delta(pairs.size(), 0.0);
  for (std::size_t i = 0; i < pairs.size(); ++i) {
    const Pair& p = pairs[i];
    if (params.method == MergeMethod::Lccp) {
      pass[i] = p.convex;
    } else {
      delta[i] = (1.0 - out.lambda) * p.dg + out.lambda * p.dd;  // Eq. 17
      pass[i] = delta[i] < params.threshold || (params.convex_passes && p.crease);
    }
  }
  UnionFind uf(k);
  const bool vote = params.method == MergeMethod::Fused && params.border_vote > 0.0;
  if (!vote) {
    for (std::size_t i = 0; i < pairs.size(); ++i)
      if (pass[i]) {
        uf.unite(pairs[i].s, pairs[i].t);
        ++out.merged_pairs;
      }
  } else {
    // Regions (union-find roots) and, per region, its neighbour regions with
    // the adjacent pairs between them: passing and all. Passing pairs are
    // taken in ascending fused distance (ties: pair order); each joins its
    // two regions when at least border_vote of the pairs between them pass.
    struct Counts {
      std::uint32_t pass = 0, total = 0;
    };
    std::vector<std::map<std::uint32_t, Counts>> border(k);
    for (std::size_t i = 0; i < pairs.size(); ++i)
      for (const auto& [a, b] : {std::pair{pairs[i].s, pairs[i].t}, std::pair{pairs[i].t, pairs[i].s}}) {
        Counts& c = border[a][b];
        c.pass += pass[i] ? 1 : 0;
        ++c.total;
      }
    auto join = [&](const std::vector<std::uint32_t>& order, double fraction) {
      for (const std::uint32_t i : order) {
        const std::uint32_t a = uf.find(pairs[i].s), b = uf.find(pairs[i].t);
        if (a == b) continue;
        const Counts c = border[a][b];
        if (static_cast<double>(c.pass) < fraction * static_cast<double>(c.total)) continue;
        uf.unite(a, b);
        ++out.merged_pairs;
        const std::uint32_t r = uf.find(a), o = r == a ? b : a;  // r survives, o is absorbed
        for (const auto& [n, cn] : border[o]) {
          if (n == r || n == o) continue;
          Counts& x = border[r][n];
          x.pass += cn.pass;
          x.total += cn.total;
          border[n].erase(o);
          border[n][r] = x;
        }
        border[r].erase(o);
        border[o].clear();
      }
    };
    auto sorted = [&](auto keep) {
      std::vector<std::uint32_t> order;
      for (std::size_t i = 0; i < pairs.size(); ++i)
        if (keep(i)) order.push_back(static_cast<std::uint32_t>(i));
      std::stable_sort(order.begin(), order.end(), [&](std::uint32_t x, std::uint32_t y) { return delta[x] < delta[y]; });
      return order;
    };
    join(sorted([&](std::size_t i) { return pass[i] != 0; }), params.border_vote);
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

void BridgeParams::validate() const {
  auto check = [](bool ok, const char* what, double v) {
    if (!ok) throw InvalidArgument(std::string("segment: bridge ") + what + ", got " + format_number(v, 12));
  };
  check(min_nodes >= 6, "min nodes must be >= 6", min_nodes);
  check(max_fit_rms > 0.0 && std::isfinite(max_fit_rms), "max fit rms must be finite and > 0", max_fit_rms);
  check(max_union_rms_ratio >= 1.0 && std::isfinite(max_union_rms_ratio), "union rms ratio must be finite and >= 1",
        max_union_rms_ratio);
  check(min_radial > 0.0 && min_radial <= 1.0, "min radial must be in (0, 1]", min_radial);
  check(max_axis_angle_deg >= 0.0 && max_axis_angle_deg <= 90.0, "axis angle must be in [0, 90] degrees",
        max_axis_angle_deg);
  check(max_junction_angle_deg >= 0.0 && max_junction_angle_deg <= 90.0, "junction angle must be in [0, 90] degrees",
        max_junction_angle_deg);
  check(max_radius_ratio >= 1.0 && std::isfinite(max_radius_ratio), "radius ratio must be finite and >= 1",
        max_radius_ratio);
  check(min_radius > 0.0 && std::isfinite(min_radius), "min radius must be finite and > 0", min_radius);
  check(max_radius >= min_radius && std::isfinite(max_radius), "max radius must be finite and >= min radius", max_radius);
  check(max_gap > 0.0 && std::isfinite(max_gap), "max gap must be finite and > 0 [x radius]", max_gap);
  check(min_occluded >= 0.0 && min_occluded <= 1.0, "min occluded share must be in [0, 1]", min_occluded);
  check(max_conflict >= 0.0 && max_conflict <= 1.0, "max conflict share must be in [0, 1]", max_conflict);
}

std::string BridgeParams::to_json() const {
  return detail::json_text({
      {"enabled", enabled}, {"junctions", junctions}, {"min_nodes", min_nodes}, {"max_fit_rms", max_fit_rms},
      {"max_union_rms_ratio", max_union_rms_ratio}, {"min_radial", min_radial},
      {"max_axis_angle_deg", max_axis_angle_deg}, {"max_junction_angle_deg", max_junction_angle_deg},
      {"max_radius_ratio", max_radius_ratio}, {"min_radius", min_radius}, {"max_radius", max_radius},
      {"max_gap", max_gap}, {"min_occluded", min_occluded}, {"max_conflict", max_conflict}});
}

BridgeResult bridge_occlusions(std::span<const Eigen::Vector3d> points, std::span<const std::int32_t> point_instance,
                               std::size_t instances, const VoxelGraph& graph,
                               std::span<const std::int32_t> node_instance, const Eigen::Vector3d& viewpoint,
                               double seed_size, const BridgeParams& params) {
  params.validate();
  if (point_instance.size() != points.size())
    throw InvalidArgument("segment: " + std::to_string(point_instance.size()) + " instances for " +
                          std::to_string(points.size()) + " points");
  if (node_instance.size() != graph.size())
    throw InvalidArgument("segment: the node instances do not match the voxel graph");
  detail::check_seed_size(seed_size);
  BridgeResult out;
  out.instance_map.resize(instances);
  std::iota(out.instance_map.begin(), out.instance_map.end(), 0);
  out.instances = instances;
  if (!params.enabled || instances < 2) return out;
  const double voxel = graph.voxel_size;
  // Nodes per instance (CSR) and the pieces' cylinders.
  std::vector<std::uint32_t> offsets(instances + 1, 0);
  Eigen::Vector3d target = Eigen::Vector3d::Zero();
  std::size_t fg = 0;
  for (std::size_t q = 0; q < graph.size(); ++q) {
    const std::int32_t i = node_instance[q];
    if (i < 0 || static_cast<std::size_t>(i) >= instances) continue;
    ++offsets[static_cast<std::size_t>(i) + 1];
    target += graph.centroids[q];
    ++fg;
  }
  if (fg == 0) return out;
  target /= static_cast<double>(fg);
  if ((target - viewpoint).norm() <= 0.0) return out;
  for (std::size_t i = 0; i < instances; ++i) offsets[i + 1] += offsets[i];
  std::vector<Eigen::Vector3d> cen(offsets[instances]);
  std::vector<Eigen::Vector3f> nor(offsets[instances]);
  {
    std::vector<std::uint32_t> fill(offsets.begin(), offsets.end() - 1);
    for (std::size_t q = 0; q < graph.size(); ++q) {
      const std::int32_t i = node_instance[q];
      if (i < 0 || static_cast<std::size_t>(i) >= instances) continue;
      const std::uint32_t k = fill[static_cast<std::size_t>(i)]++;
      cen[k] = graph.centroids[q];
      nor[k] = graph.normals[q];
    }
  }
  std::vector<Cylinder> cyl(instances);
  for (std::size_t i = 0; i < instances; ++i) {
    const std::size_t b = offsets[i], m = offsets[i + 1] - b;
    if (m < static_cast<std::size_t>(params.min_nodes)) continue;
    cyl[i] = fit_cylinder(std::span(cen).subspan(b, m), std::span(nor).subspan(b, m));
    if (!piece_ok(cyl[i], voxel, seed_size, params)) cyl[i].ok = false;
    out.cylinders += cyl[i].ok ? 1 : 0;
  }
  if (out.cylinders < 2) return out;
  // The depth image is built when a pair first reaches the line-of-sight test.
  std::optional<DepthImage> image;
  const double cos_axis = std::cos(params.max_axis_angle_deg * std::numbers::pi / 180.0);
  UnionFind uf(instances);
  std::vector<Eigen::Vector3d> uc;
  std::vector<Eigen::Vector3f> un;
  // The hidden section of two coaxial pieces of one straight cylinder, or
  // nothing.
  auto coaxial = [&](std::size_t a, std::size_t b) -> std::optional<Section> {
    const Cylinder& ca = cyl[a];
    const Cylinder& cb = cyl[b];
    if (std::abs(ca.axis.dot(cb.axis)) < cos_axis) return std::nullopt;
    const double rr = std::max(ca.radius, cb.radius) / std::min(ca.radius, cb.radius);
    if (rr > params.max_radius_ratio) return std::nullopt;
    // Quick reject: the pieces' axes must nearly meet, and the pieces lie
    // within the largest gap of each other.
    const Eigen::Vector3d dc = cb.centre - ca.centre;
    if ((dc - dc.dot(ca.axis) * ca.axis).norm() > 0.5 * ca.radius) return std::nullopt;
    const double span = 0.5 * (ca.t1 - ca.t0 + cb.t1 - cb.t0);
    if (dc.norm() > span + 1.25 * params.max_gap * std::max(ca.radius, cb.radius)) return std::nullopt;
    // One cylinder through both.
    uc.assign(cen.begin() + offsets[a], cen.begin() + offsets[a + 1]);
    uc.insert(uc.end(), cen.begin() + offsets[b], cen.begin() + offsets[b + 1]);
    un.assign(nor.begin() + offsets[a], nor.begin() + offsets[a + 1]);
    un.insert(un.end(), nor.begin() + offsets[b], nor.begin() + offsets[b + 1]);
    const Cylinder cu = fit_cylinder(uc, un, &ca.axis);
    if (!piece_ok(cu, voxel, seed_size, params)) return std::nullopt;
    if (cu.rms > params.max_union_rms_ratio * std::max(ca.rms, cb.rms) + 0.1 * voxel) return std::nullopt;
    if (std::max(cu.radius, std::max(ca.radius, cb.radius)) / std::min(cu.radius, std::min(ca.radius, cb.radius)) >
        params.max_radius_ratio)
      return std::nullopt;
    // The pieces' extents along the union's axis: one must follow the other.
    double a0 = std::numeric_limits<double>::infinity(), a1 = -a0, b0 = a0, b1 = -a0;
    for (std::size_t k = offsets[a]; k < offsets[a + 1]; ++k) {
      const double t = (cen[k] - cu.centre).dot(cu.axis);
      a0 = std::min(a0, t);
      a1 = std::max(a1, t);
    }
    for (std::size_t k = offsets[b]; k < offsets[b + 1]; ++k) {
      const double t = (cen[k] - cu.centre).dot(cu.axis);
      b0 = std::min(b0, t);
      b1 = std::max(b1, t);
    }
    const double g0 = a1 < b0 ? a1 : b1, g1 = a1 < b0 ? b0 : a0;  // the hidden section [g0, g1]
    if (!(g1 - g0 >= voxel) || g1 - g0 > params.max_gap * cu.radius) return std::nullopt;
    return Section{cu.centre, cu.axis, g0, g1, cu.radius};
  };
  for (std::size_t a = 0; a < instances; ++a) {
    if (!cyl[a].ok) continue;
    for (std::size_t b = a + 1; b < instances; ++b) {
      if (!cyl[b].ok) continue;
      // A straight cylinder (the bridge) or else a tee junction, either piece
      // the run: the hypothesised surfaces of the hidden sections must be
      // behind nearer points; the table or another surface seen at or behind
      // them means the object is not there.
      std::vector<Section> sections;
      bool tee = false;
      if (const std::optional<Section> c = coaxial(a, b)) {
        sections.push_back(*c);
      } else if (params.junctions) {
        std::optional<std::vector<Section>> j = junction(cyl[a], cyl[b], voxel, params);
        if (!j) j = junction(cyl[b], cyl[a], voxel, params);
        if (!j) continue;
        sections = std::move(*j);
        tee = true;
      } else {
        continue;
      }
      if (!image) image = depth_image(points, point_instance, viewpoint, target, voxel);
      if (image->depth.empty()) break;
      Sight sight;
      for (const Section& s : sections)
        look_at(*image, s, viewpoint, voxel, static_cast<std::int32_t>(a), static_cast<std::int32_t>(b), sight);
      if (!sight.hidden(params)) continue;
      uf.unite(static_cast<std::uint32_t>(a), static_cast<std::uint32_t>(b));
      ++out.bridged_pairs;
      out.junction_pairs += tee ? 1 : 0;
    }
  }
  std::vector<std::int32_t> root_id(instances, -1);
  out.instances = 0;
  for (std::size_t i = 0; i < instances; ++i) {
    const std::uint32_t r = uf.find(static_cast<std::uint32_t>(i));
    if (root_id[r] < 0) root_id[r] = static_cast<std::int32_t>(out.instances++);
    out.instance_map[i] = root_id[r];
  }
  return out;
}

}  // namespace svkit
