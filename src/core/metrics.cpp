// Mesh-vs-points and mesh-vs-truth metrics (svkit/metrics.h). Point-to-mesh
// distances go through CGAL's AABB tree (exact predicates, double
// constructions) over coordinates recentred on the mesh's bounding box.
#include "svkit/metrics.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>
#include <string>

#include <Eigen/Geometry>

#include <CGAL/AABB_segment_primitive.h>
#include <CGAL/AABB_traits.h>
#include <CGAL/AABB_tree.h>
#include <CGAL/AABB_triangle_primitive.h>
#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>

#include "core/json_internal.h"
#include "core/parallel_internal.h"
#include "core/random_internal.h"
#include "svkit/error.h"
#include "svkit/neighbors.h"

namespace svkit {
namespace {

using Kernel = CGAL::Exact_predicates_inexact_constructions_kernel;
using Point = Kernel::Point_3;
using Triangle = Kernel::Triangle_3;
using Segment = Kernel::Segment_3;
using TriangleIt = std::vector<Triangle>::const_iterator;
using SegmentIt = std::vector<Segment>::const_iterator;
using TriangleTree = CGAL::AABB_tree<CGAL::AABB_traits<Kernel, CGAL::AABB_triangle_primitive<Kernel, TriangleIt>>>;
using SegmentTree = CGAL::AABB_tree<CGAL::AABB_traits<Kernel, CGAL::AABB_segment_primitive<Kernel, SegmentIt>>>;

constexpr double kInf = std::numeric_limits<double>::infinity();
// Draws per requested sample before sample_mesh_surface gives up filling the
// ball (a ball that holds less than 1/64 of the candidate faces' area).
constexpr std::size_t kMaxDrawsPerSample = 64;

void check_faces(const TriangleMesh& mesh) {
  const std::size_t nv = mesh.vertices.size();
  for (std::size_t f = 0; f < mesh.faces.size(); ++f)
    for (int k = 0; k < 3; ++k)
      if (mesh.faces[f][k] >= nv)
        throw InvalidArgument("mesh face " + std::to_string(f) + ": vertex index " + std::to_string(mesh.faces[f][k]) +
                              " out of range (" + std::to_string(nv) + " vertices)");
}

Point to_point(const Eigen::Vector3d& p) { return {p.x(), p.y(), p.z()}; }

using detail::to_unit;

bool in_range(const CoverageParams& p, double r) {
  return r >= p.min_range && (p.max_range == 0.0 || r <= p.max_range);
}

}  // namespace

std::vector<double> distances_to_mesh(const TriangleMesh& mesh, std::span<const Eigen::Vector3d> points) {
  check_faces(mesh);
  std::vector<double> out(points.size(), kInf);
  if (mesh.faces.empty() || points.empty()) return out;

  // Recentre on the bounding box of the used vertices.
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(kInf), hi = Eigen::Vector3d::Constant(-kInf);
  for (const auto& f : mesh.faces)
    for (auto v : f) {
      lo = lo.cwiseMin(mesh.vertices[v]);
      hi = hi.cwiseMax(mesh.vertices[v]);
    }
  const Eigen::Vector3d centre = 0.5 * (lo + hi);

  std::vector<Triangle> triangles;
  std::vector<Segment> segments;
  std::vector<Point> lone_points;  // faces whose three corners coincide
  triangles.reserve(mesh.faces.size());
  for (const auto& f : mesh.faces) {
    const Point a = to_point(mesh.vertices[f[0]] - centre), b = to_point(mesh.vertices[f[1]] - centre),
                c = to_point(mesh.vertices[f[2]] - centre);
    if (!CGAL::collinear(a, b, c)) {
      triangles.emplace_back(a, b, c);
      continue;
    }
    // Collinear: the segment between the two corners farthest apart.
    const double ab = CGAL::squared_distance(a, b), bc = CGAL::squared_distance(b, c),
                 ca = CGAL::squared_distance(c, a);
    if (ab == 0.0 && bc == 0.0 && ca == 0.0) {
      lone_points.push_back(a);
    } else if (ab >= bc && ab >= ca) {
      segments.emplace_back(a, b);
    } else if (bc >= ca) {
      segments.emplace_back(b, c);
    } else {
      segments.emplace_back(c, a);
    }
  }
  TriangleTree triangle_tree(triangles.begin(), triangles.end());
  SegmentTree segment_tree(segments.begin(), segments.end());
  if (!triangles.empty()) {
    triangle_tree.build();
    triangle_tree.accelerate_distance_queries();
  }
  if (!segments.empty()) {
    segment_tree.build();
    segment_tree.accelerate_distance_queries();
  }

  detail::parallel_for(detail::Range<std::size_t>(0, points.size(), 256), [&](const detail::Range<std::size_t>& r) {
    for (std::size_t i = r.begin(); i != r.end(); ++i) {
      const Point q = to_point(points[i] - centre);
      double best = kInf;
      if (!triangles.empty()) best = std::min(best, CGAL::to_double(triangle_tree.squared_distance(q)));
      if (!segments.empty()) best = std::min(best, CGAL::to_double(segment_tree.squared_distance(q)));
      for (const auto& p : lone_points) best = std::min(best, CGAL::squared_distance(q, p));
      out[i] = std::sqrt(best);
    }
  });
  return out;
}

double share_within(std::span<const double> distances, double threshold) {
  if (distances.empty()) return 0.0;
  std::size_t n = 0;
  for (double d : distances) n += d <= threshold ? 1 : 0;
  return double(n) / double(distances.size());
}

void CoverageParams::validate() const {
  if (!(threshold >= 0.0) || !std::isfinite(threshold))
    throw InvalidArgument("coverage threshold must be finite and >= 0, got " + std::to_string(threshold));
  if (!(band_width > 0.0) || !std::isfinite(band_width))
    throw InvalidArgument("range band width must be finite and > 0, got " + std::to_string(band_width));
  if (!(max_range >= 0.0) || !std::isfinite(max_range))
    throw InvalidArgument("coverage max range must be finite and >= 0, got " + std::to_string(max_range));
  if (!(min_range >= 0.0) || !std::isfinite(min_range))
    throw InvalidArgument("coverage min range must be finite and >= 0, got " + std::to_string(min_range));
  if (max_range > 0.0 && min_range > max_range)
    throw InvalidArgument("coverage min range " + std::to_string(min_range) + " is beyond the max range " +
                          std::to_string(max_range));
  if (!sensor.allFinite()) throw InvalidArgument("coverage sensor position must be finite");
}

std::string CoverageParams::to_json() const {
  return detail::json_text({
      {"threshold", threshold}, {"band_width", band_width}, {"max_range", max_range},
      {"min_range", min_range}, {"sensor", detail::json_value(sensor)}});
}

MeshCoverage mesh_coverage(std::span<const Eigen::Vector3d> points, std::span<const double> distances,
                           const CoverageParams& params) {
  params.validate();
  if (points.size() != distances.size())
    throw InvalidArgument("mesh coverage: " + std::to_string(points.size()) + " points but " +
                          std::to_string(distances.size()) + " distances");
  MeshCoverage c;
  c.threshold = params.threshold;
  c.min_range = params.min_range;
  c.max_range = params.max_range;
  for (std::size_t i = 0; i < points.size(); ++i) {
    const double r = (points[i] - params.sensor).norm();
    if (!in_range(params, r)) continue;
    const auto band = static_cast<std::size_t>(std::floor(r / params.band_width));
    if (band >= c.bands.size()) {
      const std::size_t old = c.bands.size();
      c.bands.resize(band + 1);
      for (std::size_t k = old; k < c.bands.size(); ++k) {
        c.bands[k].range_min = double(k) * params.band_width;
        c.bands[k].range_max = double(k + 1) * params.band_width;
      }
    }
    const bool covered = distances[i] <= params.threshold;
    ++c.points;
    ++c.bands[band].points;
    if (covered) {
      ++c.covered;
      ++c.bands[band].covered;
    }
  }
  return c;
}

MeshCoverage mesh_coverage(const TriangleMesh& mesh, std::span<const Eigen::Vector3d> points,
                           const CoverageParams& params) {
  params.validate();
  if (params.max_range == 0.0 && params.min_range == 0.0) {
    const auto d = distances_to_mesh(mesh, points);
    return mesh_coverage(points, d, params);
  }
  // Only the points within range need a distance.
  std::vector<Eigen::Vector3d> kept;
  kept.reserve(points.size());
  for (const auto& p : points)
    if (in_range(params, (p - params.sensor).norm())) kept.push_back(p);
  const auto d = distances_to_mesh(mesh, kept);
  return mesh_coverage(kept, d, params);
}

double triangle_aspect_ratio(const Eigen::Vector3d& a, const Eigen::Vector3d& b, const Eigen::Vector3d& c) {
  const double longest = std::sqrt(std::max({(b - a).squaredNorm(), (c - b).squaredNorm(), (a - c).squaredNorm()}));
  const double twice_area = (b - a).cross(c - a).norm();
  if (!(twice_area > 0.0)) return kInf;
  // shortest altitude = 2 area / longest edge
  return longest * longest / twice_area;
}

void MeshQualityParams::validate() const {
  coverage.validate();
  if (!(aspect_limit >= 1.0) || !std::isfinite(aspect_limit))
    throw InvalidArgument("aspect limit must be finite and >= 1, got " + std::to_string(aspect_limit));
}

std::string MeshQualityParams::to_json() const {
  return detail::json_text(
      {{"coverage", detail::json_object(coverage.to_json())}, {"aspect_limit", aspect_limit}});
}

MeshQuality mesh_quality(const TriangleMesh& mesh, std::span<const Eigen::Vector3d> points,
                         const MeshQualityParams& params) {
  params.validate();
  check_faces(mesh);
  MeshQuality q;
  q.coverage = mesh_coverage(mesh, points, params.coverage);

  std::vector<double> aspect(mesh.faces.size());
  for (std::size_t f = 0; f < mesh.faces.size(); ++f) {
    const auto& t = mesh.faces[f];
    aspect[f] = triangle_aspect_ratio(mesh.vertices[t[0]], mesh.vertices[t[1]], mesh.vertices[t[2]]);
  }
  q.aspect.faces = aspect.size();
  q.aspect.limit = params.aspect_limit;
  for (const double a : aspect) q.aspect.above_limit += a > params.aspect_limit ? 1 : 0;
  if (!aspect.empty()) {
    q.aspect.p50 = quantile(aspect, 0.5);
    q.aspect.p95 = quantile(aspect, 0.95);
    q.aspect.max = *std::max_element(aspect.begin(), aspect.end());
  }

  std::vector<std::uint8_t> used(mesh.vertices.size(), 0);
  for (const auto& t : mesh.faces)
    for (const auto v : t) used[v] = 1;
  std::vector<Eigen::Vector3d> cloud;
  cloud.reserve(points.size());
  for (const auto& p : points)
    if (p.allFinite()) cloud.push_back(p);
  std::vector<std::uint32_t> vertices;
  for (std::size_t v = 0; v < used.size(); ++v)
    if (used[v]) vertices.push_back(static_cast<std::uint32_t>(v));
  q.vertex_distance.vertices = vertices.size();
  if (!vertices.empty() && !cloud.empty()) {
    const NeighborIndex index(cloud);
    std::vector<double> d(vertices.size());
    detail::parallel_for(detail::Range<std::size_t>(0, vertices.size(), 256),
                         [&](const detail::Range<std::size_t>& r) {
                           std::vector<std::uint32_t> idx;
                           std::vector<double> dsq;
                           for (std::size_t i = r.begin(); i != r.end(); ++i) {
                             index.knn(mesh.vertices[vertices[i]], 1, idx, dsq);
                             d[i] = dsq.empty() ? kInf : std::sqrt(dsq[0]);
                           }
                         });
    q.vertex_distance.p50 = quantile(d, 0.5);
    q.vertex_distance.p95 = quantile(d, 0.95);
    q.vertex_distance.max = *std::max_element(d.begin(), d.end());
  }
  return q;
}

std::string MeshQuality::to_json() const {
  detail::Json bands = detail::Json::array();
  for (const auto& b : coverage.bands) {
    if (b.range_max <= coverage.min_range) continue;  // bands wholly below min_range hold nothing
    bands.push_back({{"range_min", b.range_min}, {"range_max", b.range_max}, {"points", b.points},
                     {"covered", b.covered}, {"share", b.share()}});
  }
  return detail::json_text(
      {{"tolerance", coverage.threshold},
       {"min_range", coverage.min_range},
       {"max_range", coverage.max_range},
       {"points", coverage.points},
       {"covered", coverage.covered},
       {"share", coverage.share()},
       {"bands", bands},
       {"aspect",
        {{"faces", aspect.faces}, {"limit", aspect.limit}, {"above_limit", aspect.above_limit},
         {"share_above", aspect.share_above()}, {"p50", detail::json_extended(aspect.p50)},
         {"p95", detail::json_extended(aspect.p95)}, {"max", detail::json_extended(aspect.max)}}},
       {"vertex_distance",
        {{"vertices", vertex_distance.vertices}, {"p50", vertex_distance.p50}, {"p95", vertex_distance.p95},
         {"max", detail::json_extended(vertex_distance.max)}}}});
}

void SurfaceSampleParams::validate() const {
  if (samples < 1) throw InvalidArgument("surface sampling needs at least 1 sample");
  if (!center.allFinite()) throw InvalidArgument("surface sampling centre must be finite");
  if (!(radius >= 0.0) || !std::isfinite(radius))
    throw InvalidArgument("surface sampling radius must be finite and >= 0, got " + std::to_string(radius));
}

std::string SurfaceSampleParams::to_json() const {
  return detail::json_text({
      {"seed", seed}, {"samples", samples}, {"center", detail::json_value(center)}, {"radius", radius}});
}

SurfaceSamples sample_mesh_surface(const TriangleMesh& mesh, const SurfaceSampleParams& params) {
  params.validate();
  check_faces(mesh);
  SurfaceSamples out;
  const bool limited = params.radius > 0.0;
  // Candidate faces (corners relative to the centre) and their cumulative area.
  std::vector<std::uint32_t> candidates;
  std::vector<double> cumulative;
  double total = 0.0;
  for (std::size_t f = 0; f < mesh.faces.size(); ++f) {
    const auto& c = mesh.faces[f];
    const Eigen::Vector3d a = mesh.vertices[c[0]] - params.center, b = mesh.vertices[c[1]] - params.center,
                          d = mesh.vertices[c[2]] - params.center;
    if (limited) {
      // Every point of the triangle is within max(|b - a|, |d - a|) of a.
      const double reach = std::max((b - a).norm(), (d - a).norm());
      if (a.norm() - reach > params.radius) continue;
    }
    const double area = 0.5 * (b - a).cross(d - a).norm();
    if (!(area > 0.0)) continue;
    total += area;
    candidates.push_back(static_cast<std::uint32_t>(f));
    cumulative.push_back(total);
  }
  out.candidate_area = total;
  if (candidates.empty()) return out;

  std::mt19937_64 engine(params.seed ^ 0x243F6A8885A308D3ull);
  out.points.reserve(params.samples);
  out.faces.reserve(params.samples);
  const std::size_t max_draws = limited ? kMaxDrawsPerSample * params.samples : params.samples;
  while (out.points.size() < params.samples && out.drawn < max_draws) {
    ++out.drawn;
    const double pick = to_unit(engine()) * total;
    auto it = std::upper_bound(cumulative.begin(), cumulative.end(), pick);
    if (it == cumulative.end()) --it;
    const std::uint32_t f = candidates[static_cast<std::size_t>(it - cumulative.begin())];
    double u = to_unit(engine()), v = to_unit(engine());
    if (u + v > 1.0) {
      u = 1.0 - u;
      v = 1.0 - v;
    }
    const auto& c = mesh.faces[f];
    const Eigen::Vector3d a = mesh.vertices[c[0]] - params.center;
    const Eigen::Vector3d rel =
        a + u * (mesh.vertices[c[1]] - params.center - a) + v * (mesh.vertices[c[2]] - params.center - a);
    if (limited && rel.norm() > params.radius) continue;
    out.points.push_back(rel + params.center);
    out.faces.push_back(f);
  }
  return out;
}

double quantile(std::span<const double> values, double q) {
  if (!(q >= 0.0 && q <= 1.0)) throw InvalidArgument("quantile must be in [0, 1], got " + std::to_string(q));
  if (values.empty()) return 0.0;
  std::vector<double> v(values.begin(), values.end());
  const auto n = v.size();
  std::size_t rank = static_cast<std::size_t>(std::ceil(q * double(n)));
  rank = std::clamp<std::size_t>(rank, 1, n);
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(rank - 1), v.end());
  return v[rank - 1];
}

