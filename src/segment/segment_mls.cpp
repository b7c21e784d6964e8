// S2 refinement (Eq. 10-12): per supervoxel, radius outliers, then a
// weighted least-squares quadratic z = f(x, y) in the supervoxel's PCA frame
// (Gaussian weights by the distance to the centroid), refitted on its
// inliers; points off the surface are dropped (the "adhesion" bridging
// touching parts), the kept points projected onto it give the patch
// centroid, and the surface normal there the patch normal. Supervoxels are
// independent: they are processed in parallel, each writing its own slots.
#include <algorithm>
#include <cmath>
#include <numeric>
#include <string>

#include <Eigen/Cholesky>
#include <Eigen/Geometry>
#include <Eigen/Eigenvalues>

#include "core/json_internal.h"
#include "core/parallel_internal.h"
#include "core/text_internal.h"
#include "segment/segment_internal.h"
#include "svkit/error.h"
#include "svkit/segment.h"

namespace svkit {
namespace {

using detail::format_number;

struct PatchFit {
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
  Eigen::Vector3d normal = Eigen::Vector3d::UnitZ();
  std::uint32_t kept = 0;
  std::uint32_t radius_removed = 0;
};

// Radius outliers among `pts` (a supervoxel's points): a hash grid of cell
// size r, 27 cells per query. keep[i] = 0 for the removed.
std::uint32_t radius_filter(const std::vector<Eigen::Vector3d>& pts, double r, int min_nb, std::vector<char>& keep) {
  const std::size_t n = pts.size();
  keep.assign(n, 1);
  if (min_nb <= 0 || n == 0) return 0;
  Eigen::Vector3d lo = pts[0];
  for (const auto& p : pts) lo = lo.cwiseMin(p);
  std::vector<Eigen::Vector3i> cell(n);
  Eigen::Vector3i hi = Eigen::Vector3i::Zero();
  for (std::size_t i = 0; i < n; ++i) {
    const Eigen::Vector3d c = (pts[i] - lo) / r;
    cell[i] = Eigen::Vector3i(static_cast<int>(c.x()), static_cast<int>(c.y()), static_cast<int>(c.z()));
    hi = hi.cwiseMax(cell[i]);
  }
  const std::int64_t nx = hi.x() + 3, ny = hi.y() + 3;  // +1 border on each side
  auto key = [&](const Eigen::Vector3i& c) {
    return (c.x() + 1) + nx * ((c.y() + 1) + ny * static_cast<std::int64_t>(c.z() + 1));
  };
  std::vector<std::pair<std::int64_t, std::uint32_t>> order(n);
  for (std::size_t i = 0; i < n; ++i) order[i] = {key(cell[i]), static_cast<std::uint32_t>(i)};
  std::sort(order.begin(), order.end());
  const double r_sq = r * r;
  std::uint32_t removed = 0;
  for (std::size_t i = 0; i < n; ++i) {
    int found = 0;
    // The point's own cell first (it usually settles the test), then the 26 others.
    for (int c = 0; c < 27 && found < min_nb; ++c) {
      const int o = c == 0 ? 13 : (c <= 13 ? c - 1 : c);  // 13 = (0, 0, 0)
      const Eigen::Vector3i d(o % 3 - 1, (o / 3) % 3 - 1, o / 9 - 1);
      const std::int64_t kq = key(cell[i] + d);
      auto it = std::lower_bound(order.begin(), order.end(), std::make_pair(kq, std::uint32_t{0}));
      for (; it != order.end() && it->first == kq && found < min_nb; ++it)
        if (it->second != i && (pts[it->second] - pts[i]).squaredNorm() <= r_sq) ++found;
    }
    if (found < min_nb) {
      keep[i] = 0;
      ++removed;
    }
  }
  return removed;
}

// The quadratic's monomials at (x, y), x and y scaled by 1/h.
inline Eigen::Matrix<double, 6, 1> monomials(double x, double y) {
  Eigen::Matrix<double, 6, 1> m;
  m << 1.0, x, y, x * x, x * y, y * y;
  return m;
}

PatchFit fit_patch(std::vector<Eigen::Vector3d>& pts, std::vector<char>& keep, std::vector<char>& near,
                   const Eigen::Vector3d& viewpoint,
                   const Eigen::Vector3d& voxel_normal, double voxel, double seed, const MlsParams& p) {
  PatchFit out;
  const std::size_t n = pts.size();
  near.assign(n, 0);
  out.radius_removed = radius_filter(pts, p.radius_factor * voxel, p.min_neighbors, keep);
  std::size_t m = 0;
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (std::size_t i = 0; i < n; ++i)
    if (keep[i]) {
      mean += pts[i];
      ++m;
    }
  if (m == 0) return out;
  mean /= static_cast<double>(m);
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  for (std::size_t i = 0; i < n; ++i)
    if (keep[i]) cov.noalias() += (pts[i] - mean) * (pts[i] - mean).transpose();
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(cov);
  Eigen::Vector3d w = es.eigenvectors().col(0);
  // Facing the viewpoint; when the viewpoint lies in the patch's plane (a
  // surface seen edge-on: the side is decided by rounding, so by the
  // coordinates' offset and scale), like the patch's mean voxel normal.
  const double side = w.dot(viewpoint - mean);
  if (std::abs(side) <= 1e-9 * (viewpoint - mean).norm() ? w.dot(voxel_normal) < 0.0 : side < 0.0) w = -w;
  Eigen::Vector3d u = es.eigenvectors().col(2);
  Eigen::Vector3d v = w.cross(u);
  if (m < static_cast<std::size_t>(std::max(p.min_fit_points, 6))) {
    // Too few points for a stable quadratic (or for a PCA plane): the mean
    // point and the mean voxel normal (estimated over the voxel neighbourhood,
    // across supervoxels), all points kept. Its radius outliers within
    // member_floor x R_voxel of the plane through the mean point are
    // candidates, as in a fitted patch (no fit, so no sigma): the small
    // supervoxels of sparse, grazing or tiny parts lose most of their points
    // to the radius test, and without this they stay background (28-71 % of
    // the failing small parts of the piles, doc/segment.md).
    out.centroid = mean;
    out.normal = voxel_normal.squaredNorm() > 0.0 ? voxel_normal.normalized() : w;
    out.kept = static_cast<std::uint32_t>(m);
    if (p.member_radius_outliers)
      for (std::size_t i = 0; i < n; ++i)
        if (!keep[i] && std::abs((pts[i] - mean).dot(out.normal)) <= p.member_floor * voxel) near[i] = 1;
    return out;
  }
  const double h = p.bandwidth_factor * seed;
  std::vector<Eigen::Vector3d> local(n);
  std::vector<double> weight(n);
  for (std::size_t i = 0; i < n; ++i) {
    const Eigen::Vector3d d = pts[i] - mean;
    local[i] = Eigen::Vector3d(d.dot(u) / h, d.dot(v) / h, d.dot(w));
    weight[i] = std::exp(-(local[i].x() * local[i].x() + local[i].y() * local[i].y()));
  }
  Eigen::Matrix<double, 6, 1> alpha = Eigen::Matrix<double, 6, 1>::Zero();
  std::vector<double> res;
  const std::vector<char> radius_keep = keep;  // before the residual tests
  double sigma = 0.0;
  const double floor = p.residual_floor * voxel;
  for (int round = 0; round <= p.robust_iterations; ++round) {
    Eigen::Matrix<double, 6, 6> ata = Eigen::Matrix<double, 6, 6>::Zero();
    Eigen::Matrix<double, 6, 1> atb = Eigen::Matrix<double, 6, 1>::Zero();
    std::size_t used = 0;
    for (std::size_t i = 0; i < n; ++i) {
      if (!keep[i]) continue;
      const auto a = monomials(local[i].x(), local[i].y());
      ata.noalias() += weight[i] * a * a.transpose();
      atb.noalias() += weight[i] * local[i].z() * a;
      ++used;
    }
    if (used < 6) break;
    // Small ridge for flat or collinear patches (the quadratic terms are
    // then undetermined; the ridge keeps them near 0).
    const double ridge = 1e-9 * ata.trace();
    ata.diagonal().array() += ridge;
    const Eigen::LDLT<Eigen::Matrix<double, 6, 6>> ldlt(ata);
    if (ldlt.info() != Eigen::Success) break;
    const Eigen::Matrix<double, 6, 1> sol = ldlt.solve(atb);
    if (!sol.allFinite()) break;
    alpha = sol;
    // Robust sigma of the residuals of the current inliers (MAD).
    res.clear();
    for (std::size_t i = 0; i < n; ++i)
      if (keep[i]) res.push_back(std::abs(local[i].z() - monomials(local[i].x(), local[i].y()).dot(alpha)));
    auto mid = res.begin() + static_cast<std::ptrdiff_t>(res.size() / 2);
    std::nth_element(res.begin(), mid, res.end());
    sigma = 1.4826 * *mid;
    const double thr = std::max(p.residual_sigma * sigma, floor);
    for (std::size_t i = 0; i < n; ++i)
      if (keep[i] && std::abs(local[i].z() - monomials(local[i].x(), local[i].y()).dot(alpha)) > thr) keep[i] = 0;
  }
  // Centroid of the kept points projected onto the surface, normal there.
  double sx = 0.0, sy = 0.0, sz = 0.0;
  std::uint32_t kept = 0;
  for (std::size_t i = 0; i < n; ++i)
    if (keep[i]) {
      sx += local[i].x();
      sy += local[i].y();
      sz += monomials(local[i].x(), local[i].y()).dot(alpha);
      ++kept;
    }
  if (kept == 0) return out;
  // Candidates: points the fit dropped that lie within max(member_sigma x
  // sigma, member_floor x R_voxel) of the fitted surface. The pipeline gives
  // them back to the patch's instance after the merging when their nearest
  // kept point belongs to it too (segment.cpp); the far adhesion points and
  // the mixed points nearer another object stay background.
  const double member_thr = std::max(p.member_sigma * sigma, p.member_floor * voxel);
  near.assign(n, 0);
  for (std::size_t i = 0; i < n; ++i)
    if (!keep[i] && (p.member_radius_outliers || radius_keep[i]) &&
        std::abs(local[i].z() - monomials(local[i].x(), local[i].y()).dot(alpha)) <= member_thr)
      near[i] = 1;
  const double cx = sx / kept, cy = sy / kept, cz = sz / kept;
  out.centroid = mean + u * (cx * h) + v * (cy * h) + w * cz;
  // Gradient of f in unscaled coordinates: df/dx = (a1 + 2 a3 x + a4 y) / h.
  const double fx = (alpha(1) + 2.0 * alpha(3) * cx + alpha(4) * cy) / h;
  const double fy = (alpha(2) + alpha(4) * cx + 2.0 * alpha(5) * cy) / h;
  const Eigen::Vector3d nrm = (w - fx * u - fy * v).normalized();
  out.normal = nrm.allFinite() ? nrm : w;
  out.kept = kept;
  return out;
}

}  // namespace

void MlsParams::validate() const {
  if (!(radius_factor > 0.0) || !std::isfinite(radius_factor))
    throw InvalidArgument("segment: MLS radius factor must be finite and > 0, got " + format_number(radius_factor, 12));
  if (min_neighbors < 0)
    throw InvalidArgument("segment: MLS min neighbours must be >= 0, got " + std::to_string(min_neighbors));
  if (!(bandwidth_factor > 0.0) || !std::isfinite(bandwidth_factor))
    throw InvalidArgument("segment: MLS bandwidth factor must be finite and > 0, got " +
                          format_number(bandwidth_factor, 12));
  if (!(residual_sigma >= 0.0) || !std::isfinite(residual_sigma))
    throw InvalidArgument("segment: MLS residual sigma must be finite and >= 0, got " +
                          format_number(residual_sigma, 12));
  if (!(residual_floor >= 0.0) || !std::isfinite(residual_floor))
    throw InvalidArgument("segment: MLS residual floor must be finite and >= 0, got " +
                          format_number(residual_floor, 12));
  if (!(member_sigma >= 0.0) || !std::isfinite(member_sigma))
    throw InvalidArgument("segment: MLS member sigma must be finite and >= 0, got " + format_number(member_sigma, 12));
  if (!(member_floor >= 0.0) || !std::isfinite(member_floor))
    throw InvalidArgument("segment: MLS member floor must be finite and >= 0, got " + format_number(member_floor, 12));
  if (min_fit_points < 0)
    throw InvalidArgument("segment: MLS min fit points must be >= 0, got " + std::to_string(min_fit_points));
  if (robust_iterations < 0)
    throw InvalidArgument("segment: MLS robust iterations must be >= 0, got " + std::to_string(robust_iterations));
}

std::string MlsParams::to_json() const {
  return detail::json_text({
      {"enabled", enabled}, {"radius_factor", radius_factor}, {"min_neighbors", min_neighbors},
      {"bandwidth_factor", bandwidth_factor}, {"residual_sigma", residual_sigma}, {"residual_floor", residual_floor},
      {"robust_iterations", robust_iterations}, {"member_sigma", member_sigma},
      {"member_radius_outliers", member_radius_outliers}, {"min_fit_points", min_fit_points},
      {"member_floor", member_floor}});
}

Patches refine_mls(std::span<const Eigen::Vector3d> points, std::span<const std::uint32_t> point_voxel,
                   const VoxelGraph& graph, const VccsSupervoxels& sv, const Eigen::Vector3d& viewpoint,
                   double seed_size, const MlsParams& params) {
  params.validate();
  detail::check_seed_size(seed_size);
  if (point_voxel.size() != points.size())
    throw InvalidArgument("segment: " + std::to_string(point_voxel.size()) + " voxel indices for " +
                          std::to_string(points.size()) + " points");
  if (sv.node_labels.size() != graph.size())
    throw InvalidArgument("segment: the supervoxels do not belong to this voxel graph");
  const std::size_t k = sv.size();
  Patches out;
  out.point_patch.assign(points.size(), Patches::kNone);
  out.point_candidate.assign(points.size(), Patches::kNone);
  out.centroids.assign(k, Eigen::Vector3d::Zero());
  out.normals.assign(k, Eigen::Vector3f::UnitZ());
  out.points.assign(k, 0);
  out.adjacency = sv.adjacency;
  if (k == 0) return out;
  // Grid voxel -> supervoxel.
  const std::size_t nvox = graph.voxel.empty() ? 0 : graph.voxel.back() + 1;
  std::vector<std::int32_t> voxel_sv(nvox, -1);
  for (std::size_t i = 0; i < graph.size(); ++i) voxel_sv[graph.voxel[i]] = sv.node_labels[i];
  // Points per supervoxel (CSR, ascending point index).
  std::vector<std::uint32_t> offsets(k + 1, 0);
  for (std::size_t i = 0; i < points.size(); ++i) {
    const std::uint32_t vx = point_voxel[i];
    if (vx < nvox && voxel_sv[vx] >= 0) ++offsets[static_cast<std::size_t>(voxel_sv[vx]) + 1];
  }
  for (std::size_t s = 0; s < k; ++s) offsets[s + 1] += offsets[s];
  std::vector<std::uint32_t> members(offsets[k]);
  {
    std::vector<std::uint32_t> fill(offsets.begin(), offsets.end() - 1);
    for (std::size_t i = 0; i < points.size(); ++i) {
      const std::uint32_t vx = point_voxel[i];
      if (vx < nvox && voxel_sv[vx] >= 0) members[fill[static_cast<std::size_t>(voxel_sv[vx])]++] = static_cast<std::uint32_t>(i);
    }
  }
  out.input_points = members.size();
  std::vector<std::uint32_t> radius_removed(k, 0);
  detail::parallel_for(detail::Range<std::size_t>(0, k, 8), [&](const detail::Range<std::size_t>& r) {
    std::vector<Eigen::Vector3d> pts;
    std::vector<char> keep, near;
    for (std::size_t s = r.begin(); s != r.end(); ++s) {
      const std::size_t b = offsets[s], e = offsets[s + 1];
      if (!params.enabled) {
        Eigen::Vector3d sum = Eigen::Vector3d::Zero();
        for (std::size_t j = b; j < e; ++j) sum += points[members[j]] - sv.centres[s];
        out.centroids[s] = e > b ? Eigen::Vector3d(sv.centres[s] + sum / static_cast<double>(e - b)) : sv.centres[s];
        out.normals[s] = sv.normals[s];
        out.points[s] = static_cast<std::uint32_t>(e - b);
        for (std::size_t j = b; j < e; ++j) out.point_patch[members[j]] = static_cast<std::int32_t>(s);
        continue;
      }
      pts.resize(e - b);
      for (std::size_t j = b; j < e; ++j) pts[j - b] = points[members[j]];
      const PatchFit fit = fit_patch(pts, keep, near, viewpoint, sv.normals[s].cast<double>(), graph.voxel_size, seed_size, params);
      out.centroids[s] = fit.centroid;
      out.normals[s] = fit.normal.cast<float>();
      out.points[s] = fit.kept;
      radius_removed[s] = fit.radius_removed;
      for (std::size_t j = b; j < e; ++j) {
        if (keep[j - b]) out.point_patch[members[j]] = static_cast<std::int32_t>(s);
        else if (near[j - b]) out.point_candidate[members[j]] = static_cast<std::int32_t>(s);
      }
    }
  });
  for (std::size_t s = 0; s < k; ++s) {
    out.kept_points += out.points[s];
    out.radius_outliers += radius_removed[s];
  }
  return out;
}

}  // namespace svkit
