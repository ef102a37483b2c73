# The user docs (web/docs/, README.md): links and anchors of the rendered pages, and the CLI
# reference against the binary's own --help. The pages are rendered by web_vendor (web/).
find_package(Python3 REQUIRED COMPONENTS Interpreter)
add_test(NAME docs_links
         COMMAND Python3::Interpreter -B ${CMAKE_CURRENT_SOURCE_DIR}/check_docs.py ${PROJECT_SOURCE_DIR} ${PEALAB_DOCS_HTML})
add_test(NAME docs_link_checker_test
         COMMAND Python3::Interpreter -B ${CMAKE_CURRENT_SOURCE_DIR}/check_docs_test.py -v)
set_tests_properties(docs_link_checker_test PROPERTIES
  ENVIRONMENT "NODE=${NODE_EXECUTABLE};PEALAB_SOURCE=${PROJECT_SOURCE_DIR}")
add_test(NAME docs_cli_reference
         COMMAND Python3::Interpreter -B ${PROJECT_SOURCE_DIR}/web/tools/cli_reference.py
                 --bin $<TARGET_FILE:pealab> --check ${PROJECT_SOURCE_DIR}/web/docs/reference/cli.md)
set_tests_properties(docs_links docs_link_checker_test docs_cli_reference PROPERTIES LABELS docs TIMEOUT 120)
