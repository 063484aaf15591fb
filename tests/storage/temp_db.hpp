// A fresh directory per test for the database file (and its -wal, -shm siblings).
#pragma once

#include <unistd.h>

#include <filesystem>
#include <string>

namespace granular::storage::testing {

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
