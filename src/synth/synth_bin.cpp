// Synthetic piles of tee pipes and elbows: closed part meshes (the elbow a
// swept tube, the tee the CGAL union of two swept tubes), a BVH ray caster,
// a drop-and-slide placement that sweeps each new part against the table and
// the parts already placed, a structured-light depth camera (depth noise
// growing with depth, grazing-angle and projector-shadow dropouts) and the
// adhesion / flying pixels that glue touching parts together in real scans.
// See include/svkit/synth_bin.h for the conventions.
#include "svkit/synth_bin.h"

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <fstream>
#include <limits>
#include <numbers>
#include <optional>
#include <sstream>
#include <string>

#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/Polygon_mesh_processing/corefinement.h>
#include <CGAL/Surface_mesh.h>
#include <Eigen/Geometry>
#include <nlohmann/json.hpp>

#include "core/json_internal.h"
#include "core/parallel_internal.h"
#include "core/random_internal.h"
#include "core/text_internal.h"
#include "svkit/error.h"
#include "svkit/io.h"

namespace svkit {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kPi = std::numbers::pi;
constexpr double kDegToRad = kPi / 180.0;

// ---- part dimensions [mm] ---------------------------------------------------
// Reducing tee 42.4 x 33.7 (DN32 run, DN25 branch; EN 10253 pipe ODs), 130 mm
// run, branch end 62 mm from the run axis.
constexpr double kTeeRunRadius = 21.2;
constexpr double kTeeRunHalfLength = 65.0;
constexpr double kTeeBranchRadius = 16.85;
constexpr double kTeeBranchLength = 62.0;
// 90 degree elbow, OD 33.7 (DN25), bend radius 50 mm at the centreline, 15 mm
// straight ends.
constexpr double kElbowRadius = 16.85;
constexpr double kElbowBendRadius = 50.0;
constexpr double kElbowStraight = 15.0;
// Tessellation: chord error r (1 - cos(pi / 96)) < 0.012 mm for r = 21.2.
constexpr int kRingSegments = 96;
constexpr double kAxialStep = 2.5;   // [mm] between rings on straight tubes
constexpr double kArcStepDeg = 2.5;  // between rings on the bend
// Template sample density: one sample per kSampleArea mm^2 on average.
constexpr double kSampleArea = 1.0;
constexpr std::uint64_t kTemplateSeed = 0x7E3A1ull;

// ---- camera model ------------------------------------------------------------
constexpr double kProjectorBaseline = 75.0;  // [mm] along +x, as Kinect-class sensors
constexpr double kGrazingLostCos = 0.12;     // |cos incidence| below: no return
constexpr double kGrazingRampCos = 0.30;     // ... ramping to always returned here
constexpr double kRandomDropout = 0.002;     // speckle dropouts
constexpr double kPlacementGap = 0.05;       // [mm] left between touching parts
constexpr double kShadowEps = 0.05;          // [mm] shadow-ray start offset

// ---- placement ------------------------------------------------------------------
constexpr double kPileArea = 0.6;   // pile area = parts x part footprint x this / density
constexpr int kCandidates = 3;      // drops tried per part; the lowest landing wins
constexpr double kHeightCell = 1.5; // [mm] height-map cell for scoring candidates
constexpr double kSlide = 0.3;      // after the drop, slide towards the centre by up to this share

// ---- random numbers with defined results on every standard library ----------

/// A pixel's stream of one camera pass (`stream`): a function of (seed,
/// stream, pixel) only, so the image does not depend on the thread count.
detail::IndexedRng pixel_rng(std::uint64_t seed, std::uint64_t stream, std::uint64_t pixel) {
  return {seed ^ (stream * 0xA24BAED4963EE407ull), pixel};
}

// ---- meshes -------------------------------------------------------------------

/// A closed tube swept along a planar centreline (points + unit tangents),
/// ring frame from `up` (perpendicular to every tangent), flat caps.
TriangleMesh swept_tube(const std::vector<Eigen::Vector3d>& centre, const std::vector<Eigen::Vector3d>& tangent,
                        const Eigen::Vector3d& up, double radius) {
  TriangleMesh m;
  const auto rings = static_cast<std::uint32_t>(centre.size());
  constexpr auto n = static_cast<std::uint32_t>(kRingSegments);
  for (std::uint32_t i = 0; i < rings; ++i) {
    const Eigen::Vector3d b = tangent[i].cross(up).normalized();
    for (std::uint32_t j = 0; j < n; ++j) {
      const double a = 2.0 * kPi * j / n;
      m.vertices.push_back(centre[i] + radius * (std::cos(a) * up + std::sin(a) * b));
    }
  }
  auto v = [&](std::uint32_t i, std::uint32_t j) { return i * n + (j % n); };
  for (std::uint32_t i = 0; i + 1 < rings; ++i)
    for (std::uint32_t j = 0; j < n; ++j) {
      m.faces.push_back({v(i, j), v(i + 1, j), v(i + 1, j + 1)});
      m.faces.push_back({v(i, j), v(i + 1, j + 1), v(i, j + 1)});
    }
  const auto c0 = static_cast<std::uint32_t>(m.vertices.size());
  m.vertices.push_back(centre.front());
  const auto c1 = static_cast<std::uint32_t>(m.vertices.size());
  m.vertices.push_back(centre.back());
  for (std::uint32_t j = 0; j < n; ++j) {
    m.faces.push_back({c0, v(0, j), v(0, j + 1)});
    m.faces.push_back({c1, v(rings - 1, j + 1), v(rings - 1, j)});
  }
  // Orient outwards: positive signed volume.
  double vol = 0.0;
  for (const auto& f : m.faces)
    vol += m.vertices[f[0]].dot(m.vertices[f[1]].cross(m.vertices[f[2]]));
  if (vol < 0.0)
    for (auto& f : m.faces) std::swap(f[1], f[2]);
  return m;
}

TriangleMesh straight_tube(const Eigen::Vector3d& a, const Eigen::Vector3d& b, double radius) {
  const Eigen::Vector3d t = (b - a).normalized();
  const int steps = std::max(1, static_cast<int>(std::ceil((b - a).norm() / kAxialStep)));
  std::vector<Eigen::Vector3d> c, tg;
  for (int i = 0; i <= steps; ++i) {
    c.push_back(a + (b - a) * (static_cast<double>(i) / steps));
    tg.push_back(t);
  }
  return swept_tube(c, tg, Eigen::Vector3d::UnitZ(), radius);
}

using Kernel = CGAL::Exact_predicates_inexact_constructions_kernel;
using SurfaceMesh = CGAL::Surface_mesh<Kernel::Point_3>;

SurfaceMesh to_cgal(const TriangleMesh& m) {
  SurfaceMesh s;
  std::vector<SurfaceMesh::Vertex_index> vi;
  for (const auto& p : m.vertices) vi.push_back(s.add_vertex(Kernel::Point_3(p.x(), p.y(), p.z())));
  for (const auto& f : m.faces) s.add_face(vi[f[0]], vi[f[1]], vi[f[2]]);
  return s;
}

TriangleMesh from_cgal(const SurfaceMesh& s) {
  TriangleMesh m;
  std::vector<std::uint32_t> index(s.number_of_vertices() + s.number_of_removed_vertices(), 0);
  for (auto v : s.vertices()) {
    index[v.idx()] = static_cast<std::uint32_t>(m.vertices.size());
    const auto& p = s.point(v);
    m.vertices.emplace_back(p.x(), p.y(), p.z());
  }
  for (auto f : s.faces()) {
    std::array<std::uint32_t, 3> tri{};
    int k = 0;
    for (auto v : CGAL::vertices_around_face(s.halfedge(f), s)) {
      if (k < 3) tri[static_cast<std::size_t>(k)] = index[v.idx()];
      ++k;
    }
    if (k != 3) throw AlgorithmError("tee mesh union produced a non-triangle face");
    m.faces.push_back(tri);
  }
  return m;
}

TriangleMesh tee_mesh() {
  const TriangleMesh run = straight_tube({-kTeeRunHalfLength, 0, 0}, {kTeeRunHalfLength, 0, 0}, kTeeRunRadius);
  const TriangleMesh branch = straight_tube({0, 0, 0}, {0, kTeeBranchLength, 0}, kTeeBranchRadius);
  SurfaceMesh a = to_cgal(run), b = to_cgal(branch), out;
  if (!CGAL::Polygon_mesh_processing::corefine_and_compute_union(a, b, out))
    throw AlgorithmError("tee mesh: the union of the run and branch tubes failed");
  return from_cgal(out);
}

TriangleMesh elbow_mesh() {
  std::vector<Eigen::Vector3d> c, t;
  const int straight_steps = std::max(1, static_cast<int>(std::ceil(kElbowStraight / kAxialStep)));
  // Straight end along +y up to (R, 0, 0), the bend to (0, R, 0), the other
  // straight end along -x.
  for (int i = 0; i < straight_steps; ++i) {
    c.emplace_back(kElbowBendRadius, -kElbowStraight * (1.0 - static_cast<double>(i) / straight_steps), 0.0);
    t.emplace_back(0.0, 1.0, 0.0);
  }
  const int arc_steps = static_cast<int>(std::ceil(90.0 / kArcStepDeg));
  for (int i = 0; i <= arc_steps; ++i) {
    const double phi = 0.5 * kPi * i / arc_steps;
    c.emplace_back(kElbowBendRadius * std::cos(phi), kElbowBendRadius * std::sin(phi), 0.0);
    t.emplace_back(-std::sin(phi), std::cos(phi), 0.0);
  }
  for (int i = 1; i <= straight_steps; ++i) {
    c.emplace_back(-kElbowStraight * static_cast<double>(i) / straight_steps, kElbowBendRadius, 0.0);
    t.emplace_back(-1.0, 0.0, 0.0);
  }
  return swept_tube(c, t, Eigen::Vector3d::UnitZ(), kElbowRadius);
}

Eigen::Vector3d face_normal(const TriangleMesh& m, std::size_t f) {
  const auto& F = m.faces[f];
  return (m.vertices[F[1]] - m.vertices[F[0]]).cross(m.vertices[F[2]] - m.vertices[F[0]]).normalized();
}

// ---- BVH ray caster -----------------------------------------------------------

class Bvh {
 public:
  explicit Bvh(const TriangleMesh& mesh) {
    const std::size_t n = mesh.faces.size();
    std::vector<std::uint32_t> order(n);
    std::vector<Eigen::Vector3d> centroid(n);
    for (std::size_t f = 0; f < n; ++f) {
      order[f] = static_cast<std::uint32_t>(f);
      const auto& F = mesh.faces[f];
      centroid[f] = (mesh.vertices[F[0]] + mesh.vertices[F[1]] + mesh.vertices[F[2]]) / 3.0;
    }
    build(mesh, order, centroid, 0, n);
    for (std::uint32_t f : order) {
      const auto& F = mesh.faces[f];
      tris_.push_back({mesh.vertices[F[0]], mesh.vertices[F[1]] - mesh.vertices[F[0]],
                       mesh.vertices[F[2]] - mesh.vertices[F[0]], f});
    }
  }

