// The measurement behind svkit::NeighborIndex: candidate neighbour-search
// structures on the HDL-32E frame (69,088 points, density varying ~1000x from
// near to far range). Workloads, single-threaded, every point as a query:
//   *_build        build the structure
//   *_knn16        k = 16 nearest (the normals workload)
//   *_radius       all points within 0.3 m, sorted by distance (the radius-outlier
//                  workload), around the 64,056 real returns (the frame's 5,032
//                  copies of (0,0,0), missing returns, would make it output-bound)
// Candidates:
//   svkit          NeighborIndex: nanoflann 1.4 kd-tree over recentred, deduplicated
//                  doubles with result sets ordered by (distance, index);
//                  svkit_knn16_all = NeighborIndex::knn_all (leaf-batched), 1 thread
//   nanoflann      bare nanoflann KNNResultSet / radiusSearch (no tie order), leaf size = Arg
//   cgal           CGAL Orthogonal_k_neighbor_search / Fuzzy_sphere on a Kd_tree (sliding midpoint, bucket 10)
//   grid           voxel hash grid (std::unordered_map of cells), cell size = Arg [mm], shell-by-shell kNN
// Results and the command are in doc/stages.md ("Neighbour search").
#include <benchmark/benchmark.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <unordered_map>
#include <vector>

#include <CGAL/Fuzzy_sphere.h>
#include <CGAL/Orthogonal_k_neighbor_search.h>
#include <CGAL/Search_traits_3.h>
#include <CGAL/Search_traits_adapter.h>
#include <CGAL/Simple_cartesian.h>
#include <CGAL/property_map.h>
#include <nanoflann.hpp>

#include "svkit/io.h"
#include "svkit/neighbors.h"
#include "svkit/parallel.h"

