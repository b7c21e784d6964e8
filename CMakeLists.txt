cmake_minimum_required(VERSION 3.20)
project(svkit VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
# Relative to the installed program, so an install with --prefix elsewhere runs too.
set(CMAKE_INSTALL_RPATH "$ORIGIN/../lib;$ORIGIN/../lib/x86_64-linux-gnu")
set(CMAKE_INSTALL_RPATH_USE_LINK_PATH ON)

option(SVKIT_BUILD_TESTS "Build the test suite" ON)
option(SVKIT_BUILD_BENCH "Build the benchmarks in bench/" ON)
option(SVKIT_BENCH_PCL "Build the optional PCL peer benchmarks (needs Debian's libpcl-dev)" OFF)
option(SVKIT_SANITIZE "Build with AddressSanitizer + UndefinedBehaviorSanitizer" OFF)
option(SVKIT_TSAN "Build with ThreadSanitizer" OFF)
# svkit's parallel loops (src/parallel_internal.h) run on TBB, or on plain
# std::thread workers: ThreadSanitizer needs the latter, because Debian's TBB
# is not instrumented and its scheduler shows up as false reports.
option(SVKIT_STD_THREADS "Run svkit's parallel loops on std::thread instead of TBB" OFF)
if(SVKIT_TSAN)
  set(SVKIT_STD_THREADS ON CACHE BOOL "Run svkit's parallel loops on std::thread instead of TBB" FORCE)
endif()
option(SVKIT_FUZZ "Build the libFuzzer targets in fuzz/ (needs CMAKE_CXX_COMPILER=clang++)" OFF)
option(SVKIT_PYTHON "Build the Python package svkit (pybind11, for /usr/bin/python3) in python/" ON)
# A sanitized extension cannot be loaded by the plain interpreter (the
# sanitizer runtime must come first in the process), so the sanitizer and
# fuzzing builds leave the Python package out.
if(SVKIT_PYTHON AND (SVKIT_SANITIZE OR SVKIT_TSAN OR SVKIT_FUZZ))
  message(STATUS "svkit: SVKIT_PYTHON is off in a sanitizer / fuzzing build")
  set(SVKIT_PYTHON OFF CACHE BOOL "Build the Python package svkit (pybind11, for /usr/bin/python3) in python/" FORCE)
endif()

include(GNUInstallDirs)
include(CMakePackageConfigHelpers)

# CGAL puts its own FindEigen3/FindOpenMesh on the module path: ask for the
# real package configs explicitly.
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(OpenMesh CONFIG REQUIRED)
find_package(CGAL 5.5 REQUIRED)
find_package(TBB REQUIRED)
find_package(Threads REQUIRED)
find_package(liblzf CONFIG REQUIRED)
find_package(JPEG REQUIRED)  # CMake's module; Debian libjpeg62-turbo-dev (svkit render -o x.jpg)

set(SVKIT_WARNINGS -Wall -Wextra)
if(SVKIT_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()
if(SVKIT_TSAN)
  add_compile_options(-fsanitize=thread -fno-omit-frame-pointer)
  add_link_options(-fsanitize=thread)
endif()

add_subdirectory(src)
add_subdirectory(apps/svkit)
if(SVKIT_PYTHON)
  add_subdirectory(python)
endif()

if(SVKIT_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(SVKIT_BUILD_BENCH)
  add_subdirectory(bench)
endif()
if(SVKIT_FUZZ AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/fuzz/CMakeLists.txt)
  add_subdirectory(fuzz)
endif()

# Installed CMake package: find_package(svkit) + svkit::svkit
install(DIRECTORY include/svkit DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(EXPORT svkitTargets NAMESPACE svkit:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/svkit)
configure_package_config_file(cmake/svkitConfig.cmake.in
  ${CMAKE_CURRENT_BINARY_DIR}/svkitConfig.cmake
  INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/svkit)
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/svkitConfigVersion.cmake
  COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/svkitConfig.cmake
              ${CMAKE_CURRENT_BINARY_DIR}/svkitConfigVersion.cmake
        DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/svkit)