  /// Nearest hit with t in (t_min, t_max): t and the face, or false.
  bool intersect(const Eigen::Vector3d& o, const Eigen::Vector3d& d, double t_min, double t_max, double& t_hit,
                 std::uint32_t& face) const {
    const Eigen::Vector3d inv(1.0 / d.x(), 1.0 / d.y(), 1.0 / d.z());
    std::array<std::uint32_t, 64> stack{};
    int top = 0;
    stack[top++] = 0;
    bool hit = false;
    double best = t_max;
    while (top > 0) {
      const Node& node = nodes_[stack[--top]];
      if (!box_hit(node, o, inv, t_min, best)) continue;
      if (node.count > 0) {
        for (std::uint32_t k = node.first; k < node.first + node.count; ++k) {
          double t = 0.0;
          if (tri_hit(tris_[k], o, d, t) && t > t_min && t < best) {
            best = t;
            face = tris_[k].face;
            hit = true;
          }
        }
      } else {
        stack[top++] = node.right;
        stack[top++] = node.left;
      }
    }
    t_hit = best;
    return hit;
  }

 private:
  struct Node {
    Eigen::Vector3d lo, hi;
    std::uint32_t left = 0, right = 0, first = 0, count = 0;
  };
  struct Tri {
    Eigen::Vector3d v0, e1, e2;
    std::uint32_t face;
  };

