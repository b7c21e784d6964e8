// RANSAC plane fit: minimal samples of three points drawn by a local
// std::mt19937_64 seeded from the parameters, the iteration budget shrunk as
// the best support grows (standard confidence bound), then least-squares
// refits on the inliers. Inlier counts are integers summed in parallel, so the
// result is identical for any thread count.
#include "svkit/plane.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>
#include <sstream>
#include <string>

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>

#include "core/json_internal.h"
#include "core/parallel_internal.h"
#include "core/text_internal.h"
#include "svkit/error.h"

namespace svkit {
namespace {

constexpr std::size_t kGrain = 16384;
// A sample is degenerate (collinear) when the sine of its angle is below this.
constexpr double kMinSine = 1e-9;
// Refit rounds; each one refits on the inliers and reselects them.
constexpr int kRefitRounds = 5;

using detail::format_number;

// Uniform integer in [0, n): the high word of a 64x64-bit product, the same
// on every platform (std::uniform_int_distribution is not specified exactly).
std::size_t draw(std::mt19937_64& rng, std::size_t n) {
  return static_cast<std::size_t>((static_cast<unsigned __int128>(rng()) * n) >> 64);
}

struct Plane {
  Eigen::Vector3d n = Eigen::Vector3d::Zero();
  double d = 0.0;
  [[nodiscard]] double distance(const Eigen::Vector3d& p) const { return std::abs(n.dot(p) + d); }
};

std::size_t count_inliers(std::span<const Eigen::Vector3d> pts, const Plane& pl, double thr) {
  return detail::parallel_reduce(
      detail::Range<std::size_t>(0, pts.size(), kGrain), std::size_t{0},
      [&](const detail::Range<std::size_t>& r, std::size_t c) {
        for (std::size_t i = r.begin(); i != r.end(); ++i) c += pl.distance(pts[i]) <= thr;
        return c;
      },
      [](std::size_t a, std::size_t b) { return a + b; });
}

std::vector<std::uint32_t> inliers_of(std::span<const Eigen::Vector3d> pts, const Plane& pl, double thr) {
  std::vector<std::uint32_t> out;
  for (std::size_t i = 0; i < pts.size(); ++i)
    if (pl.distance(pts[i]) <= thr) out.push_back(static_cast<std::uint32_t>(i));
  return out;
}

// Least-squares plane through the given points (smallest principal axis).
bool fit(std::span<const Eigen::Vector3d> pts, const std::vector<std::uint32_t>& idx, Plane& out) {
  if (idx.size() < 3) return false;
  Eigen::Vector3d c = Eigen::Vector3d::Zero();
  for (const auto i : idx) c += pts[i];
  c /= static_cast<double>(idx.size());
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  for (const auto i : idx) {
    const Eigen::Vector3d q = pts[i] - c;
    cov.noalias() += q * q.transpose();
  }
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(cov);
  if (es.info() != Eigen::Success) return false;
  const Eigen::Vector3d ev = es.eigenvalues();
  if (!(ev(1) > 0.0)) return false;  // collinear or coincident
  out.n = es.eigenvectors().col(0).normalized();
  out.d = -out.n.dot(c);
  return true;
}

}  // namespace

void PlaneParams::validate() const {
  if (!(distance_threshold > 0.0) || !std::isfinite(distance_threshold))
    throw InvalidArgument("plane: distance_threshold must be finite and > 0, got " + format_number(distance_threshold));
  if (max_iterations < 1)
    throw InvalidArgument("plane: max_iterations must be >= 1, got " + std::to_string(max_iterations));
  if (!(confidence > 0.0 && confidence < 1.0))
    throw InvalidArgument("plane: confidence must be in (0, 1), got " + format_number(confidence));
  if (!(min_inlier_fraction >= 0.0 && min_inlier_fraction <= 1.0))
    throw InvalidArgument("plane: min_inlier_fraction must be in [0, 1], got " + format_number(min_inlier_fraction));
}

std::string PlaneParams::to_json() const {
  return detail::json_text({
      {"distance_threshold", distance_threshold}, {"max_iterations", max_iterations}, {"confidence", confidence},
      {"min_inlier_fraction", min_inlier_fraction}, {"seed", seed}, {"refine", refine}});
}

PlaneResult fit_plane_ransac(std::span<const Eigen::Vector3d> points, const PlaneParams& params) {
  params.validate();
  PlaneResult result;
  const std::size_t n = points.size();
  if (n >= std::numeric_limits<std::uint32_t>::max())
    throw InvalidArgument("plane: " + std::to_string(n) + " points exceed the 32-bit index range");
  for (std::size_t i = 0; i < n; ++i)
    if (!points[i].allFinite()) throw InvalidArgument("plane: point " + std::to_string(i) + " is not finite");
  if (n < 3) return result;

  // Work in coordinates centred on the bounding box, for precision far from 0.
  Eigen::Vector3d lo = points[0], hi = points[0];
  for (const auto& p : points) {
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
  const Eigen::Vector3d centre = 0.5 * (lo + hi);
  std::vector<Eigen::Vector3d> local(n);
  for (std::size_t i = 0; i < n; ++i) local[i] = points[i] - centre;
  const double thr = params.distance_threshold;

  std::mt19937_64 rng(params.seed);
  Plane best;
  std::size_t best_count = 0;
  long long needed = params.max_iterations;
  int it = 0;
  const double log_fail = std::log(1.0 - params.confidence);
  while (it < needed) {
    ++it;
    const std::size_t a = draw(rng, n);
    std::size_t b = draw(rng, n - 1);
    b += b >= a;
    std::size_t c = draw(rng, n - 2);
    // c is drawn from the n - 2 indices other than a and b, in order.
    const std::size_t lo_ab = std::min(a, b), hi_ab = std::max(a, b);
    c += c >= lo_ab;
    c += c >= hi_ab;
    const Eigen::Vector3d u = local[b] - local[a];
    const Eigen::Vector3d v = local[c] - local[a];
    const Eigen::Vector3d nrm = u.cross(v);
    const double len = nrm.norm();
    if (!(len > kMinSine * u.norm() * v.norm())) continue;
    Plane pl;
    pl.n = nrm / len;
    pl.d = -pl.n.dot(local[a]);
    const std::size_t count = count_inliers(local, pl, thr);
    if (count > best_count) {
      best_count = count;
      best = pl;
      const double w3 = std::pow(static_cast<double>(count) / static_cast<double>(n), 3.0);
      if (w3 >= 1.0) {
        needed = it;
      } else {
        const double bound = std::ceil(log_fail / std::log1p(-w3));
        needed = std::min<long long>(params.max_iterations, static_cast<long long>(std::min(bound, 1e18)));
      }
    }
  }
  result.iterations = it;
  if (best_count == 0) return result;

  std::vector<std::uint32_t> inl = inliers_of(local, best, thr);
  if (params.refine) {
    for (int round = 0; round < kRefitRounds; ++round) {
      Plane refit;
      if (!fit(local, inl, refit)) break;
      std::vector<std::uint32_t> next = inliers_of(local, refit, thr);
      if (next.size() < inl.size()) break;  // the refit lost support: keep the sample's plane
      const bool same = next == inl;
      best = refit;
      inl = std::move(next);
      if (same) break;
    }
  }

  // Back to input coordinates; the normal faces the coordinate origin (the
  // sensor, for sensor-frame clouds): d >= 0. A plane through the origin gets
  // its largest normal component positive.
  Eigen::Vector3d nrm = best.n;
  double d = best.d - nrm.dot(centre);
  Eigen::Index big = 0;
  nrm.cwiseAbs().maxCoeff(&big);
  if (d < 0.0 || (d == 0.0 && nrm(big) < 0.0)) {
    nrm = -nrm;
    d = -d;
  }
  result.coefficients = Eigen::Vector4d(nrm.x(), nrm.y(), nrm.z(), d);
  double sq = 0.0;
  for (const auto i : inl) sq += best.distance(local[i]) * best.distance(local[i]);
  result.rms = inl.empty() ? 0.0 : std::sqrt(sq / static_cast<double>(inl.size()));
  const double need = std::max(3.0, std::ceil(params.min_inlier_fraction * static_cast<double>(n)));
  result.success = static_cast<double>(inl.size()) >= need;
  result.inliers = std::move(inl);
  return result;
}

}  // namespace svkit
