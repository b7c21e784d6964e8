// Ground and obstacle classes from supervoxels (ground.h): level
// supervoxels, the ground height at the sensor's foot, growth through the
// adjacency while tangent planes meet, a second chance for level ground
// beyond a step, and per-point heights above the local ground.
#include "svkit/ground.h"

#include <algorithm>
#include <cmath>
#include <deque>
#include <limits>
#include <numbers>
#include <string>
#include <utility>
#include <vector>

#include "core/json_internal.h"
#include "core/normals_internal.h"
#include "core/parallel_internal.h"
#include "core/text_internal.h"
#include "svkit/error.h"
#include "svkit/neighbors.h"
#include "svkit/plane.h"

namespace svkit {
namespace {

using detail::format_number;

void require(bool ok, const std::string& what) {
  if (!ok) throw InvalidArgument("ground: " + what);
}

// z of the plane through c with normal n (n.z > 0) above (x, y).
double plane_z(const Eigen::Vector3d& c, const Eigen::Vector3d& n, double x, double y) {
  return c.z() - (n.x() * (x - c.x()) + n.y() * (y - c.y())) / n.z();
}

double horizontal_distance(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  return std::hypot(a.x() - b.x(), a.y() - b.y());
}

// The plane of each supervoxel's own points (centroid, PCA normal facing
// +z, rms distance): the voxel normals a supervoxel's normal averages are
// smoothed over 16 neighbours and bend across a kerb, its points do not. A
// supervoxel whose points are a line (one scan ring) keeps its centre and
// normal; one without points has rms infinity.
struct PointPlanes {
  std::vector<Eigen::Vector3d> centre, normal;
  std::vector<double> rms;
  std::vector<std::uint32_t> offsets, members;  // the points of supervoxel s: members[offsets[s] .. offsets[s+1])
};

PointPlanes point_planes(const Supervoxels& sv, std::span<const Eigen::Vector3d> points,
                         std::span<const std::int32_t> point_supervoxel) {
  const std::size_t ns = sv.size();
  std::vector<std::uint32_t> offsets(ns + 1, 0), members(points.size());
  for (const std::int32_t s : point_supervoxel)
    if (s >= 0) ++offsets[static_cast<std::size_t>(s) + 1];
  for (std::size_t s = 0; s < ns; ++s) offsets[s + 1] += offsets[s];
  std::vector<std::uint32_t> fill(offsets.begin(), offsets.end() - 1);
  for (std::size_t i = 0; i < points.size(); ++i)
    if (point_supervoxel[i] >= 0) members[fill[static_cast<std::size_t>(point_supervoxel[i])]++] = std::uint32_t(i);
  PointPlanes out;
  out.offsets = offsets;
  out.members = members;
  out.centre = sv.centres;
  out.normal.resize(ns);
  out.rms.assign(ns, std::numeric_limits<double>::infinity());
  detail::parallel_for(detail::Range<std::size_t>(0, ns, 64), [&](const detail::Range<std::size_t>& r) {
    std::vector<Eigen::Vector3d> local;
    for (std::size_t s = r.begin(); s < r.end(); ++s) {
      out.normal[s] = sv.normals[s].cast<double>();
      const std::uint32_t b = offsets[s], e = offsets[s + 1];
      if (b == e) continue;
      Eigen::Vector3d mean = Eigen::Vector3d::Zero();
      for (std::uint32_t k = b; k < e; ++k) mean += points[members[k]];
      mean /= double(e - b);
      local.clear();
      for (std::uint32_t k = b; k < e; ++k) local.push_back(points[members[k]] - mean);
      const detail::PcaNormal fit = detail::pca_normal(local);
      if (fit.defined && fit.planar) {
        out.centre[s] = mean;
        out.normal[s] = fit.normal.z() < 0.0 ? Eigen::Vector3d(-fit.normal) : fit.normal;
      }
      double sum_sq = 0.0;
      for (const auto& q : local) sum_sq += std::pow(q.dot(out.normal[s]) - (out.centre[s] - mean).dot(out.normal[s]), 2);
      out.rms[s] = std::sqrt(sum_sq / double(e - b));
    }
  });
  return out;
}

// The supervoxels of one frame as the classifier sees them.
class GroundGrowth {
 public:
  static constexpr double kFlatShare = 0.5;  // rms offset from the plane, share of max_step

