# Google Benchmark: ns per control step (a benchmark, not a test: not registered with ctest).
# Run: build/tests/bench/control_bench  (or `pealab bench` for the one-line-per-controller form)
find_package(benchmark REQUIRED)
add_executable(control_bench control_bench.cpp)
target_link_libraries(control_bench PRIVATE pealab_core benchmark::benchmark)

# Trace storage: raw vs compressed blobs of the paper suite, size and store/read medians.
# Run: build/tests/bench/trace_store_bench
add_executable(trace_store_bench trace_store_bench.cpp)
target_link_libraries(trace_store_bench PRIVATE pealab_core pealab_db)
