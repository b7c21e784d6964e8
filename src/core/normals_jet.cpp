// NormalMethod::Jet: CGAL's Monge jet fitting (Cazals & Pouget) on the
// neighbourhood estimate_normals() found with the shared NeighborIndex. This
// is the per-point computation of CGAL::jet_estimate_normals (query the
// neighbours, fit, take the Monge normal); calling it here instead of the
// whole function keeps one neighbourhood definition for both methods (the
// same k, radius cap and (distance, index) tie-break as PCA), lets
// degenerate neighbourhoods be detected before fitting (the CGAL function
// would hand them to the solver), and runs in svkit's own deterministic
// parallel loop. CGAL is included in this file only.
#include <span>

#include <CGAL/Eigen_svd.h>
#include <CGAL/Monge_via_jet_fitting.h>
#include <CGAL/Simple_cartesian.h>
#include <Eigen/Core>

namespace svkit::detail {

Eigen::Vector3d jet_normal(std::span<const Eigen::Vector3d> local, const Eigen::Vector3d& fallback);

namespace {
using Kernel = CGAL::Simple_cartesian<double>;
using Fitting = CGAL::Monge_via_jet_fitting<Kernel, Kernel, CGAL::Eigen_svd>;
// Quadric jets (CGAL's default degree) need (2+1)(2+2)/2 = 6 points; smaller
// neighbourhoods get a degree-1 jet (a least-squares plane).
constexpr unsigned kDegree = 2;
constexpr std::size_t kQuadricPoints = 6;
}  // namespace

Eigen::Vector3d jet_normal(std::span<const Eigen::Vector3d> local, const Eigen::Vector3d& fallback) {
  if (local.size() < 3) return fallback;
  thread_local std::vector<Kernel::Point_3> pts;
  pts.clear();
  for (const auto& q : local) pts.emplace_back(q.x(), q.y(), q.z());
  const unsigned degree = local.size() >= kQuadricPoints ? kDegree : 1;
  Fitting fitting;
  const Fitting::Monge_form form = fitting(pts.begin(), pts.end(), degree, 1);
  const Kernel::Vector_3 v = form.normal_direction();
  const Eigen::Vector3d n(v.x(), v.y(), v.z());
  const double len = n.norm();
  if (!(len > 0.0) || !n.allFinite()) return fallback;
  return n / len;
}

}  // namespace svkit::detail