  std::uint32_t build(const TriangleMesh& mesh, std::vector<std::uint32_t>& order,
                      const std::vector<Eigen::Vector3d>& centroid, std::size_t begin, std::size_t end) {
    const auto id = static_cast<std::uint32_t>(nodes_.size());
    nodes_.emplace_back();
    Eigen::Vector3d lo = Eigen::Vector3d::Constant(kInf), hi = Eigen::Vector3d::Constant(-kInf);
    Eigen::Vector3d clo = lo, chi = hi;
    for (std::size_t k = begin; k < end; ++k) {
      for (std::uint32_t v : mesh.faces[order[k]]) {
        lo = lo.cwiseMin(mesh.vertices[v]);
        hi = hi.cwiseMax(mesh.vertices[v]);
      }
      clo = clo.cwiseMin(centroid[order[k]]);
      chi = chi.cwiseMax(centroid[order[k]]);
    }
    nodes_[id].lo = lo;
    nodes_[id].hi = hi;
    if (end - begin <= 4) {
      nodes_[id].first = static_cast<std::uint32_t>(begin);
      nodes_[id].count = static_cast<std::uint32_t>(end - begin);
      return id;
    }
    int axis = 0;
    (chi - clo).maxCoeff(&axis);
    const std::size_t mid = (begin + end) / 2;
    std::nth_element(order.begin() + static_cast<std::ptrdiff_t>(begin), order.begin() + static_cast<std::ptrdiff_t>(mid),
                     order.begin() + static_cast<std::ptrdiff_t>(end), [&](std::uint32_t a, std::uint32_t b) {
                       return centroid[a][axis] < centroid[b][axis] || (centroid[a][axis] == centroid[b][axis] && a < b);
                     });
    const std::uint32_t l = build(mesh, order, centroid, begin, mid);
    const std::uint32_t r = build(mesh, order, centroid, mid, end);
    nodes_[id].left = l;
    nodes_[id].right = r;
    return id;
  }

  static bool box_hit(const Node& n, const Eigen::Vector3d& o, const Eigen::Vector3d& inv, double t_min, double t_max) {
    double t0 = t_min, t1 = t_max;
    for (int i = 0; i < 3; ++i) {
      double a = (n.lo[i] - o[i]) * inv[i], b = (n.hi[i] - o[i]) * inv[i];
      if (a > b) std::swap(a, b);
      if (std::isnan(a) || std::isnan(b)) continue;  // 0 * inf: ray in the slab's plane
      t0 = std::max(t0, a);
      t1 = std::min(t1, b);
      if (t0 > t1) return false;
    }
    return true;
  }

  // Moeller-Trumbore, both sides.
  static bool tri_hit(const Tri& tri, const Eigen::Vector3d& o, const Eigen::Vector3d& d, double& t) {
    const Eigen::Vector3d p = d.cross(tri.e2);
    const double det = tri.e1.dot(p);
    if (std::abs(det) < 1e-14) return false;
    const double inv = 1.0 / det;
    const Eigen::Vector3d s = o - tri.v0;
    const double u = s.dot(p) * inv;
    if (u < 0.0 || u > 1.0) return false;
    const Eigen::Vector3d q = s.cross(tri.e1);
    const double v = d.dot(q) * inv;
    if (v < 0.0 || u + v > 1.0) return false;
    t = tri.e2.dot(q) * inv;
    return true;
  }

  std::vector<Node> nodes_;
  std::vector<Tri> tris_;
};

// ---- the scene ----------------------------------------------------------------

struct Instance {
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
  Eigen::Vector3d t = Eigen::Vector3d::Zero();
  [[nodiscard]] Eigen::Vector3d to_world(const Eigen::Vector3d& p) const { return R * p + t; }
};

struct Hit {
  double t = kInf;
  int part = -1;  // index into instances, -1 = none
  std::uint32_t face = 0;
};

class Scene {
 public:
  Scene(const BinTemplate& tpl, const Bvh& bvh) : tpl_(tpl), bvh_(bvh) {
    for (const auto& v : tpl.mesh.vertices) radius_ = std::max(radius_, v.norm());
  }
  std::vector<Instance> parts;

  /// Nearest hit of the unit ray o + t d, t in (t_min, t_max), with any part
  /// except `skip` (-1 = none), or only part `only` when >= 0.
  [[nodiscard]] Hit intersect(const Eigen::Vector3d& o, const Eigen::Vector3d& d, double t_min, double t_max,
                              int only = -1) const {
    Hit h;
    h.t = t_max;
    const std::size_t begin = only >= 0 ? static_cast<std::size_t>(only) : 0;
    const std::size_t end = only >= 0 ? begin + 1 : parts.size();
    for (std::size_t k = begin; k < end; ++k) {
      const Instance& p = parts[k];
      const Eigen::Vector3d oc = p.t - o;
      const double b = oc.dot(d);
      if (b + radius_ < t_min || b - radius_ > h.t) continue;
      if (oc.squaredNorm() - b * b > radius_ * radius_) continue;
      const Eigen::Vector3d lo = p.R.transpose() * (o - p.t), ld = p.R.transpose() * d;
      double t = 0.0;
      std::uint32_t f = 0;
      if (bvh_.intersect(lo, ld, t_min, h.t, t, f)) {
        h.t = t;
        h.part = static_cast<int>(k);
        h.face = f;
      }
    }
    return h;
  }
  [[nodiscard]] double radius() const { return radius_; }
  [[nodiscard]] const BinTemplate& tpl() const { return tpl_; }

