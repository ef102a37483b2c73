#pragma once
// The database's migrations, embedded at build time from db/migrations/NNNN_*.sql (see
// db/embed_sql.cmake). Migration N takes a database from PRAGMA user_version N-1 to N.
#include <cstddef>

namespace pealab::db {

/// One numbered migration: `version` is the user_version it leaves behind.
struct Migration {
  int version;
  const char* file;
  const char* sql;
};

/// In order, versions 1, 2, 3, ... without gaps.
extern const Migration kMigrations[];
extern const std::size_t kMigrationCount;
/// db/schema.sql: the readable sum of all migrations (tests prove they agree).
extern const char* const kSchemaSql;

}  // namespace pealab::db
