# Velodyne capture decoding and `svkit mesh CAPTURE` end to end:
# bench_pcap. It runs the svkit program it was built with for the end-to-end
# figure, so it depends on svkit_cli. No PCL peer (PCL's HDLGrabber only
# replays captures in real time).
svkit_bench(bench_pcap bench_pcap.cpp)
target_compile_definitions(bench_pcap PRIVATE SVKIT_CLI="$<TARGET_FILE:svkit_cli>")
add_dependencies(bench_pcap svkit_cli)
