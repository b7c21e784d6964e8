# lidar/: S1: sparse LiDAR frames to variable-scale supervoxels and their dual surface mesh.
target_sources(svkit PRIVATE
  ${CMAKE_CURRENT_SOURCE_DIR}/lidar_mesh.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/sharp.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/supervoxels.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/surface.cpp
)