  // Level: the plane of its points within max_slope_deg of +z and the
  // points within kFlatShare x max_step of it (rms): a piece of a wall's
  // foot or a patch across a step is no level surface.
  GroundGrowth(const Supervoxels& sv, PointPlanes planes, const Eigen::Vector3d& sensor, const GroundParams& p)
      : sv_(sv), pl_(std::move(planes)), sensor_(sensor), p_(p), level_(sv.size(), 0), region_(sv.size(), 0),
        reference_(sv.size(), -1) {
    const double min_nz = std::cos(p.max_slope_deg * std::numbers::pi / 180.0);
    for (std::size_t s = 0; s < sv.size(); ++s)
      level_[s] = pl_.normal[s].z() >= min_nz && pl_.normal[s].z() > 0.0 && pl_.rms[s] <= kFlatShare * p.max_step;
  }

  // Step 2: the ground plane around the sensor's foot (n.z > 0); false when
  // nothing is level there. Given a sensor height, the horizontal plane that
  // far below the sensor; else a RANSAC plane through the centres of the
  // level supervoxels within seed_radius, at least half a metre below the
  // sensor (the roof of the vehicle carrying it is level too): the road
  // around a vehicle is the largest level surface there, and a plane, not a
  // height, since the sensor may be tilted against the road.
  bool foot_plane(Eigen::Vector4d& plane, bool& estimated) const {
    estimated = p_.sensor_height == 0.0;
    if (!estimated) {
      plane = Eigen::Vector4d(0.0, 0.0, 1.0, -(sensor_.z() - p_.sensor_height));
      return true;
    }
    constexpr double kBelow = 0.5;
    std::vector<Eigen::Vector3d> centres;
    for (std::size_t s = 0; s < sv_.size(); ++s)
      if (near_foot(s) && pl_.centre[s].z() < sensor_.z() - kBelow) centres.push_back(pl_.centre[s]);
    if (centres.size() < 3) return false;
    PlaneParams rp;
    rp.distance_threshold = 0.5 * p_.obstacle_height;
    rp.min_inlier_fraction = 0.0;
    const PlaneResult fit = fit_plane_ransac(centres, rp);
    if (!fit.success) return false;
    plane = fit.coefficients;
    if (plane.z() < 0.0) plane = -plane;
    return plane.z() > 0.0;
  }

  // Step 3: growth from the level supervoxels around the foot on that plane.
  void grow_from_foot(const Eigen::Vector4d& plane) {
    std::deque<std::uint32_t> queue;
    for (std::size_t s = 0; s < sv_.size(); ++s)
      if (near_foot(s) && std::abs((plane.head<3>().dot(pl_.centre[s]) + plane.w()) / plane.z()) <= p_.obstacle_height)
        join(s, 1, queue);
    grow(1, queue);
  }

  // Step 4: level supervoxels within obstacle_height of the local ground of
  // the grown region, and what grows from them.
  // A level supervoxel joins when its centre is within obstacle_height of
  // the local ground; any other when all its points are (a single scan line
  // on the road defines no normal, but its height above the road is plain).
  // Returns the number of supervoxels that joined.
  std::size_t second_chance(std::span<const Eigen::Vector3d> points) {
    const LocalGround local(pl_, region_, p_.max_ground_gap);
    if (local.empty()) return 0;
    std::size_t joined = 0;
    std::deque<std::uint32_t> queue;
    for (std::size_t s = 0; s < sv_.size(); ++s) {
      if (region_[s] != 0) continue;
      const std::int64_t g = local.nearest(pl_.centre[s]);
      if (g < 0) continue;
      const auto gu = static_cast<std::size_t>(g);
      const auto height = [&](const Eigen::Vector3d& q) { return q.z() - plane_z(pl_.centre[gu], pl_.normal[gu], q.x(), q.y()); };
      if (level_[s]) {
        if (std::abs(height(pl_.centre[s])) <= p_.obstacle_height &&
            !local.above_any(pl_.centre[s], p_.obstacle_height)) {
          join(s, 2, queue);
          ++joined;
        }
        continue;
      }
      const std::uint32_t b = pl_.offsets[s], e = pl_.offsets[s + 1];
      bool low = b < e;
      for (std::uint32_t k = b; k < e && low; ++k) low = std::abs(height(points[pl_.members[k]])) <= p_.ground_band;
      if (low && !local.above_any(pl_.centre[s], p_.obstacle_height)) {
        region_[s] = 2;
        reference_[s] = static_cast<std::int32_t>(g);  // its own plane is no surface: measure against the road's
        ++joined;
      }
    }
    grow(2, queue);
    return joined;
  }

