// Synthetic HDL-32E frames: analytic scene primitives, a seeded random scene
// and the ray caster. See include/svkit/synth.h for the conventions.
#include "svkit/synth.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <fstream>
#include <limits>
#include <numbers>
#include <ostream>
#include <sstream>
#include <string>
#include <utility>

#include "core/json_internal.h"
#include "core/parallel_internal.h"
#include "core/random_internal.h"
#include "svkit/error.h"
#include "svkit/io.h"

namespace svkit {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kDegToRad = std::numbers::pi / 180.0;

// HDL-32E elevations of data/calib/32db.yaml (vert_correction), in degrees,
// sorted ascending.
constexpr std::array<double, 32> kHdl32eElevationsDeg = {
    -30.67, -29.33, -28.00, -26.67, -25.33, -24.00, -22.67, -21.33, -20.00, -18.67, -17.33,
    -16.00, -14.67, -13.33, -12.00, -10.67, -9.33,  -8.00,  -6.67,  -5.33,  -4.00,  -2.67,
    -1.33,  0.00,   1.33,   2.67,   4.00,   5.33,   6.67,   8.00,   9.33,   10.67};

// ---- random numbers with defined results on every standard library --------

/// Per-ray stream: a function of (seed, ray index) only.
detail::IndexedRng ray_rng(std::uint64_t seed, std::uint64_t ray) { return {seed ^ 0x5DEECE66Dull, ray}; }

// ---- primitive geometry ----------------------------------------------------

/// Rotation about z by -yaw applied to v (world -> box frame).
Eigen::Vector3d to_local(const SynthPrimitive& b, const Eigen::Vector3d& v) {
  const double c = std::cos(b.yaw_deg * kDegToRad), s = std::sin(b.yaw_deg * kDegToRad);
  return {c * v.x() + s * v.y(), -s * v.x() + c * v.y(), v.z()};
}
Eigen::Vector3d to_world(const SynthPrimitive& b, const Eigen::Vector3d& v) {
  const double c = std::cos(b.yaw_deg * kDegToRad), s = std::sin(b.yaw_deg * kDegToRad);
  return {c * v.x() - s * v.y(), s * v.x() + c * v.y(), v.z()};
}

/// Roots of a t^2 + b t + c = 0 (a > 0), numerically stable; false if none.
bool solve_quadratic(double a, double b, double c, double& t0, double& t1) {
  const double disc = b * b - 4.0 * a * c;
  if (disc < 0.0 || a <= 0.0) return false;
  const double sq = std::sqrt(disc);
  const double q = -0.5 * (b + std::copysign(sq, b));
  if (q == 0.0) {
    t0 = t1 = 0.0;
    return true;
  }
  t0 = q / a;
  t1 = c / q;
  if (t0 > t1) std::swap(t0, t1);
  return true;
}

struct Candidate {
  double best = kInf;
  double t_min, t_max;
  void offer(double t) {
    if (t >= t_min && t <= t_max && t < best) best = t;
  }
};

}  // namespace

std::string_view to_string(SynthClass cls) {
  switch (cls) {
    case SynthClass::Ground: return "ground";
    case SynthClass::Wall: return "wall";
    case SynthClass::Box: return "box";
    case SynthClass::Pole: return "pole";
    case SynthClass::Person: return "person";
  }
  return "unknown";
}

SynthClass parse_synth_class(std::string_view name) {
  for (SynthClass c : {SynthClass::Ground, SynthClass::Wall, SynthClass::Box, SynthClass::Pole, SynthClass::Person})
    if (to_string(c) == name) return c;
  throw InvalidArgument("unknown synthetic object class '" + std::string(name) +
                        "' (expected ground, wall, box, pole or person)");
}

