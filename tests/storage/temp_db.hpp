// A fresh directory per test for the database file (and its -wal, -shm siblings).
#pragma once

#include <unistd.h>

#include <filesystem>
#include <string>

#include "granular/storage/store.hpp"

namespace granular::storage::testing {

/// The declarations of the types these tests append beyond the lifecycle, as the daemon
/// makes them (service/src/event_types.cpp): warning, and the heap's avalanche with its table.
inline StoreOptions declared_types(StoreOptions o = {}) {
  o.event_types = {{"warning", "", {"running"}, "", false, Projection::none, {}, {}},
                   {"avalanche", "", {"running"}, "", false, Projection::row, "avalanches", {"size_grains", "mass"}}};
  return o;
}

class TempDb {
 public:
  TempDb() {
    std::string templ = (std::filesystem::temp_directory_path() / "granular-store-XXXXXX").string();
    dir_ = ::mkdtemp(templ.data());
    path_ = (dir_ / "runs.db").string();
  }
  ~TempDb() {
    std::error_code ec;
    std::filesystem::remove_all(dir_, ec);
  }
  TempDb(const TempDb&) = delete;
  TempDb& operator=(const TempDb&) = delete;
  const std::string& path() const { return path_; }

 private:
  std::filesystem::path dir_;
  std::string path_;
};

}  // namespace granular::storage::testing
