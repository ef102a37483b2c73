pealab_test(run_manager_test run_manager_test.cpp pealab_server pealab_db)
target_include_directories(run_manager_test PRIVATE ${PROJECT_SOURCE_DIR}/tests)
