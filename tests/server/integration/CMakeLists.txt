# Integration tests: the real `pealab serve` binary on a free loopback port with a temporary
# database, driven over HTTP and WebSocket by Python 3 (standard library only).
find_package(Python3 REQUIRED COMPONENTS Interpreter)
foreach(suite api stream security crash suite storage hardening load_faults stages workflow study tune docs walkthrough)
  add_test(NAME server_${suite}_test
           COMMAND Python3::Interpreter -B ${CMAKE_CURRENT_SOURCE_DIR}/${suite}_test.py -v)
  set_tests_properties(server_${suite}_test PROPERTIES
    ENVIRONMENT "PEALAB_BIN=$<TARGET_FILE:pealab>;PEALAB_WEB_ROOT=${PROJECT_SOURCE_DIR}/web"
    TIMEOUT 120
    LABELS server)
endforeach()
