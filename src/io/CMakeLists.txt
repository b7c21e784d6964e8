# io/: files in and out: point clouds, meshes, labels; PNG pictures of meshes (render).
target_sources(svkit PRIVATE
  io.cpp io_bin.cpp io_internal.h io_mesh.cpp io_pcd.cpp io_ply.cpp io_xyz.cpp render.cpp)
