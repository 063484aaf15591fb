// Numbered schema migrations, keyed by PRAGMA user_version.
#pragma once

#include <string>

#include "sqlite.hpp"

namespace granular::storage::detail {

/// Schema version this binary writes (the highest migration it carries).
int latest_schema_version();
/// Throws StoreError if the database is newer than this binary; touches nothing.
void refuse_newer(Conn& conn, const std::string& path);
/// Brings the database to latest_schema_version(), one transaction per migration.
/// Throws StoreError if the database is newer than this binary. Returns true when a
/// migration changed what the projections hold, so they must be rebuilt.
bool migrate(Conn& conn, const std::string& path);

}  // namespace granular::storage::detail
