# The served OpenAPI document through three independent validators (swagger-parser,
# openapi-schema-validator, Redocly's lint), offline: the npm packages are pinned by
# package-lock.json to versions whose engines accept Debian 12's Node 18.
find_program(NODE_EXECUTABLE node)
find_program(NPM_EXECUTABLE npm)
if(NOT NODE_EXECUTABLE)
  message(WARNING "node not found: the OpenAPI validators (tests/openapi) are not registered; run `make deps`")
  return()
endif()
set(OPENAPI_DIR ${CMAKE_CURRENT_SOURCE_DIR})
add_custom_command(
  OUTPUT ${OPENAPI_DIR}/node_modules/.package-lock.json
  COMMAND ${NPM_EXECUTABLE} ci --no-audit --no-fund --loglevel=error
  WORKING_DIRECTORY ${OPENAPI_DIR}
  DEPENDS ${OPENAPI_DIR}/package.json ${OPENAPI_DIR}/package-lock.json
  COMMENT "openapi: npm ci (swagger-parser, openapi-schema-validator, redocly openapi-core)"
  VERBATIM)
add_custom_target(openapi_node_modules ALL DEPENDS ${OPENAPI_DIR}/node_modules/.package-lock.json)

add_test(NAME openapi_validators
  COMMAND ${CMAKE_COMMAND} -E env PEALAB_BIN=$<TARGET_FILE:pealab>
    ${NODE_EXECUTABLE} --test --test-reporter=spec ${OPENAPI_DIR}/validators.test.mjs
  WORKING_DIRECTORY ${OPENAPI_DIR})
set_tests_properties(openapi_validators PROPERTIES TIMEOUT 60 LABELS server)
