# Benchmarks (Google Benchmark). Speed is measured here, never in tests.
# scripts/bench.sh configures, builds and runs them and prints the table of
# doc/benchmarks.md.
find_package(benchmark CONFIG REQUIRED)

set(SVKIT_BENCH_DEFS SVKIT_DATA_DIR="${PROJECT_SOURCE_DIR}/data")

# svkit's stages alone.
add_executable(bench_stages bench_stages.cpp)
target_compile_options(bench_stages PRIVATE ${SVKIT_WARNINGS})
target_compile_definitions(bench_stages PRIVATE ${SVKIT_BENCH_DEFS})
target_link_libraries(bench_stages PRIVATE svkit::svkit benchmark::benchmark benchmark::benchmark_main)

# Neighbour-search candidates (the measurement behind NeighborIndex's choice):
# nanoflann as NeighborIndex wraps it, bare nanoflann, CGAL's kd-tree and a
# voxel hash grid. CGAL is used here directly; the library keeps it private.
add_executable(bench_neighbors bench_neighbors.cpp)
target_compile_options(bench_neighbors PRIVATE ${SVKIT_WARNINGS})
target_compile_definitions(bench_neighbors PRIVATE ${SVKIT_BENCH_DEFS} CGAL_DISABLE_ROUNDING_MATH_CHECK=ON)
target_link_libraries(bench_neighbors PRIVATE svkit::svkit CGAL::CGAL benchmark::benchmark benchmark::benchmark_main)

# Optional peer comparison against PCL, in the same binary as svkit's stages so
# that both run in one process, interleaved (--benchmark_enable_random_interleaving).
# PCL is found library by library: Debian's PCLConfig.cmake fails on its MPI
# targets. PCL never becomes a dependency of the svkit library.
if(SVKIT_BENCH_PCL)
  find_path(SVKIT_PCL_INCLUDE_DIR pcl/point_cloud.h PATH_SUFFIXES pcl-1.13 REQUIRED)
  set(SVKIT_PCL_LIBS)
  foreach(lib pcl_common pcl_filters pcl_features pcl_search pcl_kdtree pcl_octree flann_cpp lz4)
    find_library(SVKIT_LIB_${lib} NAMES ${lib} REQUIRED)
    list(APPEND SVKIT_PCL_LIBS ${SVKIT_LIB_${lib}})
  endforeach()
  find_package(OpenMP REQUIRED)  # NormalEstimationOMP is a header template
  add_executable(bench_pcl_peer pcl_peer_stages.cpp bench_stages.cpp)
  target_compile_options(bench_pcl_peer PRIVATE ${SVKIT_WARNINGS})
  target_compile_definitions(bench_pcl_peer PRIVATE ${SVKIT_BENCH_DEFS})
  target_include_directories(bench_pcl_peer SYSTEM PRIVATE ${SVKIT_PCL_INCLUDE_DIR})
  target_link_libraries(bench_pcl_peer PRIVATE svkit::svkit ${SVKIT_PCL_LIBS} OpenMP::OpenMP_CXX
                        benchmark::benchmark benchmark::benchmark_main)
endif()

# `svkit mesh` whole pipeline (issue 3): bench_mesh alone, and with
# -DSVKIT_BENCH_PCL=ON bench_pcl_mesh = the same benchmarks plus PCL's VCCS
# and voxel grid + normals + GP3 (pcl_peer_mesh.cpp) in one binary.
add_executable(bench_mesh bench_mesh.cpp)
target_compile_options(bench_mesh PRIVATE ${SVKIT_WARNINGS})
target_compile_definitions(bench_mesh PRIVATE ${SVKIT_BENCH_DEFS})
target_link_libraries(bench_mesh PRIVATE svkit::svkit benchmark::benchmark benchmark::benchmark_main)
if(SVKIT_BENCH_PCL)
  find_path(SVKIT_PCL_MESH_INCLUDE_DIR pcl/point_cloud.h PATH_SUFFIXES pcl-1.13 REQUIRED)
  set(SVKIT_PCL_MESH_LIBS)
  foreach(lib pcl_segmentation pcl_surface pcl_features pcl_filters pcl_search pcl_kdtree pcl_octree pcl_common flann_cpp lz4)
    find_library(SVKIT_MESHLIB_${lib} NAMES ${lib} REQUIRED)
    list(APPEND SVKIT_PCL_MESH_LIBS ${SVKIT_MESHLIB_${lib}})
  endforeach()
  add_executable(bench_pcl_mesh pcl_peer_mesh.cpp bench_mesh.cpp)
  target_compile_options(bench_pcl_mesh PRIVATE ${SVKIT_WARNINGS})
  target_compile_definitions(bench_pcl_mesh PRIVATE ${SVKIT_BENCH_DEFS})
  target_include_directories(bench_pcl_mesh SYSTEM PRIVATE ${SVKIT_PCL_MESH_INCLUDE_DIR})
  target_link_libraries(bench_pcl_mesh PRIVATE svkit::svkit ${SVKIT_PCL_MESH_LIBS} OpenMP::OpenMP_CXX
                        benchmark::benchmark benchmark::benchmark_main)
endif()

# Benchmarks of later stages, one file each (pcap decoding, segmentation,
# registration, peak memory); each may add its own optional PCL peer under SVKIT_BENCH_PCL.
foreach(part pcap segment register memory)
  include(${CMAKE_CURRENT_SOURCE_DIR}/${part}.cmake OPTIONAL)
endforeach()
