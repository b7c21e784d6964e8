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
#include <numbers>
#include <sstream>
#include <string>

#include <Eigen/Cholesky>
#include <Eigen/Geometry>
#include <Eigen/LU>
#include <Eigen/SVD>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include "svkit/error.h"
#include "svkit/registration.h"

namespace svkit {
namespace {

std::string num(double v) {
  std::ostringstream s;
  s.precision(17);
  s << v;
  return s.str();
}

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
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(h, Eigen::ComputeFullU | Eigen::ComputeFullV);
  const Eigen::Matrix3d u = svd.matrixU();
  Eigen::Matrix3d v = svd.matrixV();
  if ((v * u.transpose()).determinant() < 0.0) v.col(2) = -v.col(2);  // reflection fix
  const Eigen::Matrix3d r = v * u.transpose();
  out.topLeftCorner<3, 3>() = r;
  out.topRightCorner<3, 1>() = qc - r * pc;
  return out;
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

void IcpParams::validate() const {
  if (method != IcpMethod::PointToPoint && method != IcpMethod::PointToPlane)
    throw InvalidArgument("icp: unknown method " + std::to_string(static_cast<int>(method)));
  if (!(max_correspondence_distance > 0.0) || !std::isfinite(max_correspondence_distance))
    throw InvalidArgument("icp: max_correspondence_distance must be finite and > 0, got " +
                          num(max_correspondence_distance));
  if (max_iterations < 1) throw InvalidArgument("icp: max_iterations must be >= 1, got " + std::to_string(max_iterations));
  if (!(relative_tolerance > 0.0 && relative_tolerance < 1.0))
    throw InvalidArgument("icp: relative_tolerance must be in (0, 1), got " + num(relative_tolerance));
}

namespace {

// Nearest target point of each moved source point within max_d2; -1 if none.
void nearest_pairs(std::span<const Eigen::Vector3d> source, const NeighborIndex& target, const Eigen::Matrix4d& pose,
                   double max_d2, std::vector<std::int64_t>& match, std::vector<double>& d2,
                   std::vector<Eigen::Vector3d>& moved) {
  const std::size_t n = source.size();
  match.assign(n, -1);
  d2.assign(n, 0.0);
  moved.resize(n);
  const Eigen::Matrix3d r = pose.topLeftCorner<3, 3>();
  const Eigen::Vector3d t = pose.topRightCorner<3, 1>();
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, 256), [&](const tbb::blocked_range<std::size_t>& rg) {
    std::vector<std::uint32_t> idx;
    std::vector<double> dd;
    for (std::size_t i = rg.begin(); i != rg.end(); ++i) {
      moved[i] = r * source[i] + t;
      target.knn(moved[i], 1, idx, dd);
      if (!idx.empty() && dd[0] <= max_d2) {
        match[i] = idx[0];
        d2[i] = dd[0];
      }
    }
  });
}

}  // namespace

Fitness evaluate_fitness(std::span<const Eigen::Vector3d> source, const NeighborIndex& target,
                         const Eigen::Matrix4d& pose, double max_correspondence_distance) {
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

IcpResult icp(std::span<const Eigen::Vector3d> source, const NeighborIndex& target,
              std::span<const Eigen::Vector3f> target_normals, const Eigen::Matrix4d& initial, const IcpParams& params) {
  params.validate();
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
  const double max_d2 = params.max_correspondence_distance * params.max_correspondence_distance;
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
                    num(params.max_correspondence_distance) + " (too few; is the initial pose close enough?)";
      break;
    }
    const double mse = sum / static_cast<double>(pp.size());
    Eigen::Matrix4d inc = Eigen::Matrix4d::Identity();
    if (!plane) {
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
        a.noalias() += j * j.transpose();
        b.noalias() += j * r;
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
  const Fitness f = evaluate_fitness(source, target, res.pose, params.max_correspondence_distance);
  res.fitness_mse = f.fitness_mse;
  res.inlier_rmse = std::sqrt(f.fitness_mse);
  res.inliers = f.inliers;
  res.inlier_fraction = f.inlier_fraction;
  return res;
}

}  // namespace svkit
