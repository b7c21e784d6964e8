# core/: the bottom layer: clouds, meshes, parallel loops, neighbour search, voxels, normals, outliers, planes, mesh topology and metrics.
target_sources(svkit PRIVATE
  ${CMAKE_CURRENT_SOURCE_DIR}/mesh.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/metrics.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/neighbors.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/normals.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/normals_jet.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/outliers.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/parallel.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/parallel_internal.h
  ${CMAKE_CURRENT_SOURCE_DIR}/plane.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/point_cloud.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/random_internal.h
  ${CMAKE_CURRENT_SOURCE_DIR}/text_internal.h
  ${CMAKE_CURRENT_SOURCE_DIR}/topology.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/union_find.h
  ${CMAKE_CURRENT_SOURCE_DIR}/voxel_grid.cpp
)
