// KITTI velodyne .bin (float32 x y z intensity) and nuScenes .pcd.bin
// (float32 x y z intensity ring), little-endian, no header.
#include <cmath>
#include <cstring>
#include <ostream>
#include <string>
#include <vector>

#include "io/io_internal.h"

namespace svkit::detail {

PointCloud read_bin(const MappedFile& file, bool nuscenes, FileInfo* info) {
  const std::filesystem::path& path = file.path();
  const std::string_view s = file.bytes();
  const std::size_t stride = nuscenes ? 20 : 16;
  if (s.empty()) throw_format(path, "empty file");
  if (s.size() % stride != 0)
    throw_format(path, std::string(nuscenes ? "nuScenes" : "KITTI") + " .bin size " + std::to_string(s.size()) +
                           " bytes is not a multiple of " + std::to_string(stride) + " (" +
                           (nuscenes ? "5" : "4") + " float32 per point): truncated or not this format; the last " +
                           std::to_string(s.size() % stride) + " bytes do not form a point");
  const std::size_t n = s.size() / stride;
  PointColumns c;
  auto col = [&](std::size_t k) { return Column{s.data() + 4 * k, stride, Scalar::F32, false}; };
  c.x = col(0);
  c.y = col(1);
  c.z = col(2);
  c.intensity = col(3);
  if (nuscenes) c.ring = col(4);
  PointCloud cloud;
  fill_cloud(c, n, cloud);
  if (info) {
    info->format = nuscenes ? FileFormat::NuscenesBin : FileFormat::KittiBin;
    info->encoding = "binary";
    info->fields = nuscenes ? std::vector<std::string>{"x", "y", "z", "intensity", "ring"}
                            : std::vector<std::string>{"x", "y", "z", "intensity"};
    info->stored_points = n;
  }
  return cloud;
}

void write_bin(std::ostream& out, const PointCloud& cloud, bool nuscenes) {
  std::string buf;
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    const auto& p = cloud.positions[i];
    append_bytes(buf, static_cast<float>(p.x()));
    append_bytes(buf, static_cast<float>(p.y()));
    append_bytes(buf, static_cast<float>(p.z()));
    append_bytes(buf, cloud.has_intensity() ? cloud.intensity[i] : 0.0f);
    if (nuscenes) append_bytes(buf, cloud.has_ring() ? static_cast<float>(cloud.ring[i]) : 0.0f);
    flush_when_full(out, buf);
  }
  flush(out, buf);
}

}  // namespace svkit::detail
