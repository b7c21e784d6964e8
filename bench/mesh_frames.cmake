# Per-frame mesh quality and time on the nuScenes sequence and the shipped
# frames (the tables of doc/mesh.md): mesh_frames alone (svkit only), and with
# -DSVKIT_BENCH_PCL=ON mesh_frames_pcl with PCL's GP3 and VCCS in the same run.
svkit_bench(mesh_frames mesh_frames.cpp PROGRAM)
if(SVKIT_BENCH_PCL)
  svkit_pcl_bench(mesh_frames_pcl mesh_frames.cpp PROGRAM
                  LIBS pcl_segmentation pcl_surface pcl_features pcl_filters pcl_search pcl_kdtree pcl_octree)
  target_compile_definitions(mesh_frames_pcl PRIVATE SVKIT_WITH_PCL_PEER=1)
endif()