  /// Per supervoxel: the supervoxel whose plane its points are measured
  /// against (itself for level ground; the local ground's for the rest, -1
  /// when none is within max_ground_gap). Call after second_chance.
  [[nodiscard]] std::vector<std::int32_t> references() const {
    std::vector<std::int32_t> out = reference_;
    const LocalGround local(pl_, region_, p_.max_ground_gap, level_);
    for (std::size_t s = 0; s < sv_.size(); ++s) {
      if (out[s] >= 0) continue;
      out[s] = region_[s] != 0 ? static_cast<std::int32_t>(s) : static_cast<std::int32_t>(local.nearest(pl_.centre[s]));
    }
    return out;
  }

  [[nodiscard]] const std::vector<std::uint8_t>& regions() const { return region_; }
  [[nodiscard]] const PointPlanes& planes() const { return pl_; }

  // The local ground of a set of ground supervoxels: the tangent plane of the
  // horizontally nearest one, within max_gap.
  class LocalGround {
   public:
    // Over the supervoxels with region != 0 (and level, when `level` is given).
    LocalGround(const PointPlanes& planes, const std::vector<std::uint8_t>& region, double max_gap,
                const std::vector<std::uint8_t>& level = {})
        : pl_(planes), max_gap_(max_gap) {
      std::vector<Eigen::Vector3d> flat;
      for (std::size_t s = 0; s < region.size(); ++s)
        if (region[s] != 0 && (level.empty() || level[s])) {
          ids_.push_back(static_cast<std::uint32_t>(s));
          flat.emplace_back(planes.centre[s].x(), planes.centre[s].y(), 0.0);
        }
      if (!flat.empty()) index_ = NeighborIndex(flat);
    }
    [[nodiscard]] bool empty() const { return ids_.empty(); }
    // Is p more than limit + d tan(5 deg) above the centre of a ground
    // supervoxel at horizontal distance d <= max_gap? Ground is the lowest
    // surface where it is: a level patch above nearby ground is a roof, a
    // box top or a canopy. Centres, not planes: the plane of a single scan
    // line is a guess, and 5 degrees is the grade a road keeps between two
    // patches of it.
    [[nodiscard]] bool above_any(const Eigen::Vector3d& p, double limit) const {
      if (ids_.empty()) return false;
      static const double kGrade = std::tan(5.0 * std::numbers::pi / 180.0);
      std::vector<std::uint32_t> idx;
      std::vector<double> d2;
      index_.radius(Eigen::Vector3d(p.x(), p.y(), 0.0), max_gap_, idx, d2);
      for (std::size_t k = 0; k < idx.size(); ++k)
        if (p.z() - pl_.centre[ids_[idx[k]]].z() > limit + std::sqrt(d2[k]) * kGrade) return true;
      return false;
    }
    // The ground supervoxel horizontally nearest to p within max_gap, or -1.
    [[nodiscard]] std::int64_t nearest(const Eigen::Vector3d& p) const {
      if (ids_.empty()) return -1;
      std::vector<std::uint32_t> idx;
      std::vector<double> d2;
      index_.knn(Eigen::Vector3d(p.x(), p.y(), 0.0), 1, idx, d2);
      if (idx.empty() || d2[0] > max_gap_ * max_gap_) return -1;
      return ids_[idx[0]];
    }

