#include "granular/storage/inspect.hpp"

#include <cstdint>
#include <cstdio>
#include <cstring>
#include <memory>
#include <stdexcept>

#include "sqlite.hpp"

namespace granular::storage {

std::vector<std::string> dump_projections(const std::string& path) {
  detail::Conn c(path, SQLITE_OPEN_READONLY, 5000);
  c.exec("BEGIN");  // one snapshot for all tables
  static constexpr const char* kTables[][2] = {
      {"runs", "id"},
      {"series", "id"},
      {"samples", "series_id, t"},
      {"sample_blocks", "series_id, t_first"},
      {"avalanches", "seq"},
  };
  std::vector<std::string> out;
  for (const auto& [table, order] : kTables) {
    auto q = c.query(std::string("SELECT * FROM ") + table + " ORDER BY " + order);
    const int n = sqlite3_column_count(q.raw());
    while (q.step()) {
      std::string line = table;
      for (int i = 0; i < n; ++i) {
        line += '|';
        switch (sqlite3_column_type(q.raw(), i)) {
          case SQLITE_NULL: line += "NULL"; break;
          case SQLITE_INTEGER:
            line += 'i';
            line += std::to_string(q.int64(i));
            break;
          case SQLITE_FLOAT: {
            const double d = q.real(i);
            std::uint64_t bits = 0;
            std::memcpy(&bits, &d, sizeof bits);
            char buf[24];
            std::snprintf(buf, sizeof buf, "r%016llx", static_cast<unsigned long long>(bits));
            line += buf;
            break;
          }
          default:
            line += '\'';
            line += q.text(i);
            line += '\'';
            break;
        }
      }
      out.push_back(std::move(line));
    }
  }
  c.exec("COMMIT");
  return out;
}

std::string sqlite_version() { return sqlite3_libversion(); }

std::string integrity_check(const std::string& path) {
  // Read-write where the file allows it: a crash can leave a hot rollback journal (killed
  // during the first migration, before WAL is on) that SQLite must roll back on open, and
  // a read-only connection cannot ("attempt to write a readonly database").
  std::unique_ptr<detail::Conn> conn;
  try {
    conn = std::make_unique<detail::Conn>(path, SQLITE_OPEN_READWRITE, 5000);
  } catch (const std::runtime_error&) {  // StoreError: no write access
    conn = std::make_unique<detail::Conn>(path, SQLITE_OPEN_READONLY, 5000);
  }
  detail::Conn& c = *conn;
  auto q = c.query("PRAGMA integrity_check");
  std::string out;
  while (q.step()) {
    if (!out.empty()) out += '\n';
    out += q.text(0);
  }
  return out;
}

}  // namespace granular::storage