 private:
  const BinTemplate& tpl_;
  const Bvh& bvh_;
  double radius_ = 0.0;
};

/// How far `moving` (world samples `ms`) can travel along unit `d` before
/// touching the table (when d points down) or a part of `scene` (world
/// samples `placed[k]`), capped at `limit`. Samples of each side are cast
/// against the other side's mesh, so contacts between sample points are
/// still found at the far side's surface.
double sweep(const Scene& scene, const Scene& moving_scene, const std::vector<Eigen::Vector3d>& ms,
             const std::vector<std::vector<Eigen::Vector3d>>& placed, const Eigen::Vector3d& d, double limit) {
  double best = limit;
  if (d.z() < 0.0)
    for (const auto& s : ms) best = std::min(best, s.z() / -d.z());
  const Instance& m = moving_scene.parts[0];
  const double r = scene.radius();
  for (std::size_t k = 0; k < scene.parts.size(); ++k) {
    // Parts whose spheres stay apart along the whole sweep cannot meet.
    const Eigen::Vector3d c = scene.parts[k].t - m.t;
    const double along = std::clamp(c.dot(d), 0.0, best);
    if ((c - along * d).norm() > 2.0 * r) continue;
    const int kk = static_cast<int>(k);
    best = detail::parallel_reduce(
        detail::Range<std::size_t>(0, ms.size(), 1024), best,
        [&](const detail::Range<std::size_t>& range, double b) {
          for (std::size_t i = range.begin(); i != range.end(); ++i) {
            const Hit h = scene.intersect(ms[i], d, 0.0, b, kk);
            if (h.part >= 0) b = std::min(b, h.t);
          }
          return b;
        },
        [](double a, double b) { return std::min(a, b); });
    const Eigen::Vector3d back = -d;
    const auto& qs = placed[k];
    best = detail::parallel_reduce(
        detail::Range<std::size_t>(0, qs.size(), 1024), best,
        [&](const detail::Range<std::size_t>& range, double b) {
          for (std::size_t i = range.begin(); i != range.end(); ++i) {
            const Hit h = moving_scene.intersect(qs[i], back, 0.0, b, 0);
            if (h.part >= 0) b = std::min(b, h.t);
          }
          return b;
        },
        [](double a, double b) { return std::min(a, b); });
  }
  return std::max(0.0, best);
}

Eigen::Matrix3d axis_angle(const Eigen::Vector3d& axis, double angle) {
  return Eigen::AngleAxisd(angle, axis.normalized()).toRotationMatrix();
}

Eigen::Matrix4d to_matrix(const Instance& p) {
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  m.topLeftCorner<3, 3>() = p.R;
  m.topRightCorner<3, 1>() = p.t;
  return m;
}

// ---- placement ------------------------------------------------------------------

/// Height map of the pile's top surface (table = 0) on a square grid of
/// kHeightCell cells centred on the origin, for choosing among candidate
/// drops cheaply; the exact sweep follows.
class HeightMap {
 public:
  explicit HeightMap(double half_grid)
      : half_grid_(half_grid), cells_(static_cast<std::size_t>(std::ceil(2.0 * half_grid / kHeightCell))),
        height_(cells_ * cells_, 0.0f) {}
  /// The height under w; 0 (the table) outside the grid.
  [[nodiscard]] double at(const Eigen::Vector3d& w) const {
    const std::ptrdiff_t cell = cell_of(w);
    return cell < 0 ? 0.0 : height_[static_cast<std::size_t>(cell)];
  }
  /// Raises the cell under s to s's height.
  void raise(const Eigen::Vector3d& s) {
    const std::ptrdiff_t cell = cell_of(s);
    if (cell < 0) return;
    float& h = height_[static_cast<std::size_t>(cell)];
    h = std::max(h, static_cast<float>(s.z()));
  }

