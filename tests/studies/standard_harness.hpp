// The standard preset's plan and report in a test: reproduce into a fresh folder with a runner
// that runs nothing, or one that makes up the runs' summaries.
#pragma once

#include <gtest/gtest.h>

#include <filesystem>
#include <functional>
#include <sstream>
#include <string>
#include <unistd.h>
#include <vector>

#include "granular/studies/pool.hpp"
#include "granular/studies/reproduce.hpp"

namespace granular::studies::testing {

/// reproduce --preset standard --only `only` with `runner` into a fresh folder, which
/// `inspect` sees before it is removed; the exit status, and the log into `log`.
inline int reproduce_standard(const std::vector<std::string>& only, PlanRunner runner, std::string& log,
                              const std::function<void(const std::filesystem::path&)>& inspect = {}) {
  const auto dir = std::filesystem::temp_directory_path() / ("granular-studies-standard-" + std::to_string(::getpid()));
  std::filesystem::remove_all(dir);
  ReproduceOptions o;
  o.preset = "standard";
  o.out_dir = dir.string();
  o.only = only;
  o.runner = std::move(runner);
  std::ostringstream out;
  const int status = reproduce(o, out);
  log = out.str();
  if (inspect) inspect(dir);
  std::filesystem::remove_all(dir);
  return status;
}

/// The standard plan's jobs (of `only`), captured by a runner that runs none.
inline std::vector<Job> standard_jobs(const std::vector<std::string>& only, std::string* log_out = nullptr) {
  std::vector<Job> seen;
  std::string log;
  EXPECT_EQ(reproduce_standard(only, [&](const std::vector<Job>& jobs, const std::function<void(std::size_t, const RunOutput&)>&) {
              seen = jobs;
              return std::vector<RunOutput>(jobs.size());
            }, log), 3) << log;
  if (log_out) *log_out = log;
  return seen;
}

}  // namespace granular::studies::testing
