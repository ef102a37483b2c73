# The C far side (server/examples/far_side): its loop against a scripted port (GoogleTest), the
# symbols its object needs (only the port layer), and the host port end to end against
# `pealab serve --stages`: lockstep runs bit-equal to plantd's and to the simulation, and
# plantd's own protocol and watchdog tests run against it.
add_subdirectory(${PROJECT_SOURCE_DIR}/server/examples/far_side ${CMAKE_CURRENT_BINARY_DIR}/far_side)

pealab_test(far_side_test far_side_test.cpp pealab_far_side)
target_include_directories(far_side_test PRIVATE ${PROJECT_SOURCE_DIR}/server)

add_test(NAME far_side.calls_only_its_port
         COMMAND ${CMAKE_COMMAND} -DLIB=$<TARGET_FILE:pealab_far_side> -DNM=${CMAKE_NM}
                 -P ${CMAKE_CURRENT_SOURCE_DIR}/undefined_symbols.cmake)

find_package(Python3 REQUIRED COMPONENTS Interpreter)
add_test(NAME far_side.against_pealab COMMAND Python3::Interpreter -B ${CMAKE_CURRENT_SOURCE_DIR}/far_side_e2e_test.py -v)
set_tests_properties(far_side.against_pealab PROPERTIES
  ENVIRONMENT "PEALAB_BIN=$<TARGET_FILE:pealab>;FAR_SIDE_BIN=$<TARGET_FILE:far_side_host>;PEALAB_WEB_ROOT=${PROJECT_SOURCE_DIR}/web"
  TIMEOUT 180 LABELS server)