 private:
  [[nodiscard]] std::ptrdiff_t cell_of(const Eigen::Vector3d& w) const {
    const auto cx = static_cast<std::ptrdiff_t>(std::floor((w.x() + half_grid_) / kHeightCell));
    const auto cy = static_cast<std::ptrdiff_t>(std::floor((w.y() + half_grid_) / kHeightCell));
    const auto n = static_cast<std::ptrdiff_t>(cells_);
    if (cx < 0 || cy < 0 || cx >= n || cy >= n) return -1;
    return cy * n + cx;
  }
  double half_grid_;
  std::size_t cells_;
  std::vector<float> height_;
};

/// The best of kCandidates random rest poses over a pile of side `side`: the
/// one whose samples land lowest on the height map. Rest pose: the part's
/// plane (template z) about horizontal, random yaw, a small tilt; some parts
/// lean more.
Instance lowest_drop(detail::SeededRng& rng, const std::vector<Eigen::Vector3d>& samples, const HeightMap& heights,
                     double side) {
  Instance p;
  double best_z = kInf;
  for (int cand = 0; cand < kCandidates; ++cand) {
    const double yaw = rng.uniform(0.0, 2.0 * kPi);
    const bool flip = rng.unit() < 0.5;
    const bool steep = rng.unit() < 0.15;
    const double tilt = (steep ? rng.uniform(8.0, 25.0) : rng.uniform(0.0, 5.0)) * kDegToRad;
    const double tilt_dir = rng.uniform(0.0, 2.0 * kPi);
    const Eigen::Matrix3d flat = flip ? axis_angle(Eigen::Vector3d::UnitX(), kPi) : Eigen::Matrix3d::Identity();
    Instance c;
    c.R = axis_angle({std::cos(tilt_dir), std::sin(tilt_dir), 0.0}, tilt) *
          axis_angle(Eigen::Vector3d::UnitZ(), yaw) * flat;
    c.t = {rng.uniform(-0.5 * side, 0.5 * side), rng.uniform(-0.5 * side, 0.5 * side), 0.0};
    double z = 0.0;
    for (const auto& v : samples) {
      const Eigen::Vector3d r = c.R * v;
      z = std::max(z, heights.at(c.t + r) - r.z());
    }
    if (z < best_z) {
      best_z = z;
      p = c;
    }
  }
  return p;
}

/// Moves part p down onto the pile (`scene`, world samples `placed`), slides
/// it towards the pile centre and drops it again; returns its world samples
/// at rest.
std::vector<Eigen::Vector3d> settle(Instance& p, const Scene& scene, const Bvh& bvh,
                                    const std::vector<Eigen::Vector3d>& samples,
                                    const std::vector<std::vector<Eigen::Vector3d>>& placed) {
  Scene moving(scene.tpl(), bvh);
  moving.parts.push_back(p);
  std::vector<Eigen::Vector3d> ms(samples.size());
  auto update = [&] {
    moving.parts[0] = p;
    for (std::size_t i = 0; i < samples.size(); ++i) ms[i] = p.to_world(samples[i]);
  };
  auto move = [&](const Eigen::Vector3d& d, double limit) {
    update();
    const double s = sweep(scene, moving, ms, placed, d, limit);
    p.t += std::max(0.0, s - kPlacementGap) * d;
  };
  const Eigen::Vector3d down(0.0, 0.0, -1.0);
  move(down, kInf);
  const Eigen::Vector2d xy(p.t.x(), p.t.y());
  if (xy.norm() > 1.0) {
    p.t.z() += 1.0;  // lift off the support, slide in, settle
    move(Eigen::Vector3d(-xy.x(), -xy.y(), 0.0).normalized(), kSlide * xy.norm());
    move(down, kInf);
  }
  update();
  return ms;
}

/// The pile: params.parts parts placed one after the other, each dropped
/// from above the highest point so far and settled.
Scene place_parts(const BinTemplate& tpl, const Bvh& bvh, const SynthBinParams& params) {
  // Collision samples: the template sample plus every mesh vertex (rims and
  // seams).
  std::vector<Eigen::Vector3d> samples = tpl.cloud.positions;
  samples.insert(samples.end(), tpl.mesh.vertices.begin(), tpl.mesh.vertices.end());

  detail::SeededRng rng(params.seed);
  Scene scene(tpl, bvh);
  std::vector<std::vector<Eigen::Vector3d>> placed;
  const BoundingBox tbox = bounding_box(tpl.mesh.vertices);
  const double footprint = (tbox.max.x() - tbox.min.x()) * (tbox.max.y() - tbox.min.y());
  const double side = std::sqrt(params.parts * footprint * kPileArea / params.pile_density);
  HeightMap heights(0.5 * side + tpl.size);
  double top = 0.0;  // highest placed point
  for (int k = 0; k < params.parts; ++k) {
    Instance p = lowest_drop(rng, samples, heights, side);
    double low = kInf;
    for (const auto& v : tpl.mesh.vertices) low = std::min(low, (p.R * v).z());
    p.t.z() = top + 5.0 - low;
    std::vector<Eigen::Vector3d> ms = settle(p, scene, bvh, samples, placed);
    scene.parts.push_back(p);
    for (const auto& s : ms) {
      top = std::max(top, s.z());
      heights.raise(s);
    }
    placed.push_back(std::move(ms));
  }
  return scene;
}

// ---- the depth camera -----------------------------------------------------------

/// A pinhole camera camera_height above the table origin looking down -z,
/// image_width x image_height pixels (row-major, v down), with its projector
/// kProjectorBaseline along +x.
struct Camera {
  int W, H;
  double f;  ///< focal length [pixels]
  Eigen::Vector3d centre, projector;
  double height, depth_noise;
  explicit Camera(const SynthBinParams& params)
      : W(params.image_width), H(params.image_height),
        f(0.5 * W / std::tan(0.5 * params.fov_deg * kDegToRad)), centre(0.0, 0.0, params.camera_height),
        projector(kProjectorBaseline, 0.0, params.camera_height), height(params.camera_height),
        depth_noise(params.depth_noise) {}
  [[nodiscard]] std::size_t pixels() const { return static_cast<std::size_t>(W) * static_cast<std::size_t>(H); }
  [[nodiscard]] std::size_t pixel(int u, int v) const {
    return static_cast<std::size_t>(v) * static_cast<std::size_t>(W) + static_cast<std::size_t>(u);
  }
  [[nodiscard]] bool inside(int u, int v) const { return u >= 0 && v >= 0 && u < W && v < H; }
  /// Unit direction of the ray through the centre of pixel (u, v).
  [[nodiscard]] Eigen::Vector3d ray_dir(int u, int v) const {
    return Eigen::Vector3d((u + 0.5 - 0.5 * W) / f, -(v + 0.5 - 0.5 * H) / f, -1.0).normalized();
  }
  /// The same for pixel index i = v W + u.
  [[nodiscard]] Eigen::Vector3d ray_dir(std::size_t i) const {
    const auto w = static_cast<std::size_t>(W);
    return ray_dir(static_cast<int>(i % w), static_cast<int>(i / w));
  }
  /// Standard deviation of the depth noise at depth z [mm]: grows with z^2.
  [[nodiscard]] double sigma_at(double z) const {
    const double r = z / height;
    return depth_noise * r * r;
  }
};

/// Per pixel: label (-1 no return, 0 table, k part k) and depth along the
/// optical axis [mm]; after glue_parts, `kind` 1 for adhesion and 2 for
/// flying pixels (0 otherwise).
struct DepthImage {
  std::vector<int> label;
  std::vector<double> depth;
  std::vector<std::uint8_t> kind;
};

/// Ray casting with noisy depth; returns are lost at grazing incidence, in
/// the projector's shadow and at random (speckle). Pixel i draws from
/// pixel_rng(seed, 1, i).
DepthImage cast_depth(const Scene& scene, const Camera& camera, std::uint64_t seed) {
  const std::size_t npix = camera.pixels();
  DepthImage img;
  img.label.assign(npix, -1);
  img.depth.assign(npix, 0.0);
  const Eigen::Vector3d& cam = camera.centre;
  const TriangleMesh& mesh = scene.tpl().mesh;
  detail::parallel_for(detail::Range<std::size_t>(0, npix, 2048), [&](const detail::Range<std::size_t>& r) {
    for (std::size_t i = r.begin(); i != r.end(); ++i) {
      const Eigen::Vector3d d = camera.ray_dir(i);
      detail::IndexedRng prng = pixel_rng(seed, 1, i);
      const double t_table = cam.z() / -d.z();
      const Hit h = scene.intersect(cam, d, 0.0, t_table);
      const double t = h.part >= 0 ? h.t : t_table;
      const Eigen::Vector3d n = h.part >= 0 ? Eigen::Vector3d(scene.parts[static_cast<std::size_t>(h.part)].R *
                                                             face_normal(mesh, h.face))
                                            : Eigen::Vector3d::UnitZ();
      const Eigen::Vector3d x = cam + t * d;
      const double c = std::abs(n.dot(d));
      const double keep = std::clamp((c - kGrazingLostCos) / (kGrazingRampCos - kGrazingLostCos), 0.0, 1.0);
      if (prng.unit() >= keep || prng.unit() < kRandomDropout) continue;
      const Eigen::Vector3d to_proj = camera.projector - x;
      const double dist = to_proj.norm();
      const Hit s = scene.intersect(x + kShadowEps * n, to_proj / dist, 0.0, dist);
      if (s.part >= 0) continue;
      const double z = t * -d.z();
      const double z_noisy = z + camera.sigma_at(z) * prng.normal();
      if (!(z_noisy > 0.0)) continue;  // noise beyond the camera: a lost return
      img.depth[i] = z_noisy;
      img.label[i] = h.part + 1;
    }
  });
  return img;
}

/// For a pixel (u, v) in the gap between two different parts A and B (within
/// w pixels of both, and roughly on the image segment between them): the
/// depth interpolated between A's and B's nearest pixels; nullopt elsewhere.
std::optional<double> gap_depth(const DepthImage& img, const Camera& camera, int u, int v, int w) {
  // Nearest pixel of each part label around (u, v).
  struct Near {
    int label = 0;
    double d2 = kInf;
    int u = 0, v = 0;
  };
  std::array<Near, 8> near{};
  std::size_t found = 0;
  for (int dv = -w; dv <= w; ++dv)
    for (int du = -w; du <= w; ++du) {
      const int uu = u + du, vv = v + dv;
      if (!camera.inside(uu, vv)) continue;
      const int l = img.label[camera.pixel(uu, vv)];
      const double d2 = du * du + dv * dv;
      if (l <= 0 || d2 > w * w + 0.5) continue;
      std::size_t k = 0;
      while (k < found && near[k].label != l) ++k;
      if (k == found) {
        if (found == near.size()) continue;
        ++found;
        near[k].label = l;
      }
      if (d2 < near[k].d2) near[k] = {l, d2, uu, vv};
    }
  if (found < 2) return std::nullopt;
  // The two nearest labels (lowest label on ties).
  auto before = [](const Near& x, const Near& y) { return x.d2 < y.d2 || (x.d2 == y.d2 && x.label < y.label); };
  std::size_t ia = 0;
  for (std::size_t k = 1; k < found; ++k)
    if (before(near[k], near[ia])) ia = k;
  std::size_t ib = ia == 0 ? 1 : 0;
  for (std::size_t k = 0; k < found; ++k)
    if (k != ia && before(near[k], near[ib])) ib = k;
  const Near& a = near[ia];
  const Near& b = near[ib];
  const double da = std::sqrt(a.d2), db = std::sqrt(b.d2);
  const double dab = std::hypot(a.u - b.u, a.v - b.v);
  if (!(da + db <= 1.3 * dab + 0.5)) return std::nullopt;
  const double za = img.depth[camera.pixel(a.u, a.v)], zb = img.depth[camera.pixel(b.u, b.v)];
  return za + da / (da + db) * (zb - za);
}

/// Adhesion and flying pixels, labelled 0. A table or lost pixel in the gap
/// between two parts (gap_depth) is measured on the surface spanned between
/// them; a part pixel just below the edge of a higher part, or a table pixel
/// at a part's edge, becomes a flying pixel mixed between the two depths.
/// Reads only `img`, so pixels are independent; pixel i draws from
/// pixel_rng(seed, 2, i).
DepthImage glue_parts(const DepthImage& img, const Camera& camera, const SynthBinParams& params) {
  DepthImage out;
  out.label = img.label;
  out.depth = img.depth;
  out.kind.assign(camera.pixels(), 0);
  const int w = static_cast<int>(std::ceil(2.0 * params.adhesion));
  const int W = camera.W, H = camera.H;
  detail::parallel_for(detail::Range<int>(0, H, 8), [&](const detail::Range<int>& rows) {
    for (int v = rows.begin(); v != rows.end(); ++v)
      for (int u = 0; u < W; ++u) {
        const std::size_t i = camera.pixel(u, v);
        const int own = img.label[i];
        detail::IndexedRng prng = pixel_rng(params.seed, 2, i);
        if (w > 0 && own <= 0) {
          if (const std::optional<double> z = gap_depth(img, camera, u, v, w)) {
            out.depth[i] = *z + 2.0 * camera.sigma_at(*z) * prng.normal();
            out.label[i] = 0;
            out.kind[i] = 1;
            continue;
          }
        }
        if (own < 0) continue;
        // Depth edges one pixel away: flying pixels.
        double z_near = kInf;
        int near_label = own;
        for (int dv = -1; dv <= 1; ++dv)
          for (int du = -1; du <= 1; ++du) {
            const int uu = u + du, vv = v + dv;
            if (!camera.inside(uu, vv)) continue;
            const std::size_t j = camera.pixel(uu, vv);
            if (img.label[j] > 0 && img.label[j] != own && img.depth[j] < z_near) {
              z_near = img.depth[j];
              near_label = img.label[j];
            }
          }
        if (near_label == own || z_near > img.depth[i] - 1.0) continue;  // no higher neighbour part
        const double p = own == 0 ? params.flying_pixels : std::min(1.0, 0.7 * params.adhesion);
        if (prng.unit() >= p) continue;
        const double s = 0.2 + 0.6 * prng.unit();
        out.depth[i] = img.depth[i] + s * (z_near - img.depth[i]);
        out.label[i] = 0;
        out.kind[i] = own == 0 ? 2 : 1;
      }
  });
  return out;
}

/// The organised cloud of the image into out.cloud, with the per-part point
/// counts and the adhesion and flying pixel counts.
void organised_cloud(const DepthImage& img, const Camera& camera, int parts, SynthBinScene& out) {
  const std::size_t npix = camera.pixels();
  PointCloud& cloud = out.cloud;
  cloud.width = static_cast<std::uint32_t>(camera.W);
  cloud.height = static_cast<std::uint32_t>(camera.H);
  cloud.file_point_count = npix;
  cloud.sensor_origin = camera.centre;
  out.part_points.assign(static_cast<std::size_t>(parts), 0);
  for (std::size_t i = 0; i < npix; ++i) {
    if (img.label[i] < 0 || !(img.depth[i] > 0.0)) continue;  // lost, or pushed behind the camera by noise
    const Eigen::Vector3d d = camera.ray_dir(i);
    cloud.positions.push_back(camera.centre + (img.depth[i] / -d.z()) * d);
    cloud.labels.push_back(img.label[i]);
    cloud.file_index.push_back(static_cast<std::uint32_t>(i));
    if (img.label[i] > 0) ++out.part_points[static_cast<std::size_t>(img.label[i] - 1)];
    out.adhesion_points += img.kind[i] == 1;
    out.flying_points += img.kind[i] == 2;
  }
  if (cloud.size() == npix) cloud.file_index.clear();
}

/// Per part, the share of its template samples the camera sees: a sample is
/// seen when it faces the camera, projects into the image and the camera ray
/// reaches it before any other surface.
std::vector<double> visible_fractions(const Scene& scene, const Camera& camera, int parts) {
  const BinTemplate& tpl = scene.tpl();
  const auto& tp = tpl.cloud.positions;
  const Eigen::Vector3d& cam = camera.centre;
  const double f = camera.f;
  const int W = camera.W, H = camera.H;
  std::vector<double> out(static_cast<std::size_t>(parts), 0.0);
  for (std::size_t k = 0; k < scene.parts.size(); ++k) {
    const Instance& p = scene.parts[k];
    const std::size_t seen = detail::parallel_reduce(
        detail::Range<std::size_t>(0, tp.size(), 1024), std::size_t{0},
        [&](const detail::Range<std::size_t>& r, std::size_t c) {
          for (std::size_t i = r.begin(); i != r.end(); ++i) {
            const Eigen::Vector3d x = p.to_world(tp[i]);
            const Eigen::Vector3d n = p.R * tpl.cloud.normals[i].cast<double>();
            const Eigen::Vector3d to = x - cam;
            const double dist = to.norm();
            const Eigen::Vector3d d = to / dist;
            if (n.dot(d) >= 0.0) continue;
            const double u = f * d.x() / -d.z() + 0.5 * W, v = -f * d.y() / -d.z() + 0.5 * H;
            if (u < 0.0 || v < 0.0 || u >= W || v >= H) continue;
            const Hit h = scene.intersect(cam, d, 0.0, dist - 0.05);
            c += h.part < 0;
          }
          return c;
        },
        [](std::size_t a, std::size_t b) { return a + b; });
    out[k] = tp.empty() ? 0.0 : static_cast<double>(seen) / static_cast<double>(tp.size());
  }
  return out;
}

using detail::format_number;

}  // namespace

