find_package(CLI11 CONFIG REQUIRED)
find_package(nlohmann_json 3 CONFIG REQUIRED)
include(${PROJECT_SOURCE_DIR}/cmake/viewer.cmake)
# One file per subcommand; main.cpp dispatches, cli_common.cpp holds what they share.
add_executable(svkit_cli main.cpp cli_common.cpp
  cmd_info.cpp cmd_convert.cpp cmd_filter.cpp cmd_normals.cpp cmd_mesh.cpp cmd_stats.cpp cmd_render.cpp
  cmd_synth.cpp cmd_segment.cpp cmd_eval.cpp cmd_register.cpp cmd_localize.cpp cmd_view.cpp ${SVKIT_VIEWER_SOURCE})
set_target_properties(svkit_cli PROPERTIES OUTPUT_NAME svkit RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bin)
target_compile_options(svkit_cli PRIVATE ${SVKIT_WARNINGS})
target_compile_definitions(svkit_cli PRIVATE SVKIT_VERSION="${PROJECT_VERSION}")
target_include_directories(svkit_cli PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(svkit_cli PRIVATE svkit::svkit CLI11::CLI11 nlohmann_json::nlohmann_json)
install(TARGETS svkit_cli RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
