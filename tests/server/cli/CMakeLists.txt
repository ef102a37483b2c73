find_package(Python3 REQUIRED COMPONENTS Interpreter)
add_test(NAME cli.run_command COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/run_command_test.py $<TARGET_FILE:pealab>)
set_tests_properties(cli.run_command PROPERTIES TIMEOUT 120)