double SynthPrimitive::distance_to_surface(const Eigen::Vector3d& p) const {
  switch (kind) {
    case Kind::Plane: return std::abs(p.z() - center.z());
    case Kind::Box: {
      const Eigen::Vector3d q = to_local(*this, p - center).cwiseAbs();
      const Eigen::Vector3d d = q - half_size;
      if (d.maxCoeff() > 0.0) return d.cwiseMax(0.0).norm();
      return -d.maxCoeff();  // inside: nearest face
    }
    case Kind::Cylinder: {
      const double rho = std::hypot(p.x() - center.x(), p.y() - center.y());
      const double z = p.z() - center.z(), h = half_size.z();
      const double side = std::hypot(rho - radius, std::max(std::abs(z) - h, 0.0));
      const double out = std::max(rho - radius, 0.0);
      const double cap = std::hypot(out, std::abs(z) - h);  // the nearer of the two caps
      return std::min(side, cap);
    }
    case Kind::Sphere: return std::abs((p - center).norm() - radius);
  }
  return kInf;
}

std::optional<double> SynthPrimitive::intersect(const Eigen::Vector3d& o, const Eigen::Vector3d& d, double t_min,
                                                double t_max) const {
  Candidate cand{kInf, t_min, t_max};
  switch (kind) {
    case Kind::Plane:
      if (d.z() != 0.0) cand.offer((center.z() - o.z()) / d.z());
      break;
    case Kind::Box: {
      const Eigen::Vector3d lo = to_local(*this, o - center), ld = to_local(*this, d);
      double t_enter = -kInf, t_exit = kInf;
      for (int i = 0; i < 3; ++i) {
        if (ld[i] == 0.0) {
          if (std::abs(lo[i]) > half_size[i]) return std::nullopt;
          continue;
        }
        double a = (-half_size[i] - lo[i]) / ld[i], b = (half_size[i] - lo[i]) / ld[i];
        if (a > b) std::swap(a, b);
        t_enter = std::max(t_enter, a);
        t_exit = std::min(t_exit, b);
      }
      if (t_enter > t_exit) return std::nullopt;
      cand.offer(t_enter);
      cand.offer(t_exit);
      break;
    }
    case Kind::Cylinder: {
      const double ox = o.x() - center.x(), oy = o.y() - center.y(), oz = o.z() - center.z();
      const double h = half_size.z(), r2 = radius * radius;
      double t0 = 0, t1 = 0;
      if (solve_quadratic(d.x() * d.x() + d.y() * d.y(), 2.0 * (ox * d.x() + oy * d.y()), ox * ox + oy * oy - r2, t0,
                          t1)) {
        for (double t : {t0, t1})
          if (std::abs(oz + t * d.z()) <= h) cand.offer(t);
      }
      if (d.z() != 0.0) {
        for (double zc : {-h, h}) {
          const double t = (zc - oz) / d.z();
          const double x = ox + t * d.x(), y = oy + t * d.y();
          if (x * x + y * y <= r2) cand.offer(t);
        }
      }
      break;
    }
    case Kind::Sphere: {
      const Eigen::Vector3d oc = o - center;
      double t0 = 0, t1 = 0;
      if (solve_quadratic(d.squaredNorm(), 2.0 * oc.dot(d), oc.squaredNorm() - radius * radius, t0, t1)) {
        cand.offer(t0);
        cand.offer(t1);
      }
      break;
    }
  }
  if (cand.best == kInf) return std::nullopt;
  return cand.best;
}

Eigen::Vector3d SynthPrimitive::normal_at(const Eigen::Vector3d& p) const {
  switch (kind) {
    case Kind::Plane: return Eigen::Vector3d::UnitZ();
    case Kind::Box: {
      const Eigen::Vector3d q = to_local(*this, p - center);
      const Eigen::Vector3d d = q.cwiseAbs() - half_size;
      Eigen::Index axis = 0;
      d.maxCoeff(&axis);
      Eigen::Vector3d n = Eigen::Vector3d::Zero();
      n[axis] = q[axis] >= 0.0 ? 1.0 : -1.0;
      return to_world(*this, n);
    }
    case Kind::Cylinder: {
      const double dx = p.x() - center.x(), dy = p.y() - center.y(), z = p.z() - center.z();
      const double rho = std::hypot(dx, dy), h = half_size.z();
      const double side = std::hypot(rho - radius, std::max(std::abs(z) - h, 0.0));
      const double cap = std::hypot(std::max(rho - radius, 0.0), std::abs(z) - h);
      if (cap < side || rho == 0.0) return {0.0, 0.0, z >= 0.0 ? 1.0 : -1.0};
      return {dx / rho, dy / rho, 0.0};
    }
    case Kind::Sphere: {
      const Eigen::Vector3d v = p - center;
      const double n = v.norm();
      return n > 0.0 ? Eigen::Vector3d(v / n) : Eigen::Vector3d::UnitZ();
    }
  }
  return Eigen::Vector3d::UnitZ();
}

