# web: static files served by `pealab serve` from this folder. The build vendors uPlot from
# node_modules (pinned by package-lock.json) into web/vendor/ (gitignored): no CDN at run time.
find_program(NPM_EXECUTABLE npm)
set(WEB_DIR ${CMAKE_CURRENT_SOURCE_DIR})
add_custom_command(
  OUTPUT ${WEB_DIR}/vendor/uPlot.esm.js ${WEB_DIR}/vendor/uPlot.min.css
  COMMAND ${CMAKE_COMMAND} -DWEB_DIR=${WEB_DIR} -DNPM=${NPM_EXECUTABLE} -P ${WEB_DIR}/vendor.cmake
  DEPENDS ${WEB_DIR}/package.json ${WEB_DIR}/package-lock.json ${WEB_DIR}/vendor.cmake
  COMMENT "web: vendoring uPlot into web/vendor"
  VERBATIM)
add_custom_target(web_vendor ALL DEPENDS ${WEB_DIR}/vendor/uPlot.esm.js ${WEB_DIR}/vendor/uPlot.min.css)
