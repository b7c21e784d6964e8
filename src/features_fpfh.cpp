// FPFH descriptors (features.h). Three passes, each parallel over points and
// writing only its own slots:
//  1. the radius neighbourhood of every keypoint (kept for pass 3);
//  2. SPFH of every distinct point of those neighbourhoods, each over its
//     own radius neighbourhood (a flag array marks them, in point order);
//  3. FPFH of each keypoint = its SPFH + the distance-weighted mean of its
//     neighbours' SPFH, each 11-bin part renormalised to 100.
// Pair angles are computed in double from coordinates relative to the pair
// (differences of the stored doubles), so far-from-origin data keeps its
// precision; descriptors are stored as float.
#include "svkit/features.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <sstream>
#include <string>

#include <Eigen/Geometry>
#include <Eigen/LU>

#include <nanoflann.hpp>

#include "parallel_internal.h"
#include "svkit/error.h"
#include "svkit/neighbors.h"

namespace svkit {
namespace {

constexpr int kBinsPerAngle = 11;
constexpr double kHistogramSum = 100.0;

std::string num(double v) {
  std::ostringstream s;
  s.precision(17);
  s << v;
  return s.str();
}

inline int bin_of(double v, double lo, double hi) {
  const int b = static_cast<int>(std::floor(kBinsPerAngle * (v - lo) / (hi - lo)));
  return std::clamp(b, 0, kBinsPerAngle - 1);
}

// The bin of theta = atan2(y, x) among kBinsPerAngle equal bins of
// [-pi, pi] without the arc tangent: theta >= the boundary -pi + 2 pi k / 11
// is the sign of sin(theta - boundary) (both in the same half-turn), so the
// bin counts the boundaries of theta's half-plane it passes (the same bin as
// floor(11 (theta + pi) / (2 pi)) up to rounding at a boundary).
struct ThetaBounds {
  std::array<double, kBinsPerAngle - 1> c{}, s{};
  ThetaBounds() {
    for (int k = 1; k < kBinsPerAngle; ++k) {
      const double a = -std::numbers::pi + 2.0 * std::numbers::pi * k / kBinsPerAngle;
      c[static_cast<std::size_t>(k - 1)] = std::cos(a);
      s[static_cast<std::size_t>(k - 1)] = std::sin(a);
    }
  }
};
inline int theta_bin(double y, double x) {
  static const ThetaBounds b;
  constexpr int kHalf = kBinsPerAngle / 2;  // 5 boundaries below 0, 5 above
  const int first = y < 0.0 ? 0 : kHalf;
  int bin = y < 0.0 ? 0 : kHalf;
  for (int k = first; k < first + kHalf; ++k) {
    const auto i = static_cast<std::size_t>(k);
    bin += (b.c[i] * y - b.s[i] * x >= 0.0) ? 1 : 0;
  }
  return bin;
}

// Pair features of (p1, n1) and (p2, n2): the Darboux frame at the point whose
// normal is closer to the connecting line. Returns false for coincident points.
inline bool pair_features(const Eigen::Vector3d& p1, const Eigen::Vector3d& n1, const Eigen::Vector3d& p2,
                          const Eigen::Vector3d& n2, int& theta, double& alpha, double& phi) {
  Eigen::Vector3d d = p2 - p1;
  const double len = d.norm();
  if (!(len > 0.0)) return false;
  d /= len;
  const double a1 = n1.dot(d);
  const double a2 = n2.dot(d);
  Eigen::Vector3d u = n1, nt = n2;
  phi = a1;
  // acos is decreasing: the smaller angle to the line has the larger |cos|.
  if (std::abs(a1) < std::abs(a2)) {
    u = n2;
    nt = n1;
    d = -d;
    phi = -a2;
  }
  Eigen::Vector3d v = d.cross(u);
  const double vn = v.norm();
  if (!(vn > 0.0)) {  // normal along the line: the frame is undefined
    theta = theta_bin(0.0, 1.0);  // theta = 0
    alpha = 0.0;
    return true;
  }
  v /= vn;
  const Eigen::Vector3d w = u.cross(v);
  alpha = v.dot(nt);
  theta = theta_bin(w.dot(nt), u.dot(nt));
  return true;
}

using Histogram = std::array<double, kFpfhBins>;

// SPFH of point i over its radius neighbourhood (idx sorted, i among them).
void spfh(std::size_t i, std::span<const Eigen::Vector3d> pts, std::span<const Eigen::Vector3f> normals,
          std::span<const std::uint32_t> idx, Histogram& h) {
  h.fill(0.0);
  const Eigen::Vector3d& p = pts[i];
  const Eigen::Vector3d n = normals[i].cast<double>();
  int count = 0;
  thread_local std::vector<std::array<int, 3>> bins;
  bins.clear();
  for (const std::uint32_t j : idx) {
    if (j == i) continue;
    int theta = 0;
    double alpha, phi;
    if (!pair_features(p, n, pts[j], normals[j].cast<double>(), theta, alpha, phi)) continue;
    bins.push_back({theta, bin_of(alpha, -1.0, 1.0),
                    bin_of(phi, -1.0, 1.0)});
    ++count;
  }
  if (count == 0) return;
  const double inc = kHistogramSum / count;
  for (const auto& b : bins) {
    h[static_cast<std::size_t>(b[0])] += inc;
    h[static_cast<std::size_t>(kBinsPerAngle + b[1])] += inc;
    h[static_cast<std::size_t>(2 * kBinsPerAngle + b[2])] += inc;
  }
}

}  // namespace

bool is_valid(const Fpfh& f) {
  return std::any_of(f.begin(), f.end(), [](float v) { return v != 0.0f; });
}

void FpfhParams::validate() const {
  if (!(radius > 0.0) || !std::isfinite(radius))
    throw InvalidArgument("fpfh: radius must be finite and > 0, got " + num(radius));
}

std::vector<Fpfh> fpfh(const NeighborIndex& index, std::span<const Eigen::Vector3f> normals,
                       std::span<const std::uint32_t> keypoints, const FpfhParams& params) {
  params.validate();
  const std::size_t n = index.size();
  if (normals.size() != n)
    throw InvalidArgument("fpfh: " + std::to_string(normals.size()) + " normals for " + std::to_string(n) +
                          " points (one unit normal per point is needed)");
  for (const std::uint32_t k : keypoints)
    if (k >= n)
      throw InvalidArgument("fpfh: keypoint index " + std::to_string(k) + " out of range (" + std::to_string(n) +
                            " points)");
  const auto pts = index.points();
  const double r = params.radius;
  const std::size_t nk = keypoints.size();

  // 1. Keypoint neighbourhoods.
  std::vector<std::vector<std::uint32_t>> nbr(nk);
  std::vector<std::vector<double>> nbr_d2(nk);
  detail::parallel_for(detail::Range<std::size_t>(0, nk, 16), [&](const detail::Range<std::size_t>& rg) {
    for (std::size_t k = rg.begin(); k != rg.end(); ++k) index.radius(pts[keypoints[k]], r, nbr[k], nbr_d2[k]);
  });

  // 2. SPFH of every point in a keypoint neighbourhood.
  std::vector<std::uint8_t> needed(n, 0);
  for (std::size_t k = 0; k < nk; ++k) {
    needed[keypoints[k]] = 1;
    for (const std::uint32_t j : nbr[k]) needed[j] = 1;
  }
  std::vector<std::uint32_t> slot(n, 0);
  std::vector<std::uint32_t> needed_points;
  for (std::size_t i = 0; i < n; ++i)
    if (needed[i]) {
      slot[i] = static_cast<std::uint32_t>(needed_points.size());
      needed_points.push_back(static_cast<std::uint32_t>(i));
    }
  // A keypoint's neighbourhood is already known: reuse it (no second search).
  constexpr std::uint32_t kNone = std::numeric_limits<std::uint32_t>::max();
  std::vector<std::uint32_t> keypoint_of(n, kNone);
  for (std::size_t k = 0; k < nk; ++k) keypoint_of[keypoints[k]] = static_cast<std::uint32_t>(k);
  std::vector<Histogram> spf(needed_points.size());
  detail::parallel_for(detail::Range<std::size_t>(0, needed_points.size(), 16),
                    [&](const detail::Range<std::size_t>& rg) {
                      std::vector<std::uint32_t> idx;
                      std::vector<double> d2;
                      for (std::size_t s = rg.begin(); s != rg.end(); ++s) {
                        const std::uint32_t i = needed_points[s];
                        if (keypoint_of[i] != kNone) {
                          spfh(i, pts, normals, nbr[keypoint_of[i]], spf[s]);
                        } else {
                          index.radius(pts[i], r, idx, d2);
                          spfh(i, pts, normals, idx, spf[s]);
                        }
                      }
                    });

  // 3. FPFH: own SPFH + (1/m) sum SPFH(q) / |q - p|, parts renormalised.
  std::vector<Fpfh> out(nk);
  detail::parallel_for(detail::Range<std::size_t>(0, nk, 16), [&](const detail::Range<std::size_t>& rg) {
    for (std::size_t k = rg.begin(); k != rg.end(); ++k) {
      const std::uint32_t p = keypoints[k];
      Histogram acc{};
      Histogram nb{};
      int m = 0;
      for (std::size_t t = 0; t < nbr[k].size(); ++t) {
        const std::uint32_t q = nbr[k][t];
        if (q == p || !(nbr_d2[k][t] > 0.0)) continue;
        const double w = 1.0 / std::sqrt(nbr_d2[k][t]);
        const Histogram& h = spf[slot[q]];
        for (std::size_t b = 0; b < kFpfhBins; ++b) nb[b] += w * h[b];
        ++m;
      }
      const Histogram& own = spf[slot[p]];
      for (std::size_t b = 0; b < kFpfhBins; ++b) acc[b] = own[b] + (m > 0 ? nb[b] / m : 0.0);
      Fpfh& f = out[k];
      for (int part = 0; part < 3; ++part) {
        double sum = 0.0;
        for (int b = 0; b < kBinsPerAngle; ++b) sum += acc[static_cast<std::size_t>(part * kBinsPerAngle + b)];
        const double scale = sum > 0.0 ? kHistogramSum / sum : 0.0;
        for (int b = 0; b < kBinsPerAngle; ++b) {
          const auto bi = static_cast<std::size_t>(part * kBinsPerAngle + b);
          f[bi] = static_cast<float>(acc[bi] * scale);
        }
      }
    }
  });
  return out;
}

std::vector<Fpfh> fpfh(const NeighborIndex& index, std::span<const Eigen::Vector3f> normals,
                       const FpfhParams& params) {
  std::vector<std::uint32_t> all(index.size());
  for (std::size_t i = 0; i < all.size(); ++i) all[i] = static_cast<std::uint32_t>(i);
  return fpfh(index, normals, all, params);
}

// ---------------------------------------------------------------------------
// FeatureIndex: nanoflann kd-tree over the descriptors (float, 33 dims).
// Measured against a vectorised brute force (bin-major, 16 descriptors per
// step): equal on the LiDAR pair (2,165 target descriptors), twice as fast
// on the tee template (its ~10^4 descriptors).

namespace {
struct FeatureData {
  std::vector<Fpfh> f;
  [[nodiscard]] std::size_t kdtree_get_point_count() const { return f.size(); }
  [[nodiscard]] float kdtree_get_pt(std::uint32_t i, std::size_t dim) const { return f[i][dim]; }
  template <class Box>
  bool kdtree_get_bbox(Box& /*box*/) const {
    return false;
  }
};
using FeatureTree = nanoflann::KDTreeSingleIndexAdaptor<nanoflann::L2_Simple_Adaptor<float, FeatureData, float>,
                                                        FeatureData, static_cast<int>(kFpfhBins), std::uint32_t>;
}  // namespace

struct FeatureIndex::Impl {
  FeatureData data;
  std::unique_ptr<FeatureTree> tree;
};

FeatureIndex::FeatureIndex() : impl_(std::make_unique<Impl>()) {}
FeatureIndex::FeatureIndex(std::span<const Fpfh> features) : impl_(std::make_unique<Impl>()) {
  impl_->data.f.assign(features.begin(), features.end());
  if (!impl_->data.f.empty()) {
    impl_->tree = std::make_unique<FeatureTree>(static_cast<int>(kFpfhBins), impl_->data,
                                                nanoflann::KDTreeSingleIndexAdaptorParams(10));
    impl_->tree->buildIndex();
  }
}
FeatureIndex::~FeatureIndex() = default;
FeatureIndex::FeatureIndex(FeatureIndex&&) noexcept = default;
FeatureIndex& FeatureIndex::operator=(FeatureIndex&&) noexcept = default;

std::size_t FeatureIndex::size() const { return impl_->data.f.size(); }

void FeatureIndex::knn(const Fpfh& query, std::size_t k, std::vector<std::uint32_t>& indices,
                       std::vector<float>& dist_sq) const {
  const std::size_t m = std::min(k, size());
  indices.resize(m);
  dist_sq.resize(m);
  if (m == 0) return;
  nanoflann::KNNResultSet<float, std::uint32_t> rs(m);
  rs.init(indices.data(), dist_sq.data());
  impl_->tree->findNeighbors(rs, query.data(), nanoflann::SearchParams());
  // Ties by index (the tree's order among equal distances depends on its shape).
  std::vector<std::pair<float, std::uint32_t>> tmp(m);
  for (std::size_t i = 0; i < m; ++i) tmp[i] = {dist_sq[i], indices[i]};
  std::sort(tmp.begin(), tmp.end());
  for (std::size_t i = 0; i < m; ++i) {
    dist_sq[i] = tmp[i].first;
    indices[i] = tmp[i].second;
  }
}

}  // namespace svkit
