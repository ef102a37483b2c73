find_package(GTest REQUIRED)
find_package(Python3 REQUIRED COMPONENTS Interpreter)
include(GoogleTest)

# Tests that assert a time or a ratio of times (a latency bound, a wall-clock duration, CPU over
# wall) carry the label `timing`: `make test` runs every other test first (ctest -LE timing -j 2),
# then these one at a time (ctest -L timing -j 1, RUN_SERIAL too) and retries a failure once,
# because the machines running the suite are shared and noisy. Everything else must pass on a
# loaded machine; a test whose time was incidental asserts the behaviour instead.

# One executable per test file, mirroring the source tree. TIMING "Suite.Name:Suite.Other" (a
# gtest filter) names its timing tests.
function(pealab_test name src)
  cmake_parse_arguments(PT "" "TIMING" "" ${ARGN})
  add_executable(${name} ${src})
  target_link_libraries(${name} PRIVATE ${PT_UNPARSED_ARGUMENTS} GTest::gtest GTest::gtest_main)
  target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR}/tests)
  if(PT_TIMING)
    gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 TEST_FILTER "-${PT_TIMING}")
    gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 TEST_FILTER "${PT_TIMING}"
                         PROPERTIES LABELS timing RUN_SERIAL TRUE)
  else()
    gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60)
  endif()
endfunction()

# One Python unittest file: NAME runs its tests, but those marked @timing / @harness.timing
# (tests/support/timing.py, on the method), which run as NAME_timing with the label `timing`.
#   pealab_py_test(NAME FILE [ARGS a...] [ENVIRONMENT k=v...] [TIMEOUT s] [LABELS l...])
function(pealab_py_test name file)
  cmake_parse_arguments(PY "" "TIMEOUT" "ARGS;ENVIRONMENT;LABELS" ${ARGN})
  if(NOT PY_TIMEOUT)
    set(PY_TIMEOUT 120)
  endif()
  set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${file})  # markers are read here
  file(READ ${file} text)
  string(REGEX MATCHALL "\n[ \t]*def test_" tests "${text}")
  string(REGEX MATCHALL "\n[ \t]*@(harness\\.)?timing[ \t]*(#[^\n]*)?\n" marks "${text}")
  list(LENGTH tests n_tests)
  list(LENGTH marks n_timing)
  set(runner ${PROJECT_SOURCE_DIR}/tests/support/select_tests.py)
  if(n_tests GREATER n_timing)
    add_test(NAME ${name} COMMAND Python3::Interpreter -B ${runner} --untimed ${file} ${PY_ARGS})
    set_tests_properties(${name} PROPERTIES TIMEOUT ${PY_TIMEOUT} ENVIRONMENT "${PY_ENVIRONMENT}")
    if(PY_LABELS)
      set_tests_properties(${name} PROPERTIES LABELS "${PY_LABELS}")
    endif()
  endif()
  if(n_timing GREATER 0)
    add_test(NAME ${name}_timing COMMAND Python3::Interpreter -B ${runner} --timing ${file} ${PY_ARGS})
    set_tests_properties(${name}_timing PROPERTIES TIMEOUT ${PY_TIMEOUT} ENVIRONMENT "${PY_ENVIRONMENT}"
                         LABELS "timing;${PY_LABELS}" RUN_SERIAL TRUE)
  endif()
endfunction()

# The README's commands on a fresh Debian 12 root (debootstrap, chroot: root and tens of
# minutes), so it is registered but skipped unless asked for: PEALAB_FRESH_DEBIAN=1 ctest -R fresh_debian.
add_test(NAME fresh_debian COMMAND ${CMAKE_COMMAND} -E env bash ${PROJECT_SOURCE_DIR}/tests/fresh-debian/ctest.sh)
set_tests_properties(fresh_debian PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 7200 LABELS fresh_debian RUN_SERIAL TRUE)

add_subdirectory(core)
add_subdirectory(bench)
add_subdirectory(server/json)
add_subdirectory(server/cli)
add_subdirectory(db)
add_subdirectory(e2e)
add_subdirectory(openapi)
add_subdirectory(server/http)
add_subdirectory(server/api)
add_subdirectory(server/runs)
add_subdirectory(server/integration)
add_subdirectory(server/plugins)
add_subdirectory(server/bench)
add_subdirectory(server/realtime)
add_subdirectory(server/hil)
add_subdirectory(server/stages)
add_subdirectory(clients)
add_subdirectory(docs)
add_subdirectory(server/examples/far_side)
# The layers as the tree has them: no cycle between folders (none allowed), server/http transport only.
find_package(Python3 REQUIRED COMPONENTS Interpreter)
add_test(NAME import_graph COMMAND Python3::Interpreter -B ${CMAKE_CURRENT_SOURCE_DIR}/server/layers/import_graph.py
         --check ${PROJECT_SOURCE_DIR})
