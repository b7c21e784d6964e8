// FPFH descriptors (fpfh.h). Fixed-radius neighbourhoods come from a
// grid of cubes of edge r (RadiusGrid: no sorting by distance, no tree).
// Four passes, each parallel over points and writing only its own slots:
//  1. the neighbourhood of every keypoint (kept for passes 2-4);
//  2. the neighbourhood of every other point in those (the "needed" points,
//     whose SPFH is used), and the bins of each of their pairs towards a
//     point of higher rank;
//  3. SPFH of every needed point from integer bin counts: the pair (p, q)
//     gives the same angles seen from p or from q (the frame sits at the
//     point whose normal is closer to the line, whichever comes first), so
//     each pair between two needed points is computed once; only a tie
//     (both normals equally close) is computed from each side;
//  4. FPFH of each keypoint = its SPFH + the distance-weighted mean of its
//     neighbours' SPFH, each 11-bin part renormalised to 100.
// On the synthetic pile's template and segments the descriptors are bit for
// bit those of a per-point computation (a kd-tree radius search per point,
// every pair computed from both sides). Pair angles are computed in double
// from coordinates relative to the pair (differences of the stored doubles),
// so far-from-origin data keeps its precision; descriptors are stored as
// float.
#include "svkit/fpfh.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <numbers>
#include <sstream>
#include <string>

#include <Eigen/Geometry>
#include <Eigen/LU>

#include <nanoflann.hpp>

#include "core/json_internal.h"
#include "core/parallel_internal.h"
#include "core/text_internal.h"
#include "svkit/error.h"
#include "svkit/neighbors.h"

