# Peak resident memory per stage of the mesh and segment pipelines on ten
# million points (doc/robustness.md "Memory"). A plain program, not
# Google Benchmark: `bench_memory mesh|segment [--input FILE] [--write FILE]`.
svkit_bench(bench_memory bench_memory.cpp PROGRAM)
target_link_libraries(bench_memory PRIVATE Threads::Threads)
