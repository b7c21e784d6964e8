# io/: files in and out: point clouds, meshes, labels; PNG pictures of meshes (render).
target_sources(svkit PRIVATE
  ${CMAKE_CURRENT_SOURCE_DIR}/io.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/io_bin.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/io_internal.h
  ${CMAKE_CURRENT_SOURCE_DIR}/io_mesh.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/io_pcd.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/io_ply.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/io_xyz.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/render.cpp
)
