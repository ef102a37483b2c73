# Copies uPlot from web/node_modules into web/vendor/ (served by `pealab serve`; no CDN).
# Runs `npm ci` first when node_modules is missing or older than package-lock.json.
# Usage: cmake -DWEB_DIR=<repo>/web -DNPM=<npm> -P vendor.cmake
set(mod "${WEB_DIR}/node_modules/uplot/dist")
set(stamp "${WEB_DIR}/node_modules/.package-lock.json")
set(need_ci FALSE)
if(NOT EXISTS "${mod}/uPlot.esm.js" OR NOT EXISTS "${stamp}")
  set(need_ci TRUE)
elseif("${WEB_DIR}/package-lock.json" IS_NEWER_THAN "${stamp}")
  set(need_ci TRUE)
endif()
if(need_ci)
  if(NOT NPM)
    message(FATAL_ERROR "web: node_modules is missing or stale and npm was not found; run `make web` (or `cd web && npm ci`)")
  endif()
  message(STATUS "web: npm ci")
  execute_process(COMMAND "${NPM}" ci --no-audit --no-fund --loglevel=error
                  WORKING_DIRECTORY "${WEB_DIR}" RESULT_VARIABLE rc)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "web: npm ci failed (${rc})")
  endif()
endif()
file(MAKE_DIRECTORY "${WEB_DIR}/vendor")
foreach(f uPlot.esm.js uPlot.min.css)
  file(COPY_FILE "${mod}/${f}" "${WEB_DIR}/vendor/${f}" ONLY_IF_DIFFERENT)
endforeach()
file(COPY_FILE "${WEB_DIR}/node_modules/uplot/LICENSE" "${WEB_DIR}/vendor/uPlot.LICENSE" ONLY_IF_DIFFERENT)
# Mark the outputs up to date for the build tool even when the copies were unchanged.
file(TOUCH_NOCREATE "${WEB_DIR}/vendor/uPlot.esm.js" "${WEB_DIR}/vendor/uPlot.min.css")