namespace svkit {
namespace {

constexpr int kBinsPerAngle = 11;
constexpr double kHistogramSum = 100.0;

using detail::format_number;

// = clamp(floor(x), 0, 10) for x = 11 (v - lo) / (hi - lo): on [0, 10] the
// truncation is the floor (no libm call: floor is one on plain x86-64).
inline int bin_of(double v, double lo, double hi) {
  const double x = kBinsPerAngle * (v - lo) / (hi - lo);
  return static_cast<int>(std::clamp(x, 0.0, static_cast<double>(kBinsPerAngle - 1)));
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
// The same bins for (p2, n2, p1, n1) unless `tie` (both normals equally close).
inline bool pair_features(const Eigen::Vector3d& p1, const Eigen::Vector3d& n1, const Eigen::Vector3d& p2,
                          const Eigen::Vector3d& n2, int& theta, double& alpha, double& phi, bool& tie) {
  Eigen::Vector3d d = p2 - p1;
  const double len = d.norm();
  if (!(len > 0.0)) return false;
  d /= len;
  const double a1 = n1.dot(d);
  const double a2 = n2.dot(d);
  Eigen::Vector3d u = n1, nt = n2;
  phi = a1;
  tie = std::abs(a1) == std::abs(a2);  // then the pair (p2, p1) takes the frame at p2, not p1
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

// Fixed-radius neighbourhoods from a grid of cubes of edge r: the points
// sorted by (cube z, y, x, index) get a rank; a point's neighbours, scanned
// over the 9 rows of 3 cubes around its own in ascending order, come out in
// ascending rank, so the neighbour j of i finds i in its own list by binary
// search (the pair's angles are computed once for both points).
class RadiusGrid {
 public:
  RadiusGrid(std::span<const Eigen::Vector3d> pts, double r) : pts_(pts), r2_(r * r) {
    const std::size_t n = pts.size();
    Eigen::Vector3d lo = pts.empty() ? Eigen::Vector3d::Zero() : pts[0];
    for (const auto& p : pts) lo = lo.cwiseMin(p);
    const double inv = 1.0 / r;
    cell_.resize(n);
    constexpr double kMaxCell = 4.0e18;  // clamped (a radius below the data's resolution): still exact, as
                                         // the neighbours of a clamped point are in its cube or the next
    for (std::size_t i = 0; i < n; ++i) {
      const Eigen::Vector3d c = ((pts[i] - lo) * inv).array().floor().min(kMaxCell);
      cell_[i] = {static_cast<std::int64_t>(c.z()), static_cast<std::int64_t>(c.y()), static_cast<std::int64_t>(c.x())};
    }
    point_.resize(n);
    for (std::size_t i = 0; i < n; ++i) point_[i] = static_cast<std::uint32_t>(i);
    std::sort(point_.begin(), point_.end(), [&](std::uint32_t a, std::uint32_t b) {
      return cell_[a] < cell_[b] || (cell_[a] == cell_[b] && a < b);
    });
    rank_.resize(n);
    for (std::size_t k = 0; k < n; ++k) rank_[point_[k]] = static_cast<std::uint32_t>(k);
    for (std::size_t k = 0; k < n; ++k)
      if (k == 0 || cell_[point_[k]] != cell_[point_[k - 1]]) {
        keys_.push_back(cell_[point_[k]]);
        start_.push_back(static_cast<std::uint32_t>(k));
      }
    start_.push_back(static_cast<std::uint32_t>(n));
  }
  [[nodiscard]] std::uint32_t rank(std::uint32_t i) const { return rank_[i]; }
  [[nodiscard]] std::uint32_t point(std::uint32_t k) const { return point_[k]; }
  /// The points j != i within r of point i, by ascending rank (their ranks).
  void neighbours(std::uint32_t i, std::vector<std::uint32_t>& out) const {
    out.clear();
    const Key& c = cell_[i];
    const Eigen::Vector3d& p = pts_[i];
    for (std::int64_t dz = -1; dz <= 1; ++dz)
      for (std::int64_t dy = -1; dy <= 1; ++dy) {
        const Key first{c[0] + dz, c[1] + dy, c[2] - 1}, last{c[0] + dz, c[1] + dy, c[2] + 1};
        const auto b = std::lower_bound(keys_.begin(), keys_.end(), first);
        const auto e = std::upper_bound(b, keys_.end(), last);
        if (b == e) continue;
        const std::uint32_t kb = start_[static_cast<std::size_t>(b - keys_.begin())];
        const std::uint32_t ke = start_[static_cast<std::size_t>(e - keys_.begin())];
        for (std::uint32_t k = kb; k < ke; ++k) {
          const std::uint32_t j = point_[k];
          if (j != i && (pts_[j] - p).squaredNorm() <= r2_) out.push_back(k);
        }
      }
  }

 private:
  using Key = std::array<std::int64_t, 3>;
  std::span<const Eigen::Vector3d> pts_;
  double r2_;
  std::vector<Key> cell_;               // per point
  std::vector<std::uint32_t> point_;    // rank -> point
  std::vector<std::uint32_t> rank_;     // point -> rank
  std::vector<Key> keys_;               // distinct cubes, ascending
  std::vector<std::uint32_t> start_;    // their first rank (+ end)
};

// A pair's three bins packed (theta | alpha << 8 | phi << 16); kNoPair for
// coincident points; kOwnFrame when the two normals make the same angle with
// the line (each point then takes the frame at itself: computed per side).
constexpr std::uint32_t kNoPair = 0xFFFFFFFFu, kOwnFrame = 0xFFFFFFFEu;

inline std::uint32_t pair_bins(const Eigen::Vector3d& p1, const Eigen::Vector3d& n1, const Eigen::Vector3d& p2,
                               const Eigen::Vector3d& n2, bool shared) {
  int theta = 0;
  double alpha = 0.0, phi = 0.0;
  bool tie = false;
  if (!pair_features(p1, n1, p2, n2, theta, alpha, phi, tie)) return kNoPair;
  if (shared && tie) return kOwnFrame;
  return static_cast<std::uint32_t>(theta) | static_cast<std::uint32_t>(bin_of(alpha, -1.0, 1.0)) << 8 |
         static_cast<std::uint32_t>(bin_of(phi, -1.0, 1.0)) << 16;
}

}  // namespace

bool is_valid(const Fpfh& f) {
  return std::any_of(f.begin(), f.end(), [](float v) { return v != 0.0f; });
}

void FpfhParams::validate() const {
  if (!(radius > 0.0) || !std::isfinite(radius))
    throw InvalidArgument("fpfh: radius must be finite and > 0, got " + format_number(radius));
}

std::string FpfhParams::to_json() const {
  return detail::json_text({
      {"radius", radius}});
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
  const std::size_t nk = keypoints.size();
  const RadiusGrid grid(pts, params.radius);
  using detail::parallel_for;
  using detail::Range;
  // 1. Keypoint neighbourhoods (ranks), then every point they reach.
  std::vector<std::vector<std::uint32_t>> knbr(nk);
  parallel_for(Range<std::size_t>(0, nk, 16), [&](const Range<std::size_t>& rg) {
    std::vector<std::uint32_t> scratch;  // grows once; each list gets its exact size
    for (std::size_t k = rg.begin(); k != rg.end(); ++k) {
      grid.neighbours(keypoints[k], scratch);
      knbr[k].assign(scratch.begin(), scratch.end());
    }
  });
  constexpr std::uint32_t kNone = std::numeric_limits<std::uint32_t>::max();
  std::vector<std::uint32_t> slot(n, kNone);  // rank -> slot of a needed point
  for (std::size_t k = 0; k < nk; ++k) {
    slot[grid.rank(keypoints[k])] = 0;
    for (const std::uint32_t j : knbr[k]) slot[j] = 0;
  }
  std::vector<std::uint32_t> needed;  // ranks, ascending
  for (std::uint32_t k = 0; k < n; ++k)
    if (slot[k] == 0) {
      slot[k] = static_cast<std::uint32_t>(needed.size());
      needed.push_back(k);
    }
  std::vector<std::uint32_t> keypoint_of(needed.size(), kNone);
  for (std::size_t k = 0; k < nk; ++k) keypoint_of[slot[grid.rank(keypoints[k])]] = static_cast<std::uint32_t>(k);
  // 2. Neighbourhoods of the needed points (a keypoint's is known), and the
  //    bins of each pair towards a higher rank.
  std::vector<std::vector<std::uint32_t>> own(needed.size());
  std::vector<std::vector<std::uint32_t>> bins(needed.size());
  const auto nbr_of = [&](std::size_t s) -> const std::vector<std::uint32_t>& {
    return keypoint_of[s] != kNone ? knbr[keypoint_of[s]] : own[s];
  };
  parallel_for(Range<std::size_t>(0, needed.size(), 16), [&](const Range<std::size_t>& rg) {
    std::vector<std::uint32_t> scratch;
    for (std::size_t s = rg.begin(); s != rg.end(); ++s) {
      const std::uint32_t ri = needed[s], i = grid.point(ri);
      if (keypoint_of[s] == kNone) {
        grid.neighbours(i, scratch);
        own[s].assign(scratch.begin(), scratch.end());
      }
      const auto& nb = nbr_of(s);
      const Eigen::Vector3d ni = normals[i].cast<double>();
      auto& b = bins[s];
      b.assign(nb.size(), kNoPair);
      for (std::size_t t = 0; t < nb.size(); ++t)
        if (nb[t] > ri) {
          const std::uint32_t j = grid.point(nb[t]);
          b[t] = pair_bins(pts[i], ni, pts[j], normals[j].cast<double>(), slot[nb[t]] != kNone);
        }
    }
  });
  // 3. SPFH of every needed point: its pairs towards higher ranks from its
  //    own list, towards lower ranks from the other point's list.
  std::vector<Histogram> spf(needed.size());
  parallel_for(Range<std::size_t>(0, needed.size(), 16), [&](const Range<std::size_t>& rg) {
    for (std::size_t s = rg.begin(); s != rg.end(); ++s) {
      const std::uint32_t ri = needed[s], i = grid.point(ri);
      const auto& nb = nbr_of(s);
      std::array<std::uint32_t, kFpfhBins> count{};
      std::uint32_t pairs = 0;
      const auto add = [&](std::uint32_t code) {
        if (code == kNoPair) return;
        count[code & 0xFFu] += 1;
        count[kBinsPerAngle + ((code >> 8) & 0xFFu)] += 1;
        count[2 * kBinsPerAngle + (code >> 16)] += 1;
        ++pairs;
      };
      for (std::size_t t = 0; t < nb.size(); ++t) {
        const std::uint32_t rj = nb[t], j = grid.point(rj);
        std::uint32_t code = kOwnFrame;
        if (rj > ri) {
          code = bins[s][t];
        } else if (slot[rj] != kNone) {
          const auto& other = nbr_of(slot[rj]);
          const auto at = std::lower_bound(other.begin(), other.end(), ri);
          // i is in j's list (the distance test is symmetric); else compute it here
          if (at != other.end() && *at == ri) code = bins[slot[rj]][static_cast<std::size_t>(at - other.begin())];
        }
        if (code == kOwnFrame) code = pair_bins(pts[i], normals[i].cast<double>(), pts[j], normals[j].cast<double>(), false);
        add(code);
      }
      Histogram& h = spf[s];
      h.fill(0.0);
      if (pairs == 0) continue;
      const double inc = kHistogramSum / pairs;
      for (std::size_t b = 0; b < kFpfhBins; ++b) h[b] = inc * count[b];
    }
  });
  // 4. FPFH: own SPFH + (1/m) sum SPFH(q) / |q - p|, parts renormalised.
  std::vector<Fpfh> out(nk);
  parallel_for(Range<std::size_t>(0, nk, 16), [&](const Range<std::size_t>& rg) {
    for (std::size_t k = rg.begin(); k != rg.end(); ++k) {
      const std::uint32_t p = keypoints[k];
      Histogram acc{}, nb{};
      int m = 0;
      for (const std::uint32_t rq : knbr[k]) {
        const double d2 = (pts[grid.point(rq)] - pts[p]).squaredNorm();
        if (!(d2 > 0.0)) continue;
        const double w = 1.0 / std::sqrt(d2);
        const Histogram& h = spf[slot[rq]];
        for (std::size_t b = 0; b < kFpfhBins; ++b) nb[b] += w * h[b];
        ++m;
      }
      const Histogram& own_h = spf[slot[grid.rank(p)]];
      for (std::size_t b = 0; b < kFpfhBins; ++b) acc[b] = own_h[b] + (m > 0 ? nb[b] / m : 0.0);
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
// on the tee template (its ~10^4 descriptors). In 33 dimensions the tree
// still computes ~40 % of the distances (tee template), so the distance is
// what counts: four bins at a time (GCC/Clang vector extension), the bins
// stored by decreasing variance over the indexed descriptors, and a stop as
// soon as the partial sum exceeds the current k-th distance (sums of
// squares only grow, so a stopped point could not have been kept: the
// result is exact). nanoflann's leaf loop does not pass that bound, so the
// query buffer carries it: [bins (permuted, padded), k, the k distances of
// the result set]. 980 -> 577 million instructions for the pile's 5,333
// queries against the tee template, the same neighbours in the same order.

namespace {
constexpr std::size_t kPadded = 36;      // 33 bins + 3 zeros: nine groups of four
constexpr std::size_t kKSlot = kPadded;  // query buffer: k here, then the result set's k distances
using Padded = std::array<float, kPadded>;
using Float4 = float __attribute__((vector_size(16)));

inline Float4 load4(const float* x) {
  Float4 v;
  std::memcpy(&v, x, sizeof v);
  return v;
}

struct FeatureData {
  std::vector<Padded> f;
  [[nodiscard]] std::size_t kdtree_get_point_count() const { return f.size(); }
  [[nodiscard]] float kdtree_get_pt(std::uint32_t i, std::size_t dim) const { return f[i][dim]; }
  template <class Box>
  bool kdtree_get_bbox(Box& /*box*/) const {
    return false;
  }
};

// Squared L2 distance, stopping once above the bound in the query buffer.
struct BoundedL2 {
  using ElementType = float;
  using DistanceType = float;
  const FeatureData& data;
  explicit BoundedL2(const FeatureData& d) : data(d) {}
  [[nodiscard]] float evalMetric(const float* a, std::uint32_t b, std::size_t /*dim*/) const {
    const float* p = data.f[b].data();
    const auto k = static_cast<std::size_t>(a[kKSlot]);
    const float worst = a[kKSlot + k];  // the k-th distance so far (float max until k are found)
    Float4 acc = {0.0f, 0.0f, 0.0f, 0.0f};
    const auto sum = [&] { return (acc[0] + acc[2]) + (acc[1] + acc[3]); };
    for (std::size_t d = 0; d < kPadded; d += 4) {
      const Float4 t = load4(a + d) - load4(p + d);
      acc += t * t;
      if (d % 8 == 4 && d < 28 && sum() > worst) return sum();
    }
    return sum();
  }
  template <class U, class V>
  [[nodiscard]] float accum_dist(U a, V b, std::size_t /*dim*/) const {
    return (a - b) * (a - b);
  }
};
using FeatureTree = nanoflann::KDTreeSingleIndexAdaptor<BoundedL2, FeatureData, static_cast<int>(kFpfhBins), std::uint32_t>;
}  // namespace

struct FeatureIndex::Impl {
  FeatureData data;
  std::array<std::size_t, kFpfhBins> order{};  // stored bin d = descriptor bin order[d]
  std::unique_ptr<FeatureTree> tree;
};

FeatureIndex::FeatureIndex() : impl_(std::make_unique<Impl>()) {}
FeatureIndex::FeatureIndex(std::span<const Fpfh> features) : impl_(std::make_unique<Impl>()) {
  std::array<double, kFpfhBins> mean{}, var{};
  for (const Fpfh& f : features)
    for (std::size_t d = 0; d < kFpfhBins; ++d) mean[d] += f[d];
  for (double& m : mean) m /= static_cast<double>(std::max<std::size_t>(1, features.size()));
  for (const Fpfh& f : features)
    for (std::size_t d = 0; d < kFpfhBins; ++d) var[d] += (f[d] - mean[d]) * (f[d] - mean[d]);
  auto& order = impl_->order;
  for (std::size_t d = 0; d < kFpfhBins; ++d) order[d] = d;
  std::stable_sort(order.begin(), order.end(), [&](std::size_t x, std::size_t y) { return var[x] > var[y]; });
  impl_->data.f.resize(features.size());
  for (std::size_t i = 0; i < features.size(); ++i) {
    impl_->data.f[i].fill(0.0f);
    for (std::size_t d = 0; d < kFpfhBins; ++d) impl_->data.f[i][d] = features[i][order[d]];
  }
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
  std::vector<float> buf(kKSlot + 1 + m, 0.0f);
  for (std::size_t d = 0; d < kFpfhBins; ++d) buf[d] = query[impl_->order[d]];
  buf[kKSlot] = static_cast<float>(m);
  nanoflann::KNNResultSet<float, std::uint32_t> rs(m);
  rs.init(indices.data(), buf.data() + kKSlot + 1);
  impl_->tree->findNeighbors(rs, buf.data(), nanoflann::SearchParams());
  // Ties by index (the tree's order among equal distances depends on its shape).
  std::vector<std::pair<float, std::uint32_t>> tmp(m);
  for (std::size_t i = 0; i < m; ++i) tmp[i] = {buf[kKSlot + 1 + i], indices[i]};
  std::sort(tmp.begin(), tmp.end());
  for (std::size_t i = 0; i < m; ++i) {
    dist_sq[i] = tmp[i].first;
    indices[i] = tmp[i].second;
  }
}

}  // namespace svkit
