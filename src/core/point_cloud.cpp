#include "svkit/point_cloud.h"

#include <limits>
#include <string>

#include "svkit/error.h"

namespace svkit {

namespace {
template <class V>
void check_length(const V& v, std::size_t n, const char* name) {
  if (!v.empty() && v.size() != n)
    throw InvalidArgument(std::string("point cloud: ") + name + " has " + std::to_string(v.size()) +
                          " entries for " + std::to_string(n) + " points");
}

template <class V>
V pick(const V& v, std::span<const std::uint32_t> indices) {
  V out;
  if (v.empty()) return out;
  out.reserve(indices.size());
  for (const std::uint32_t i : indices) out.push_back(v[i]);
  return out;
}
}  // namespace

void PointCloud::validate() const {
  const std::size_t n = size();
  check_length(normals, n, "normals");
  check_length(intensity, n, "intensity");
  check_length(ring, n, "ring");
  check_length(colors, n, "colors");
  check_length(labels, n, "labels");
  check_length(file_index, n, "file_index");
  if (file_point_count != 0 && file_point_count < n)
    throw InvalidArgument("point cloud: file_point_count " + std::to_string(file_point_count) + " < " +
                          std::to_string(n) + " points");
  const std::size_t in_file = file_points();
  for (std::size_t i = 0; i < file_index.size(); ++i) {
    if (file_index[i] >= in_file)
      throw InvalidArgument("point cloud: file_index[" + std::to_string(i) + "] = " + std::to_string(file_index[i]) +
                            " is out of range (file has " + std::to_string(in_file) + " points)");
    if (i > 0 && file_index[i] <= file_index[i - 1])
      throw InvalidArgument("point cloud: file_index is not increasing at " + std::to_string(i));
  }
  if ((width == 0) != (height == 0))
    throw InvalidArgument("point cloud: organised size " + std::to_string(width) + " x " + std::to_string(height) +
                          " has one zero side");
  if (is_organised() && static_cast<std::uint64_t>(width) * height != in_file)
    throw InvalidArgument("point cloud: organised size " + std::to_string(width) + " x " + std::to_string(height) +
                          " differs from the " + std::to_string(in_file) + " points of the file");
  for (std::size_t i = 0; i < n; ++i)
    if (!positions[i].allFinite())
      throw InvalidArgument("point cloud: position " + std::to_string(i) + " is not finite");
  if (sensor_origin && !sensor_origin->allFinite()) throw InvalidArgument("point cloud: the sensor origin is not finite");
}

PointCloud select(const PointCloud& cloud, std::span<const std::uint32_t> indices) {
  for (const std::uint32_t i : indices)
    if (i >= cloud.size())
      throw InvalidArgument("select: index " + std::to_string(i) + " out of range for " +
                            std::to_string(cloud.size()) + " points");
  PointCloud out;
  out.positions = pick(cloud.positions, indices);
  out.normals = pick(cloud.normals, indices);
  out.intensity = pick(cloud.intensity, indices);
  out.ring = pick(cloud.ring, indices);
  out.colors = pick(cloud.colors, indices);
  out.labels = pick(cloud.labels, indices);
  out.file_index.reserve(indices.size());
  for (const std::uint32_t i : indices) out.file_index.push_back(static_cast<std::uint32_t>(cloud.index_in_file(i)));
  out.file_point_count = cloud.file_points();
  out.width = cloud.width;
  out.height = cloud.height;
  out.sensor_origin = cloud.sensor_origin;
  return out;
}

BoundingBox bounding_box(std::span<const Eigen::Vector3d> points) {
  BoundingBox box;
  for (const auto& p : points) {
    if (!p.allFinite()) continue;
    if (box.empty) {
      box.min = box.max = p;
      box.empty = false;
    } else {
      box.min = box.min.cwiseMin(p);
      box.max = box.max.cwiseMax(p);
    }
  }
  return box;
}

}  // namespace svkit
