# Google Benchmark: ns per control step (a benchmark, not a test: not registered with ctest).
# Run: build/tests/bench/control_bench  (or `pealab bench` for the one-line-per-controller form)
find_package(benchmark REQUIRED)
add_executable(control_bench control_bench.cpp)
target_link_libraries(control_bench PRIVATE pealab_core benchmark::benchmark)
