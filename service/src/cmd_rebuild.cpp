// `granulard rebuild --db FILE [--verify]`: drop and rebuild the projections from the
// events alone. With --verify, also compare the rebuilt projections with the ones that
// were there before (exit 1 on a difference). Run it while the daemon is stopped: the
// rebuild holds the write lock for its whole transaction.
#include <chrono>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <string>

#include "commands.hpp"
#include "granular/service/event_types.hpp"
#include "granular/storage/inspect.hpp"
#include "granular/storage/store.hpp"

namespace granular::service {

int cmd_rebuild(int argc, char** argv) {
  std::string db;
  bool verify = false;
  for (int i = 1; i < argc; ++i) {
    if (std::strcmp(argv[i], "--db") == 0 && i + 1 < argc) {
      db = argv[++i];
    } else if (std::strcmp(argv[i], "--verify") == 0) {
      verify = true;
    } else if (std::strcmp(argv[i], "--help") == 0 || std::strcmp(argv[i], "-h") == 0) {
      std::printf("usage: granulard rebuild --db FILE [--verify]\n"
                  "  Drops and rebuilds runs, series, samples, sample_blocks and event rows (avalanches) from the\n"
                  "  events table. --verify: fail if the rebuilt tables differ from the old ones.\n");
      return 0;
    } else {
      std::fprintf(stderr, "granulard rebuild: unexpected argument '%s' (see --help)\n", argv[i]);
      return 2;
    }
  }
  if (db.empty()) {
    std::fprintf(stderr, "granulard rebuild: --db FILE is required\n");
    return 2;
  }
  if (!std::filesystem::exists(db)) {  // Store::open would create an empty one
    std::fprintf(stderr, "granulard rebuild: no database at '%s'\n", db.c_str());
    return 1;
  }
  try {
    auto store = storage::Store::open(db, store_options());  // migrates an older file first
    std::vector<std::string> before;
    if (verify) before = storage::dump_projections(db);
    const auto t0 = std::chrono::steady_clock::now();
    store->rebuild_projections();
    const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    const auto events = store->events("", 0, 0).size();
    std::printf("rebuilt projections of %s from %zu events in %.2f s\n", db.c_str(), events, s);
    if (verify) {
      const auto after = storage::dump_projections(db);
      std::size_t differ = 0, first = 0;
      const std::size_t n = std::max(before.size(), after.size());
      for (std::size_t i = 0; i < n; ++i) {
        const bool same = i < before.size() && i < after.size() && before[i] == after[i];
        if (!same && differ++ == 0) first = i;
      }
      if (differ) {
        std::fprintf(stderr, "granulard rebuild: %zu of %zu projection rows differ (first at row %zu)\n", differ, n, first);
        return 1;
      }
      std::printf("verified: %zu projection rows identical before and after\n", after.size());
    }
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "granulard rebuild: %s\n", e.what());
    return 1;
  }
}

}  // namespace granular::service
