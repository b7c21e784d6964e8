# The library, one folder per module (doc/architecture.md gives the
# allowed directions between them: core at the bottom). Each folder lists
# its files in its own CMakeLists.txt. CGAL, TBB, LZF and libjpeg stay in here.
# Shared, so an installed svkit carries its private dependencies (CGAL,
# TBB, LZF, libjpeg) itself and consumers only see Eigen.
find_package(nlohmann_json 3 CONFIG REQUIRED)  # header-only, private (JSON outputs of the library)
add_library(svkit SHARED)
add_library(svkit::svkit ALIAS svkit)
foreach(module core io capture lidar segment registration synth)
  add_subdirectory(${module})
endforeach()
target_compile_features(svkit PUBLIC cxx_std_20)
target_compile_options(svkit PRIVATE ${SVKIT_WARNINGS})
target_include_directories(svkit PUBLIC
  $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
# Private headers are included by module: "core/parallel_internal.h".
target_include_directories(svkit PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(svkit
  PUBLIC Eigen3::Eigen
  PRIVATE $<BUILD_INTERFACE:CGAL::CGAL>
          $<BUILD_INTERFACE:liblzf::liblzf>
          $<BUILD_INTERFACE:JPEG::JPEG>
          $<BUILD_INTERFACE:nlohmann_json::nlohmann_json> Threads::Threads)
if(SVKIT_STD_THREADS)
  target_compile_definitions(svkit PRIVATE SVKIT_STD_THREADS=1)
else()
  target_link_libraries(svkit PRIVATE $<BUILD_INTERFACE:TBB::tbb>)
endif()
# CGAL: exact predicates with GMP/MPFR; no CGAL header in include/svkit.
# OpenMesh is not linked: its 9.0 readers/writers keep float32 positions (see
# doc/formats.md); the tests use it as an independent topology check.
target_compile_definitions(svkit PRIVATE CGAL_DISABLE_ROUNDING_MATH_CHECK=ON)
set_target_properties(svkit PROPERTIES POSITION_INDEPENDENT_CODE ON EXPORT_NAME svkit)
install(TARGETS svkit EXPORT svkitTargets
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
  LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
  RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
