# lidar/: S1: sparse LiDAR frames to variable-scale supervoxels and their dual surface mesh.
target_sources(svkit PRIVATE
  ground.cpp lidar_mesh.cpp sharp.cpp supervoxels.cpp surface.cpp)
