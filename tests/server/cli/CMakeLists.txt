pealab_py_test(cli.run_command ${CMAKE_CURRENT_SOURCE_DIR}/run_command_test.py ARGS $<TARGET_FILE:pealab> TIMEOUT 120)
pealab_py_test(cli.study_command ${CMAKE_CURRENT_SOURCE_DIR}/study_command_test.py ARGS $<TARGET_FILE:pealab> TIMEOUT 300)
