# libFuzzer targets for svkit's readers: configure with clang++ and
# -DSVKIT_FUZZ=ON (scripts/fuzz.sh does both and runs them).
#
# The readers are compiled again here, with the fuzzer's coverage
# instrumentation plus AddressSanitizer and UBSan, into a static library of
# just the I/O code: the rest of svkit (CGAL, TBB stages) is not needed to
# read a file, and its sanitizer build is scripts/test_sanitize.sh.
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "SVKIT_FUZZ needs clang++ (libFuzzer): configure with -DCMAKE_CXX_COMPILER=clang++")
endif()

set(SVKIT_FUZZ_FLAGS -fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=undefined
                     -fno-omit-frame-pointer -g)
set(src ${PROJECT_SOURCE_DIR}/src)
add_library(svkit_fuzz_io STATIC
  ${src}/io/io.cpp ${src}/io/io_bin.cpp ${src}/io/io_mesh.cpp ${src}/io/io_pcd.cpp ${src}/io/io_ply.cpp
  ${src}/io/io_xyz.cpp
  ${src}/core/point_cloud.cpp ${src}/core/mesh.cpp
  ${src}/synth/synth.cpp  # read_synth_labels
  ${src}/capture/pcap.cpp ${src}/capture/velodyne.cpp ${src}/capture/velodyne_calib.cpp)
target_include_directories(svkit_fuzz_io PUBLIC ${PROJECT_SOURCE_DIR}/include ${src})
target_compile_features(svkit_fuzz_io PUBLIC cxx_std_20)
target_compile_options(svkit_fuzz_io PRIVATE ${SVKIT_WARNINGS} ${SVKIT_FUZZ_FLAGS})
target_link_libraries(svkit_fuzz_io PUBLIC Eigen3::Eigen PRIVATE TBB::tbb liblzf::liblzf)

set(SVKIT_FUZZ_TARGETS ply pcd xyz bin off obj labels synth_labels pcap calib)
foreach(t ${SVKIT_FUZZ_TARGETS})
  add_executable(fuzz_${t} fuzz_${t}.cpp)
  target_compile_options(fuzz_${t} PRIVATE ${SVKIT_WARNINGS} ${SVKIT_FUZZ_FLAGS})
  target_link_options(fuzz_${t} PRIVATE -fsanitize=fuzzer,address,undefined)
  target_link_libraries(fuzz_${t} PRIVATE svkit_fuzz_io)
  set_target_properties(fuzz_${t} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/fuzz)
endforeach()
list(TRANSFORM SVKIT_FUZZ_TARGETS PREPEND fuzz_ OUTPUT_VARIABLE SVKIT_FUZZ_EXECUTABLES)
add_custom_target(svkit_fuzz_all DEPENDS ${SVKIT_FUZZ_EXECUTABLES})