// ---- scene -------------------------------------------------------------------

double SynthScene::distance_to_surface(const Eigen::Vector3d& p) const {
  double best = kInf;
  for (const auto& prim : primitives) best = std::min(best, prim.distance_to_surface(p));
  return best;
}

double SynthScene::distance_to_object(const Eigen::Vector3d& p, std::int32_t object) const {
  if (object < 0 || static_cast<std::size_t>(object) >= objects.size())
    throw InvalidArgument("synthetic object id " + std::to_string(object) + " out of range [0, " +
                          std::to_string(objects.size()) + ")");
  double best = kInf;
  for (const auto& prim : primitives)
    if (prim.object == object) best = std::min(best, prim.distance_to_surface(p));
  return best;
}

std::int32_t SynthScene::object_at(const Eigen::Vector3d& p, double* distance) const {
  double best = kInf;
  std::int32_t id = -1;
  for (const auto& prim : primitives) {
    const double d = prim.distance_to_surface(p);
    if (d < best || (d == best && prim.object < id)) {
      best = d;
      id = prim.object;
    }
  }
  if (distance) *distance = best;
  return id;
}

std::optional<SynthHit> SynthScene::intersect(const Eigen::Vector3d& origin, const Eigen::Vector3d& dir, double t_min,
                                              double t_max) const {
  std::optional<SynthHit> hit;
  for (std::size_t i = 0; i < primitives.size(); ++i) {
    const double limit = hit ? hit->t : t_max;
    if (auto t = primitives[i].intersect(origin, dir, t_min, limit); t && (!hit || *t < hit->t))
      hit = SynthHit{*t, primitives[i].object, static_cast<std::int32_t>(i)};
  }
  return hit;
}

std::vector<SynthClass> SynthScene::object_classes() const {
  std::vector<SynthClass> out;
  out.reserve(objects.size());
  for (const auto& o : objects) out.push_back(o.cls);
  return out;
}

std::int32_t SynthScene::add_object(SynthClass cls, double reflectivity) {
  objects.push_back(SynthObject{cls, reflectivity});
  return static_cast<std::int32_t>(objects.size() - 1);
}

void SynthScene::validate() const {
  for (std::size_t i = 0; i < objects.size(); ++i)
    if (!(objects[i].reflectivity >= 0.0 && objects[i].reflectivity <= 1.0))
      throw InvalidArgument("synthetic object " + std::to_string(i) + ": reflectivity " +
                            std::to_string(objects[i].reflectivity) + " outside [0, 1]");
  for (std::size_t i = 0; i < primitives.size(); ++i) {
    const auto& p = primitives[i];
    const std::string where = "synthetic primitive " + std::to_string(i) + ": ";
    if (p.object < 0 || static_cast<std::size_t>(p.object) >= objects.size())
      throw InvalidArgument(where + "object id " + std::to_string(p.object) + " out of range");
    if (!p.center.allFinite() || !p.half_size.allFinite() || !std::isfinite(p.radius) || !std::isfinite(p.yaw_deg))
      throw InvalidArgument(where + "non-finite value");
    if ((p.kind == SynthPrimitive::Kind::Box && (p.half_size.array() <= 0.0).any()) ||
        (p.kind == SynthPrimitive::Kind::Cylinder && (p.radius <= 0.0 || p.half_size.z() <= 0.0)) ||
        (p.kind == SynthPrimitive::Kind::Sphere && p.radius <= 0.0))
      throw InvalidArgument(where + "size must be > 0");
  }
}