   private:
    const PointPlanes& pl_;
    double max_gap_;
    std::vector<std::uint32_t> ids_;
    NeighborIndex index_;
  };

 private:
  [[nodiscard]] bool near_foot(std::size_t s) const {
    return level_[s] && horizontal_distance(pl_.centre[s], sensor_) <= p_.seed_radius;
  }

  void join(std::size_t s, std::uint8_t region, std::deque<std::uint32_t>& queue) {
    region_[s] = region;
    queue.push_back(static_cast<std::uint32_t>(s));
  }

  // Do the tangent planes of a and b meet at the midpoint of their centres?
  [[nodiscard]] bool continuous(std::size_t a, std::size_t b) const {
    const Eigen::Vector3d& ca = pl_.centre[a];
    const Eigen::Vector3d& cb = pl_.centre[b];
    const double mx = 0.5 * (ca.x() + cb.x()), my = 0.5 * (ca.y() + cb.y());
    const double za = plane_z(ca, pl_.normal[a], mx, my);
    const double zb = plane_z(cb, pl_.normal[b], mx, my);
    return std::abs(za - zb) <= p_.max_step;
  }

  void grow(std::uint8_t region, std::deque<std::uint32_t>& queue) {
    const bool has_adjacency = sv_.adjacency.offsets.size() == sv_.size() + 1;
    while (has_adjacency && !queue.empty()) {
      const std::uint32_t a = queue.front();
      queue.pop_front();
      for (const std::uint32_t b : sv_.adjacency.of(a))
        if (level_[b] && region_[b] == 0 && continuous(a, b)) join(b, region, queue);
    }
  }

