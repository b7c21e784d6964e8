# Registration benchmarks (issue 5): bench_register alone, and with
# -DSVKIT_BENCH_PCL=ON bench_pcl_register = the same benchmarks plus PCL's
# FPFHEstimationOMP + SampleConsensusInitialAlignment + IterativeClosestPoint
# (pcl_peer_register.cpp) in one binary. PCL is linked library by library
# (Debian's PCLConfig.cmake fails on its MPI targets).
add_executable(bench_register bench_register.cpp)
target_compile_options(bench_register PRIVATE ${SVKIT_WARNINGS})
target_compile_definitions(bench_register PRIVATE ${SVKIT_BENCH_DEFS})
target_link_libraries(bench_register PRIVATE svkit::svkit benchmark::benchmark benchmark::benchmark_main)
# The synthetic-pile localisation figures of doc/registration.md (own
# segmentation and ground-truth labels): a plain program, not a timing benchmark.
add_executable(localize_piles localize_piles.cpp)
target_compile_options(localize_piles PRIVATE ${SVKIT_WARNINGS})
target_link_libraries(localize_piles PRIVATE svkit::svkit)
if(SVKIT_BENCH_PCL)
  find_path(SVKIT_PCL_REG_INCLUDE_DIR pcl/point_cloud.h PATH_SUFFIXES pcl-1.13 REQUIRED)
  set(SVKIT_PCL_REG_LIBS)
  foreach(lib pcl_registration pcl_features pcl_filters pcl_sample_consensus pcl_search pcl_kdtree pcl_octree
              pcl_common flann_cpp lz4)
    find_library(SVKIT_REGLIB_${lib} NAMES ${lib} REQUIRED)
    list(APPEND SVKIT_PCL_REG_LIBS ${SVKIT_REGLIB_${lib}})
  endforeach()
  find_package(OpenMP REQUIRED)  # the OMP feature estimators are header templates
  add_executable(bench_pcl_register pcl_peer_register.cpp bench_register.cpp)
  target_compile_options(bench_pcl_register PRIVATE ${SVKIT_WARNINGS})
  target_compile_definitions(bench_pcl_register PRIVATE ${SVKIT_BENCH_DEFS})
  target_include_directories(bench_pcl_register SYSTEM PRIVATE ${SVKIT_PCL_REG_INCLUDE_DIR})
  target_link_libraries(bench_pcl_register PRIVATE svkit::svkit ${SVKIT_PCL_REG_LIBS} OpenMP::OpenMP_CXX
                        benchmark::benchmark benchmark::benchmark_main)
endif()
