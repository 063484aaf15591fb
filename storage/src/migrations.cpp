#include "migrations.hpp"

#include <string_view>

#include "granular/storage/store.hpp"

namespace granular::storage::detail {
namespace {

struct Migration {
  int version;
  const char* name;
  const char* sql;
};

// storage/migrations/NNN_*.sql, embedded by CMake in file-name order.
constexpr Migration kMigrations[] = {
#include "migrations.inc"
};

int user_version(Conn& conn) {
  auto q = conn.query("PRAGMA user_version");
  return q.step() ? static_cast<int>(q.int64(0)) : 0;
}

}  // namespace

int latest_schema_version() { return kMigrations[std::size(kMigrations) - 1].version; }

void refuse_newer(Conn& conn, const std::string& path) {
  const int found = user_version(conn);
  const int latest = latest_schema_version();
  if (found > latest)
    throw StoreError("database '" + path + "' has schema version " + std::to_string(found) +
                     ", newer than this granulard supports (schema version " +
                     std::to_string(latest) + "); use a newer granulard");
}

bool migrate(Conn& conn, const std::string& path) {
  refuse_newer(conn, path);
  const int found = user_version(conn);
  const int latest = latest_schema_version();
  bool rebuild = false;
  int expected = 1;
  for (const Migration& m : kMigrations) {
    if (m.version != expected++)
      throw StoreError(std::string("storage migrations are not numbered 1..N at ") + m.name);
    // BEGIN IMMEDIATE, then re-read: another process may have migrated meanwhile.
    conn.exec("BEGIN IMMEDIATE");
    try {
      const int now = user_version(conn);
      if (now > latest) throw StoreError("database '" + path + "' was upgraded concurrently by a newer granulard");
      if (now < m.version) {
        conn.exec(m.sql);
        conn.exec("PRAGMA user_version = " + std::to_string(m.version));
        // A database created by this call has no events, so nothing to rebuild.
        if (found > 0 && std::string_view(m.sql).find("@rebuild-projections") != std::string_view::npos)
          rebuild = true;
      }
      conn.exec("COMMIT");
    } catch (...) {
      conn.exec("ROLLBACK");
      throw;
    }
  }
  return rebuild;
}

}  // namespace granular::storage::detail
