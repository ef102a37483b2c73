# Integration tests: the real `pealab serve` binary on a free loopback port with a temporary
# database, driven over HTTP and WebSocket by Python 3 (standard library only).
# Tests marked @harness.timing run apart as server_X_test_timing (label timing; tests/CMakeLists.txt).
foreach(suite api stream security crash suite storage hardening load_faults stages workflow study tune docs walkthrough
        disk_full contract)
  pealab_py_test(server_${suite}_test ${CMAKE_CURRENT_SOURCE_DIR}/${suite}_test.py
    ENVIRONMENT "PEALAB_BIN=$<TARGET_FILE:pealab>" "PEALAB_WEB_ROOT=${PROJECT_SOURCE_DIR}/web"
    TIMEOUT 300
    LABELS server)
endforeach()

# The stage hazards end to end through `pealab plantd` and a tampering relay (in the test), with
# the misbehaving test plugins (tests/server/plugins: throw42, hang). It waits on real time.
add_test(NAME server_stage_safety_test
         COMMAND Python3::Interpreter -B ${CMAKE_CURRENT_SOURCE_DIR}/stage_safety_test.py -v)
set_tests_properties(server_stage_safety_test PROPERTIES
  ENVIRONMENT "PEALAB_BIN=$<TARGET_FILE:pealab>;PEALAB_WEB_ROOT=${PROJECT_SOURCE_DIR}/web;PEALAB_TEST_PLUGINS=$<TARGET_FILE:test_plugin_throw42>,$<TARGET_FILE:test_plugin_hang>"
  TIMEOUT 300
  LABELS "server;timing")
