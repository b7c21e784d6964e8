# Peak resident memory per stage of the mesh and segment pipelines on ten
# million points (issue 7; doc/robustness.md "Memory"). A plain program, not
# Google Benchmark: `bench_memory mesh|segment [--input FILE] [--write FILE]`.
add_executable(bench_memory bench_memory.cpp)
target_compile_options(bench_memory PRIVATE ${SVKIT_WARNINGS})
target_compile_definitions(bench_memory PRIVATE ${SVKIT_BENCH_DEFS})
target_link_libraries(bench_memory PRIVATE svkit::svkit Threads::Threads)
