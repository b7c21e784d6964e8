# synth/: generators of scenes with exact ground truth (LiDAR frames, bins of parts).
target_sources(svkit PRIVATE
  synth.cpp synth_bin.cpp)
