// The benchmarks' command lines: options by name, each with a setter, so a benchmark
// declares its options once. Private to bench/.
#pragma once

#include <cstdio>
#include <cstring>
#include <functional>
#include <initializer_list>
#include <cstdlib>
#include <optional>
#include <string>
#include <type_traits>

namespace granular::bench {

struct CliOption {
  const char* name;
  /// Takes the option's value (nullptr for a flag); false refuses it (shown as incomplete).
  std::function<bool(const char*)> set;
  bool flag = false;
};

/// A flag that sets `into` to true.
inline CliOption flag_option(const char* name, bool& into) {
  return {name, [&into](const char*) { return into = true; }, true};
}
/// An option whose value is kept as text.
inline CliOption text_option(const char* name, std::string& into) {
  return {name, [&into](const char* v) { return into = v, true; }};
}
/// An option whose value is a number (atol for integers, atof otherwise, as before).
template <class T>
CliOption number_option(const char* name, T& into) {
  return {name, [&into](const char* v) {
            if constexpr (std::is_integral_v<T>) into = static_cast<T>(std::atol(v));
            else into = static_cast<T>(std::atof(v));
            return true;
          }};
}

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
