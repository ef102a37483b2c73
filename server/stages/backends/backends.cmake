# Stage backends (server/stages/backends/<name>/): each folder holds one backend's descriptor and
# its StageIo, and a backend.cmake with its own option. The enabled ones are listed in a generated
# file that registers them (stage_backends() runs it once), so no other source names a backend.
# Included from server/CMakeLists.txt; adds to PEALAB_STAGE_LIBRARY (pealab_stages).
set(PEALAB_STAGE_BACKEND_DECLARATIONS "")
set(PEALAB_STAGE_BACKEND_CALLS "")
set(PEALAB_STAGE_BACKEND_NAMES "")
# pealab_stage_backend(NAME SOURCES... [LIBRARIES libs...]): one enabled backend.
function(pealab_stage_backend name)
  cmake_parse_arguments(B "" "" "SOURCES;LIBRARIES" ${ARGN})
  target_sources(${PEALAB_STAGE_LIBRARY} PRIVATE ${B_SOURCES})
  if(B_LIBRARIES)
    target_link_libraries(${PEALAB_STAGE_LIBRARY} PUBLIC ${B_LIBRARIES})
  endif()
  set(PEALAB_STAGE_BACKEND_DECLARATIONS "${PEALAB_STAGE_BACKEND_DECLARATIONS}void register_${name}();\n" PARENT_SCOPE)
  set(PEALAB_STAGE_BACKEND_CALLS "${PEALAB_STAGE_BACKEND_CALLS}  register_${name}();\n" PARENT_SCOPE)
  set(PEALAB_STAGE_BACKEND_NAMES ${PEALAB_STAGE_BACKEND_NAMES} ${name} PARENT_SCOPE)
endfunction()

file(GLOB PEALAB_STAGE_BACKEND_FILES CONFIGURE_DEPENDS ${CMAKE_CURRENT_LIST_DIR}/*/backend.cmake)
list(SORT PEALAB_STAGE_BACKEND_FILES)
foreach(f ${PEALAB_STAGE_BACKEND_FILES})
  include(${f})
endforeach()
message(STATUS "pealab stage backends: ${PEALAB_STAGE_BACKEND_NAMES}")
configure_file(${CMAKE_CURRENT_LIST_DIR}/builtin_backends.cpp.in
               ${CMAKE_CURRENT_BINARY_DIR}/generated/builtin_stage_backends.cpp @ONLY)
target_sources(${PEALAB_STAGE_LIBRARY} PRIVATE ${CMAKE_CURRENT_BINARY_DIR}/generated/builtin_stage_backends.cpp)