namespace {

constexpr std::size_t kK = 16;
constexpr double kRadius = 0.3;

const std::vector<Eigen::Vector3d>& frame() {
  static const std::vector<Eigen::Vector3d> pts = [] {
    auto c = svkit::read_point_cloud(SVKIT_DATA_DIR "/lidar/251370668.pcd");
    return c.positions;
  }();
  return pts;
}

void counters(benchmark::State& state) { state.counters["points"] = static_cast<double>(frame().size()); }

// ---- svkit::NeighborIndex --------------------------------------------------
void svkit_build(benchmark::State& state) {
  for (auto _ : state) {
    svkit::NeighborIndex index(frame());
    benchmark::DoNotOptimize(&index);
  }
  counters(state);
}

void svkit_knn16(benchmark::State& state) {
  const svkit::NeighborIndex index(frame());
  std::vector<std::uint32_t> idx;
  std::vector<double> d2;
  for (auto _ : state) {
    std::uint64_t sum = 0;
    for (const auto& q : frame()) {
      index.knn(q, kK, idx, d2);
      sum += idx.back();
    }
    benchmark::DoNotOptimize(sum);
  }
  counters(state);
}

void svkit_knn16_all(benchmark::State& state) {
  const svkit::NeighborIndex index(frame());
  svkit::ThreadLimit limit(1);
  for (auto _ : state) {
    std::vector<std::uint32_t> last(frame().size());
    index.knn_all(kK, [&](std::size_t i, std::span<const std::uint32_t> idx, std::span<const double>) {
      last[i] = idx.back();
    });
    benchmark::DoNotOptimize(last.data());
  }
  counters(state);
}

void svkit_radius(benchmark::State& state) {
  const svkit::NeighborIndex index(frame());
  std::vector<std::uint32_t> idx;
  std::vector<double> d2;
  for (auto _ : state) {
    std::uint64_t sum = 0;
    for (const auto& q : frame()) {
      if (q.squaredNorm() < 0.01) continue;  // missing return at (0,0,0)
      index.radius(q, kRadius, idx, d2);
      sum += idx.size();
    }
    benchmark::DoNotOptimize(sum);
  }
  counters(state);
}

// ---- bare nanoflann -------------------------------------------------------
struct Adaptor {
  std::vector<Eigen::Vector3d> pts;
  [[nodiscard]] std::size_t kdtree_get_point_count() const { return pts.size(); }
  [[nodiscard]] double kdtree_get_pt(std::uint32_t i, std::size_t d) const { return pts[i][static_cast<Eigen::Index>(d)]; }
  template <class B>
  bool kdtree_get_bbox(B&) const {
    return false;
  }
};
using NanoTree = nanoflann::KDTreeSingleIndexAdaptor<nanoflann::L2_Simple_Adaptor<double, Adaptor, double, std::uint32_t>,
                                                     Adaptor, 3, std::uint32_t>;

void nanoflann_build(benchmark::State& state) {
  Adaptor a{frame()};
  for (auto _ : state) {
    NanoTree tree(3, a, nanoflann::KDTreeSingleIndexAdaptorParams(static_cast<std::size_t>(state.range(0))));
    benchmark::DoNotOptimize(&tree);
  }
  counters(state);
}

void nanoflann_knn16(benchmark::State& state) {
  Adaptor a{frame()};
  NanoTree tree(3, a, nanoflann::KDTreeSingleIndexAdaptorParams(static_cast<std::size_t>(state.range(0))));
  std::vector<std::uint32_t> idx(kK);
  std::vector<double> d2(kK);
  for (auto _ : state) {
    std::uint64_t sum = 0;
    for (const auto& q : a.pts) {
      tree.knnSearch(q.data(), kK, idx.data(), d2.data());
      sum += idx.back();
    }
    benchmark::DoNotOptimize(sum);
  }
  counters(state);
}

void nanoflann_radius(benchmark::State& state) {
  Adaptor a{frame()};
  NanoTree tree(3, a, nanoflann::KDTreeSingleIndexAdaptorParams(static_cast<std::size_t>(state.range(0))));
  std::vector<std::pair<std::uint32_t, double>> found;
  for (auto _ : state) {
    std::uint64_t sum = 0;
    for (const auto& q : a.pts) {
      if (q.squaredNorm() < 0.01) continue;  // missing return at (0,0,0)
      tree.radiusSearch(q.data(), kRadius * kRadius, found, nanoflann::SearchParams(32, 0.0f, true));
      sum += found.size();
    }
    benchmark::DoNotOptimize(sum);
  }
  counters(state);
}

// ---- CGAL kd-tree -----------------------------------------------------------
using Kernel = CGAL::Simple_cartesian<double>;
using Point = Kernel::Point_3;
using PointMap = CGAL::Pointer_property_map<Point>::const_type;
using BaseTraits = CGAL::Search_traits_3<Kernel>;
using Traits = CGAL::Search_traits_adapter<std::size_t, PointMap, BaseTraits>;
using KSearch = CGAL::Orthogonal_k_neighbor_search<Traits>;
using CgalTree = KSearch::Tree;
using Distance = KSearch::Distance;
using Sphere = CGAL::Fuzzy_sphere<Traits>;

std::vector<Point> cgal_points() {
  std::vector<Point> p;
  for (const auto& q : frame()) p.emplace_back(q.x(), q.y(), q.z());
  return p;
}

std::vector<std::size_t> iota_indices() {
  std::vector<std::size_t> ids(frame().size());
  for (std::size_t i = 0; i < ids.size(); ++i) ids[i] = i;
  return ids;
}

void cgal_build(benchmark::State& state) {
  const auto pts = cgal_points();
  const auto ids = iota_indices();
  const PointMap pmap = CGAL::make_property_map(pts);
  for (auto _ : state) {
    CgalTree tree(ids.begin(), ids.end(), CgalTree::Splitter(), Traits(pmap));
    tree.build();
    benchmark::DoNotOptimize(&tree);
  }
  counters(state);
}

void cgal_knn16(benchmark::State& state) {
  const auto pts = cgal_points();
  const auto ids = iota_indices();
  const PointMap pmap = CGAL::make_property_map(pts);
  CgalTree tree(ids.begin(), ids.end(), CgalTree::Splitter(), Traits(pmap));
  tree.build();
  const Distance dist(pmap);
  for (auto _ : state) {
    std::uint64_t sum = 0;
    for (const auto& q : pts) {
      KSearch search(tree, q, kK, 0, true, dist);
      for (const auto& hit : search) sum += hit.first;
    }
    benchmark::DoNotOptimize(sum);
  }
  counters(state);
}

void cgal_radius(benchmark::State& state) {
  const auto pts = cgal_points();
  const auto ids = iota_indices();
  const PointMap pmap = CGAL::make_property_map(pts);
  CgalTree tree(ids.begin(), ids.end(), CgalTree::Splitter(), Traits(pmap));
  tree.build();
  std::vector<std::size_t> found;
  std::vector<std::pair<double, std::size_t>> sorted;
  for (auto _ : state) {
    std::uint64_t sum = 0;
    for (const auto& q : pts) {
      if (q.x() * q.x() + q.y() * q.y() + q.z() * q.z() < 0.01) continue;  // missing return at (0,0,0)
      found.clear();
      tree.search(std::back_inserter(found), Sphere(q, kRadius, 0.0, tree.traits()));
      sorted.clear();  // sorted by (distance, index), as the others return them
      for (const auto i : found) sorted.emplace_back(CGAL::squared_distance(pts[i], q), i);
      std::sort(sorted.begin(), sorted.end());
      sum += sorted.size();
    }
    benchmark::DoNotOptimize(sum);
  }
  counters(state);
}

// ---- voxel hash grid --------------------------------------------------------
class HashGrid {
 public:
  HashGrid(const std::vector<Eigen::Vector3d>& pts, double cell) : pts_(pts), h_(cell) {
    lo_ = pts[0];
    for (const auto& p : pts) lo_ = lo_.cwiseMin(p);
    std::vector<std::pair<std::uint64_t, std::uint32_t>> keyed(pts.size());
    for (std::size_t i = 0; i < pts.size(); ++i) keyed[i] = {key(coord(pts[i])), static_cast<std::uint32_t>(i)};
    std::sort(keyed.begin(), keyed.end());
    order_.resize(pts.size());
    cells_.reserve(pts.size());
    for (std::size_t j = 0; j < keyed.size(); ++j) {
      order_[j] = keyed[j].second;
      auto [it, fresh] = cells_.try_emplace(keyed[j].first, static_cast<std::uint32_t>(j), static_cast<std::uint32_t>(j));
      it->second.second = static_cast<std::uint32_t>(j + 1);
    }
    Eigen::Vector3d hi = pts[0];
    for (const auto& p : pts) hi = hi.cwiseMax(p);
    max_shell_ = coord(hi).maxCoeff() + 1;
  }

