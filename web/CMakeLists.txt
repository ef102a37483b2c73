# web: static files served by `pealab serve` from this folder. The build vendors uPlot from
# node_modules (pinned by package-lock.json) into web/vendor/ (gitignored): no CDN at run time.
# It also renders the user docs (docs/**/*.md and the repository's README.md) with marked into
# web/vendor/docs/, which the server answers under /docs/ (server/api/docs_routes.cpp).
find_program(NPM_EXECUTABLE npm)
find_program(NODE_EXECUTABLE node)
set(WEB_DIR ${CMAKE_CURRENT_SOURCE_DIR})
add_custom_command(
  OUTPUT ${WEB_DIR}/vendor/uPlot.esm.js ${WEB_DIR}/vendor/uPlot.min.css
  COMMAND ${CMAKE_COMMAND} -DWEB_DIR=${WEB_DIR} -DNPM=${NPM_EXECUTABLE} -P ${WEB_DIR}/vendor.cmake
  DEPENDS ${WEB_DIR}/package.json ${WEB_DIR}/package-lock.json ${WEB_DIR}/vendor.cmake
  COMMENT "web: vendoring uPlot into web/vendor"
  VERBATIM)

if(NOT NODE_EXECUTABLE)
  message(FATAL_ERROR "web: node not found (docker/install-deps.sh installs it); it renders the docs")
endif()
file(GLOB_RECURSE PEALAB_DOC_SOURCES CONFIGURE_DEPENDS ${WEB_DIR}/docs/*.md)
set(PEALAB_DOCS_HTML ${WEB_DIR}/vendor/docs CACHE INTERNAL "rendered docs")
# The uPlot step runs `npm ci` when node_modules is stale, so the renderer depends on its output.
add_custom_command(
  OUTPUT ${PEALAB_DOCS_HTML}/.stamp
  COMMAND ${NODE_EXECUTABLE} ${WEB_DIR}/tools/render_docs.mjs ${PROJECT_SOURCE_DIR} ${PEALAB_DOCS_HTML}
  DEPENDS ${PEALAB_DOC_SOURCES} ${PROJECT_SOURCE_DIR}/README.md ${WEB_DIR}/tools/render_docs.mjs
          ${WEB_DIR}/vendor/uPlot.esm.js ${WEB_DIR}/package-lock.json
  COMMENT "web: rendering the docs into web/vendor/docs"
  VERBATIM)
add_custom_target(web_vendor ALL DEPENDS ${WEB_DIR}/vendor/uPlot.esm.js ${WEB_DIR}/vendor/uPlot.min.css
                                         ${PEALAB_DOCS_HTML}/.stamp)
