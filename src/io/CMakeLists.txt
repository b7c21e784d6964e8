# io/: files in and out: point clouds, meshes, labels; pictures (render: rasteriser and PNG,
# render_color: colours by attribute and legends, image_file: PNG / JPEG by extension).
target_sources(svkit PRIVATE
  io.cpp io_bin.cpp io_internal.h io_mesh.cpp io_pcd.cpp io_ply.cpp io_xyz.cpp
  render.cpp render_color.cpp image_file.cpp)
