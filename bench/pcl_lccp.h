// PCL 1.13's RANSAC plane + SupervoxelClustering + LCCPSegmentation with the
// parameters of PCL's LCCP example (voxel 0.0075 m, seed 0.03 m): the peer of
// `svkit segment` in bench_pcl_segment and segment_mosd (optional PCL builds).
// Header-only so that each benchmark binary compiles it with PCL's headers;
// svkit never links PCL.
#pragma once

#include <cstdint>
#include <map>
#include <vector>

#include <pcl/ModelCoefficients.h>
#include <pcl/PointIndices.h>
#include <pcl/filters/extract_indices.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>
#include <pcl/sample_consensus/method_types.h>
#include <pcl/sample_consensus/model_types.h>
#include <pcl/segmentation/lccp_segmentation.h>
#include <pcl/segmentation/sac_segmentation.h>
#include <pcl/segmentation/supervoxel_clustering.h>

#include "svkit/point_cloud.h"

namespace svkit_bench {

// The finite points of `cloud` as PCL points (float32 in the mOSD files: exact).
inline pcl::PointCloud<pcl::PointXYZ>::Ptr to_pcl_xyz(const svkit::PointCloud& cloud) {
  auto out = pcl::make_shared<pcl::PointCloud<pcl::PointXYZ>>();
  out->reserve(cloud.size());
  for (const auto& p : cloud.positions)
    out->push_back(pcl::PointXYZ(static_cast<float>(p.x()), static_cast<float>(p.y()), static_cast<float>(p.z())));
  return out;
}

// PCL's pipeline; labels per point of `cloud` (0 = plane / none).
inline std::vector<std::int32_t> pcl_segment_cloud(const pcl::PointCloud<pcl::PointXYZ>::Ptr& cloud, std::size_t& segments) {
  const float voxel = 0.0075f, seed = 0.03f;
  pcl::SACSegmentation<pcl::PointXYZ> sac;
  sac.setOptimizeCoefficients(true);
  sac.setModelType(pcl::SACMODEL_PLANE);
  sac.setMethodType(pcl::SAC_RANSAC);
  sac.setDistanceThreshold(voxel);
  sac.setMaxIterations(1000);
  sac.setInputCloud(cloud);
  pcl::PointIndices::Ptr plane = pcl::make_shared<pcl::PointIndices>();
  pcl::ModelCoefficients coefficients;
  sac.segment(*plane, coefficients);

  // Remaining points, and their index in `cloud`.
  std::vector<char> is_plane(cloud->size(), 0);
  for (const int i : plane->indices) is_plane[static_cast<std::size_t>(i)] = 1;
  auto rest = pcl::make_shared<pcl::PointCloud<pcl::PointXYZ>>();
  pcl::ExtractIndices<pcl::PointXYZ> extract;
  extract.setInputCloud(cloud);
  extract.setIndices(plane);
  extract.setNegative(true);
  extract.filter(*rest);
  std::vector<std::uint32_t> rest_index;
  rest_index.reserve(rest->size());
  for (std::size_t i = 0; i < cloud->size(); ++i)
    if (!is_plane[i]) rest_index.push_back(static_cast<std::uint32_t>(i));

  pcl::SupervoxelClustering<pcl::PointXYZ> vccs(voxel, seed);
  vccs.setUseSingleCameraTransform(false);
  vccs.setInputCloud(rest);
  vccs.setColorImportance(0.0f);
  vccs.setSpatialImportance(1.0f);
  vccs.setNormalImportance(4.0f);
  std::map<std::uint32_t, pcl::Supervoxel<pcl::PointXYZ>::Ptr> clusters;
  vccs.extract(clusters);
  std::multimap<std::uint32_t, std::uint32_t> adjacency;
  vccs.getSupervoxelAdjacency(adjacency);

  pcl::LCCPSegmentation<pcl::PointXYZ> lccp;
  lccp.setConcavityToleranceThreshold(10.0f);
  lccp.setSanityCheck(true);
  lccp.setSmoothnessCheck(true, voxel, seed, 0.1f);
  lccp.setKFactor(0);
  lccp.setMinSegmentSize(0);
  lccp.setInputSupervoxels(clusters, adjacency);
  lccp.segment();
  pcl::PointCloud<pcl::PointXYZL>::Ptr labelled = vccs.getLabeledCloud();
  lccp.relabelCloud(*labelled);

  std::vector<std::int32_t> labels(cloud->size(), 0);
  std::map<std::uint32_t, int> seen;
  for (std::size_t i = 0; i < labelled->size() && i < rest_index.size(); ++i) {
    const std::uint32_t l = labelled->points[i].label;
    labels[rest_index[i]] = static_cast<std::int32_t>(l);
    if (l) seen[l] = 1;
  }
  segments = seen.size();
  return labels;
}

}  // namespace svkit_bench