  // k nearest (unordered among ties), shell by shell around the query's cell.
  void knn(const Eigen::Vector3d& q, std::size_t k, std::vector<std::pair<double, std::uint32_t>>& heap) const {
    heap.clear();
    const Eigen::Vector3i c = coord(q);
    for (int r = 0; r <= max_shell_; ++r) {
      for (int dz = -r; dz <= r; ++dz)
        for (int dy = -r; dy <= r; ++dy)
          for (int dx = -r; dx <= r; ++dx) {
            if (std::max({std::abs(dx), std::abs(dy), std::abs(dz)}) != r) continue;  // shell only
            const Eigen::Vector3i n = c + Eigen::Vector3i(dx, dy, dz);
            if ((n.array() < 0).any()) continue;
            const auto it = cells_.find(key(n));
            if (it == cells_.end()) continue;
            for (std::uint32_t j = it->second.first; j < it->second.second; ++j) {
              const double d = (pts_[order_[j]] - q).squaredNorm();
              if (heap.size() < k) {
                heap.emplace_back(d, order_[j]);
                std::push_heap(heap.begin(), heap.end());
              } else if (d < heap.front().first) {
                std::pop_heap(heap.begin(), heap.end());
                heap.back() = {d, order_[j]};
                std::push_heap(heap.begin(), heap.end());
              }
            }
          }
      // Points beyond shell r are at least r * h away.
      if (heap.size() == k && heap.front().first <= (r * h_) * (r * h_)) return;
    }
  }

