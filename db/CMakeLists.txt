# db: RunStore over SQLite (schema.sql + numbered migrations).
find_package(SQLite3 REQUIRED)
add_library(pealab_db INTERFACE)
target_link_libraries(pealab_db INTERFACE SQLite::SQLite3)