// ---- random scene ----------------------------------------------------------

void SynthSceneParams::validate() const {
  if (!(sensor_height > 0.0) || !std::isfinite(sensor_height))
    throw InvalidArgument("sensor height must be > 0 m, got " + std::to_string(sensor_height));
  if (!(clear_radius >= 0.0) || !std::isfinite(clear_radius))
    throw InvalidArgument("clear radius must be >= 0 m, got " + std::to_string(clear_radius));
  if (!(extent > clear_radius) || !std::isfinite(extent))
    throw InvalidArgument("scene extent must be finite and > clear radius (" + std::to_string(clear_radius) +
                          " m), got " + std::to_string(extent));
  // Placement tries every earlier footprint for each object, so the cost grows with
  // the square of the count; a full disc would spin through all of it in vain.
  constexpr int kMaxObjects = 1000;
  const std::pair<const char*, int> counts[] = {
      {"walls", walls}, {"boxes", boxes}, {"poles", poles}, {"people", people}};
  for (const auto& [name, count] : counts)
    if (count < 0 || count > kMaxObjects)
      throw InvalidArgument(std::string(name) + " must be in [0, " + std::to_string(kMaxObjects) + "], got " +
                            std::to_string(count));
}

std::string SynthSceneParams::to_json() const {
  return detail::json_text({
      {"seed", seed}, {"sensor_height", sensor_height}, {"extent", extent}, {"clear_radius", clear_radius},
      {"flat", flat}, {"walls", walls}, {"boxes", boxes}, {"poles", poles}, {"people", people}});
}

namespace {

/// 2D oriented rectangle: footprint of an object on the ground.
struct Footprint {
  Eigen::Vector2d c;
  Eigen::Vector2d half;
  double yaw_rad;
  [[nodiscard]] Eigen::Vector2d axis(int i) const {
    return i == 0 ? Eigen::Vector2d(std::cos(yaw_rad), std::sin(yaw_rad))
                  : Eigen::Vector2d(-std::sin(yaw_rad), std::cos(yaw_rad));
  }
  /// Distance from q to the rectangle (0 inside).
  [[nodiscard]] double distance(const Eigen::Vector2d& q) const {
    const Eigen::Vector2d v = q - c;
    const double dx = std::max(std::abs(v.dot(axis(0))) - half.x(), 0.0);
    const double dy = std::max(std::abs(v.dot(axis(1))) - half.y(), 0.0);
    return std::hypot(dx, dy);
  }
};

/// Separating-axis test with a gap of at least `margin` between the two.
bool overlaps(const Footprint& a, const Footprint& b, double margin) {
  for (const Footprint* f : {&a, &b})
    for (int i = 0; i < 2; ++i) {
      const Eigen::Vector2d ax = f->axis(i);
      const auto extent = [&](const Footprint& g) {
        return g.half.x() * std::abs(g.axis(0).dot(ax)) + g.half.y() * std::abs(g.axis(1).dot(ax));
      };
      if (std::abs((b.c - a.c).dot(ax)) > extent(a) + extent(b) + margin) return false;
    }
  return true;
}

}  // namespace