std::string_view to_string(BinPart part) {
  switch (part) {
    case BinPart::Tee: return "tee";
    case BinPart::Elbow: return "elbow";
  }
  return "unknown";
}

BinPart parse_bin_part(std::string_view name) {
  if (name == "tee") return BinPart::Tee;
  if (name == "elbow") return BinPart::Elbow;
  throw InvalidArgument("unknown part '" + std::string(name) + "' (expected tee or elbow)");
}

void SynthBinParams::validate() const {
  if (parts < 1 || parts > 200) throw InvalidArgument("parts must be in [1, 200], got " + std::to_string(parts));
  if (!(camera_height > 0.0 && std::isfinite(camera_height)))
    throw InvalidArgument("camera height must be > 0 mm, got " + format_number(camera_height));
  if (image_width < 8 || image_height < 8 || image_width > 8192 || image_height > 8192)
    throw InvalidArgument("image size must be in [8, 8192] pixels, got " + std::to_string(image_width) + " x " +
                          std::to_string(image_height));
  if (!(fov_deg > 0.0 && fov_deg < 170.0)) throw InvalidArgument("fov must be in (0, 170) deg, got " + format_number(fov_deg));
  if (!(depth_noise >= 0.0 && depth_noise <= camera_height))
    throw InvalidArgument("depth noise must be in [0, camera height " + format_number(camera_height) + "] mm, got " +
                          format_number(depth_noise));
  if (!(adhesion >= 0.0 && adhesion <= 10.0)) throw InvalidArgument("adhesion must be in [0, 10], got " + format_number(adhesion));
  if (!(flying_pixels >= 0.0 && flying_pixels <= 1.0))
    throw InvalidArgument("flying-pixel probability must be in [0, 1], got " + format_number(flying_pixels));
  if (!(pile_density > 0.0 && pile_density <= 10.0))
    throw InvalidArgument("pile density must be in (0, 10], got " + format_number(pile_density));
}

