// Normal estimation. Per point: the k nearest neighbours from the shared
// NeighborIndex (capped at `radius`), their covariance in double coordinates
// relative to the query point, and the eigenvector of its smallest eigenvalue
// (Eigen's closed-form 3x3 solver, which shifts and scales the matrix, so the
// result does not depend on the data's scale). NormalMethod::Jet fits a CGAL
// jet surface to the same neighbourhood instead (normals_jet.cpp). Points are
// processed in parallel (NeighborIndex::knn_all); every point's result depends
// on that point only and is written to its own slot, so the output is
// identical for any thread count.
#include "svkit/normals.h"

#include <cmath>
#include <string>
#include <vector>

#include <Eigen/Eigenvalues>

#include "core/json_internal.h"
#include "core/normals_internal.h"
#include "core/text_internal.h"
#include "svkit/error.h"
#include "svkit/neighbors.h"

namespace svkit {
namespace detail {
// Defined in normals_jet.cpp (keeps CGAL out of this file). `local` holds the
// neighbourhood relative to the query point, the query point first; returns
// the unoriented unit normal of a jet fitted to it, or `fallback` when the fit
// fails.
Eigen::Vector3d jet_normal(std::span<const Eigen::Vector3d> local, const Eigen::Vector3d& fallback);
}  // namespace detail

namespace {

// Below this share of the largest eigenvalue the middle one is decided by the
// iterative solver (normals_internal.h).
constexpr double kRecheck = 1e-6;

using detail::format_number;

Eigen::Vector3d towards(const Eigen::Vector3d& viewpoint, const Eigen::Vector3d& p) {
  const Eigen::Vector3d v = viewpoint - p;
  const double len = v.norm();
  return len > 0.0 ? Eigen::Vector3d(v / len) : Eigen::Vector3d::UnitZ();
}

}  // namespace

detail::PcaNormal detail::pca_normal(std::span<const Eigen::Vector3d> local) {
  PcaNormal out;
  const std::size_t count = local.size();
  if (count < 3) return out;
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const Eigen::Vector3d& q : local) mean += q;
  mean /= static_cast<double>(count);
  // Only the lower triangle: the eigen solver reads no other entries. Six
  // scalar sums stay in registers (a Vector3d temporary per neighbour goes
  // through the stack and stalls on store forwarding).
  double s00 = 0.0, s10 = 0.0, s20 = 0.0, s11 = 0.0, s21 = 0.0, s22 = 0.0;
  for (const Eigen::Vector3d& q : local) {
    const double x = q.x() - mean.x(), y = q.y() - mean.y(), z = q.z() - mean.z();
    s00 += x * x;
    s10 += y * x;
    s20 += z * x;
    s11 += y * y;
    s21 += z * y;
    s22 += z * z;
  }
  const double n = static_cast<double>(count);
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  cov(0, 0) = s00 / n;
  cov(1, 0) = s10 / n;
  cov(2, 0) = s20 / n;
  cov(1, 1) = s11 / n;
  cov(2, 1) = s21 / n;
  cov(2, 2) = s22 / n;
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es;
  es.computeDirect(cov);
  Eigen::Vector3d ev = es.eigenvalues();  // ascending
  if (!(ev(1) > kRecheck * ev(2))) {
    es.compute(cov);
    ev = es.eigenvalues();
  }
  if (ev(2) > 0.0 && ev(1) > kPcaDegenerate * ev(2)) {
    out.normal = es.eigenvectors().col(0).normalized();
    out.defined = true;
    out.planar = ev(1) >= kPcaLinear * ev(2);
  }
  return out;
}

void NormalParams::validate() const {
  // Above 256 the search (sorted insertion, O(k) per candidate) and the output
  // (N k entries) stop being a normal-estimation job; the mesh caps normal_k alike.
  if (k < 3 || k > 256) throw InvalidArgument("normals: k must be in [3, 256], got " + std::to_string(k));
  if (!(radius >= 0.0) || !std::isfinite(radius))
    throw InvalidArgument("normals: radius must be finite and >= 0 (0 = unbounded), got " + format_number(radius));
  if (!viewpoint.allFinite()) throw InvalidArgument("normals: the viewpoint is not finite");
  if (method != NormalMethod::Pca && method != NormalMethod::Jet)
    throw InvalidArgument("normals: unknown method " + std::to_string(static_cast<int>(method)));
}

std::string NormalParams::to_json() const {
  return detail::json_text({
      {"k", k}, {"radius", radius}, {"viewpoint", detail::json_value(viewpoint)},
      {"method", method == NormalMethod::Jet ? "jet" : "pca"}});
}

std::vector<Eigen::Vector3f> estimate_normals(std::span<const Eigen::Vector3d> points, const NormalParams& params) {
  params.validate();
  return estimate_normals(NeighborIndex(points), params);
}

std::vector<Eigen::Vector3f> estimate_normals(const NeighborIndex& index, const NormalParams& params) {
  params.validate();
  const std::size_t n = index.size();
  const auto pts = index.points();
  const double r_sq = params.radius * params.radius;
  const bool capped = params.radius > 0.0;
  const bool jet = params.method == NormalMethod::Jet;
  std::vector<Eigen::Vector3f> normals(n);
  index.knn_all(static_cast<std::size_t>(params.k), [&](std::size_t i, std::span<const std::uint32_t> idx,
                                                        std::span<const double> d2) {
    const Eigen::Vector3d& p = pts[i];
    std::size_t count = idx.size();
    if (capped)
      while (count > 0 && d2[count - 1] > r_sq) --count;  // sorted: drop the tail beyond the radius
    Eigen::Vector3d nrm = towards(params.viewpoint, p);
    if (count >= 3) {
      // Coordinates relative to the query point: small numbers, full precision.
      thread_local std::vector<Eigen::Vector3d> local;
      local.resize(count);
      for (std::size_t j = 0; j < count; ++j) local[j] = pts[idx[j]] - p;  // the query (distance 0) first
      const detail::PcaNormal fit = detail::pca_normal(local);
      if (fit.defined) {
        const Eigen::Vector3d est = jet ? detail::jet_normal(local, fit.normal) : fit.normal;
        if (est.allFinite()) nrm = est.dot(params.viewpoint - p) < 0.0 ? Eigen::Vector3d(-est) : est;
      }
    }
    normals[i] = nrm.cast<float>();
  });
  return normals;
}

}  // namespace svkit