  const Supervoxels& sv_;
  PointPlanes pl_;
  Eigen::Vector3d sensor_;
  const GroundParams& p_;
  std::vector<std::uint8_t> level_;
  std::vector<std::uint8_t> region_;
  std::vector<std::int32_t> reference_;
};

// Step 5's fallback and the report's figure: the plane through the ground
// supervoxels' centres (c > 0); zero without ground.
Eigen::Vector4d ground_plane(const PointPlanes& planes, const std::vector<std::uint8_t>& region) {
  std::vector<Eigen::Vector3d> centres;
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (std::size_t s = 0; s < region.size(); ++s)
    if (region[s] != 0) {
      centres.push_back(planes.centre[s]);
      mean += planes.centre[s];
    }
  if (centres.size() < 3) return Eigen::Vector4d::Zero();
  mean /= double(centres.size());
  for (auto& c : centres) c -= mean;
  const detail::PcaNormal fit = detail::pca_normal(centres);
  if (!fit.defined) return Eigen::Vector4d::Zero();
  Eigen::Vector3d n = fit.normal.normalized();
  if (n.z() < 0.0) n = -n;
  return Eigen::Vector4d(n.x(), n.y(), n.z(), -n.dot(mean));
}

}  // namespace

void GroundParams::validate() const {
  require(max_slope_deg >= 0.0 && max_slope_deg < 90.0,
          "max_slope_deg must be in [0, 90), got " + format_number(max_slope_deg, 10));
  require(max_step >= 0.0 && std::isfinite(max_step), "max_step must be finite and >= 0, got " +
          format_number(max_step, 10));
  require(obstacle_height > 0.0 && std::isfinite(obstacle_height),
          "obstacle_height must be finite and > 0, got " + format_number(obstacle_height, 10));
  require(ground_band >= 0.0 && ground_band <= obstacle_height,
          "ground_band must be in [0, obstacle_height], got " + format_number(ground_band, 10));
  require(sensor_height >= 0.0 && std::isfinite(sensor_height),
          "sensor_height must be finite and >= 0, got " + format_number(sensor_height, 10));
  require(seed_radius > 0.0 && std::isfinite(seed_radius), "seed_radius must be finite and > 0, got " +
          format_number(seed_radius, 10));
  require(max_ground_gap > 0.0 && std::isfinite(max_ground_gap),
          "max_ground_gap must be finite and > 0, got " + format_number(max_ground_gap, 10));
}

std::string GroundParams::to_json() const {
  return detail::json_text({{"max_slope_deg", max_slope_deg}, {"max_step", max_step},
                            {"obstacle_height", obstacle_height}, {"ground_band", ground_band},
                            {"sensor_height", sensor_height}, {"seed_radius", seed_radius},
                            {"max_ground_gap", max_ground_gap}});
}

GroundResult classify_ground(const Supervoxels& supervoxels, std::span<const Eigen::Vector3d> points,
                             std::span<const std::int32_t> point_supervoxel, const Eigen::Vector3d& sensor,
                             const GroundParams& params) {
  params.validate();
  require(sensor.allFinite(), "the sensor position is not finite");
  require(points.size() == point_supervoxel.size(), std::to_string(point_supervoxel.size()) +
          " supervoxel ids for " + std::to_string(points.size()) + " points");
  const std::size_t ns = supervoxels.size();
  for (const std::int32_t s : point_supervoxel)
    require(s < static_cast<std::int64_t>(ns), "supervoxel id " + std::to_string(s) + " out of range");

  GroundResult out;
  GroundGrowth growth(supervoxels, point_planes(supervoxels, points, point_supervoxel), sensor, params);
  Eigen::Vector4d foot = Eigen::Vector4d::Zero();
  if (growth.foot_plane(foot, out.height_estimated)) {
    out.ground_height = -(foot.x() * sensor.x() + foot.y() * sensor.y() + foot.w()) / foot.z();
    growth.grow_from_foot(foot);
    // Outwards ring by ring: what joined is the local ground of the next pass.
    constexpr int kMaxPasses = 64;
    for (int pass = 0; pass < kMaxPasses && growth.second_chance(points) > 0; ++pass) {
    }
  }
  out.supervoxel_region = growth.regions();
  out.supervoxel_class.resize(ns);
  for (std::size_t s = 0; s < ns; ++s) {
    const bool ground = out.supervoxel_region[s] != 0;
    out.supervoxel_class[s] = ground ? GroundClass::Ground : GroundClass::Obstacle;
    ++(ground ? out.ground_supervoxels : out.obstacle_supervoxels);
  }
  out.plane = ground_plane(growth.planes(), out.supervoxel_region);
  if (out.plane.z() > 0.0) out.slope_deg = std::acos(std::min(1.0, out.plane.z())) * 180.0 / std::numbers::pi;

  // Step 5, in parallel: each point writes its own slot.
  const std::vector<std::int32_t> ref = growth.references();
  const PointPlanes& pl = growth.planes();
  const Eigen::Vector4d plane = out.plane;
  out.point_class.assign(points.size(), GroundClass::Unknown);
  detail::parallel_for(detail::Range<std::size_t>(0, points.size(), 1024), [&](const detail::Range<std::size_t>& r) {
    for (std::size_t i = r.begin(); i < r.end(); ++i) {
      const std::int32_t s = point_supervoxel[i];
      if (s < 0) continue;
      const Eigen::Vector3d& p = points[i];
      const std::int32_t g = ref[static_cast<std::size_t>(s)];
      double h = 0.0;
      bool known = true;
      if (g >= 0)
        h = p.z() - plane_z(pl.centre[static_cast<std::size_t>(g)], pl.normal[static_cast<std::size_t>(g)], p.x(), p.y());
      else if (plane.z() > 0.0)
        h = (plane.head<3>().dot(p) + plane.w()) / plane.z();
      else
        known = false;
      const bool ground_sv = out.supervoxel_region[static_cast<std::size_t>(s)] != 0;
      const double limit = ground_sv ? params.obstacle_height : params.ground_band;
      out.point_class[i] = known && h <= limit ? GroundClass::Ground : GroundClass::Obstacle;
    }
  });
  for (const GroundClass c : out.point_class)
    ++(c == GroundClass::Ground ? out.ground_points : c == GroundClass::Obstacle ? out.obstacle_points
                                                                                 : out.unknown_points);
  return out;
}

}  // namespace svkit
