// Command-line parsing shared by `granulard serve` and the API benchmark.
#pragma once

#include <optional>
#include <string>

#include "granular/service/daemon.hpp"

namespace granular::service {

/// Parses serve's flags into `out`. Returns an error message, or nullopt. Sets `help`.
std::optional<std::string> parse_serve_args(int argc, char** argv, DaemonOptions& out, bool& help);
extern const char* const kServeUsage;

}  // namespace granular::service