std::string SynthBinParams::to_json() const {
  return detail::json_text({
      {"seed", seed}, {"part", std::string(to_string(part))}, {"parts", parts}, {"camera_height", camera_height},
      {"image_width", image_width}, {"image_height", image_height}, {"fov_deg", fov_deg},
      {"depth_noise", depth_noise}, {"adhesion", adhesion}, {"flying_pixels", flying_pixels},
      {"pile_density", pile_density}});
}

BinTemplate synth_bin_template(BinPart part) {
  BinTemplate tpl;
  tpl.part = part;
  tpl.mesh = part == BinPart::Tee ? tee_mesh() : elbow_mesh();
  // Template frame: origin at the bounding-box centre.
  const BoundingBox box = bounding_box(tpl.mesh.vertices);
  const Eigen::Vector3d centre = 0.5 * (box.min + box.max);
  for (auto& v : tpl.mesh.vertices) v -= centre;
  tpl.size = (box.max - box.min).norm();

  // Vertex normals: area-weighted face normals (smooth on the tubes; the
  // rims and seams get an average).
  tpl.mesh.vertex_normals.assign(tpl.mesh.vertices.size(), Eigen::Vector3f::Zero());
  std::vector<Eigen::Vector3d> acc(tpl.mesh.vertices.size(), Eigen::Vector3d::Zero());
  for (const auto& f : tpl.mesh.faces) {
    const Eigen::Vector3d n =
        (tpl.mesh.vertices[f[1]] - tpl.mesh.vertices[f[0]]).cross(tpl.mesh.vertices[f[2]] - tpl.mesh.vertices[f[0]]);
    for (std::uint32_t v : f) acc[v] += n;
  }
  for (std::size_t i = 0; i < acc.size(); ++i) tpl.mesh.vertex_normals[i] = acc[i].normalized().cast<float>();

  // Dense surface sample with face normals, area-proportional, fixed seed.
  detail::SeededRng rng(kTemplateSeed);
  for (std::size_t f = 0; f < tpl.mesh.faces.size(); ++f) {
    const auto& F = tpl.mesh.faces[f];
    const Eigen::Vector3d a = tpl.mesh.vertices[F[0]], b = tpl.mesh.vertices[F[1]], c = tpl.mesh.vertices[F[2]];
    const double area = 0.5 * (b - a).cross(c - a).norm();
    const double expected = area / kSampleArea;
    auto count = static_cast<int>(expected);
    if (rng.unit() < expected - count) ++count;
    const Eigen::Vector3f n = face_normal(tpl.mesh, f).cast<float>();
    for (int k = 0; k < count; ++k) {
      double u = rng.unit(), v = rng.unit();
      if (u + v > 1.0) {
        u = 1.0 - u;
        v = 1.0 - v;
      }
      tpl.cloud.positions.push_back(a + u * (b - a) + v * (c - a));
      tpl.cloud.normals.push_back(n);
    }
  }

  tpl.symmetries.push_back(Eigen::Matrix4d::Identity());
  Eigen::Matrix4d s = Eigen::Matrix4d::Identity();
  if (part == BinPart::Tee) {
    // Half turn about the branch axis (template y through the origin).
    s(0, 0) = -1.0;
    s(2, 2) = -1.0;
  } else {
    // Half turn about the bisector of the bend (x = y, z = 0): swaps the ends.
    s.topLeftCorner<3, 3>() << 0, 1, 0, 1, 0, 0, 0, 0, -1;
  }
  tpl.symmetries.push_back(s);
  return tpl;
}

