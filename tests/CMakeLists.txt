find_package(GTest REQUIRED)
include(GoogleTest)

# Shared test helpers (temp folders, synthetic clouds).
add_library(svkit_test_support STATIC test_support.cpp)
target_link_libraries(svkit_test_support PUBLIC svkit::svkit GTest::gtest)
target_compile_definitions(svkit_test_support PUBLIC
  SVKIT_DATA_DIR="${PROJECT_SOURCE_DIR}/data"
  SVKIT_CLI="$<TARGET_FILE:svkit_cli>"
  SVKIT_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

# One executable per tests/<stage>_test.cpp, listed by the module it tests.
set(SVKIT_TESTS
  # core
  neighbors_test voxel_grid_test normals_test outliers_test plane_test topology_test metrics_test
  openmesh_crosscheck_test params_test determinism_test
  parallel_test
  # io
  io_test io_bad_input_test render_test fuzz_regression_test
  # capture
  pcap_test velodyne_test pcap_cli_test
  # lidar
  supervoxels_test sharp_test surface_test ground_test lidar_mesh_test mesh_cli_test mesh_manifest_cli_test
  # segment
  segment_test eval_test segment_cli_test eval_cli_test
  # registration
  fpfh_test icp_test registration_test register_cli_test
  # synth
  synth_test synth_bin_test
  # the command line as a whole
  cli_test)
foreach(name ${SVKIT_TESTS})
  add_executable(${name} ${name}.cpp)
  target_compile_options(${name} PRIVATE ${SVKIT_WARNINGS})
  target_link_libraries(${name} PRIVATE svkit_test_support GTest::gtest_main)
  add_dependencies(${name} svkit_cli)
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600)
endforeach()
# OpenMesh's halfedge mesh is the independent check of svkit's topology figures.
target_link_libraries(openmesh_crosscheck_test PRIVATE OpenMeshCore)
target_link_libraries(render_test PRIVATE JPEG::JPEG)  # an independent decoder of svkit's JPEG files

# The modules include each other only in the directions doc/architecture.md allows.
add_test(NAME module_dependencies
  COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/module_dependencies.py ${PROJECT_SOURCE_DIR})

# Files svkit writes, read back by a reader that is not ours (Debian's meshio).
# Every example of README.md runs as written and writes only into out/.
add_test(NAME readme_examples
  COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/readme_examples.py $<TARGET_FILE:svkit_cli>
          ${PROJECT_SOURCE_DIR}/README.md ${PROJECT_SOURCE_DIR}/data)
add_test(NAME meshio_reads_svkit_files
  COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/meshio_roundtrip.py $<TARGET_FILE:svkit_cli> ${PROJECT_SOURCE_DIR}/data)

# Installed package consumed by a separate project.
add_test(NAME installed_package_consumer
  COMMAND ${CMAKE_COMMAND} -DSVKIT_SOURCE=${PROJECT_SOURCE_DIR} -DSVKIT_BUILD=${PROJECT_BINARY_DIR}
          -DWORK=${PROJECT_BINARY_DIR}/consumer_test -P ${CMAKE_CURRENT_SOURCE_DIR}/consumer/run_consumer.cmake)
set_tests_properties(installed_package_consumer PROPERTIES TIMEOUT 900)

# PCD files svkit writes, read back by PCL's own reader (Debian's pcl-tools,
# installed by scripts/setup.sh; a test dependency only, never linked).
find_program(SVKIT_PCL_PCD2PLY pcl_pcd2ply REQUIRED)
find_program(SVKIT_PCL_CONVERT_PCD pcl_convert_pcd_ascii_binary REQUIRED)
find_program(SVKIT_PCL_PLY2OBJ pcl_ply2obj REQUIRED)
find_program(SVKIT_PCL_NORMALS pcl_normal_estimation REQUIRED)
add_test(NAME pcl_reads_svkit_pcd
  COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/pcl_reads_svkit_pcd.py $<TARGET_FILE:svkit_cli>
          ${PROJECT_SOURCE_DIR}/data ${SVKIT_PCL_PCD2PLY} ${SVKIT_PCL_CONVERT_PCD} ${SVKIT_PCL_PLY2OBJ}
          ${SVKIT_PCL_NORMALS})

# svkit view in a real browser (Debian's chromium, headless, software WebGL):
# the page of a LiDAR mesh and of a segmented tabletop scene draws what it was
# given, and the same checks fail on a page whose script is broken.
# SVKIT_VIEWER=ON (setup.sh, CI) requires chromium; AUTO without it builds the
# viewer and says that its browser test is left out.
find_program(SVKIT_CHROMIUM NAMES chromium chromium-browser)
if(SVKIT_VIEWER_ENABLED AND NOT SVKIT_CHROMIUM)
  if(SVKIT_VIEWER STREQUAL "ON")
    message(FATAL_ERROR "SVKIT_VIEWER=ON but no chromium for the svkit view browser test (Debian package chromium)")
  endif()
  message(WARNING "svkit view: no chromium found, the browser test view_* is not registered")
endif()
if(SVKIT_VIEWER_ENABLED AND SVKIT_CHROMIUM)
  set(_view_cases lidar_mesh tabletop)
  if(NOT SVKIT_SANITIZE)  # the broken page runs no svkit code that the other two do not
    list(APPEND _view_cases broken)
  endif()
  foreach(_case IN LISTS _view_cases)
    add_test(NAME view_${_case}
      COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/view_test.py $<TARGET_FILE:svkit_cli>
              ${PROJECT_SOURCE_DIR}/data ${_case} ${SVKIT_CHROMIUM})
    set_tests_properties(view_${_case} PROPERTIES TIMEOUT 300)
  endforeach()
endif()
# The page's embedded scene read back without a browser, and the errors of svkit view.
add_executable(view_cli_test view_cli_test.cpp)
target_compile_options(view_cli_test PRIVATE ${SVKIT_WARNINGS})
target_compile_definitions(view_cli_test PRIVATE SVKIT_TEST_VIEWER=$<BOOL:${SVKIT_VIEWER_ENABLED}>)
target_link_libraries(view_cli_test PRIVATE svkit_test_support GTest::gtest_main)
add_dependencies(view_cli_test svkit_cli)
gtest_discover_tests(view_cli_test DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600)
# The Python package (python/, not in sanitizer builds): pytest, one test per
# file of tests/python/, on the package in the build tree.
if(SVKIT_PYTHON)
  foreach(name cli_parity arrays errors concurrency dask examples)
    add_test(NAME python_${name}
      COMMAND ${CMAKE_COMMAND} -E env PYTHONPATH=${PROJECT_BINARY_DIR}/python PYTHONDONTWRITEBYTECODE=1
              SVKIT_CLI=$<TARGET_FILE:svkit_cli> SVKIT_SOURCE_DIR=${PROJECT_SOURCE_DIR}
              ${SVKIT_PYTHON_INTERPRETER} -m pytest -q -p no:cacheprovider
              ${CMAKE_CURRENT_SOURCE_DIR}/python/test_${name}.py)
    set_tests_properties(python_${name} PROPERTIES TIMEOUT 300)
  endforeach()
endif()
