pealab_test(trace_table_test trace_table_test.cpp pealab_server)
# Counts every allocation (its own operator new): alone in its binary.
pealab_test(trace_memory_test trace_memory_test.cpp pealab_server)
pealab_test(static_files_test static_files_test.cpp pealab_server)
pealab_test(json_body_test json_body_test.cpp pealab_server)
pealab_test(openapi_test openapi_test.cpp pealab_server pealab_db)
pealab_test(api_test api_test.cpp pealab_server pealab_db)
target_include_directories(openapi_test PRIVATE ${PROJECT_SOURCE_DIR}/tests)
target_include_directories(api_test PRIVATE ${PROJECT_SOURCE_DIR}/tests)
# A controller compiled into this test only: every layer must list it (issue 9).
pealab_test(registry_layers_test registry_layers_test.cpp pealab_server pealab_db)
target_sources(registry_layers_test PRIVATE test_only_controller.cpp)
target_include_directories(registry_layers_test PRIVATE ${PROJECT_SOURCE_DIR}/tests)
