// Rigid-transform helpers and ICP (registration.h).
//
// ICP, per iteration: nearest target point of every moved source point (in
// parallel, one slot per point), the pairs within the correspondence
// distance gathered in source order, then one increment:
//  - point-to-point: Kabsch (SVD of the cross-covariance, reflection fixed);
//  - point-to-plane: the linearised 6x6 normal equations of
//    sum ((R q + t - m) . n)^2 about the pairs' centroid, the rotation
//    rebuilt exactly from the axis-angle vector (never a linearised matrix).
// The pose is re-orthonormalised (SVD, det +1) after every composition.
// Sums run sequentially in source order, so the result is the same for any
// thread count.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <numbers>
#include <sstream>
#include <string>

#include <Eigen/Cholesky>
#include <Eigen/Geometry>
#include <Eigen/LU>
#include <Eigen/SVD>

#include "core/json_internal.h"
#include "core/parallel_internal.h"
#include "core/text_internal.h"
#include "svkit/error.h"
#include "registration/registration_internal.h"
#include "svkit/registration.h"

namespace svkit {
namespace {

using detail::format_number;

Eigen::Matrix3d proper_rotation(const Eigen::Matrix3d& m) {
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(m, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d u = svd.matrixU();
  const Eigen::Matrix3d v = svd.matrixV();
  if ((u * v.transpose()).determinant() < 0.0) u.col(2) = -u.col(2);
  return u * v.transpose();
}

double diagonal(std::span<const Eigen::Vector3d> pts) {
  const BoundingBox b = bounding_box(pts);
  return b.empty ? 0.0 : (b.max - b.min).norm();
}

// The rotation of the cross-covariance h (source x target) about the
// centroids pc, qc (SVD, reflection fixed) and the translation.
Eigen::Matrix4d kabsch_pose(const Eigen::Matrix3d& h, const Eigen::Vector3d& pc, const Eigen::Vector3d& qc) {
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(h, Eigen::ComputeFullU | Eigen::ComputeFullV);
  const Eigen::Matrix3d u = svd.matrixU();
  Eigen::Matrix3d v = svd.matrixV();
  if ((v * u.transpose()).determinant() < 0.0) v.col(2) = -v.col(2);  // reflection fix
  const Eigen::Matrix3d r = v * u.transpose();
  Eigen::Matrix4d out = Eigen::Matrix4d::Identity();
  out.topLeftCorner<3, 3>() = r;
  out.topRightCorner<3, 1>() = qc - r * pc;
  return out;
}

}  // namespace

Eigen::Matrix4d rigid_transform(std::span<const Eigen::Vector3d> p, std::span<const Eigen::Vector3d> q) {
  if (p.size() != q.size())
    throw InvalidArgument("rigid_transform: " + std::to_string(p.size()) + " source and " + std::to_string(q.size()) +
                          " target points (pairs are needed)");
  Eigen::Matrix4d out = Eigen::Matrix4d::Identity();
  if (p.empty()) return out;
  const double inv = 1.0 / static_cast<double>(p.size());
  Eigen::Vector3d pc = Eigen::Vector3d::Zero(), qc = Eigen::Vector3d::Zero();
  // Centroids relative to the first pair (far-from-origin data keeps its digits).
  const Eigen::Vector3d p0 = p[0], q0 = q[0];
  for (std::size_t i = 0; i < p.size(); ++i) {
    pc += p[i] - p0;
    qc += q[i] - q0;
  }
  pc = p0 + pc * inv;
  qc = q0 + qc * inv;
  Eigen::Matrix3d h = Eigen::Matrix3d::Zero();
  for (std::size_t i = 0; i < p.size(); ++i) h.noalias() += (p[i] - pc) * (q[i] - qc).transpose();
  return kabsch_pose(h, pc, qc);
}

Eigen::Matrix4d orthonormalize(const Eigen::Matrix4d& pose) {
  Eigen::Matrix4d out = pose;
  out.topLeftCorner<3, 3>() = proper_rotation(pose.topLeftCorner<3, 3>());
  out.row(3) << 0.0, 0.0, 0.0, 1.0;
  return out;
}

PoseDifference pose_difference(const Eigen::Matrix4d& a, const Eigen::Matrix4d& b) {
  const Eigen::Matrix3d r = a.topLeftCorner<3, 3>().transpose() * b.topLeftCorner<3, 3>();
  const Eigen::Quaterniond qr(proper_rotation(r));
  PoseDifference d;
  d.rotation_deg = 2.0 * std::atan2(qr.vec().norm(), std::abs(qr.w())) * 180.0 / std::numbers::pi;
  d.translation = (a.topRightCorner<3, 1>() - b.topRightCorner<3, 1>()).norm();
  return d;
}

std::vector<Eigen::Vector3d> transform_points(std::span<const Eigen::Vector3d> points, const Eigen::Matrix4d& pose) {
  std::vector<Eigen::Vector3d> out(points.size());
  const Eigen::Matrix3d r = pose.topLeftCorner<3, 3>();
  const Eigen::Vector3d t = pose.topRightCorner<3, 1>();
  for (std::size_t i = 0; i < points.size(); ++i) out[i] = r * points[i] + t;
  return out;
}

// ---------------------------------------------------------------------------
// NearestWithin

namespace {
constexpr std::uint64_t kFreeSlot = std::numeric_limits<std::uint64_t>::max();
constexpr std::int64_t kCellOffset = 8;                 // cells below the minimum corner (build reach < 4)
constexpr std::int64_t kCellLimit = (1 << 21) - 2 * kCellOffset;
inline std::uint64_t cell_key(std::int64_t x, std::int64_t y, std::int64_t z) {
  return static_cast<std::uint64_t>(x + kCellOffset) | (static_cast<std::uint64_t>(y + kCellOffset) << 21) |
         (static_cast<std::uint64_t>(z + kCellOffset) << 42);
}
inline std::uint64_t cell_hash(std::uint64_t key) {
  key *= 0x9E3779B97F4A7C15ull;
  return key ^ (key >> 29);
}
}  // namespace

NearestWithin::NearestWithin(std::span<const Eigen::Vector3d> points, double max_distance, double cell_fraction)
    : max_distance_(max_distance), points_(points.begin(), points.end()) {
  if (!(max_distance > 0.0) || !std::isfinite(max_distance))
    throw InvalidArgument("NearestWithin: max_distance must be finite and > 0, got " + format_number(max_distance));
  if (!(cell_fraction >= 0.25 && cell_fraction <= 1.0))
    throw InvalidArgument("NearestWithin: cell_fraction must be in [0.25, 1], got " + format_number(cell_fraction));
  cell_ = cell_fraction * max_distance;
  inv_cell_ = 1.0 / cell_;
  if (points_.empty()) return;
  const BoundingBox box = bounding_box(points_);
  origin_ = box.min;
  const double cells = ((box.max - box.min) * inv_cell_).maxCoeff();
  if (!(cells < static_cast<double>(kCellLimit)))
    throw InvalidArgument("the maximum correspondence distance " + format_number(max_distance) +
                          " is too small for points spanning " + format_number((box.max - box.min).maxCoeff()) +
                          " along an axis (at most 2^21 - 16 cells of half that distance)");
  // Every cell whose centre is within reach of a point lists it: a query in
  // the cell then finds all points within max_distance (slack for rounding).
  const double reach = (max_distance + 0.5 * std::sqrt(3.0) * cell_) * (1.0 + 1e-9);
  const double reach2 = reach * reach;
  // The cells of point i, in a fixed order.
  const auto for_cells = [&](std::size_t i, const auto& visit) {
    const Eigen::Vector3d r = points_[i] - origin_;
    const Eigen::Vector3d lo = ((r.array() - reach) * inv_cell_).floor();
    const Eigen::Vector3d hi = ((r.array() + reach) * inv_cell_).floor();
    for (auto z = static_cast<std::int64_t>(lo.z()); z <= static_cast<std::int64_t>(hi.z()); ++z)
      for (auto y = static_cast<std::int64_t>(lo.y()); y <= static_cast<std::int64_t>(hi.y()); ++y)
        for (auto x = static_cast<std::int64_t>(lo.x()); x <= static_cast<std::int64_t>(hi.x()); ++x) {
          const Eigen::Vector3d c((static_cast<double>(x) + 0.5) * cell_, (static_cast<double>(y) + 0.5) * cell_,
                                  (static_cast<double>(z) + 0.5) * cell_);
          if ((c - r).squaredNorm() <= reach2) visit(cell_key(x, y, z));
        }
  };
  // Pass 1: the cells (open addressing) and their counts; pass 2: the lists,
  // filled in ascending point order.
  std::size_t cap = 1024;
  while (cap < 32 * points_.size()) cap <<= 1;  // ~100 cells a point, shared by neighbours
  std::size_t used = 0;
  const auto slot_of = [&](std::uint64_t key) {
    std::uint64_t slot = cell_hash(key) & mask_;
    while (slot_key_[slot] != key && slot_key_[slot] != kFreeSlot) slot = (slot + 1) & mask_;
    return slot;
  };
  std::vector<std::uint32_t> count;
  const auto reset = [&](std::size_t c) {
    mask_ = c - 1;
    slot_key_.assign(c, kFreeSlot);
    count.assign(c, 0);
    used = 0;
  };
  reset(cap);
  for (bool fits = false; !fits;) {
    fits = true;
    std::size_t done = 0;
    for (std::size_t i = 0; i < points_.size() && fits; ++i) {
      for_cells(i, [&](std::uint64_t key) {
        const std::uint64_t slot = slot_of(key);
        if (slot_key_[slot] == kFreeSlot) {
          slot_key_[slot] = key;
          ++used;
        }
        ++count[slot];
      });
      fits = 2 * used <= cap;  // at most half full (one point adds < 200 cells)
      done = i + 1;
    }
    if (!fits) {  // a larger table, sized from the cells per point so far (sparse clouds share few cells)
      const double projected = static_cast<double>(used) / static_cast<double>(done) * static_cast<double>(points_.size());
      std::size_t want = cap << 2;
      while (static_cast<double>(want) < 2.5 * projected) want <<= 1;
      cap = want;
      reset(cap);
    }
  }
  slot_begin_.assign(cap, 0);
  slot_end_.assign(cap, 0);
  std::uint32_t total = 0;
  for (std::size_t s = 0; s < cap; ++s) {
    slot_begin_[s] = slot_end_[s] = total;
    total += count[s];
  }
  list_.resize(total);
  rho_.resize(total);
  for (std::size_t i = 0; i < points_.size(); ++i)
    for_cells(i, [&](std::uint64_t key) { list_[slot_end_[slot_of(key)]++] = static_cast<std::uint32_t>(i); });
  // Each list by (distance to the cell centre, index).
  std::vector<std::pair<double, std::uint32_t>> tmp;
  for (std::size_t s = 0; s < cap; ++s) {
    if (slot_key_[s] == kFreeSlot) continue;
    const std::uint64_t key = slot_key_[s];
    const auto coord = [&](int axis) {
      return (static_cast<double>(static_cast<std::int64_t>((key >> (21 * axis)) & 0x1FFFFF) - kCellOffset) + 0.5) * cell_;
    };
    const Eigen::Vector3d c(coord(0), coord(1), coord(2));
    tmp.clear();
    for (std::uint32_t e = slot_begin_[s]; e < slot_end_[s]; ++e)
      tmp.emplace_back((points_[list_[e]] - origin_ - c).norm(), list_[e]);
    std::sort(tmp.begin(), tmp.end());
    for (std::uint32_t e = slot_begin_[s]; e < slot_end_[s]; ++e) {
      rho_[e] = tmp[e - slot_begin_[s]].first;
      list_[e] = tmp[e - slot_begin_[s]].second;
    }
  }
}

bool NearestWithin::nearest(const Eigen::Vector3d& q, std::uint32_t& index, double& dist_sq) const {
  if (points_.empty()) return false;
  const Eigen::Vector3d rel = q - origin_;
  const Eigen::Vector3d c = (rel * inv_cell_).array().floor();
  constexpr auto lo = static_cast<double>(-kCellOffset), hi = static_cast<double>(kCellLimit + kCellOffset);
  if (!(c.x() >= lo && c.x() < hi && c.y() >= lo && c.y() < hi && c.z() >= lo && c.z() < hi)) return false;  // NaN too
  const std::uint64_t key =
      cell_key(static_cast<std::int64_t>(c.x()), static_cast<std::int64_t>(c.y()), static_cast<std::int64_t>(c.z()));
  std::uint64_t slot = cell_hash(key) & mask_;
  while (slot_key_[slot] != key) {
    if (slot_key_[slot] == kFreeSlot) return false;
    slot = (slot + 1) & mask_;
  }
  // |p - q| >= rho(p) - |q - centre|: once rho exceeds |q - centre| + the
  // best distance (or max_distance), no later point can be nearer.
  const double delta = (rel - (c.array() + 0.5).matrix() * cell_).norm();
  const double slack = 1e-9 * cell_;
  double best = std::numeric_limits<double>::infinity();
  double limit = delta + max_distance_ + slack;
  std::uint32_t who = 0;
  for (std::uint32_t e = slot_begin_[slot]; e < slot_end_[slot]; ++e) {
    if (rho_[e] > limit) break;
    const std::uint32_t j = list_[e];
    const double d2 = (points_[j] - q).squaredNorm();
    if (d2 < best || (d2 == best && j < who)) {  // ties: the lower index
      best = d2;
      who = j;
      limit = delta + std::sqrt(d2) + slack;
    }
  }
  if (!(best <= max_distance_ * max_distance_)) return false;
  index = who;
  dist_sq = best;
  return true;
}

void IcpParams::validate() const {
  if (method != IcpMethod::PointToPoint && method != IcpMethod::PointToPlane)
    throw InvalidArgument("icp: unknown method " + std::to_string(static_cast<int>(method)));
  if (max_iterations < 1) throw InvalidArgument("icp: max_iterations must be >= 1, got " + std::to_string(max_iterations));
  if (!(relative_tolerance > 0.0 && relative_tolerance < 1.0))
    throw InvalidArgument("icp: relative_tolerance must be in (0, 1), got " + format_number(relative_tolerance));
  if (kernel != RobustKernel::None && kernel != RobustKernel::Huber && kernel != RobustKernel::Tukey &&
      kernel != RobustKernel::GemanMcClure)
    throw InvalidArgument("icp: unknown kernel " + std::to_string(static_cast<int>(kernel)));
  if (!std::isfinite(kernel_scale) || kernel_scale < 0.0)
    throw InvalidArgument("icp: kernel_scale must be finite and >= 0, got " + format_number(kernel_scale));
}

const char* detail::kernel_name(RobustKernel k) {
  switch (k) {
    case RobustKernel::Huber: return "huber";
    case RobustKernel::Tukey: return "tukey";
    case RobustKernel::GemanMcClure: return "geman-mcclure";
    default: return "none";
  }
}

namespace {

double kernel_weight(RobustKernel k, double r, double c) {
  const double a = std::abs(r);
  switch (k) {
    case RobustKernel::Huber: return a <= c ? 1.0 : c / a;
    case RobustKernel::Tukey: {
      if (a >= c) return 0.0;
      const double u = 1.0 - (r / c) * (r / c);
      return u * u;
    }
    case RobustKernel::GemanMcClure: {
      const double u = c * c / (c * c + r * r);
      return u * u;
    }
    default: return 1.0;
  }
}

}  // namespace

std::string IcpParams::to_json() const {
  return detail::json_text({
      {"method", method == IcpMethod::PointToPoint ? "point" : "plane"},
      {"max_iterations", max_iterations},
      {"relative_tolerance", relative_tolerance},
      {"kernel", detail::kernel_name(kernel)},
      {"kernel_scale", kernel_scale}});
}

namespace {

// Kabsch with the pairs weighted by the kernel of their distance.
Eigen::Matrix4d weighted_rigid_transform(const std::vector<Eigen::Vector3d>& p, const std::vector<Eigen::Vector3d>& q,
                                         RobustKernel kernel, double c) {
  std::vector<double> w(p.size());
  double wsum = 0.0;
  Eigen::Vector3d pc = Eigen::Vector3d::Zero(), qc = Eigen::Vector3d::Zero();
  for (std::size_t i = 0; i < p.size(); ++i) {
    w[i] = kernel_weight(kernel, (p[i] - q[i]).norm(), c);
    wsum += w[i];
    pc += w[i] * (p[i] - p[0]);
    qc += w[i] * (q[i] - q[0]);
  }
  if (!(wsum > 0.0)) return Eigen::Matrix4d::Identity();
  pc = p[0] + pc / wsum;
  qc = q[0] + qc / wsum;
  Eigen::Matrix3d h = Eigen::Matrix3d::Zero();
  for (std::size_t i = 0; i < p.size(); ++i) h.noalias() += w[i] * (p[i] - pc) * (q[i] - qc).transpose();
  return kabsch_pose(h, pc, qc);
}

// The nearest target point within max_d2 (kd-tree or grid).
inline bool nearest_of(const NeighborIndex& target, const Eigen::Vector3d& q, double max_d2, std::vector<std::uint32_t>& idx,
                       std::vector<double>& dd, std::uint32_t& j, double& d2) {
  target.knn(q, 1, idx, dd);
  if (idx.empty() || !(dd[0] <= max_d2)) return false;
  j = idx[0];
  d2 = dd[0];
  return true;
}
inline bool nearest_of(const NearestWithin& target, const Eigen::Vector3d& q, double max_d2, std::vector<std::uint32_t>& /*idx*/,
                       std::vector<double>& /*dd*/, std::uint32_t& j, double& d2) {
  return target.nearest(q, j, d2) && d2 <= max_d2;
}

// Nearest target point of each moved source point within max_d2; -1 if none.
template <class Target>
void nearest_pairs(std::span<const Eigen::Vector3d> source, const Target& target, const Eigen::Matrix4d& pose,
                   double max_d2, std::vector<std::int64_t>& match, std::vector<double>& d2,
                   std::vector<Eigen::Vector3d>& moved) {
  const std::size_t n = source.size();
  match.assign(n, -1);
  d2.assign(n, 0.0);
  moved.resize(n);
  const Eigen::Matrix3d r = pose.topLeftCorner<3, 3>();
  const Eigen::Vector3d t = pose.topRightCorner<3, 1>();
  detail::parallel_for(detail::Range<std::size_t>(0, n, 256), [&](const detail::Range<std::size_t>& rg) {
    std::vector<std::uint32_t> idx;
    std::vector<double> dd;
    for (std::size_t i = rg.begin(); i != rg.end(); ++i) {
      moved[i] = r * source[i] + t;
      std::uint32_t j = 0;
      double dj = 0.0;
      if (nearest_of(target, moved[i], max_d2, idx, dd, j, dj)) {
        match[i] = j;
        d2[i] = dj;
      }
    }
  });
}

template <class Target>
Fitness fitness_of(std::span<const Eigen::Vector3d> source, const Target& target, const Eigen::Matrix4d& pose,
                   double max_correspondence_distance) {
  Fitness f;
  if (source.empty() || target.size() == 0) return f;
  std::vector<std::int64_t> match;
  std::vector<double> d2;
  std::vector<Eigen::Vector3d> moved;
  nearest_pairs(source, target, pose, max_correspondence_distance * max_correspondence_distance, match, d2, moved);
  double sum = 0.0;
  for (std::size_t i = 0; i < source.size(); ++i)
    if (match[i] >= 0) {
      sum += d2[i];
      ++f.inliers;
    }
  f.fitness_mse = f.inliers ? sum / static_cast<double>(f.inliers) : 0.0;
  f.inlier_fraction = static_cast<double>(f.inliers) / static_cast<double>(source.size());
  return f;
}

template <class Target>
IcpResult icp_with(std::span<const Eigen::Vector3d> source, const Target& target,
                   std::span<const Eigen::Vector3f> target_normals, const Eigen::Matrix4d& initial,
                   double max_correspondence_distance, const IcpParams& params) {
  params.validate();
  if (!(max_correspondence_distance > 0.0) || !std::isfinite(max_correspondence_distance))
    throw InvalidArgument("icp: max_correspondence_distance must be finite and > 0, got " +
                          format_number(max_correspondence_distance));
  if (!initial.allFinite()) throw InvalidArgument("icp: the initial pose is not finite");
  if (!target_normals.empty() && target_normals.size() != target.size())
    throw InvalidArgument("icp: " + std::to_string(target_normals.size()) + " target normals for " +
                          std::to_string(target.size()) + " target points");
  IcpResult res;
  res.pose = orthonormalize(initial);
  const bool plane = params.method == IcpMethod::PointToPlane && !target_normals.empty();
  const std::size_t min_pairs = plane ? 6 : 3;
  if (source.size() < 3 || target.size() < 3) {
    res.message = "icp: " + std::to_string(source.size()) + " source and " + std::to_string(target.size()) +
                  " target points; at least 3 each are needed";
    return res;
  }
  const auto tpts = target.points();
  const double extent = std::max(diagonal(source), std::numeric_limits<double>::min());
  const double max_d2 = max_correspondence_distance * max_correspondence_distance;
  const bool robust = params.kernel != RobustKernel::None;
  const double kscale = params.kernel_scale > 0.0 ? params.kernel_scale : max_correspondence_distance / 3.0;
  std::vector<std::int64_t> match;
  std::vector<double> d2;
  std::vector<Eigen::Vector3d> moved, pp, qq;
  double prev_mse = -1.0;
  for (int it = 0; it < params.max_iterations; ++it) {
    nearest_pairs(source, target, res.pose, max_d2, match, d2, moved);
    pp.clear();
    qq.clear();
    double sum = 0.0;
    std::vector<std::uint32_t> pair_target;
    for (std::size_t i = 0; i < source.size(); ++i)
      if (match[i] >= 0) {
        pp.push_back(moved[i]);
        qq.push_back(tpts[static_cast<std::size_t>(match[i])]);
        pair_target.push_back(static_cast<std::uint32_t>(match[i]));
        sum += d2[i];
      }
    if (pp.size() < min_pairs) {
      res.message = "icp: " + std::to_string(pp.size()) + " pairs within the correspondence distance " +
                    format_number(max_correspondence_distance) + " (too few; is the initial pose close enough?)";
      break;
    }
    const double mse = sum / static_cast<double>(pp.size());
    Eigen::Matrix4d inc = Eigen::Matrix4d::Identity();
    if (!plane && robust) {
      inc = weighted_rigid_transform(pp, qq, params.kernel, kscale);
    } else if (!plane) {
      inc = rigid_transform(pp, qq);
    } else {
      Eigen::Vector3d c = Eigen::Vector3d::Zero();
      for (const auto& p : pp) c += p - pp[0];
      c = pp[0] + c / static_cast<double>(pp.size());
      Eigen::Matrix<double, 6, 6> a = Eigen::Matrix<double, 6, 6>::Zero();
      Eigen::Matrix<double, 6, 1> b = Eigen::Matrix<double, 6, 1>::Zero();
      for (std::size_t k = 0; k < pp.size(); ++k) {
        const Eigen::Vector3d n = target_normals[pair_target[k]].cast<double>();
        const Eigen::Vector3d p = pp[k] - c;
        Eigen::Matrix<double, 6, 1> j;
        j.head<3>() = p.cross(n);
        j.tail<3>() = n;
        const double r = (pp[k] - qq[k]).dot(n);
        const double w = robust ? kernel_weight(params.kernel, r, kscale) : 1.0;
        if (w == 0.0) continue;
        a.noalias() += w * (j * j.transpose());
        b.noalias() += (w * r) * j;
      }
      // Tiny damping: planar scenes leave directions unconstrained.
      const double damp = 1e-12 * a.trace() + std::numeric_limits<double>::min();
      a.diagonal().array() += damp;
      const Eigen::Matrix<double, 6, 1> x = a.ldlt().solve(-b);
      if (!x.allFinite()) {
        res.message = "icp: singular point-to-plane system";
        break;
      }
      const Eigen::Vector3d w = x.head<3>();
      const double angle = w.norm();
      const Eigen::Matrix3d r =
          angle > 0.0 ? Eigen::AngleAxisd(angle, w / angle).toRotationMatrix() : Eigen::Matrix3d::Identity();
      inc.topLeftCorner<3, 3>() = r;
      inc.topRightCorner<3, 1>() = c - r * c + x.tail<3>();
    }
    res.pose = orthonormalize(inc * res.pose);
    res.iterations = it + 1;
    // Convergence: relative change of the MSE, or an increment that moves
    // no point of the source's extent by more than the tolerance.
    const Eigen::Quaterniond qi(inc.topLeftCorner<3, 3>().eval());
    const double rot = 2.0 * std::atan2(qi.vec().norm(), std::abs(qi.w()));
    Eigen::Vector3d c = Eigen::Vector3d::Zero();
    for (const auto& p : pp) c += p - pp[0];
    c = pp[0] + c / static_cast<double>(pp.size());
    const double motion = (inc.topLeftCorner<3, 3>() * c + inc.topRightCorner<3, 1>() - c).norm() + rot * extent;
    const bool small_step = motion <= params.relative_tolerance * extent;
    const bool flat_mse = prev_mse >= 0.0 && std::abs(prev_mse - mse) <= params.relative_tolerance * prev_mse;
    prev_mse = mse;
    if (small_step || flat_mse) {
      res.converged = true;
      break;
    }
  }
  if (!res.converged && res.message.empty())
    res.message = "icp: not converged in " + std::to_string(params.max_iterations) + " iterations";
  const Fitness f = fitness_of(source, target, res.pose, max_correspondence_distance);
  res.fitness_mse = f.fitness_mse;
  res.inlier_rmse = std::sqrt(f.fitness_mse);
  res.inliers = f.inliers;
  res.inlier_fraction = f.inlier_fraction;
  return res;
}

}  // namespace

Fitness evaluate_fitness(std::span<const Eigen::Vector3d> source, const NeighborIndex& target,
                         const Eigen::Matrix4d& pose, double max_correspondence_distance) {
  return fitness_of(source, target, pose, max_correspondence_distance);
}

Fitness evaluate_fitness(std::span<const Eigen::Vector3d> source, const NearestWithin& target,
                         const Eigen::Matrix4d& pose, double max_correspondence_distance) {
  if (max_correspondence_distance > target.max_distance())
    throw InvalidArgument("evaluate_fitness: the grid covers " + format_number(target.max_distance()) + ", less than the distance " +
                          format_number(max_correspondence_distance));
  return fitness_of(source, target, pose, max_correspondence_distance);
}

IcpResult icp(std::span<const Eigen::Vector3d> source, const NeighborIndex& target,
              std::span<const Eigen::Vector3f> target_normals, const Eigen::Matrix4d& initial,
              double max_correspondence_distance, const IcpParams& params) {
  return icp_with(source, target, target_normals, initial, max_correspondence_distance, params);
}

IcpResult icp(std::span<const Eigen::Vector3d> source, const NearestWithin& target,
              std::span<const Eigen::Vector3f> target_normals, const Eigen::Matrix4d& initial,
              double max_correspondence_distance, const IcpParams& params) {
  if (max_correspondence_distance > target.max_distance())
    throw InvalidArgument("icp: the grid covers " + format_number(target.max_distance()) + ", less than the correspondence distance " +
                          format_number(max_correspondence_distance));
  return icp_with(source, target, target_normals, initial, max_correspondence_distance, params);
}

}  // namespace svkit
