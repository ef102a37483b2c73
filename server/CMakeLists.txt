# server: the JSON edge, the CLI subcommands, and (later) HTTP/WebSocket. One library plus main.
find_package(nlohmann_json 3.11 REQUIRED)
find_package(CLI11 REQUIRED)

add_library(pealab_server STATIC
  json/experiment_json.cpp
  json/trace_csv.cpp
  cli/run_command.cpp
  cli/serve_command.cpp
)
target_include_directories(pealab_server PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
include(lab_server.cmake)
target_link_libraries(pealab_server PUBLIC pealab_core pealab_db nlohmann_json::nlohmann_json CLI11::CLI11 Threads::Threads)
target_compile_definitions(pealab_server PUBLIC PEALAB_VERSION="${PROJECT_VERSION}")

add_executable(pealab main.cpp)
target_link_libraries(pealab PRIVATE pealab_server)
set_target_properties(pealab PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR})
