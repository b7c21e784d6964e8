#pragma once
// The HDL-32E frame as a PCL cloud, for the PCL peer benchmarks (loaded once
// with svkit's reader, outside any timed loop).
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>

#include "svkit/io.h"

namespace svkit::bench {

inline pcl::PointCloud<pcl::PointXYZ>::Ptr pcl_frame() {
  static const pcl::PointCloud<pcl::PointXYZ>::Ptr cloud = [] {
    const svkit::PointCloud c = svkit::read_point_cloud(SVKIT_DATA_DIR "/lidar/251370668.pcd");
    auto out = pcl::make_shared<pcl::PointCloud<pcl::PointXYZ>>();
    out->reserve(c.size());
    for (const auto& p : c.positions)  // float32 in the file: the conversion is exact
      out->push_back(pcl::PointXYZ(static_cast<float>(p.x()), static_cast<float>(p.y()), static_cast<float>(p.z())));
    return out;
  }();
  return cloud;
}

}  // namespace svkit::bench
