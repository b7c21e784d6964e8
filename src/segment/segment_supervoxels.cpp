// S2 over-segmentation: the voxel graph (26-adjacency), VCCS-style seeding
// (S2 Eq. 4-6) and simultaneous layer-by-layer growth with the fused distance
// D (S2 Eq. 7-9). Everything here is sequential and visits nodes, seeds and
// neighbours in index order; a node reached by several supervoxels in one
// layer takes the smallest (D, id), which does not depend on the visiting
// order, so results are deterministic.
#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <string>

#include "core/json_internal.h"
#include "core/text_internal.h"
#include "segment/segment_internal.h"
#include "svkit/error.h"
#include "svkit/neighbors.h"
#include "svkit/segment.h"

namespace svkit {
namespace {

using detail::format_number;

}  // namespace

void VccsParams::validate() const {
  if (!(density_divisor > 0.0) || !std::isfinite(density_divisor))
    throw InvalidArgument("segment: seed density divisor must be finite and > 0, got " +
                          format_number(density_divisor, 12));
  if (!(spatial_weight >= 0.0) || !(normal_weight >= 0.0) || !std::isfinite(spatial_weight) ||
      !std::isfinite(normal_weight) || spatial_weight + normal_weight <= 0.0)
    throw InvalidArgument("segment: spatial and normal weights must be finite, >= 0 and not both 0, got " +
                          format_number(spatial_weight, 12) + ", " + format_number(normal_weight, 12));
  if (!(reach_factor > 0.0) || !std::isfinite(reach_factor))
    throw InvalidArgument("segment: reach factor must be finite and > 0, got " + format_number(reach_factor, 12));
  if (max_iterations < 1)
    throw InvalidArgument("segment: max iterations must be >= 1, got " + std::to_string(max_iterations));
  if (!(centre_tolerance >= 0.0) || !std::isfinite(centre_tolerance))
    throw InvalidArgument("segment: centre tolerance must be finite and >= 0, got " +
                          format_number(centre_tolerance, 12));
}

std::string VccsParams::to_json() const {
  return detail::json_text({
      {"density_divisor", density_divisor}, {"spatial_weight", spatial_weight},
      {"normal_weight", normal_weight}, {"reach_factor", reach_factor}, {"max_iterations", max_iterations},
      {"centre_tolerance", centre_tolerance}});
}

VoxelGraph voxel_graph(const Voxels& voxels, std::span<const std::uint32_t> selected,
                       std::span<const Eigen::Vector3f> normals) {
  if (normals.size() != selected.size())
    throw InvalidArgument("segment: " + std::to_string(normals.size()) + " normals for " +
                          std::to_string(selected.size()) + " voxels");
  VoxelGraph g;
  g.voxel_size = voxels.voxel_size;
  g.origin = voxels.origin;
  g.voxel.assign(selected.begin(), selected.end());
  for (std::size_t i = 0; i < g.voxel.size(); ++i) {
    if (g.voxel[i] >= voxels.size())
      throw InvalidArgument("segment: voxel index " + std::to_string(g.voxel[i]) + " out of range");
    if (i > 0 && g.voxel[i] <= g.voxel[i - 1]) throw InvalidArgument("segment: selected voxels must be ascending");
  }
  const std::size_t n = g.voxel.size();
  g.centroids.resize(n);
  g.coords.resize(n);
  g.normals.assign(normals.begin(), normals.end());
  // Dense map grid voxel -> node.
  std::vector<std::int32_t> node_of(voxels.size(), -1);
  for (std::size_t i = 0; i < n; ++i) {
    g.centroids[i] = voxels.centroids[g.voxel[i]];
    g.coords[i] = voxels.coords[g.voxel[i]];
    node_of[g.voxel[i]] = static_cast<std::int32_t>(i);
  }
  g.offsets.assign(n + 1, 0);
  g.neighbors.reserve(n * 12);
  for (std::size_t i = 0; i < n; ++i) {
    const Eigen::Vector3i& c = g.coords[i];
    // Ascending key order = z, then y, then x (key = x | y << 21 | z << 42).
    for (int dz = -1; dz <= 1; ++dz)
      for (int dy = -1; dy <= 1; ++dy)
        for (int dx = -1; dx <= 1; ++dx) {
          if (dx == 0 && dy == 0 && dz == 0) continue;
          const Eigen::Vector3i q(c.x() + dx, c.y() + dy, c.z() + dz);
          if (q.minCoeff() < 0) continue;
          const std::int64_t v = voxels.find(q);
          if (v < 0) continue;
          const std::int32_t j = node_of[static_cast<std::size_t>(v)];
          if (j >= 0) g.neighbors.push_back(static_cast<std::uint32_t>(j));
        }
    g.offsets[i + 1] = static_cast<std::uint32_t>(g.neighbors.size());
  }
  return g;
}

std::vector<std::uint32_t> seed_vccs(const VoxelGraph& graph, double seed_size, const VccsParams& params) {
  params.validate();
  detail::check_seed_size(seed_size);
  if (seed_size < graph.voxel_size)
    throw InvalidArgument("segment: seed size " + format_number(seed_size, 12) + " is below the voxel size " +
                          format_number(graph.voxel_size, 12));
  const std::size_t n = graph.size();
  if (n == 0) return {};
  // Candidates: per occupied R_seed cell (aligned with the voxel grid), the
  // node nearest the cell centre (ties: lower node).
  struct Cand {
    std::int64_t cell;
    double d2;
    std::uint32_t node;
  };
  const double rs = seed_size;
  std::vector<Cand> cands(n);
  Eigen::Vector3i cmin = Eigen::Vector3i::Constant(std::numeric_limits<int>::max());
  std::vector<Eigen::Vector3i> cells(n);
  for (std::size_t i = 0; i < n; ++i) {
    const Eigen::Vector3d rel = graph.centroids[i] - graph.origin;
    cells[i] = Eigen::Vector3i(static_cast<int>(std::floor(rel.x() / rs)), static_cast<int>(std::floor(rel.y() / rs)),
                               static_cast<int>(std::floor(rel.z() / rs)));
    cmin = cmin.cwiseMin(cells[i]);
  }
  Eigen::Vector3i cmax = Eigen::Vector3i::Constant(std::numeric_limits<int>::min());
  for (auto& c : cells) {
    c -= cmin;
    cmax = cmax.cwiseMax(c);
  }
  const std::int64_t nx = cmax.x() + 1, ny = cmax.y() + 1;
  for (std::size_t i = 0; i < n; ++i) {
    const Eigen::Vector3i& c = cells[i];
    const Eigen::Vector3d centre = graph.origin + (Eigen::Vector3d((c + cmin).cast<double>()) + Eigen::Vector3d::Constant(0.5)) * rs;
    cands[i] = {c.x() + nx * (c.y() + ny * static_cast<std::int64_t>(c.z())), (graph.centroids[i] - centre).squaredNorm(),
                static_cast<std::uint32_t>(i)};
  }
  std::sort(cands.begin(), cands.end(), [](const Cand& a, const Cand& b) {
    if (a.cell != b.cell) return a.cell < b.cell;
    if (a.d2 != b.d2) return a.d2 < b.d2;
    return a.node < b.node;
  });
  // Density test (S2 Eq. 4-6).
  const double r_search = rs / 2.0;
  const double min_n = std::numbers::pi * r_search * r_search / (params.density_divisor * graph.voxel_size * graph.voxel_size);
  const NeighborIndex index(graph.centroids);
  std::vector<std::uint32_t> seeds;
  std::vector<std::uint32_t> idx;
  std::vector<double> d2;
  for (std::size_t i = 0; i < n; ++i) {
    if (i > 0 && cands[i].cell == cands[i - 1].cell) continue;
    index.radius(graph.centroids[cands[i].node], r_search, idx, d2);
    if (static_cast<double>(idx.size()) > min_n) seeds.push_back(cands[i].node);
  }
  return seeds;
}

VccsSupervoxels grow_vccs(const VoxelGraph& graph, std::span<const std::uint32_t> seeds, double seed_size,
                          const VccsParams& params) {
  params.validate();
  detail::check_seed_size(seed_size);
  const std::size_t n = graph.size();
  for (const std::uint32_t s : seeds)
    if (s >= n) throw InvalidArgument("segment: seed node " + std::to_string(s) + " out of range");
  VccsSupervoxels out;
  out.seeds = seeds.size();
  out.node_labels.assign(n, VccsSupervoxels::kUnassigned);
  const std::size_t k = seeds.size();
  std::vector<std::uint32_t> seed_nodes(seeds.begin(), seeds.end());
  std::vector<Eigen::Vector3d> centres(k);
  std::vector<Eigen::Vector3d> cnormals(k);
  for (std::size_t s = 0; s < k; ++s) {
    centres[s] = graph.centroids[seed_nodes[s]];
    cnormals[s] = graph.normals[seed_nodes[s]].cast<double>();
  }
  const double rs = seed_size;
  const double reach_sq = params.reach_factor * params.reach_factor * rs * rs;
  const double ws = params.spatial_weight / (3.0 * rs * rs);
  const double wn = params.normal_weight;
  const double tol_sq = params.centre_tolerance * params.centre_tolerance * graph.voxel_size * graph.voxel_size;

  std::vector<std::int32_t>& label = out.node_labels;
  std::vector<double> best(n, std::numeric_limits<double>::infinity());
  std::vector<std::int32_t> best_k(n, -1);
  std::vector<std::uint32_t> cur, next, touched;
  for (int it = 0; it < params.max_iterations; ++it) {
    std::fill(label.begin(), label.end(), VccsSupervoxels::kUnassigned);
    cur.clear();
    for (std::size_t s = 0; s < k; ++s) {
      label[seed_nodes[s]] = static_cast<std::int32_t>(s);
      cur.push_back(seed_nodes[s]);
    }
    while (!cur.empty()) {
      touched.clear();
      for (const std::uint32_t v : cur) {
        const auto s = static_cast<std::size_t>(label[v]);
        for (const std::uint32_t u : graph.of(v)) {
          if (label[u] != VccsSupervoxels::kUnassigned) continue;
          const double ds_sq = (graph.centroids[u] - centres[s]).squaredNorm();
          if (ds_sq > reach_sq) continue;
          const double dn = 1.0 - std::abs(graph.normals[u].cast<double>().dot(cnormals[s]));
          const double d = ws * ds_sq + wn * dn * dn;  // D^2 (monotone in D)
          if (best_k[u] < 0) touched.push_back(u);
          if (d < best[u] || (d == best[u] && static_cast<std::int32_t>(s) < best_k[u])) {
            best[u] = d;
            best_k[u] = static_cast<std::int32_t>(s);
          }
        }
      }
      next.clear();
      for (const std::uint32_t u : touched) {
        label[u] = best_k[u];
        best[u] = std::numeric_limits<double>::infinity();
        best_k[u] = -1;
        next.push_back(u);
      }
      cur.swap(next);
    }
    out.iterations = it + 1;
    // Update the centres, reseed at the member nearest the centre.
    std::vector<Eigen::Vector3d> sum(k, Eigen::Vector3d::Zero()), nsum(k, Eigen::Vector3d::Zero());
    std::vector<std::uint32_t> cnt(k, 0);
    for (std::size_t i = 0; i < n; ++i)
      if (label[i] >= 0) {
        const auto s = static_cast<std::size_t>(label[i]);
        sum[s] += graph.centroids[i] - centres[s];  // relative: small numbers
        nsum[s] += graph.normals[i].cast<double>();
        ++cnt[s];
      }
    double moved_sq = 0.0;
    std::vector<Eigen::Vector3d> new_centres(k);
    for (std::size_t s = 0; s < k; ++s) {
      new_centres[s] = centres[s] + sum[s] / static_cast<double>(cnt[s]);  // cnt >= 1: the seed node
      moved_sq = std::max(moved_sq, (new_centres[s] - centres[s]).squaredNorm());
      const double len = nsum[s].norm();
      if (len > 0.0) cnormals[s] = nsum[s] / len;
    }
    centres = new_centres;
    if (moved_sq <= tol_sq || it + 1 == params.max_iterations) break;
    std::vector<double> nearest(k, std::numeric_limits<double>::infinity());
    for (std::size_t i = 0; i < n; ++i)
      if (label[i] >= 0) {
        const auto s = static_cast<std::size_t>(label[i]);
        const double d = (graph.centroids[i] - centres[s]).squaredNorm();
        if (d < nearest[s]) {
          nearest[s] = d;
          seed_nodes[s] = static_cast<std::uint32_t>(i);
        }
      }
  }

  // Results. Every supervoxel holds at least its seed node.
  out.centres = centres;
  out.normals.resize(k);
  out.node_counts.assign(k, 0);
  for (std::size_t s = 0; s < k; ++s) out.normals[s] = cnormals[s].cast<float>();
  for (std::size_t i = 0; i < n; ++i) {
    if (label[i] >= 0)
      ++out.node_counts[static_cast<std::size_t>(label[i])];
    else
      ++out.unassigned;
  }
  // Adjacency.
  std::vector<std::pair<std::uint32_t, std::uint32_t>> pairs;
  for (std::size_t i = 0; i < n; ++i) {
    if (label[i] < 0) continue;
    for (const std::uint32_t j : graph.of(i))
      if (label[j] >= 0 && label[j] != label[i])
        pairs.emplace_back(static_cast<std::uint32_t>(label[i]), static_cast<std::uint32_t>(label[j]));
  }
  std::sort(pairs.begin(), pairs.end());
  pairs.erase(std::unique(pairs.begin(), pairs.end()), pairs.end());
  out.adjacency.offsets.assign(k + 1, 0);
  for (const auto& [a, b] : pairs) ++out.adjacency.offsets[a + 1];
  for (std::size_t s = 0; s < k; ++s) out.adjacency.offsets[s + 1] += out.adjacency.offsets[s];
  out.adjacency.neighbors.reserve(pairs.size());
  for (const auto& [a, b] : pairs) out.adjacency.neighbors.push_back(b);
  return out;
}

}  // namespace svkit
