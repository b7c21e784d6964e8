#pragma once
// numpy <-> svkit arrays: views of result memory (the result object is the
// array's base, so it lives while a view does), arrays owning a moved
// vector, and the point arguments (PointCloud or (N, 3) array).
#include <array>
#include <cmath>
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>

#include <Eigen/Core>

#include "svkit/error.h"
#include "svkit/mesh.h"
#include "svkit/point_cloud.h"

namespace svkit::python {

namespace py = pybind11;

static_assert(sizeof(Eigen::Vector3d) == 3 * sizeof(double), "Vector3d arrays are (N, 3) float64");
static_assert(sizeof(Eigen::Vector3f) == 3 * sizeof(float), "Vector3f arrays are (N, 3) float32");
static_assert(sizeof(Rgb) == 3, "Rgb arrays are (N, 3) uint8");

/// Element type and columns of a vector's items as a numpy array.
template <class T>
struct Layout {
  using Scalar = T;
  static constexpr py::ssize_t cols = 0;  // 1-D
};
template <> struct Layout<Eigen::Vector3d> { using Scalar = double; static constexpr py::ssize_t cols = 3; };
template <> struct Layout<Eigen::Vector3f> { using Scalar = float; static constexpr py::ssize_t cols = 3; };
template <> struct Layout<Eigen::Vector3i> { using Scalar = std::int32_t; static constexpr py::ssize_t cols = 3; };
template <> struct Layout<Rgb> { using Scalar = std::uint8_t; static constexpr py::ssize_t cols = 3; };
template <> struct Layout<std::array<std::uint32_t, 3>> { using Scalar = std::uint32_t; static constexpr py::ssize_t cols = 3; };

/// A view of `v` (no copy); `base` keeps the memory alive.
template <class T>
py::array view(const std::vector<T>& v, py::handle base) {
  using L = Layout<T>;
  using S = typename L::Scalar;
  const auto n = static_cast<py::ssize_t>(v.size());
  const auto* data = reinterpret_cast<const S*>(v.data());
  if (v.empty()) {  // numpy needs a pointer; an empty array owns nothing to share
    if constexpr (L::cols == 0) return py::array_t<S>(std::vector<py::ssize_t>{0});
    else return py::array_t<S>(std::vector<py::ssize_t>{0, L::cols});
  }
  if constexpr (L::cols == 0) {
    return py::array_t<S>({n}, {static_cast<py::ssize_t>(sizeof(S))}, data, base);
  } else {
    return py::array_t<S>({n, L::cols}, {static_cast<py::ssize_t>(sizeof(T)), static_cast<py::ssize_t>(sizeof(S))},
                          data, base);
  }
}

/// A 4 x 4 view of a column-major Eigen matrix.
inline py::array view(const Eigen::Matrix4d& m, py::handle base) {
  return py::array_t<double>({4, 4}, {8, 32}, m.data(), base);
}
inline py::array view(const Eigen::Vector4d& v, py::handle base) { return py::array_t<double>({4}, {8}, v.data(), base); }
inline py::array view(const Eigen::Vector3d& v, py::handle base) { return py::array_t<double>({3}, {8}, v.data(), base); }

/// An array owning `v` (moved, no copy).
template <class T>
py::array owned(std::vector<T>&& v) {
  auto* heap = new std::vector<T>(std::move(v));
  py::capsule base(heap, [](void* p) { delete static_cast<std::vector<T>*>(p); });
  return view(*heap, base);
}

/// "(N, 3) float32 or float64 array" errors name the argument and what it got.
[[noreturn]] inline void bad_array(const std::string& what, const std::string& expected, py::handle value) {
  std::string got;
  if (py::isinstance<py::array>(value)) {
    auto a = py::reinterpret_borrow<py::array>(value);
    got = "shape " + py::str(py::tuple(py::cast(std::vector<py::ssize_t>(a.shape(), a.shape() + a.ndim())))).cast<std::string>() +
          ", dtype " + py::str(a.dtype()).cast<std::string>();
  } else {
    got = py::str(py::type::of(value)).cast<std::string>();
  }
  throw InvalidArgument(what + ": expected " + expected + ", got " + got);
}

/// `value` as a numpy array (lists are converted), without copying an array.
inline py::array as_array(py::handle value, const std::string& what, const std::string& expected) {
  if (py::isinstance<py::array>(value)) return py::reinterpret_borrow<py::array>(value);
  py::object a;
  try {
    a = py::module_::import("numpy").attr("asarray")(value);
  } catch (const py::error_already_set&) {
    bad_array(what, expected, value);
  }
  return py::reinterpret_borrow<py::array>(a);
}

/// (N, 3) float32 / float64 array check; returns N.
inline py::ssize_t check_points_array(const py::array& a, const std::string& what, py::handle original) {
  const char kind = a.dtype().kind();
  if (a.ndim() != 2 || a.shape(1) != 3 || kind != 'f' || (a.itemsize() != 4 && a.itemsize() != 8))
    bad_array(what, "an (N, 3) float32 or float64 array", original);
  return a.shape(0);
}

/// Points of an (N, 3) array, read without a copy when it is C-contiguous
/// float64 (else copied). Non-finite rows are an error naming the row.
struct PointsArg {
  std::span<const Eigen::Vector3d> span;
  std::vector<Eigen::Vector3d> copy;
  bool copied = false;
  py::object keep;  // the array the span points into
};

inline void check_finite(std::span<const Eigen::Vector3d> pts, const std::string& what) {
  for (std::size_t i = 0; i < pts.size(); ++i)
    if (!pts[i].allFinite())
      throw InvalidArgument(what + ": row " + std::to_string(i) +
                            " is not finite (NaN or Inf); drop such rows first, e.g. a[numpy.isfinite(a).all(axis=1)]");
}

}  // namespace svkit::python
