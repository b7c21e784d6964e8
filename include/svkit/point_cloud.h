#pragma once
/// \file point_cloud.h
/// The point cloud that flows between svkit stages: positions in double
/// precision (so coordinates far from the origin, e.g. UTM near 5e5 m, keep
/// sub-millimetre accuracy), optional per-point attributes, and the map back
/// to the order of the file the points came from.
#include <array>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <span>
#include <vector>

#include <Eigen/Core>

namespace svkit {

/// 8-bit RGB colour.
struct Rgb {
  std::uint8_t r = 0, g = 0, b = 0;
  friend bool operator==(const Rgb&, const Rgb&) = default;
};

/// Positions plus optional attributes. An attribute vector is either empty
/// (absent) or has exactly one entry per point.
///
/// Invalid points of a file (NaN/Inf coordinates) are not stored; instead
/// `file_index[i]` gives the position in the file of point i, and
/// `file_point_count` the number of points the file stores, so that later
/// stages can write one value per point of the file, in file order.
struct PointCloud {
  std::vector<Eigen::Vector3d> positions;
  std::vector<Eigen::Vector3f> normals;   ///< unit normals (optional)
  std::vector<float> intensity;           ///< sensor intensity / reflectance (optional)
  std::vector<std::uint16_t> ring;        ///< laser ring / channel (optional)
  std::vector<Rgb> colors;                ///< RGB colour (optional)
  std::vector<std::int32_t> labels;       ///< integer label (optional)

  /// Index in the file of each stored point; empty means the identity.
  std::vector<std::uint32_t> file_index;
  /// Points stored in the file, invalid ones included; 0 means size().
  std::size_t file_point_count = 0;
  /// Organised layout of the file (width x height == file points), 0 x 0 if
  /// the file is unorganised.
  std::uint32_t width = 0;
  std::uint32_t height = 0;
  /// Position of the sensor that captured the points, in the points' frame,
  /// when the file records one (the translation of a PCD file's VIEWPOINT;
  /// svkit's synthetic scans set it). The commands take it as the default of
  /// their viewpoint / sensor option (doc/formats.md).
  std::optional<Eigen::Vector3d> sensor_origin;

  [[nodiscard]] std::size_t size() const { return positions.size(); }
  [[nodiscard]] bool empty() const { return positions.empty(); }
  [[nodiscard]] bool has_normals() const { return !normals.empty(); }
  [[nodiscard]] bool has_intensity() const { return !intensity.empty(); }
  [[nodiscard]] bool has_ring() const { return !ring.empty(); }
  [[nodiscard]] bool has_colors() const { return !colors.empty(); }
  [[nodiscard]] bool has_labels() const { return !labels.empty(); }
  [[nodiscard]] bool is_organised() const { return width > 0 && height > 0; }

  /// Points stored in the file the cloud came from (invalid ones included).
  [[nodiscard]] std::size_t file_points() const { return file_point_count ? file_point_count : size(); }
  /// Position in the file of stored point i.
  [[nodiscard]] std::size_t index_in_file(std::size_t i) const { return file_index.empty() ? i : file_index[i]; }

  /// Throws svkit::InvalidArgument when an attribute's length differs from
  /// size(), a file index is out of range or not increasing, or a position or
  /// the sensor origin is not finite.
  void validate() const;
};

/// The points `indices` of `cloud`, with all attributes and the file mapping
/// kept (file_point_count and the organised size are kept as well).
[[nodiscard]] PointCloud select(const PointCloud& cloud, std::span<const std::uint32_t> indices);

/// Spreads one value per stored point to one value per point of the file, in
/// file order; points of the file that were not stored get `missing`.
template <class T>
[[nodiscard]] std::vector<T> to_file_order(const PointCloud& cloud, std::span<const T> values, T missing) {
  std::vector<T> out(cloud.file_points(), missing);
  for (std::size_t i = 0; i < values.size() && i < cloud.size(); ++i) out[cloud.index_in_file(i)] = values[i];
  return out;
}

/// Axis-aligned bounding box of a set of points.
struct BoundingBox {
  Eigen::Vector3d min = Eigen::Vector3d::Zero();
  Eigen::Vector3d max = Eigen::Vector3d::Zero();
  bool empty = true;
};
[[nodiscard]] BoundingBox bounding_box(std::span<const Eigen::Vector3d> points);

}  // namespace svkit
