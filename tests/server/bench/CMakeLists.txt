# A load client for the lab server (a benchmark, not a test): see run_bench.sh.
find_package(Boost 1.74 REQUIRED)
find_package(nlohmann_json 3.11 REQUIRED)
add_executable(pealab_server_bench server_bench.cpp)
target_link_libraries(pealab_server_bench PRIVATE Boost::headers nlohmann_json::nlohmann_json Threads::Threads)
target_compile_definitions(pealab_server_bench PRIVATE BOOST_ASIO_NO_DEPRECATED)
