// The benchmarks' command lines: options by name, each with a setter, so a benchmark
// declares its options once. Private to bench/.
#pragma once

#include <cstdio>
#include <cstring>
#include <functional>
#include <initializer_list>
#include <optional>

namespace granular::bench {

struct CliOption {
  const char* name;
  /// Takes the option's value (nullptr for a flag); false refuses it (shown as incomplete).
  std::function<bool(const char*)> set;
  bool flag = false;
};

/// Parses argv[1..] against `options`; --help and -h print the usage to stdout. Returns the
/// exit code when the benchmark must stop here (0 after --help, 2 for a bad option), or
/// nothing when every option was taken.
inline std::optional<int> parse_cli(int argc, char** argv, const char* command, std::initializer_list<CliOption> options,
                                    const std::function<void(std::FILE*)>& usage) {
  for (int i = 1; i < argc; ++i) {
    const char* a = argv[i];
    const CliOption* hit = nullptr;
    for (const CliOption& o : options)
      if (std::strcmp(a, o.name) == 0) hit = &o;
    bool ok = false;
    if (hit && hit->flag) ok = hit->set(nullptr);
    else if (hit && i + 1 < argc) ok = hit->set(argv[++i]);
    if (ok) continue;
    const bool help = std::strcmp(a, "--help") == 0 || std::strcmp(a, "-h") == 0;
    if (!help) std::fprintf(stderr, "granulard bench %s: unknown or incomplete option '%s'\n", command, a);
    usage(help ? stdout : stderr);
    return help ? 0 : 2;
  }
  return std::nullopt;
}

}  // namespace granular::bench
