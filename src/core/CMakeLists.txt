# core/: the bottom layer: clouds, meshes, parallel loops, neighbour search, voxels, normals, outliers, planes, mesh topology and metrics.
target_sources(svkit PRIVATE
  json_internal.h mesh.cpp metrics.cpp neighbors.cpp normals.cpp normals_internal.h normals_jet.cpp outliers.cpp
  parallel.cpp parallel_internal.h plane.cpp point_cloud.cpp random_internal.h text_internal.h
  topology.cpp union_find.h voxel_grid.cpp)
