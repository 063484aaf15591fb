// Read-only inspection helpers for tests and `granulard rebuild --verify`.
#pragma once

#include <string>
#include <vector>

namespace granular::storage {

/// Every projection row (runs, series, samples, sample_blocks, avalanches) as one text
/// line "table|col|col...", in primary-key order; reals as their exact bit pattern, so
/// two dumps are equal only if the projections are identical.
std::vector<std::string> dump_projections(const std::string& path);

/// The SQLite library version in use (e.g. "3.40.1").
std::string sqlite_version();

/// PRAGMA integrity_check of the file ("ok" when sound).
std::string integrity_check(const std::string& path);

}  // namespace granular::storage
