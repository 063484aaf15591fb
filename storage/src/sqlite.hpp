// Thin RAII layer over the SQLite C API: one connection, cached prepared statements.
// A Conn is used by one thread at a time (connections are opened SQLITE_OPEN_NOMUTEX).
#pragma once

#include <sqlite3.h>

#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <vector>
#include <string_view>
#include <unordered_map>

namespace granular::storage::detail {

/// Throws StoreError (or ConflictError for constraint violations) with SQLite's message.
[[noreturn]] void throw_sqlite(sqlite3* db, int rc, std::string_view what);

class Query;

class Conn {
 public:
  Conn(const std::string& path, int flags, int busy_timeout_ms);
  ~Conn();
  Conn(const Conn&) = delete;
  Conn& operator=(const Conn&) = delete;

  sqlite3* handle() const { return db_; }
  /// Runs one or more statements without results.
  void exec(std::string_view sql);
  /// A cached prepared statement, reset and unbound when the Query goes out of scope.
  /// Do not hold two Queries with the same SQL text at once.
  Query query(std::string_view sql);
  /// An uncached statement, finalized with the Query: for SQL built per request
  /// (list_runs filters), which would otherwise grow the cache without bound.
  Query query_once(std::string_view sql);
  std::int64_t last_insert_rowid() const { return sqlite3_last_insert_rowid(db_); }
  bool in_transaction() const { return sqlite3_get_autocommit(db_) == 0; }

 private:
  sqlite3* db_ = nullptr;
  std::unordered_map<std::string, sqlite3_stmt*> cache_;
};

class Query {
 public:
  Query(sqlite3* db, sqlite3_stmt* stmt, bool owned = false) : db_(db), stmt_(stmt), owned_(owned) {}
  ~Query();
  Query(const Query&) = delete;
  Query& operator=(const Query&) = delete;
  Query(Query&& other) noexcept : db_(other.db_), stmt_(other.stmt_), owned_(other.owned_) {
    other.stmt_ = nullptr;
  }

  Query& bind(int index, std::int64_t value);
  Query& bind(int index, int value) { return bind(index, static_cast<std::int64_t>(value)); }
  Query& bind(int index, double value);
  Query& bind(int index, std::string_view value);
  Query& bind(int index, const char* value) { return bind(index, std::string_view(value)); }
  Query& bind(int index, const std::string& value) { return bind(index, std::string_view(value)); }
  Query& bind_blob(int index, std::span<const std::uint8_t> value);
  Query& bind_null(int index);

  /// Advances; true while a row is available.
  bool step();
  /// Steps a statement expected to produce no row (or ignores rows).
  void run();

  bool is_null(int col) const { return sqlite3_column_type(stmt_, col) == SQLITE_NULL; }
  std::int64_t int64(int col) const { return sqlite3_column_int64(stmt_, col); }
  double real(int col) const { return sqlite3_column_double(stmt_, col); }
  std::string text(int col) const;
  /// Steps through every row: the first column of each as text.
  std::vector<std::string> first_texts() {
    std::vector<std::string> out;
    while (step()) out.push_back(text(0));
    return out;
  }
  std::span<const std::uint8_t> blob(int col) const;
  sqlite3_stmt* raw() const { return stmt_; }

 private:
  sqlite3* db_;
  sqlite3_stmt* stmt_;
  bool owned_ = false;
};

}  // namespace granular::storage::detail
