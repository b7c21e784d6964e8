#pragma once
// Private helpers for the Params structs' to_json() (src/*.cpp only; not
// installed): svkit's small value types as JSON values. Objects keep their
// keys in insertion order, so each to_json() lists the fields in declaration
// order.
#include <array>
#include <cmath>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>

#include <Eigen/Core>
#include <nlohmann/json.hpp>

#include "svkit/point_cloud.h"

namespace svkit::detail {

using Json = nlohmann::ordered_json;

/// [x, y, z].
inline Json json_value(const Eigen::Vector3d& v) { return Json::array({v.x(), v.y(), v.z()}); }

/// null when absent, else [x, y, z].
inline Json json_value(const std::optional<Eigen::Vector3d>& v) { return v ? json_value(*v) : Json(nullptr); }

/// Rows: [[m00, m01, m02, m03], ...].
inline Json json_value(const Eigen::Matrix4d& m) {
  Json rows = Json::array();
  for (int r = 0; r < 4; ++r) rows.push_back(Json::array({m(r, 0), m(r, 1), m(r, 2), m(r, 3)}));
  return rows;
}

/// [r, g, b].
inline Json json_value(const Rgb& c) { return Json::array({c.r, c.g, c.b}); }

/// A double that may be infinite (a "no limit" default): JSON has no inf or
/// NaN (nlohmann writes them as null), so these are the strings "inf", "-inf",
/// "nan"; finite values stay numbers.
inline Json json_extended(double v) {
  if (std::isfinite(v)) return v;
  if (std::isnan(v)) return "nan";
  return v > 0 ? "inf" : "-inf";
}

/// Another struct's to_json() text as a nested object.
inline Json json_object(const std::string& text) { return Json::parse(text); }

/// The text every to_json() returns.
inline std::string json_text(const Json& j) { return j.dump(); }

}  // namespace svkit::detail