SurfaceAccuracy surface_accuracy(const TriangleMesh& mesh, const std::function<double(const Eigen::Vector3d&)>& distance,
                                 const SurfaceAccuracyParams& params) {
  if (!(params.tolerance >= 0.0)) throw InvalidArgument("accuracy tolerance must be >= 0");
  const SurfaceSamples samples = sample_mesh_surface(mesh, params.sampling);
  SurfaceAccuracy a;
  a.tolerance = params.tolerance;
  a.samples = samples.points.size();
  a.area = samples.area();
  if (samples.points.empty()) return a;
  std::vector<double> d(samples.points.size());
  detail::parallel_for(detail::Range<std::size_t>(0, d.size(), 512), [&](const detail::Range<std::size_t>& r) {
    for (std::size_t i = r.begin(); i != r.end(); ++i) d[i] = distance(samples.points[i]);
  });
  double sum = 0.0;
  for (double x : d) sum += x;  // fixed order
  a.mean = sum / double(d.size());
  std::sort(d.begin(), d.end());
  const auto rank = [&](double q) {
    const auto k = std::clamp<std::size_t>(static_cast<std::size_t>(std::ceil(q * double(d.size()))), 1, d.size());
    return d[k - 1];
  };
  a.p50 = rank(0.5);
  a.p95 = rank(0.95);
  a.max = d.back();
  a.share_within_tolerance = share_within(d, params.tolerance);
  return a;
}

BinaryScores binary_scores(std::span<const std::uint8_t> predicted, std::span<const std::uint8_t> truth,
                           std::span<const std::uint8_t> ignore) {
  if (predicted.size() != truth.size() || (!ignore.empty() && ignore.size() != truth.size()))
    throw InvalidArgument("binary scores: " + std::to_string(predicted.size()) + " predicted flags, " +
                          std::to_string(truth.size()) + " true flags, " + std::to_string(ignore.size()) +
                          " ignore flags (all must match, ignore may be empty)");
  BinaryScores s;
  for (std::size_t i = 0; i < truth.size(); ++i) {
    if (!ignore.empty() && ignore[i]) {
      ++s.ignored;
      continue;
    }
    const bool p = predicted[i] != 0, t = truth[i] != 0;
    if (p && t) ++s.true_positives;
    else if (p) ++s.false_positives;
    else if (t) ++s.false_negatives;
    else ++s.true_negatives;
  }
  return s;
}

}  // namespace svkit