  // All points within r, sorted by (distance, index) like NeighborIndex::radius.
  void radius(const Eigen::Vector3d& q, double r, std::vector<std::pair<double, std::uint32_t>>& out) const {
    out.clear();
    const int s = static_cast<int>(std::ceil(r / h_));
    const Eigen::Vector3i c = coord(q);
    for (int dz = -s; dz <= s; ++dz)
      for (int dy = -s; dy <= s; ++dy)
        for (int dx = -s; dx <= s; ++dx) {
          const Eigen::Vector3i n = c + Eigen::Vector3i(dx, dy, dz);
          if ((n.array() < 0).any()) continue;
          const auto it = cells_.find(key(n));
          if (it == cells_.end()) continue;
          for (std::uint32_t j = it->second.first; j < it->second.second; ++j) {
            const double d = (pts_[order_[j]] - q).squaredNorm();
            if (d <= r * r) out.emplace_back(d, order_[j]);
          }
        }
    std::sort(out.begin(), out.end());
  }

 private:
  [[nodiscard]] Eigen::Vector3i coord(const Eigen::Vector3d& p) const {
    return ((p - lo_) / h_).array().floor().cast<int>();
  }
  static std::uint64_t key(const Eigen::Vector3i& c) {
    return static_cast<std::uint64_t>(c.x()) | static_cast<std::uint64_t>(c.y()) << 21 |
           static_cast<std::uint64_t>(c.z()) << 42;
  }
  const std::vector<Eigen::Vector3d>& pts_;
  double h_;
  Eigen::Vector3d lo_;
  std::vector<std::uint32_t> order_;
  std::unordered_map<std::uint64_t, std::pair<std::uint32_t, std::uint32_t>> cells_;
  int max_shell_ = 0;
};

double cell_of(const benchmark::State& state) { return static_cast<double>(state.range(0)) * 1e-3; }

void grid_build(benchmark::State& state) {
  for (auto _ : state) {
    HashGrid g(frame(), cell_of(state));
    benchmark::DoNotOptimize(&g);
  }
  counters(state);
}

void grid_knn16(benchmark::State& state) {
  const HashGrid g(frame(), cell_of(state));
  std::vector<std::pair<double, std::uint32_t>> heap;
  for (auto _ : state) {
    std::uint64_t sum = 0;
    for (const auto& q : frame()) {
      g.knn(q, kK, heap);
      sum += heap.front().second;
    }
    benchmark::DoNotOptimize(sum);
  }
  counters(state);
}

void grid_radius(benchmark::State& state) {
  const HashGrid g(frame(), cell_of(state));
  std::vector<std::pair<double, std::uint32_t>> found;
  for (auto _ : state) {
    std::uint64_t sum = 0;
    for (const auto& q : frame()) {
      if (q.squaredNorm() < 0.01) continue;  // missing return at (0,0,0)
      g.radius(q, kRadius, found);
      sum += found.size();
    }
    benchmark::DoNotOptimize(sum);
  }
  counters(state);
}

}  // namespace

#define SVKIT_NB(fn) BENCHMARK(fn)->Unit(benchmark::kMillisecond)->UseRealTime()
SVKIT_NB(svkit_build);
SVKIT_NB(svkit_knn16);
SVKIT_NB(svkit_knn16_all);
SVKIT_NB(svkit_radius);
SVKIT_NB(nanoflann_build)->ArgName("leaf")->Arg(10);
SVKIT_NB(nanoflann_knn16)->ArgName("leaf")->Arg(4)->Arg(10)->Arg(20)->Arg(40);
SVKIT_NB(nanoflann_radius)->ArgName("leaf")->Arg(10);
SVKIT_NB(cgal_build);
SVKIT_NB(cgal_knn16);
SVKIT_NB(cgal_radius);
SVKIT_NB(grid_build)->ArgName("cell_mm")->Arg(300);
SVKIT_NB(grid_knn16)->ArgName("cell_mm")->Arg(150)->Arg(300)->Arg(1000);
SVKIT_NB(grid_radius)->ArgName("cell_mm")->Arg(150)->Arg(300);
