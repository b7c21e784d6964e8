# segment/: S2: stacked objects to instances, and scoring against ground truth.
target_sources(svkit PRIVATE
  ${CMAKE_CURRENT_SOURCE_DIR}/eval.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/segment.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/segment_merge.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/segment_mls.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/segment_supervoxels.cpp
)
