# Google Benchmark: ns per control step (a benchmark, not a test: not registered with ctest).
# Run: build/tests/bench/control_bench  (or `pealab bench` for the one-line-per-controller form)
find_package(benchmark REQUIRED)
add_executable(control_bench control_bench.cpp)
target_link_libraries(control_bench PRIVATE pealab_core benchmark::benchmark)

# Trace storage: the full paper suite stored raw, with record "all" and with record "io", size,
# store/read/window medians, bit-for-bit read-back. Run: build/tests/bench/trace_store_bench
add_executable(trace_store_bench trace_store_bench.cpp)
target_link_libraries(trace_store_bench PRIVATE pealab_server)

# The Numba reference loop (numba_step_loop.py) transliterated to C++, as built here (x86-64
# baseline, no contraction: the Numba loop's trace bit for bit) and with -march=native
# -ffast-math (what a compiler may do with the same loop when rounding is free). Run by
# step_loop_vs_numba.py --cpp build/tests/bench/cpp_step_loop.
add_executable(cpp_step_loop cpp_step_loop.cpp)
add_executable(cpp_step_loop_fastmath cpp_step_loop.cpp)
target_compile_options(cpp_step_loop_fastmath PRIVATE -march=native -ffast-math)
