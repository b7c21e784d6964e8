# Velodyne capture decoding and `svkit mesh CAPTURE` end to end (issue 6):
# bench_pcap. It runs the svkit program it was built with for the end-to-end
# figure, so it depends on svkit_cli. No PCL peer (PCL's HDLGrabber only
# replays captures in real time).
add_executable(bench_pcap ${CMAKE_CURRENT_SOURCE_DIR}/bench_pcap.cpp)
target_compile_options(bench_pcap PRIVATE ${SVKIT_WARNINGS})
target_compile_definitions(bench_pcap PRIVATE ${SVKIT_BENCH_DEFS} SVKIT_CLI="$<TARGET_FILE:svkit_cli>")
target_link_libraries(bench_pcap PRIVATE svkit::svkit benchmark::benchmark benchmark::benchmark_main)
add_dependencies(bench_pcap svkit_cli)
