# The lab server part of pealab_server (included from server/CMakeLists.txt): HTTP/WebSocket
# (Boost.Beast), the REST API, the run manager, request logs (spdlog), MATLAB export (matio).
find_package(Boost 1.74 REQUIRED)
find_package(spdlog REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(MATIO REQUIRED IMPORTED_TARGET matio)

set(PEALAB_OPENAPI_CPP ${CMAKE_CURRENT_BINARY_DIR}/generated/openapi_document.cpp)
add_custom_command(
  OUTPUT ${PEALAB_OPENAPI_CPP}
  COMMAND ${CMAKE_COMMAND} -DIN=${CMAKE_CURRENT_SOURCE_DIR}/api/openapi.json -DOUT=${PEALAB_OPENAPI_CPP}
          -DFUNC=pealab::api::openapi_document -DHEADER=api/openapi.hpp -P ${CMAKE_CURRENT_SOURCE_DIR}/api/embed_text.cmake
  DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/api/openapi.json ${CMAKE_CURRENT_SOURCE_DIR}/api/embed_text.cmake
  COMMENT "Embedding server/api/openapi.json"
  VERBATIM)

target_sources(pealab_server PRIVATE
  json/json_body.cpp
  http/message.cpp
  http/router.cpp
  http/listener.cpp
  http/http_session.cpp
  http/websocket_session.cpp
  http/server.cpp
  http/work_pool.cpp
  http/ws_budget.cpp
  api/api.cpp
  api/runs_routes.cpp
  api/suites_routes.cpp
  api/limits.cpp
  api/studies_routes.cpp
  api/frf_route.cpp
  api/frequency_answers.cpp
  studies/study_manager.cpp
  studies/tune_manager.cpp
  api/tune_routes.cpp
  api/static_files.cpp
  api/docs_routes.cpp
  api/trace_table.cpp
  realtime/latency_histogram.cpp
  realtime/realtime_loop.cpp
  hil/udp_socket.cpp
  hil/plant_emulator.cpp
  cli/plantd_command.cpp
  cli/bench_realtime_command.cpp
  api/param_result.cpp
  api/submission.cpp
  api/workflow_routes.cpp
  ${PEALAB_OPENAPI_CPP}
)
target_link_libraries(pealab_server PUBLIC Boost::headers spdlog::spdlog PkgConfig::MATIO)
# One Asio/Beast configuration for every translation unit.
target_compile_definitions(pealab_server PUBLIC BOOST_ASIO_NO_DEPRECATED BOOST_BEAST_USE_STD_STRING_VIEW)

# Runs: the run queue and its simulation runner, the stage runner (one session per stage run),
# the writer every stored change goes through, and the facade the API sees.
target_sources(pealab_server PRIVATE
  runs/live_run.cpp
  runs/run_writer.cpp
  runs/sim_runner.cpp
  runs/run_queue.cpp
  runs/stage_runner.cpp
  runs/stage_session.cpp
  runs/run_manager.cpp
)

# Real stages: the admin's stages file, the backend descriptors, the safety layer over a StageIo;
# the backends themselves, each with its own option (stages/backends/*/backend.cmake).
target_sources(pealab_server PRIVATE
  stages/stage_fields.cpp
  stages/stage_backend.cpp
  stages/stage_registry.cpp
  stages/hardware_stage.cpp
)
include(stages/backends/backends.cmake)
