# server: the JSON edge, the CLI subcommands, and (later) HTTP/WebSocket. One library plus main.
find_package(nlohmann_json 3.11 REQUIRED)
find_package(CLI11 REQUIRED)

# Tuned presets (`pealab tune` output, committed) are embedded into the binary at configure time:
# presets/tuned/<type>.json (nominal stage) and presets/tuned/<stage>/<type>.json. Each document
# names its own type and stage ("tuning": {"stage"}); the path is only where it is kept.
file(GLOB_RECURSE PEALAB_TUNED_PRESETS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/presets/tuned/*.json)
list(SORT PEALAB_TUNED_PRESETS)
set(PEALAB_TUNED_ENTRIES "")
foreach(preset ${PEALAB_TUNED_PRESETS})
  file(RELATIVE_PATH preset_path ${CMAKE_CURRENT_SOURCE_DIR}/presets ${preset})
  file(READ ${preset} preset_text)
  string(APPEND PEALAB_TUNED_ENTRIES "    {\"${preset_path}\", R\"pealab_json(${preset_text})pealab_json\"},\n")
endforeach()
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${PEALAB_TUNED_PRESETS})
configure_file(presets/tuned_presets.cpp.in ${CMAKE_CURRENT_BINARY_DIR}/tuned_presets.cpp @ONLY)

add_library(pealab_server STATIC
  json/experiment_json.cpp
  json/experiment_schema.cpp
  json/trace_csv.cpp
  json/diagnostics_json.cpp
  json/loop_json.cpp
  cli/run_command.cpp
  cli/serve_command.cpp
  cli/web_root.cpp
  cli/suite_command.cpp
  cli/tune_command.cpp
  cli/bench_command.cpp
  cli/study_command.cpp
  json/study_json.cpp
  json/preset_json.cpp
  studies/study_runner.cpp
  studies/shards.cpp
  studies/study_db.cpp
  json/suite_json.cpp
  suite/suite_runner.cpp
  presets/presets.cpp
  presets/builtin_lookup.cpp
  plugins/sha256.cpp
  plugins/plugin_loader.cpp
  ${CMAKE_CURRENT_BINARY_DIR}/tuned_presets.cpp
)
target_include_directories(pealab_server PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
include(lab_server.cmake)
target_link_libraries(pealab_server PUBLIC pealab_core pealab_db nlohmann_json::nlohmann_json CLI11::CLI11 Threads::Threads ${CMAKE_DL_LIBS})
target_compile_definitions(pealab_server PUBLIC PEALAB_VERSION="${PROJECT_VERSION}")
# The source tree's dashboard: the last fallback of `pealab serve` without --web-root.
set_source_files_properties(cli/web_root.cpp PROPERTIES COMPILE_DEFINITIONS PEALAB_SOURCE_WEB_DIR="${PROJECT_SOURCE_DIR}/web")

add_executable(pealab main.cpp)
target_link_libraries(pealab PRIVATE pealab_server)
set_target_properties(pealab PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR})
