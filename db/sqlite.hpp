#pragma once
// A thin RAII layer over the SQLite C API: a Connection that prepares each SQL text once and
// keeps it (statements are reused, never re-prepared per call), a Statement cursor that resets
// itself, and a Transaction that rolls back unless committed. Not thread-safe: one thread uses a
// Connection at a time (RunStore hands them out under a mutex).
#include <sqlite3.h>

#include <cstdint>
#include <optional>
#include <span>
#include <stdexcept>
#include <string>
#include <string_view>
#include <unordered_map>

namespace pealab::db {

/// Any SQLite failure; `code` is the SQLite result code.
class DbError : public std::runtime_error {
 public:
  DbError(int code, const std::string& message) : std::runtime_error(message), code_(code) {}
  int code() const noexcept { return code_; }

 private:
  int code_;
};

class Connection;

/// A prepared statement in use: bind, step, read columns. Resets and clears its bindings when it
/// goes out of scope, so the cached statement is ready for the next caller.
class Statement {
 public:
  Statement(Connection& conn, sqlite3_stmt* stmt) noexcept : conn_(&conn), stmt_(stmt) {}
  Statement(const Statement&) = delete;
  Statement& operator=(const Statement&) = delete;
  ~Statement();

  Statement& bind(int i, std::int64_t v);
  Statement& bind(int i, int v) { return bind(i, static_cast<std::int64_t>(v)); }
  Statement& bind(int i, double v);  ///< NaN and infinities bind as NULL
  Statement& bind(int i, std::string_view v);
  Statement& bind(int i, const char* v) { return bind(i, std::string_view(v)); }
  Statement& bind(int i, const std::string& v) { return bind(i, std::string_view(v)); }
  Statement& bind_blob(int i, std::span<const std::byte> v);
  Statement& bind_null(int i);
  template <class T>
  Statement& bind(int i, const std::optional<T>& v) {
    return v ? bind(i, *v) : bind_null(i);
  }

  /// Steps once: true while a row is available, false when done. Throws DbError.
  bool step();
  /// Steps a statement that returns no rows.
  void exec();

  bool is_null(int col) const noexcept;
  std::int64_t int64(int col) const noexcept;
  double real(int col) const noexcept;
  std::string text(int col) const;
  std::optional<std::string> opt_text(int col) const;
  std::optional<double> opt_real(int col) const noexcept;
  std::optional<std::int64_t> opt_int64(int col) const noexcept;
  std::span<const std::byte> blob(int col) const noexcept;

 private:
  void check(int rc);
  Connection* conn_;
  sqlite3_stmt* stmt_;
};

/// One SQLite connection with its statement cache.
class Connection {
 public:
  /// How to open: read-write (creating the file if asked), read-only, or read-only and
  /// immutable (a database on a read-only file system whose WAL index cannot be created).
  enum class Mode { kReadWrite, kCreate, kReadOnly, kImmutable };
  /// Opens (creating if asked) the database file; sets busy timeout, foreign keys on.
  Connection(const std::string& path, bool create) : Connection(path, create ? Mode::kCreate : Mode::kReadWrite) {}
  Connection(const std::string& path, Mode mode);
  /// True when SQLite opened the file read-only (asked for, or the file is not writable).
  bool read_only() noexcept { return sqlite3_db_readonly(db_, "main") == 1; }
  Connection(const Connection&) = delete;
  Connection& operator=(const Connection&) = delete;
  ~Connection();

  /// The cached prepared statement for `sql` (prepared on first use).
  Statement prepare(std::string_view sql);
  /// Runs a script of statements (migrations, pragmas); not for values from outside.
  void exec_script(const char* sql);
  std::int64_t last_insert_rowid() const noexcept { return sqlite3_last_insert_rowid(db_); }
  int changes() const noexcept { return sqlite3_changes(db_); }
  sqlite3* handle() noexcept { return db_; }
  /// Throws DbError with the connection's message when rc is an error.
  void check(int rc, std::string_view what);

 private:
  sqlite3* db_ = nullptr;
  std::unordered_map<std::string, sqlite3_stmt*> cache_;
};

/// BEGIN IMMEDIATE ... COMMIT; rolls back in the destructor unless commit() ran.
class Transaction {
 public:
  explicit Transaction(Connection& conn);
  Transaction(const Transaction&) = delete;
  Transaction& operator=(const Transaction&) = delete;
  ~Transaction();
  void commit();

 private:
  Connection& conn_;
  bool done_ = false;
};

}  // namespace pealab::db
