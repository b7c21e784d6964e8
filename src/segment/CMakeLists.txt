# segment/: S2: stacked objects to instances, and scoring against ground truth.
target_sources(svkit PRIVATE
  eval.cpp segment.cpp segment_merge.cpp segment_mls.cpp segment_supervoxels.cpp)
