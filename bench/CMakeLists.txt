# Benchmarks (Google Benchmark). Speed is measured here, never in tests.
# scripts/bench.sh configures, builds and runs the pipeline benchmarks with
# their PCL peers and prints the tables of doc/benchmarks.md.
find_package(benchmark CONFIG REQUIRED)

set(SVKIT_BENCH_DEFS SVKIT_DATA_DIR="${PROJECT_SOURCE_DIR}/data")

# svkit_bench(NAME SOURCE... [PROGRAM]): an executable of bench/ linked with
# svkit and, unless PROGRAM (a plain program printing tables), Google Benchmark.
function(svkit_bench name)
  cmake_parse_arguments(B "PROGRAM" "" "" ${ARGN})
  add_executable(${name} ${B_UNPARSED_ARGUMENTS})
  target_compile_options(${name} PRIVATE ${SVKIT_WARNINGS})
  target_compile_definitions(${name} PRIVATE ${SVKIT_BENCH_DEFS})
  target_link_libraries(${name} PRIVATE svkit::svkit)
  if(NOT B_PROGRAM)
    target_link_libraries(${name} PRIVATE benchmark::benchmark benchmark::benchmark_main)
  endif()
endfunction()

# svkit_pcl_bench(NAME SOURCE... [PROGRAM] LIBS pcl_x...): a benchmark with its PCL peer
# in the same binary, so that both run in one process, interleaved
# (--benchmark_enable_random_interleaving). Only with -DSVKIT_BENCH_PCL=ON.
# PCL is found library by library: Debian's PCLConfig.cmake fails on its MPI
# targets. PCL never becomes a dependency of the svkit library. OpenMP for
# PCL's *OMP estimators, which are header templates.
function(svkit_pcl_bench name)
  cmake_parse_arguments(B "PROGRAM" "" "LIBS" ${ARGN})
  find_path(SVKIT_PCL_INCLUDE_DIR pcl/point_cloud.h PATH_SUFFIXES pcl-1.13 REQUIRED)
  find_package(OpenMP REQUIRED)
  set(libs)
  foreach(lib ${B_LIBS} pcl_common flann_cpp lz4)
    find_library(SVKIT_PCLLIB_${lib} NAMES ${lib} REQUIRED)
    list(APPEND libs ${SVKIT_PCLLIB_${lib}})
  endforeach()
  if(B_PROGRAM)
    svkit_bench(${name} ${B_UNPARSED_ARGUMENTS} PROGRAM)
  else()
    svkit_bench(${name} ${B_UNPARSED_ARGUMENTS})
  endif()
  target_include_directories(${name} SYSTEM PRIVATE ${SVKIT_PCL_INCLUDE_DIR})
  target_link_libraries(${name} PRIVATE ${libs} OpenMP::OpenMP_CXX)
endfunction()

# svkit's stages alone, and against PCL's voxel grid, normals and outlier filters.
svkit_bench(bench_stages bench_stages.cpp)
if(SVKIT_BENCH_PCL)
  svkit_pcl_bench(bench_pcl_peer pcl_peer_stages.cpp bench_stages.cpp
                  LIBS pcl_filters pcl_features pcl_search pcl_kdtree pcl_octree)
endif()

# Neighbour-search candidates (the measurement behind NeighborIndex's choice):
# nanoflann as NeighborIndex wraps it, bare nanoflann, CGAL's kd-tree and a
# voxel hash grid. CGAL is used here directly; the library keeps it private.
svkit_bench(bench_neighbors bench_neighbors.cpp)
target_compile_definitions(bench_neighbors PRIVATE CGAL_DISABLE_ROUNDING_MATH_CHECK=ON)
target_link_libraries(bench_neighbors PRIVATE CGAL::CGAL)

# `svkit mesh` whole pipeline (S1): bench_mesh alone, and with
# -DSVKIT_BENCH_PCL=ON bench_pcl_mesh = the same benchmarks plus PCL's VCCS
# and voxel grid + normals + GP3 (pcl_peer_mesh.cpp) in one binary.
svkit_bench(bench_mesh bench_mesh.cpp)
# The ground / obstacle table of doc/mesh.md against the plane rule on
# synthetic frames: a plain program, not a timing benchmark.
svkit_bench(ground_synth ground_synth.cpp PROGRAM)
if(SVKIT_BENCH_PCL)
  svkit_pcl_bench(bench_pcl_mesh pcl_peer_mesh.cpp bench_mesh.cpp
                  LIBS pcl_segmentation pcl_surface pcl_features pcl_filters pcl_search pcl_kdtree pcl_octree)
endif()

# Benchmarks of later stages, one file each (pcap decoding, segmentation,
# registration, peak memory); each may add its own optional PCL peer under SVKIT_BENCH_PCL.
foreach(part pcap segment register memory mesh_frames)
  include(${CMAKE_CURRENT_SOURCE_DIR}/${part}.cmake OPTIONAL)
endforeach()
