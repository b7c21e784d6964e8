# `svkit segment` whole pipeline (issue 4) on the mOSD scenes of data/tabletop:
# bench_segment alone, and with -DSVKIT_BENCH_PCL=ON bench_pcl_segment = the
# same benchmarks plus PCL's RANSAC plane (SACSegmentation) +
# SupervoxelClustering + LCCPSegmentation (pcl_peer_segment.cpp) in one binary,
# both scored with score_segmentation (counters precision / recognition).
add_executable(bench_segment bench_segment.cpp)
target_compile_options(bench_segment PRIVATE ${SVKIT_WARNINGS})
target_compile_definitions(bench_segment PRIVATE ${SVKIT_BENCH_DEFS})
target_link_libraries(bench_segment PRIVATE svkit::svkit benchmark::benchmark benchmark::benchmark_main)
# The accuracy tables of doc/segment.md (S2 Table 3's rows on synthetic piles
# and mOSD): a plain program, not a timing benchmark.
add_executable(segment_piles segment_piles.cpp)
target_compile_options(segment_piles PRIVATE ${SVKIT_WARNINGS})
target_compile_definitions(segment_piles PRIVATE ${SVKIT_BENCH_DEFS})
target_link_libraries(segment_piles PRIVATE svkit::svkit)
if(SVKIT_BENCH_PCL)
  find_path(SVKIT_PCL_SEG_INCLUDE_DIR pcl/point_cloud.h PATH_SUFFIXES pcl-1.13 REQUIRED)
  set(SVKIT_PCL_SEG_LIBS)
  foreach(lib pcl_segmentation pcl_features pcl_filters pcl_search pcl_kdtree pcl_octree pcl_sample_consensus
              pcl_common flann_cpp lz4)
    find_library(SVKIT_SEGLIB_${lib} NAMES ${lib} REQUIRED)
    list(APPEND SVKIT_PCL_SEG_LIBS ${SVKIT_SEGLIB_${lib}})
  endforeach()
  add_executable(bench_pcl_segment pcl_peer_segment.cpp bench_segment.cpp)
  target_compile_options(bench_pcl_segment PRIVATE ${SVKIT_WARNINGS})
  target_compile_definitions(bench_pcl_segment PRIVATE ${SVKIT_BENCH_DEFS})
  target_include_directories(bench_pcl_segment SYSTEM PRIVATE ${SVKIT_PCL_SEG_INCLUDE_DIR})
  target_link_libraries(bench_pcl_segment PRIVATE svkit::svkit ${SVKIT_PCL_SEG_LIBS}
                        benchmark::benchmark benchmark::benchmark_main)
endif()
