# server: the lab server and the CLI, one static library per folder, each linking only the
# libraries it may use. A library shows the targets that link it its own folder and nothing else
# (its include root in the build tree holds one link, <root>/<folder> -> server/<folder>), so an
# include against the layers ("http/" including "api/") fails to compile.
#
#   json      the JSON edge: experiment field tables, parse/to_json, study and suite documents
#   presets   the tuned gain presets (committed `pealab tune` output, embedded)
#   plugins   controller plugins (dlopen) and their SHA-256
#   http      transport only (Boost.Beast): listener, sessions, router, work pools, budgets
#   realtime  the real-time loop (clock_nanosleep, mlockall, SCHED_FIFO)
#   hil       the wire protocol of the UDP link and the emulator behind `pealab plantd`
#   stages    the admin's stages: registry, safety layer, backend descriptors and the backends (UDP link, Comedi)
#   storage   what a stored run keeps of its trace (record sets) and the re-simulation that gives back the rest
#   runs      the run queue and workers, the simulation and stage runners, the run writer
#   suite     the paper suite and tuning campaigns run in parallel
#   studies   studies and tuning jobs on the server, shards
#   api       the REST routes, the security gate, the run stream, the API document
#   cli       the subcommands; main.cpp wires them
find_package(nlohmann_json 3.11 REQUIRED)
find_package(CLI11 REQUIRED)
find_package(Boost 1.74 REQUIRED)
find_package(spdlog REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(MATIO REQUIRED IMPORTED_TARGET matio)        # MATLAB export of traces
find_package(OpenSSL 3 REQUIRED COMPONENTS Crypto)            # SHA-256 of plugins, constant-time token compare

add_compile_definitions(PEALAB_VERSION="${PROJECT_VERSION}")

# pealab_server_library(NAME FOLDER SOURCES ... [PUBLIC libs...] [PRIVATE libs...])
function(pealab_server_library name folder)
  cmake_parse_arguments(L "" "" "SOURCES;PUBLIC;PRIVATE" ${ARGN})
  set(root ${CMAKE_CURRENT_BINARY_DIR}/include/${name})
  file(MAKE_DIRECTORY ${root})
  file(CREATE_LINK ${CMAKE_CURRENT_SOURCE_DIR}/${folder} ${root}/${folder} SYMBOLIC)
  add_library(${name} STATIC ${L_SOURCES})
  target_include_directories(${name} PUBLIC $<BUILD_INTERFACE:${root}>)
  target_link_libraries(${name} PUBLIC ${L_PUBLIC} PRIVATE ${L_PRIVATE})
endfunction()

pealab_server_library(pealab_json json
  SOURCES json/experiment_json.cpp json/experiment_schema.cpp json/trace_csv.cpp json/diagnostics_json.cpp
          json/json_body.cpp json/study_json.cpp json/suite_json.cpp json/fields.cpp json/preset_json.cpp
          json/loop_json.cpp json/number_text.cpp
  PUBLIC pealab_core nlohmann_json::nlohmann_json
  PRIVATE pealab_db)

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
pealab_server_library(pealab_presets presets
  SOURCES presets/presets.cpp presets/builtin_lookup.cpp ${CMAKE_CURRENT_BINARY_DIR}/tuned_presets.cpp
  PUBLIC pealab_core pealab_json nlohmann_json::nlohmann_json)

pealab_server_library(pealab_plugins plugins
  SOURCES plugins/sha256.cpp plugins/plugin_loader.cpp
  PUBLIC pealab_core
  PRIVATE ${CMAKE_DL_LIBS} OpenSSL::Crypto)

pealab_server_library(pealab_http http
  SOURCES http/message.cpp http/router.cpp http/listener.cpp http/http_session.cpp http/websocket_session.cpp
          http/server.cpp http/work_pool.cpp http/ws_budget.cpp http/buffer_pool.cpp
  PUBLIC Boost::headers spdlog::spdlog nlohmann_json::nlohmann_json Threads::Threads)
# One Asio/Beast configuration for every translation unit that sees them.
target_compile_definitions(pealab_http PUBLIC BOOST_ASIO_NO_DEPRECATED BOOST_BEAST_USE_STD_STRING_VIEW)

pealab_server_library(pealab_realtime realtime
  SOURCES realtime/realtime_loop.cpp realtime/latency_histogram.cpp
  PUBLIC Threads::Threads)

pealab_server_library(pealab_hil hil
  SOURCES hil/udp_socket.cpp hil/plant_emulator.cpp
  PUBLIC pealab_core pealab_realtime)  # realtime: the one monotonic clock

# The admin's stages file, the backend descriptors and the safety layer over a StageIo; the
# backends themselves (stages/backends/<name>/, each with its own option) are added to this library.
pealab_server_library(pealab_stages stages
  SOURCES stages/stage_fields.cpp stages/stage_backend.cpp stages/stage_registry.cpp stages/hardware_stage.cpp
  PUBLIC pealab_hil pealab_core nlohmann_json::nlohmann_json Threads::Threads
  PRIVATE pealab_json pealab_realtime)  # realtime: its monotonic clock only
set(PEALAB_STAGE_LIBRARY pealab_stages)
include(stages/backends/backends.cmake)

# A stored run's record set: the plan of every channel and the regenerator of those left out.
pealab_server_library(pealab_storage storage
  SOURCES storage/trace_storage.cpp
  PUBLIC pealab_db pealab_core
  PRIVATE pealab_json)

# The run queue and its simulation runner, the stage runner (one session per stage run), the
# writer every stored change goes through, and the facade the API sees.
pealab_server_library(pealab_runs runs
  SOURCES runs/live_run.cpp runs/run_writer.cpp runs/sim_runner.cpp runs/run_queue.cpp runs/stage_runner.cpp
          runs/stage_session.cpp runs/run_manager.cpp
  PUBLIC pealab_stages pealab_db pealab_core nlohmann_json::nlohmann_json
  PRIVATE pealab_json pealab_realtime pealab_storage)

pealab_server_library(pealab_suite suite
  SOURCES suite/suite_runner.cpp
  PUBLIC pealab_core Threads::Threads)

pealab_server_library(pealab_studies studies
  SOURCES studies/study_runner.cpp studies/shards.cpp studies/study_db.cpp studies/study_manager.cpp
          studies/tune_manager.cpp
  PUBLIC pealab_runs pealab_json pealab_db
  PRIVATE pealab_suite pealab_plugins pealab_presets)  # SHA-256 of shard results; built-in presets

pealab_server_library(pealab_api api
  SOURCES api/api.cpp api/errors.cpp api/route_table.cpp api/routes.cpp api/run_views.cpp api/query.cpp
          api/system_routes.cpp api/catalog_routes.cpp api/runs_routes.cpp api/trace_routes.cpp api/frf_route.cpp
          api/stages_routes.cpp api/suites_routes.cpp api/gain_presets_routes.cpp api/studies_routes.cpp
          api/tune_routes.cpp api/submission.cpp api/param_result.cpp api/static_files.cpp api/docs_routes.cpp
          api/trace_table.cpp api/frequency_answers.cpp api/run_meta.cpp api/admin_routes.cpp
          api/streams/run_stream.cpp api/openapi.cpp
  PUBLIC pealab_http pealab_runs pealab_json pealab_db
  PRIVATE pealab_studies pealab_presets PkgConfig::MATIO OpenSSL::Crypto)

pealab_server_library(pealab_cli cli
  SOURCES cli/run_command.cpp cli/serve_command.cpp cli/web_root.cpp cli/suite_command.cpp cli/tune_command.cpp
          cli/bench_command.cpp cli/study_command.cpp cli/plantd_command.cpp cli/bench_realtime_command.cpp
          cli/admin_reload.cpp
  PUBLIC CLI11::CLI11
  PRIVATE pealab_api pealab_http pealab_studies pealab_suite pealab_runs pealab_stages pealab_hil pealab_realtime
          pealab_plugins pealab_presets pealab_json pealab_db pealab_core)
# The source tree's dashboard: the last fallback of `pealab serve` without --web-root.
set_source_files_properties(cli/web_root.cpp PROPERTIES COMPILE_DEFINITIONS PEALAB_SOURCE_WEB_DIR="${PROJECT_SOURCE_DIR}/web")

# Every server library, for the tests (each test may reach into any layer it checks).
add_library(pealab_server INTERFACE)
target_link_libraries(pealab_server INTERFACE pealab_cli pealab_api pealab_http pealab_studies pealab_suite pealab_runs
                      pealab_stages pealab_storage pealab_hil pealab_realtime pealab_plugins pealab_presets pealab_json
                      pealab_db pealab_core)
target_compile_definitions(pealab_server INTERFACE PEALAB_VERSION="${PROJECT_VERSION}")

add_executable(pealab main.cpp)
target_link_libraries(pealab PRIVATE pealab_cli)
set_target_properties(pealab PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR})
