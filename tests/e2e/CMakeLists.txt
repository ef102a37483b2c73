# Browser tests of the dashboard: node's test runner + playwright-core driving Debian's
# /usr/bin/chromium (no browser download) against a real `pealab serve` on a free loopback port
# with a temporary database. Screenshots land in ${CMAKE_BINARY_DIR}/e2e-screenshots.
find_program(NODE_EXECUTABLE node)
find_program(NPM_EXECUTABLE npm)
if(NOT NODE_EXECUTABLE)
  message(WARNING "node not found: the browser tests (tests/e2e) are not registered; run `make deps`")
  return()
endif()

set(E2E_DIR ${CMAKE_CURRENT_SOURCE_DIR})
# playwright-core, pinned by package-lock.json (the Makefile's `web` target runs the same npm ci).
add_custom_command(
  OUTPUT ${E2E_DIR}/node_modules/.package-lock.json
  COMMAND ${NPM_EXECUTABLE} ci --no-audit --no-fund --loglevel=error
  WORKING_DIRECTORY ${E2E_DIR}
  DEPENDS ${E2E_DIR}/package.json ${E2E_DIR}/package-lock.json
  COMMENT "e2e: npm ci (playwright-core)"
  VERBATIM)
add_custom_target(e2e_node_modules ALL DEPENDS ${E2E_DIR}/node_modules/.package-lock.json)

# The dashboard's pure code (decimation, spectrum, form checks) without a browser.
add_test(NAME web_unit COMMAND ${NODE_EXECUTABLE} --test ${E2E_DIR}/series.test.mjs ${E2E_DIR}/form.test.mjs ${E2E_DIR}/workflow-unit.test.mjs ${E2E_DIR}/convergence.test.mjs ${E2E_DIR}/bode.test.mjs)
set_tests_properties(web_unit PROPERTIES TIMEOUT 30)

# One browser test file against a real `pealab serve`. PROCESSORS 2: ctest -j 2 runs it alone, so
# the realtime runs and the timings are not starved.
function(pealab_e2e_test name file timeout)
  add_test(NAME ${name}
    COMMAND ${CMAKE_COMMAND} -E env
      PEALAB_BIN=$<TARGET_FILE:pealab>
      PEALAB_WEB_ROOT=${PROJECT_SOURCE_DIR}/web
      PEALAB_E2E_OUT=${CMAKE_BINARY_DIR}/e2e-screenshots
      ${NODE_EXECUTABLE} --test --test-reporter=spec ${E2E_DIR}/${file}
    WORKING_DIRECTORY ${E2E_DIR})
  set_tests_properties(${name} PROPERTIES TIMEOUT ${timeout} PROCESSORS 2)
endfunction()

pealab_e2e_test(e2e_dashboard dashboard.test.mjs 180)
# Real stages in the dashboard: `pealab serve --stages` over `pealab plantd` (web/docs/guides/real-stages.md).
pealab_e2e_test(e2e_stages stages.test.mjs 120)
# Issue 10, the daily workflow: scenario tags, comparability, diagnostics, presets, JSON panel...
pealab_e2e_test(e2e_workflow workflow.test.mjs 240)
# Issue 11: the Study and Tune views and the Bode overlay of Compare.
pealab_e2e_test(e2e_analysis analysis.test.mjs 180)
# The loop measured by a probe: run view (margins, Bode, Nyquist with the Ms circle) and Compare.
pealab_e2e_test(e2e_loop loop.test.mjs 150)
# Runs organised as researchers do: gain sets, tags and notes, filters, Compare of many runs.
pealab_e2e_test(e2e_research research.test.mjs 180)
# `pealab study plan`'s Kubernetes files against the Kubernetes API schema, offline (no cluster).
add_test(NAME k8s_manifest
  COMMAND ${CMAKE_COMMAND} -E env PEALAB_BIN=$<TARGET_FILE:pealab> ${NODE_EXECUTABLE} --test ${E2E_DIR}/k8s-manifest.test.mjs
  WORKING_DIRECTORY ${E2E_DIR})
set_tests_properties(k8s_manifest PROPERTIES TIMEOUT 60 LABELS clients)
