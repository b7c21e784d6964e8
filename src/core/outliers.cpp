// Outlier filters over the shared NeighborIndex. Per-point work runs in
// parallel with each worker writing its own slots; the statistics are summed
// sequentially in index order, so results are identical for any thread count.
#include "svkit/outliers.h"

#include <cmath>
#include <sstream>
#include <string>

#include "core/json_internal.h"
#include "core/parallel_internal.h"
#include "core/text_internal.h"
#include "svkit/error.h"
#include "svkit/neighbors.h"

namespace svkit {
namespace {

constexpr std::size_t kGrain = 512;

using detail::format_number;

FilterResult split(const std::vector<char>& keep) {
  FilterResult r;
  for (std::size_t i = 0; i < keep.size(); ++i) (keep[i] ? r.kept : r.removed).push_back(static_cast<std::uint32_t>(i));
  return r;
}

}  // namespace

void StatisticalOutlierParams::validate() const {
  // The same cap as the normals' k: the kNN search costs O(k) per candidate.
  if (k < 1 || k > 256) throw InvalidArgument("statistical outliers: k must be in [1, 256], got " + std::to_string(k));
  if (!(std_mul >= 0.0) || !std::isfinite(std_mul))
    throw InvalidArgument("statistical outliers: std_mul must be finite and >= 0, got " + format_number(std_mul));
}

std::string StatisticalOutlierParams::to_json() const {
  return detail::json_text({
      {"k", k}, {"std_mul", std_mul}});
}

void RadiusOutlierParams::validate() const {
  if (!(radius > 0.0) || !std::isfinite(radius))
    throw InvalidArgument("radius outliers: radius must be finite and > 0, got " + format_number(radius));
  if (min_neighbors < 1 || min_neighbors > 256)  // counted with a kNN search capped at min_neighbors
    throw InvalidArgument("radius outliers: min_neighbors must be in [1, 256], got " + std::to_string(min_neighbors));
}

std::string RadiusOutlierParams::to_json() const {
  return detail::json_text({
      {"radius", radius}, {"min_neighbors", min_neighbors}});
}

FilterResult remove_statistical_outliers(std::span<const Eigen::Vector3d> points,
                                         const StatisticalOutlierParams& params) {
  params.validate();
  return remove_statistical_outliers(NeighborIndex(points), params);
}

FilterResult remove_statistical_outliers(const NeighborIndex& index, const StatisticalOutlierParams& params) {
  params.validate();
  const std::size_t n = index.size();
  // Mean distance of each point to its k nearest other points.
  std::vector<double> mean_dist(n, 0.0);
  const auto k = static_cast<std::size_t>(params.k);
  index.knn_all(k + 1, [&](std::size_t i, std::span<const std::uint32_t> idx, std::span<const double> d2) {
    // Drop the point itself; a duplicate with a lower index may precede it,
    // and when it is not among the results at all, drop the farthest.
    std::size_t skip = idx.size() - 1;
    for (std::size_t j = 0; j < idx.size(); ++j)
      if (idx[j] == i) {
        skip = j;
        break;
      }
    double sum = 0.0;
    std::size_t used = 0;
    for (std::size_t j = 0; j < idx.size() && used < k; ++j) {
      if (j == skip) continue;
      sum += std::sqrt(d2[j]);
      ++used;
    }
    mean_dist[i] = used ? sum / static_cast<double>(used) : 0.0;
  });
  std::vector<char> keep(n, 1);
  if (n >= 2) {
    double sum = 0.0;
    for (const double d : mean_dist) sum += d;
    const double mean = sum / static_cast<double>(n);
    double sq = 0.0;
    for (const double d : mean_dist) sq += (d - mean) * (d - mean);
    const double stddev = std::sqrt(sq / static_cast<double>(n - 1));  // sample standard deviation
    const double threshold = mean + params.std_mul * stddev;
    for (std::size_t i = 0; i < n; ++i) keep[i] = mean_dist[i] <= threshold;
  }
  return split(keep);
}

FilterResult remove_radius_outliers(std::span<const Eigen::Vector3d> points, const RadiusOutlierParams& params) {
  params.validate();
  return remove_radius_outliers(NeighborIndex(points), params);
}

FilterResult remove_radius_outliers(const NeighborIndex& index, const RadiusOutlierParams& params) {
  params.validate();
  const std::size_t n = index.size();
  std::vector<char> keep(n, 0);
  // "At least m other points within r" is "the (m + 1)-th nearest point,
  // the point itself included, is within r": a capped k-nearest search gives
  // the same decision as counting the whole ball (same squared distances,
  // same <= r^2 test), without visiting every point of a dense ball.
  const auto k = static_cast<std::size_t>(params.min_neighbors) + 1;
  const double r_sq = params.radius * params.radius;
  index.knn_all(k, [&](std::size_t i, std::span<const std::uint32_t> idx, std::span<const double> d2) {
    keep[i] = idx.size() >= k && d2[k - 1] <= r_sq;
  });
  return split(keep);
}

}  // namespace svkit
