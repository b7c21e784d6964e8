# synth/: generators of scenes with exact ground truth (LiDAR frames, bins of parts).
target_sources(svkit PRIVATE
  ${CMAKE_CURRENT_SOURCE_DIR}/synth.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/synth_bin.cpp
)
