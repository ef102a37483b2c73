#include "db/sqlite.hpp"

#include <cmath>

namespace pealab::db {

Statement::~Statement() {
  sqlite3_reset(stmt_);
  sqlite3_clear_bindings(stmt_);
}

void Statement::check(int rc) {
  if (rc != SQLITE_OK) conn_->check(rc, sqlite3_sql(stmt_));
}

Statement& Statement::bind(int i, std::int64_t v) {
  check(sqlite3_bind_int64(stmt_, i, v));
  return *this;
}

Statement& Statement::bind(int i, double v) {
  check(std::isfinite(v) ? sqlite3_bind_double(stmt_, i, v) : sqlite3_bind_null(stmt_, i));
  return *this;
}

Statement& Statement::bind(int i, std::string_view v) {
  check(sqlite3_bind_text64(stmt_, i, v.data(), v.size(), SQLITE_TRANSIENT, SQLITE_UTF8));
  return *this;
}

Statement& Statement::bind_blob(int i, std::span<const std::byte> v) {
  // SQLITE_STATIC: the caller keeps the bytes alive until the statement has stepped.
  check(v.empty() ? sqlite3_bind_zeroblob(stmt_, i, 0)
                  : sqlite3_bind_blob64(stmt_, i, v.data(), v.size(), SQLITE_STATIC));
  return *this;
}

Statement& Statement::bind_null(int i) {
  check(sqlite3_bind_null(stmt_, i));
  return *this;
}

bool Statement::step() {
  const int rc = sqlite3_step(stmt_);
  if (rc == SQLITE_ROW) return true;
  if (rc == SQLITE_DONE) return false;
  conn_->check(rc, sqlite3_sql(stmt_));
  return false;
}

void Statement::exec() {
  while (step()) {
  }
}

bool Statement::is_null(int col) const noexcept { return sqlite3_column_type(stmt_, col) == SQLITE_NULL; }
std::int64_t Statement::int64(int col) const noexcept { return sqlite3_column_int64(stmt_, col); }
double Statement::real(int col) const noexcept { return sqlite3_column_double(stmt_, col); }

std::string Statement::text(int col) const {
  const auto* p = sqlite3_column_text(stmt_, col);
  const int n = sqlite3_column_bytes(stmt_, col);
  return p ? std::string(reinterpret_cast<const char*>(p), static_cast<std::size_t>(n)) : std::string();
}

std::optional<std::string> Statement::opt_text(int col) const {
  if (is_null(col)) return std::nullopt;
  return text(col);
}

std::optional<double> Statement::opt_real(int col) const noexcept {
  if (is_null(col)) return std::nullopt;
  return real(col);
}

std::optional<std::int64_t> Statement::opt_int64(int col) const noexcept {
  if (is_null(col)) return std::nullopt;
  return int64(col);
}

std::span<const std::byte> Statement::blob(int col) const noexcept {
  const void* p = sqlite3_column_blob(stmt_, col);
  const int n = sqlite3_column_bytes(stmt_, col);
  if (!p || n <= 0) return {};
  return {static_cast<const std::byte*>(p), static_cast<std::size_t>(n)};
}

Connection::Connection(const std::string& path, Mode mode) {
  int flags = SQLITE_OPEN_NOMUTEX;
  std::string name = path;
  switch (mode) {
    case Mode::kCreate: flags |= SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE; break;
    case Mode::kReadWrite: flags |= SQLITE_OPEN_READWRITE; break;
    case Mode::kReadOnly: flags |= SQLITE_OPEN_READONLY; break;
    case Mode::kImmutable: {
      flags |= SQLITE_OPEN_READONLY | SQLITE_OPEN_URI;
      // file: URI; '?' and '#' in the path would start a query or fragment.
      std::string escaped;
      for (char ch : path) {
        if (ch == '?') escaped += "%3f";
        else if (ch == '#') escaped += "%23";
        else if (ch == '%') escaped += "%25";
        else escaped += ch;
      }
      name = "file:" + escaped + "?immutable=1";
      break;
    }
  }
  const int rc = sqlite3_open_v2(name.c_str(), &db_, flags, nullptr);
  if (rc != SQLITE_OK) {
    const std::string msg = db_ ? sqlite3_errmsg(db_) : sqlite3_errstr(rc);
    sqlite3_close(db_);
    db_ = nullptr;
    throw DbError(rc, "cannot open database '" + path + "': " + msg);
  }
  sqlite3_extended_result_codes(db_, 1);
  sqlite3_busy_timeout(db_, 10000);
  exec_script("PRAGMA foreign_keys = ON;");
}

Connection::~Connection() {
  for (auto& [sql, stmt] : cache_) sqlite3_finalize(stmt);
  sqlite3_close(db_);
}

void Connection::check(int rc, std::string_view what) {
  if (rc == SQLITE_OK || rc == SQLITE_ROW || rc == SQLITE_DONE) return;
  throw DbError(rc, std::string(sqlite3_errmsg(db_)) + " (in: " + std::string(what.substr(0, 120)) + ")");
}

Statement Connection::prepare(std::string_view sql) {
  auto it = cache_.find(std::string(sql));
  if (it == cache_.end()) {
    sqlite3_stmt* stmt = nullptr;
    check(sqlite3_prepare_v3(db_, sql.data(), static_cast<int>(sql.size()), SQLITE_PREPARE_PERSISTENT, &stmt,
                             nullptr),
          sql);
    it = cache_.emplace(std::string(sql), stmt).first;
  }
  return Statement(*this, it->second);
}

void Connection::exec_script(const char* sql) {
  char* err = nullptr;
  const int rc = sqlite3_exec(db_, sql, nullptr, nullptr, &err);
  if (rc != SQLITE_OK) {
    std::string msg = err ? err : sqlite3_errstr(rc);
    sqlite3_free(err);
    throw DbError(rc, msg);
  }
}

Transaction::Transaction(Connection& conn) : conn_(conn) { conn_.prepare("BEGIN IMMEDIATE").exec(); }

Transaction::~Transaction() {
  if (!done_) {
    try {
      conn_.prepare("ROLLBACK").exec();
    } catch (...) {  // nothing sensible to do in a destructor; SQLite rolls back on close anyway
    }
  }
}

void Transaction::commit() {
  conn_.prepare("COMMIT").exec();
  done_ = true;
}

}  // namespace pealab::db
