#pragma once
// Private disjoint-set forest shared by the stages that join elements into
// groups (src/*.cpp only; not installed).
#include <cstddef>
#include <numeric>
#include <utility>
#include <vector>

namespace svkit::detail {

/// Disjoint sets over 0 .. n-1 with path halving. The root of every set is its
/// lowest element, so roots (and ids numbered from them) do not depend on the
/// order of the unions. `Index` is the element type (std::uint32_t halves the
/// memory where n < 2^32).
template <class Index = std::size_t>
class UnionFind {
 public:
  explicit UnionFind(std::size_t n) : parent_(n) { std::iota(parent_.begin(), parent_.end(), Index{0}); }

  /// The root (lowest element) of x's set.
  Index find(Index x) {
    while (parent_[x] != x) {
      parent_[x] = parent_[parent_[x]];
      x = parent_[x];
    }
    return x;
  }

  /// Joins the sets of a and b.
  void unite(Index a, Index b) {
    a = find(a);
    b = find(b);
    if (a == b) return;
    if (a < b) std::swap(a, b);
    parent_[a] = b;
  }

 private:
  std::vector<Index> parent_;
};

}  // namespace svkit::detail
