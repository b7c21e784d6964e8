# Registration benchmarks: bench_register alone, and with
# -DSVKIT_BENCH_PCL=ON bench_pcl_register = the same benchmarks plus PCL's
# FPFHEstimationOMP + SampleConsensusInitialAlignment + IterativeClosestPoint
# (pcl_peer_register.cpp) in one binary.
svkit_bench(bench_register bench_register.cpp)
# The synthetic-pile localisation figures of doc/registration.md (own
# segmentation and ground-truth labels): a plain program, not a timing benchmark.
svkit_bench(localize_piles localize_piles.cpp PROGRAM)
# LiDAR sequence pairs (nuScenes keyframes, read from a folder given on the
# command line): per-pair errors and medians, tuned and held-out halves.
svkit_bench(register_pairs register_pairs.cpp PROGRAM)
if(SVKIT_BENCH_PCL)
  svkit_pcl_bench(bench_pcl_register pcl_peer_register.cpp bench_register.cpp
                  LIBS pcl_registration pcl_features pcl_filters pcl_sample_consensus pcl_search pcl_kdtree
                       pcl_octree)
endif()