SynthBinScene synth_bin(const SynthBinParams& params) {
  params.validate();
  SynthBinScene out;
  out.part_template = synth_bin_template(params.part);
  const BinTemplate& tpl = out.part_template;
  const Bvh bvh(tpl.mesh);

  const auto t_place = std::chrono::steady_clock::now();
  const Scene scene = place_parts(tpl, bvh, params);
  for (const Instance& p : scene.parts) out.poses.push_back(to_matrix(p));
  const auto t_camera = std::chrono::steady_clock::now();
  out.placement_ms = std::chrono::duration<double, std::milli>(t_camera - t_place).count();

  const Camera camera(params);
  const DepthImage image = glue_parts(cast_depth(scene, camera, params.seed), camera, params);
  organised_cloud(image, camera, params.parts, out);
  out.camera_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t_camera).count();

  out.visible_fraction = visible_fractions(scene, camera, params.parts);
  return out;
}

PoseError pose_error(const Eigen::Matrix4d& estimate, const Eigen::Matrix4d& truth,
                     const std::vector<Eigen::Matrix4d>& symmetries) {
  PoseError best{kInf, kInf};
  auto consider = [&](const Eigen::Matrix4d& t) {
    const Eigen::Matrix3d dr = estimate.topLeftCorner<3, 3>().transpose() * t.topLeftCorner<3, 3>();
    const double c = std::clamp(0.5 * (dr.trace() - 1.0), -1.0, 1.0);
    const double angle = std::acos(c) / kDegToRad;
    const double dt = (estimate.topRightCorner<3, 1>() - t.topRightCorner<3, 1>()).norm();
    if (angle < best.rotation_deg || (angle == best.rotation_deg && dt < best.translation)) best = {angle, dt};
  };
  if (symmetries.empty()) consider(truth);
  for (const auto& s : symmetries) consider(truth * s);
  return best;
}

void write_bin_poses(const std::filesystem::path& path, const SynthBinScene& scene) {
  nlohmann::ordered_json j;
  j["part"] = std::string(to_string(scene.part_template.part));
  j["units"] = "mm";
  j["template_size"] = scene.part_template.size;
  nlohmann::ordered_json syms = nlohmann::ordered_json::array();
  auto rows = [](const Eigen::Matrix4d& m) {
    nlohmann::ordered_json a = nlohmann::ordered_json::array();
    for (int r = 0; r < 4; ++r) a.push_back({m(r, 0), m(r, 1), m(r, 2), m(r, 3)});
    return a;
  };
  for (const auto& s : scene.part_template.symmetries) syms.push_back(rows(s));
  j["symmetries"] = syms;
  j["adhesion_points"] = scene.adhesion_points;
  j["flying_points"] = scene.flying_points;
  nlohmann::ordered_json parts = nlohmann::ordered_json::array();
  for (std::size_t k = 0; k < scene.poses.size(); ++k) {
    nlohmann::ordered_json p;
    p["label"] = k + 1;
    p["pose"] = rows(scene.poses[k]);
    p["visible_fraction"] = k < scene.visible_fraction.size() ? scene.visible_fraction[k] : 0.0;
    p["points"] = k < scene.part_points.size() ? scene.part_points[k] : 0;
    parts.push_back(p);
  }
  j["parts"] = parts;
  const std::string text = j.dump(2) + "\n";
  write_atomically(path, [&](std::ostream& os) { os << text; });
}

BinPoses read_bin_poses(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw IoError("cannot open '" + path.string() + "'");
  std::stringstream ss;
  ss << in.rdbuf();
  BinPoses out;
  try {
    const nlohmann::json j = nlohmann::json::parse(ss.str());
    out.part = parse_bin_part(j.at("part").get<std::string>());
    for (const auto& p : j.at("parts")) {
      Eigen::Matrix4d m;
      const auto& rows = p.at("pose");
      if (rows.size() != 4) throw FormatError("'" + path.string() + "': a pose must have 4 rows");
      for (int r = 0; r < 4; ++r) {
        if (rows[static_cast<std::size_t>(r)].size() != 4)
          throw FormatError("'" + path.string() + "': a pose row must have 4 numbers");
        for (int c = 0; c < 4; ++c) m(r, c) = rows[static_cast<std::size_t>(r)][static_cast<std::size_t>(c)].get<double>();
      }
      out.labels.push_back(p.at("label").get<std::int32_t>());
      out.poses.push_back(m);
      out.visible_fraction.push_back(p.value("visible_fraction", 0.0));
      out.points.push_back(p.value("points", std::size_t{0}));
    }
  } catch (const nlohmann::json::exception& e) {
    throw FormatError("'" + path.string() + "' is not a poses file of svkit synth bin: " + e.what());
  } catch (const InvalidArgument& e) {
    throw FormatError("'" + path.string() + "': " + e.what());
  }
  return out;
}

}  // namespace svkit
