# Installs the svkit build tree into a fresh prefix, builds the consumer
# project in tests/consumer against it with find_package(svkit), runs it and
# checks what it prints. Script mode:
#   cmake -DSVKIT_SOURCE=<source> -DSVKIT_BUILD=<build> -DWORK=<scratch dir> -P run_consumer.cmake
foreach(var SVKIT_SOURCE SVKIT_BUILD WORK)
  if(NOT DEFINED ${var} OR "${${var}}" STREQUAL "")
    message(FATAL_ERROR "run_consumer.cmake: pass -D${var}=...")
  endif()
endforeach()

function(run_step name)
  execute_process(COMMAND ${ARGN} RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "consumer test: ${name} failed (${rc})\n${out}\n${err}")
  endif()
  set(step_output "${out}" PARENT_SCOPE)
endfunction()

file(REMOVE_RECURSE "${WORK}")
file(MAKE_DIRECTORY "${WORK}")
set(prefix "${WORK}/prefix")

# Build the consumer the way svkit itself was built: same compiler, and with
# the sanitizers when svkit has them (an ASan library needs an ASan program).
load_cache("${SVKIT_BUILD}" READ_WITH_PREFIX svkit_ CMAKE_CXX_COMPILER CMAKE_BUILD_TYPE SVKIT_SANITIZE SVKIT_TSAN)
set(consumer_args -DCMAKE_PREFIX_PATH=${prefix} -DCMAKE_CXX_COMPILER=${svkit_CMAKE_CXX_COMPILER})
if(svkit_CMAKE_BUILD_TYPE)
  list(APPEND consumer_args -DCMAKE_BUILD_TYPE=${svkit_CMAKE_BUILD_TYPE})
endif()
if(svkit_SVKIT_SANITIZE)
  list(APPEND consumer_args "-DCMAKE_CXX_FLAGS=-fsanitize=address,undefined -fno-omit-frame-pointer"
                            "-DCMAKE_EXE_LINKER_FLAGS=-fsanitize=address,undefined")
elseif(svkit_SVKIT_TSAN)
  list(APPEND consumer_args "-DCMAKE_CXX_FLAGS=-fsanitize=thread" "-DCMAKE_EXE_LINKER_FLAGS=-fsanitize=thread")
endif()

run_step("install" ${CMAKE_COMMAND} --install "${SVKIT_BUILD}" --prefix "${prefix}")
foreach(f include/svkit/voxel_grid.h)
  if(NOT EXISTS "${prefix}/${f}")
    message(FATAL_ERROR "consumer test: ${f} was not installed")
  endif()
endforeach()
file(GLOB_RECURSE config_files "${prefix}/*/svkitConfig.cmake")
if(NOT config_files)
  message(FATAL_ERROR "consumer test: no svkitConfig.cmake under ${prefix}")
endif()

# The installed program runs from the relocated prefix (RPATH $ORIGIN/../lib).
run_step("installed svkit info" "${prefix}/bin/svkit" info "${SVKIT_SOURCE}/data/registration/bun0.pcd" --json)
if(NOT step_output MATCHES "\"finite_points\": 397")
  message(FATAL_ERROR "consumer test: installed 'svkit info' printed:\n${step_output}")
endif()

run_step("configure" ${CMAKE_COMMAND} -S "${SVKIT_SOURCE}/tests/consumer" -B "${WORK}/build" ${consumer_args})
run_step("build" ${CMAKE_COMMAND} --build "${WORK}/build")

set(app "${WORK}/build/app")
run_step("run" "${app}" "${SVKIT_SOURCE}/data/lidar/251370668.pcd" 0.5)
message(STATUS "consumer printed:\n${step_output}")
if(NOT step_output MATCHES "synthetic 125\n")
  message(FATAL_ERROR "consumer test: expected 'synthetic 125', got:\n${step_output}")
endif()
if(NOT step_output MATCHES "file 69088 ([0-9]+)\n")
  message(FATAL_ERROR "consumer test: expected 'file 69088 <voxels>', got:\n${step_output}")
endif()
if(CMAKE_MATCH_1 LESS 100 OR NOT CMAKE_MATCH_1 LESS 69088)
  message(FATAL_ERROR "consumer test: implausible voxel count ${CMAKE_MATCH_1} for 69088 points at 0.5 m")
endif()
message(STATUS "consumer test passed: installed svkit found, linked and run")