SynthScene random_scene(const SynthSceneParams& params) {
  params.validate();
  detail::SeededRng rng(params.seed);
  SynthScene scene;
  const double ground = -params.sensor_height;
  const auto ground_id = scene.add_object(SynthClass::Ground, rng.uniform(0.15, 0.3));
  SynthPrimitive plane;
  plane.kind = SynthPrimitive::Kind::Plane;
  plane.center = {0.0, 0.0, ground};
  plane.object = ground_id;
  scene.primitives.push_back(plane);
  if (params.flat) return scene;

  std::vector<Footprint> taken;
  constexpr double kGap = 0.5;      // free space between two objects [m]
  constexpr int kAttempts = 200;    // placement attempts per object
  // Places a footprint of the given half size; returns false when no free spot was found.
  const auto place = [&](Eigen::Vector2d half, Footprint& out) {
    for (int a = 0; a < kAttempts; ++a) {
      // Uniform in range (not in area): more objects near the sensor, as along a street.
      const double r = rng.uniform(params.clear_radius, params.extent);
      const double phi = rng.uniform(0.0, 2.0 * std::numbers::pi);
      const double yaw = rng.uniform(0.0, std::numbers::pi);
      Footprint f{Eigen::Vector2d(r * std::cos(phi), r * std::sin(phi)), half, yaw};
      if (f.distance(Eigen::Vector2d::Zero()) < params.clear_radius) continue;
      bool free = true;
      for (const auto& t : taken)
        if (overlaps(f, t, kGap)) {
          free = false;
          break;
        }
      if (!free) continue;
      taken.push_back(f);
      out = f;
      return true;
    }
    return false;
  };
  const auto add_box = [&](SynthClass cls, double refl_lo, double refl_hi, Eigen::Vector3d half) {
    Footprint f;
    const double refl = rng.uniform(refl_lo, refl_hi);
    if (!place(half.head<2>(), f)) return;
    const auto id = scene.add_object(cls, refl);
    SynthPrimitive b;
    b.kind = SynthPrimitive::Kind::Box;
    b.center = {f.c.x(), f.c.y(), ground + half.z()};
    b.half_size = half;
    b.yaw_deg = f.yaw_rad / kDegToRad;
    b.object = id;
    scene.primitives.push_back(b);
  };
  // An upright cylinder of radius r and height h standing on the ground at f.
  const auto add_cylinder = [&](std::int32_t id, const Footprint& f, double r, double h) {
    SynthPrimitive c;
    c.kind = SynthPrimitive::Kind::Cylinder;
    c.center = {f.c.x(), f.c.y(), ground + 0.5 * h};
    c.half_size = {r, r, 0.5 * h};
    c.radius = r;
    c.object = id;
    scene.primitives.push_back(c);
  };

  for (int i = 0; i < params.walls; ++i) {
    const Eigen::Vector3d half(0.5 * rng.uniform(6.0, 20.0), 0.15, 0.5 * rng.uniform(2.5, 6.0));
    add_box(SynthClass::Wall, 0.3, 0.6, half);
  }
  for (int i = 0; i < params.boxes; ++i) {
    const Eigen::Vector3d half(0.5 * rng.uniform(0.5, 4.5), 0.5 * rng.uniform(0.5, 2.0), 0.5 * rng.uniform(0.5, 2.0));
    add_box(SynthClass::Box, 0.3, 0.8, half);
  }
  for (int i = 0; i < params.poles; ++i) {
    const double r = rng.uniform(0.05, 0.15), h = rng.uniform(3.0, 8.0), refl = rng.uniform(0.5, 0.9);
    Footprint f;
    if (!place(Eigen::Vector2d(r, r), f)) continue;
    add_cylinder(scene.add_object(SynthClass::Pole, refl), f, r, h);
  }
  for (int i = 0; i < params.people; ++i) {
    const double r = rng.uniform(0.17, 0.25), h = rng.uniform(1.3, 1.55), refl = rng.uniform(0.2, 0.5);
    constexpr double kHead = 0.11;  // head radius [m]
    Footprint f;
    if (!place(Eigen::Vector2d(r, r), f)) continue;
    const auto id = scene.add_object(SynthClass::Person, refl);
    add_cylinder(id, f, r, h);  // the body
    SynthPrimitive head;
    head.kind = SynthPrimitive::Kind::Sphere;
    head.center = {f.c.x(), f.c.y(), ground + h + 0.8 * kHead};
    head.radius = kHead;
    head.object = id;
    scene.primitives.push_back(head);
  }
  return scene;
}

std::span<const double> hdl32e_elevations_deg() { return kHdl32eElevationsDeg; }

// ---- ray caster ----------------------------------------------------------

