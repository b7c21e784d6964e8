# `svkit segment` whole pipeline (S2) on the mOSD scenes of data/tabletop:
# bench_segment alone, and with -DSVKIT_BENCH_PCL=ON bench_pcl_segment = the
# same benchmarks plus PCL's RANSAC plane (SACSegmentation) +
# SupervoxelClustering + LCCPSegmentation (pcl_peer_segment.cpp) in one binary,
# both scored with score_segmentation (counters precision / recognition).
svkit_bench(bench_segment bench_segment.cpp)
# The accuracy tables of doc/segment.md (S2 Table 3's rows on synthetic piles
# and mOSD): a plain program, not a timing benchmark.
svkit_bench(segment_piles segment_piles.cpp PROGRAM)
# A folder of mOSD scenes (../shared/data/mosd_learn), even and odd halves, with
# the mOSD sizes and the automatic ones; segment_mosd_pcl adds PCL's LCCP.
svkit_bench(segment_mosd segment_mosd.cpp PROGRAM)
if(SVKIT_BENCH_PCL)
  svkit_pcl_bench(bench_pcl_segment pcl_peer_segment.cpp bench_segment.cpp
                  LIBS pcl_segmentation pcl_features pcl_filters pcl_search pcl_kdtree pcl_octree
                       pcl_sample_consensus)
  svkit_pcl_bench(segment_mosd_pcl segment_mosd.cpp PROGRAM
                  LIBS pcl_segmentation pcl_features pcl_filters pcl_search pcl_kdtree pcl_octree
                       pcl_sample_consensus)
  target_compile_definitions(segment_mosd_pcl PRIVATE SVKIT_SEGMENT_MOSD_PCL)
endif()
