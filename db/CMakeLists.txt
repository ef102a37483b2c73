# db: RunStore over SQLite (schema.sql + numbered migrations, embedded at build time).
find_package(SQLite3 REQUIRED)
find_package(PkgConfig REQUIRED)
# Trace blobs: zstd (Debian libzstd-dev) and XXH64 checksums (Debian libxxhash-dev).
pkg_check_modules(ZSTD REQUIRED IMPORTED_TARGET libzstd)
pkg_check_modules(XXHASH REQUIRED IMPORTED_TARGET libxxhash)

file(GLOB PEALAB_MIGRATIONS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/migrations/*.sql)
set(PEALAB_EMBEDDED_SQL ${CMAKE_CURRENT_BINARY_DIR}/generated/embedded_sql.cpp)
add_custom_command(
  OUTPUT ${PEALAB_EMBEDDED_SQL}
  COMMAND ${CMAKE_COMMAND} -DSRC=${CMAKE_CURRENT_SOURCE_DIR} -DOUT=${PEALAB_EMBEDDED_SQL}
          -P ${CMAKE_CURRENT_SOURCE_DIR}/embed_sql.cmake
  DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/embed_sql.cmake ${CMAKE_CURRENT_SOURCE_DIR}/schema.sql ${PEALAB_MIGRATIONS}
  COMMENT "Embedding db/schema.sql and db/migrations"
  VERBATIM)

add_library(pealab_db STATIC
  sqlite.cpp
  run_store.cpp
  trace_codec.cpp
  db_files.cpp
  run_store_workflow.cpp
  run_store_space.cpp
  integrity_watch.cpp
  study_store.cpp
  tune_store.cpp
  stage_estop_store.cpp
  ${PEALAB_EMBEDDED_SQL}
)
target_include_directories(pealab_db PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(pealab_db PUBLIC SQLite::SQLite3 Threads::Threads PRIVATE PkgConfig::ZSTD PkgConfig::XXHASH)
target_compile_features(pealab_db PUBLIC cxx_std_20)
