# The Python package svkit: pybind11 bindings (src/) of the library for
# Debian's /usr/bin/python3, laid out in the build tree as
# ${PROJECT_BINARY_DIR}/python/svkit/ (__init__.py, dask.py, _svkit*.so), so
# PYTHONPATH=build/python /usr/bin/python3 -c "import svkit" works; installed
# into that interpreter's site-packages (SVKIT_PYTHON_INSTALL_DIR).
if(NOT Python3_EXECUTABLE)
  set(Python3_EXECUTABLE /usr/bin/python3)
endif()
find_package(Python3 3.9 REQUIRED COMPONENTS Interpreter Development.Module)
find_package(pybind11 2.6 CONFIG REQUIRED)  # Debian: pybind11-dev

set(SVKIT_PYTHON_DIR ${PROJECT_BINARY_DIR}/python/svkit)

# Field tables of the parameter structs, from the public headers.
set(SVKIT_PARAM_HEADERS lidar_mesh supervoxels sharp surface ground segment eval registration voxel_grid normals
    outliers plane synth synth_bin velodyne)
list(TRANSFORM SVKIT_PARAM_HEADERS PREPEND ${PROJECT_SOURCE_DIR}/include/svkit/)
list(TRANSFORM SVKIT_PARAM_HEADERS APPEND .h)
set(SVKIT_PARAM_ENUMS Projection,MergeMethod,SegmentMethod,RobustLoss,IcpMethod,RobustKernel,SegmentNormals,NormalMethod,VelodyneModel,BinPart)
set(SVKIT_PARAM_FIELDS ${CMAKE_CURRENT_BINARY_DIR}/generated/param_fields.inc)
add_custom_command(OUTPUT ${SVKIT_PARAM_FIELDS}
  COMMAND ${CMAKE_COMMAND} -E make_directory ${CMAKE_CURRENT_BINARY_DIR}/generated
  COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/gen_param_fields.py ${SVKIT_PARAM_FIELDS}
          ${SVKIT_PARAM_ENUMS} ${SVKIT_PARAM_HEADERS}
  DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/gen_param_fields.py ${SVKIT_PARAM_HEADERS}
  COMMENT "svkit python: parameter field tables")

pybind11_add_module(svkit_python MODULE src/module.cpp ${SVKIT_PARAM_FIELDS})
target_include_directories(svkit_python PRIVATE ${CMAKE_CURRENT_BINARY_DIR}/generated src)
target_link_libraries(svkit_python PRIVATE svkit::svkit)
target_compile_options(svkit_python PRIVATE ${SVKIT_WARNINGS})
set_target_properties(svkit_python PROPERTIES
  OUTPUT_NAME _svkit
  LIBRARY_OUTPUT_DIRECTORY ${SVKIT_PYTHON_DIR}
  BUILD_RPATH $<TARGET_FILE_DIR:svkit>)

# The pure-Python files, copied next to the extension on every build.
set(SVKIT_PYTHON_FILES ${CMAKE_CURRENT_SOURCE_DIR}/svkit/__init__.py ${CMAKE_CURRENT_SOURCE_DIR}/svkit/dask.py)
add_custom_target(svkit_python_files ALL
  COMMAND ${CMAKE_COMMAND} -E copy_if_different ${SVKIT_PYTHON_FILES} ${SVKIT_PYTHON_DIR}/
  DEPENDS svkit_python
  SOURCES ${SVKIT_PYTHON_FILES})

# site-packages of the interpreter, relative to the install prefix when it
# lies inside it (Debian: /usr/local/lib/python3.X/dist-packages for the
# default prefix /usr/local).
execute_process(COMMAND ${Python3_EXECUTABLE} -c "import sysconfig; print(sysconfig.get_path('platlib'))"
  OUTPUT_VARIABLE SVKIT_PYTHON_PLATLIB OUTPUT_STRIP_TRAILING_WHITESPACE)
cmake_path(IS_PREFIX CMAKE_INSTALL_PREFIX "${SVKIT_PYTHON_PLATLIB}" NORMALIZE SVKIT_PLATLIB_IN_PREFIX)
if(SVKIT_PLATLIB_IN_PREFIX)
  cmake_path(RELATIVE_PATH SVKIT_PYTHON_PLATLIB BASE_DIRECTORY ${CMAKE_INSTALL_PREFIX} OUTPUT_VARIABLE SVKIT_PLATLIB_REL)
else()
  set(SVKIT_PLATLIB_REL lib/python3/dist-packages)
endif()
set(SVKIT_PYTHON_INSTALL_DIR ${SVKIT_PLATLIB_REL} CACHE STRING
  "Where cmake --install puts the svkit Python package (relative: under CMAKE_INSTALL_PREFIX)")
# Installed, the extension finds libsvkit relative to itself (any --prefix).
if(IS_ABSOLUTE "${SVKIT_PYTHON_INSTALL_DIR}")
  set(SVKIT_PYTHON_RPATH ${CMAKE_INSTALL_FULL_LIBDIR})
else()
  file(RELATIVE_PATH SVKIT_PYTHON_TO_LIB /p/${SVKIT_PYTHON_INSTALL_DIR}/svkit /p/${CMAKE_INSTALL_LIBDIR})
  set(SVKIT_PYTHON_RPATH "$ORIGIN/${SVKIT_PYTHON_TO_LIB}")
endif()
set_target_properties(svkit_python PROPERTIES INSTALL_RPATH "${SVKIT_PYTHON_RPATH}")
install(TARGETS svkit_python LIBRARY DESTINATION ${SVKIT_PYTHON_INSTALL_DIR}/svkit)
install(FILES svkit/__init__.py svkit/dask.py DESTINATION ${SVKIT_PYTHON_INSTALL_DIR}/svkit)

# The interpreter the tests (tests/CMakeLists.txt) run the package with.
set(SVKIT_PYTHON_INTERPRETER ${Python3_EXECUTABLE} CACHE INTERNAL "Interpreter of the svkit Python package")
