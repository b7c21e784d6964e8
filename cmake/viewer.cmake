# svkit view: the page's script (three.js + OrbitControls + viewer/viewer.js)
# is bundled by viewer/embed.mjs with node and esbuild from viewer/node_modules
# (npm ci in viewer/, which scripts/setup.sh runs) and compiled into the
# program, which then needs neither node nor a network.
#
# SVKIT_VIEWER: AUTO (default) builds the viewer when node and
# viewer/node_modules are there and otherwise builds `svkit view` as a command
# that says it is off; ON makes their absence a configure error (setup.sh, CI);
# OFF never builds it.
#
# Sets SVKIT_VIEWER_SOURCE (the .cpp defining viewer_assets()) and
# SVKIT_VIEWER_ENABLED.
set(SVKIT_VIEWER AUTO CACHE STRING "Build the svkit view page (AUTO, ON, OFF); needs node and npm ci in viewer/")
set_property(CACHE SVKIT_VIEWER PROPERTY STRINGS AUTO ON OFF)

set(_viewer_dir ${PROJECT_SOURCE_DIR}/viewer)
set(_viewer_why "")
if(SVKIT_VIEWER STREQUAL "OFF")
  set(_viewer_why "SVKIT_VIEWER=OFF")
else()
  find_program(SVKIT_NODE NAMES node nodejs)
  if(NOT SVKIT_NODE)
    set(_viewer_why "no node program found (Debian package nodejs)")
  elseif(NOT EXISTS ${_viewer_dir}/node_modules/three/package.json OR NOT EXISTS ${_viewer_dir}/node_modules/esbuild/package.json)
    set(_viewer_why "three.js / esbuild are not installed in viewer/node_modules (run: npm ci --prefix viewer, as scripts/setup.sh does)")
  endif()
endif()

if(_viewer_why STREQUAL "")
  set(SVKIT_VIEWER_ENABLED ON CACHE INTERNAL "svkit view has the page built in")
  file(READ ${_viewer_dir}/node_modules/three/package.json _three_json)
  string(JSON _three_version GET "${_three_json}" version)
  set(SVKIT_VIEWER_SOURCE ${PROJECT_BINARY_DIR}/viewer/view_assets.cpp)
  add_custom_command(
    OUTPUT ${SVKIT_VIEWER_SOURCE}
    COMMAND ${CMAKE_COMMAND} -E make_directory ${PROJECT_BINARY_DIR}/viewer
    COMMAND ${SVKIT_NODE} ${_viewer_dir}/embed.mjs ${SVKIT_VIEWER_SOURCE}
    DEPENDS ${_viewer_dir}/embed.mjs ${_viewer_dir}/viewer.js ${_viewer_dir}/template.html
            ${_viewer_dir}/package-lock.json ${_viewer_dir}/node_modules/three/package.json
    COMMENT "Bundling three.js and viewer/viewer.js into the svkit view page"
    VERBATIM)
  message(STATUS "svkit view: ON (three.js ${_three_version} from viewer/node_modules, bundled with ${SVKIT_NODE})")
else()
  if(SVKIT_VIEWER STREQUAL "ON")
    message(FATAL_ERROR "SVKIT_VIEWER=ON but ${_viewer_why}")
  endif()
  set(SVKIT_VIEWER_ENABLED OFF CACHE INTERNAL "svkit view has the page built in")
  set(SVKIT_VIEWER_SOURCE ${PROJECT_SOURCE_DIR}/apps/svkit/view_assets_off.cpp)
  message(WARNING "svkit view: OFF - ${_viewer_why}; the command will only say that the viewer is not built")
endif()