void SynthLidarParams::validate() const {
  if (!sensor_position.allFinite()) throw InvalidArgument("sensor position must be finite");
  for (std::size_t i = 0; i < elevations_deg.size(); ++i) {
    if (!(std::abs(elevations_deg[i]) < 90.0))
      throw InvalidArgument("laser elevation " + std::to_string(elevations_deg[i]) + " deg outside (-90, 90)");
    if (i > 0 && !(elevations_deg[i] > elevations_deg[i - 1]))
      throw InvalidArgument("laser elevations must be strictly ascending");
  }
  if (elevations_deg.size() > 65535) throw InvalidArgument("at most 65535 lasers");
  if (azimuth_steps < 1) throw InvalidArgument("azimuth steps must be >= 1, got " + std::to_string(azimuth_steps));
  if (!std::isfinite(azimuth_offset_deg)) throw InvalidArgument("azimuth offset must be finite");
  if (!(min_range >= 0.0)) throw InvalidArgument("min range must be >= 0 m, got " + std::to_string(min_range));
  if (!(max_range > min_range) || !std::isfinite(max_range))
    throw InvalidArgument("max range must be finite and > min range, got " + std::to_string(max_range));
  if (!(noise_sigma >= 0.0) || !std::isfinite(noise_sigma))
    throw InvalidArgument("noise sigma must be >= 0 m, got " + std::to_string(noise_sigma));
  if (!(dropout >= 0.0 && dropout < 1.0)) throw InvalidArgument("dropout must be in [0, 1), got " + std::to_string(dropout));
}

std::string SynthLidarParams::to_json() const {
  return detail::json_text({
      {"seed", seed}, {"sensor_position", detail::json_value(sensor_position)}, {"elevations_deg", elevations_deg},
      {"azimuth_steps", azimuth_steps}, {"azimuth_offset_deg", azimuth_offset_deg}, {"min_range", min_range},
      {"max_range", max_range}, {"noise_sigma", noise_sigma}, {"dropout", dropout}});
}

std::vector<std::uint8_t> SynthLidarFrame::obstacle_flags() const {
  std::vector<std::uint8_t> out(cloud.size());
  for (std::size_t i = 0; i < out.size(); ++i) out[i] = is_obstacle(point_class(i)) ? 1 : 0;
  return out;
}

SynthLidarFrame synth_lidar_frame(const SynthScene& scene, const SynthLidarParams& params) {
  params.validate();
  scene.validate();
  const std::span<const double> elev =
      params.elevations_deg.empty() ? std::span<const double>(kHdl32eElevationsDeg) : std::span<const double>(params.elevations_deg);
  const std::size_t lasers = elev.size(), steps = static_cast<std::size_t>(params.azimuth_steps);
  std::vector<double> cos_el(lasers), sin_el(lasers);
  for (std::size_t l = 0; l < lasers; ++l) {
    cos_el[l] = std::cos(elev[l] * kDegToRad);
    sin_el[l] = std::sin(elev[l] * kDegToRad);
  }

  struct Ray {
    double range = 0.0, true_range = 0.0;
    float intensity = 0.0f;
    std::int32_t object = -1;
  };
  const Eigen::Vector3d& o = params.sensor_position;
  std::vector<Ray> rays(lasers * steps);
  detail::parallel_for(detail::Range<std::size_t>(0, steps, 16), [&](const detail::Range<std::size_t>& r) {
    for (std::size_t s = r.begin(); s != r.end(); ++s) {
      const double az = (params.azimuth_offset_deg + 360.0 * static_cast<double>(s) / static_cast<double>(steps)) *
                        kDegToRad;
      const double ca = std::cos(az), sa = std::sin(az);
      for (std::size_t l = 0; l < lasers; ++l) {
        const std::size_t index = s * lasers + l;
        const Eigen::Vector3d dir(cos_el[l] * ca, cos_el[l] * sa, sin_el[l]);
        const auto hit = scene.intersect(o, dir, params.min_range, params.max_range);
        if (!hit) continue;
        detail::IndexedRng rng = ray_rng(params.seed, index);
        double range = hit->t;
        if (params.noise_sigma > 0.0) range += params.noise_sigma * rng.normal();
        if (params.dropout > 0.0 && rng.unit() < params.dropout) continue;
        if (range < params.min_range || range > params.max_range) continue;
        const Eigen::Vector3d p = o + hit->t * dir;
        const Eigen::Vector3d n = scene.primitives[static_cast<std::size_t>(hit->primitive)].normal_at(p);
        const double refl = scene.objects[static_cast<std::size_t>(hit->object)].reflectivity;
        Ray& out = rays[index];
        out.range = range;
        out.true_range = hit->t;
        out.object = hit->object;
        out.intensity = static_cast<float>(std::round(std::clamp(255.0 * refl * std::abs(n.dot(dir)), 0.0, 255.0)));
      }
    }
  });

  SynthLidarFrame frame;
  frame.scene = scene;
  frame.object_class = scene.object_classes();
  frame.sensor_position = o;
  frame.rays = rays.size();
  std::size_t kept = 0;
  for (const auto& r : rays) kept += r.object >= 0 ? 1 : 0;
  frame.rays_without_return = rays.size() - kept;
  auto& c = frame.cloud;
  c.sensor_origin = o;
  c.positions.reserve(kept);
  c.intensity.reserve(kept);
  c.ring.reserve(kept);
  c.labels.reserve(kept);
  frame.true_range.reserve(kept);
  for (std::size_t s = 0; s < steps; ++s) {
    const double az =
        (params.azimuth_offset_deg + 360.0 * static_cast<double>(s) / static_cast<double>(steps)) * kDegToRad;
    const double ca = std::cos(az), sa = std::sin(az);
    for (std::size_t l = 0; l < lasers; ++l) {
      const Ray& r = rays[s * lasers + l];
      if (r.object < 0) continue;
      const Eigen::Vector3d dir(cos_el[l] * ca, cos_el[l] * sa, sin_el[l]);
      c.positions.push_back(o + r.range * dir);
      c.intensity.push_back(r.intensity);
      c.ring.push_back(static_cast<std::uint16_t>(l));
      c.labels.push_back(r.object);
      frame.true_range.push_back(r.true_range);
    }
  }
  return frame;
}

