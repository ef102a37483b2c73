# Controller plugins built in-tree for the loader's tests, and the out-of-tree SDK test.
set(kinds throws=1 bad_abi=2 duplicate=3 bad_schema=4 throw_reset=5 no_entry=6 throw42=7 hang=8)
set(PEALAB_TEST_PLUGINS "")
foreach(k IN LISTS kinds)
  string(REPLACE "=" ";" kv ${k})
  list(GET kv 0 name)
  list(GET kv 1 num)
  add_library(test_plugin_${name} MODULE test_plugins.cpp)
  target_compile_definitions(test_plugin_${name} PRIVATE TEST_PLUGIN_KIND=${num})
  target_include_directories(test_plugin_${name} PRIVATE ${PROJECT_SOURCE_DIR}/core)
  target_link_libraries(test_plugin_${name} PRIVATE Eigen3::Eigen)
  set_target_properties(test_plugin_${name} PROPERTIES PREFIX "" CXX_VISIBILITY_PRESET hidden)
  list(APPEND PEALAB_TEST_PLUGINS "$<TARGET_FILE:test_plugin_${name}>")
endforeach()
string(REPLACE ";" "," PEALAB_TEST_PLUGIN_LIST "${PEALAB_TEST_PLUGINS}")
foreach(t plugins study_plugins)
  pealab_py_test(server_${t}_test ${CMAKE_CURRENT_SOURCE_DIR}/${t}_test.py
    ENVIRONMENT "PEALAB_BIN=$<TARGET_FILE:pealab>" "PEALAB_TEST_PLUGINS=${PEALAB_TEST_PLUGIN_LIST}"
    TIMEOUT 120 LABELS server)
endforeach()

# The SDK end to end: install to a temporary prefix, build the example plugin out of tree against
# it, run the paper's 1 Hz sine with it (CLI and server).
add_test(NAME sdk_example_plugin_test
         COMMAND Python3::Interpreter -B ${CMAKE_CURRENT_SOURCE_DIR}/sdk_example_test.py -v)
set_tests_properties(sdk_example_plugin_test PROPERTIES
  ENVIRONMENT "PEALAB_BIN=$<TARGET_FILE:pealab>;PEALAB_BUILD_DIR=${PROJECT_BINARY_DIR};PEALAB_SOURCE_DIR=${PROJECT_SOURCE_DIR};CMAKE_COMMAND=${CMAKE_COMMAND};PEALAB_WEB_ROOT=${PROJECT_SOURCE_DIR}/web"
  TIMEOUT 600 LABELS server)

# Reload without a restart (POST /api/admin/reload, SIGHUP): stages files and plugin directories
# changed under a live server; one stage run against `pealab plantd`.
pealab_py_test(server_reload_test ${CMAKE_CURRENT_SOURCE_DIR}/reload_test.py
  ENVIRONMENT "PEALAB_BIN=$<TARGET_FILE:pealab>" "PEALAB_TEST_PLUGINS=${PEALAB_TEST_PLUGIN_LIST}"
              "PEALAB_WEB_ROOT=${PROJECT_SOURCE_DIR}/web"
  TIMEOUT 240 LABELS server)