SynthLidarFrame synth_lidar_frame(const SynthSceneParams& scene_params, const SynthLidarParams& lidar_params) {
  return synth_lidar_frame(random_scene(scene_params), lidar_params);
}

// ---- label files -------------------------------------------------------------

void write_synth_labels(const std::filesystem::path& path, const SynthLidarFrame& frame) {
  const auto& labels = frame.cloud.labels;
  for (auto id : labels)
    if (id < 0 || static_cast<std::size_t>(id) >= frame.object_class.size())
      throw InvalidArgument("synthetic frame: point label " + std::to_string(id) + " is not an object id");
  std::string buf;
  buf.reserve(labels.size() * 10);
  for (auto id : labels) {
    buf += std::to_string(id);
    buf += ' ';
    buf += to_string(frame.object_class[static_cast<std::size_t>(id)]);
    buf += '\n';
  }
  write_atomically(path, [&](std::ostream& os) { os.write(buf.data(), static_cast<std::streamsize>(buf.size())); });
}

SynthLabels read_synth_labels(const std::filesystem::path& path) {
  std::ifstream in(path);
  if (!in) throw IoError("cannot open label file " + path.string());
  SynthLabels out;
  std::string line;
  std::size_t line_no = 0;
  while (std::getline(in, line)) {
    ++line_no;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.empty()) continue;
    std::istringstream ss(line);
    long long id = 0;
    std::string cls, rest;
    if (!(ss >> id >> cls) || (ss >> rest) || id < 0 || id > std::numeric_limits<std::int32_t>::max())
      throw FormatError(path.string() + ":" + std::to_string(line_no) + ": expected '<object id> <class>', got '" +
                        line + "'");
    try {
      out.cls.push_back(parse_synth_class(cls));
    } catch (const InvalidArgument& e) {
      throw FormatError(path.string() + ":" + std::to_string(line_no) + ": " + e.what());
    }
    out.object.push_back(static_cast<std::int32_t>(id));
  }
  if (in.bad()) throw IoError("error reading label file " + path.string());
  return out;
}

}  // namespace svkit
