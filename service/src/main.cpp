// granulard: one binary, subcommands. Thin: parsing and dispatch only.
#include <cstdio>
#include <cstring>
#include <string_view>

#include "granular/bench/bench.hpp"
#include "commands.hpp"

namespace {

struct Command {
  std::string_view name;
  int (*run)(int, char**);
  std::string_view help;
  bool bench = false;  ///< a benchmark: `granulard bench <name>`
};

// One table: the commands, then the benchmarks (listed under their own heading by usage).
constexpr Command kCommands[] = {
    {"serve", granular::service::cmd_serve, "run the HTTP/JSON daemon"},
    {"run", granular::service::cmd_run, "run a scene file offline and print its summary"},
    {"rebuild", granular::service::cmd_rebuild, "rebuild the database projections from events"},
    {"reproduce", granular::service::cmd_reproduce, "reproduce the paper's figures and table"},
    {"worker", granular::service::cmd_worker, "one run of a Slurm job (started by serve --executor slurm)"},
    {"throughput", granular::bench::bench_throughput, "engine sphere-steps per second", true},
    {"store", granular::bench::bench_store, "event store append and read rates", true},
    {"api", granular::bench::bench_api, "HTTP latency with and without live streams", true},
    {"accuracy", granular::bench::bench_accuracy, "integrator error against cost", true},
    {"stability", granular::bench::bench_stability, "stable regions of the integrators", true},
    {"peers", granular::bench::bench_peers, "granulard against LAMMPS on the same drum", true},
    {"stored", granular::bench::bench_stored, "N steps of a stored run from its checkpoint", true},
};

void list(FILE* out, bool bench) {
  for (const auto& c : kCommands)
    if (c.bench == bench) std::fprintf(out, "  %-10.*s %.*s\n", int(c.name.size()), c.name.data(), int(c.help.size()), c.help.data());
}

int usage(FILE* out) {
  std::fprintf(out, "usage: granulard <command> [options]   (granulard <command> --help)\n\ncommands:\n");
  list(out, false);
  std::fprintf(out, "  %-10s %s\n\nbenchmarks (granulard bench <name> [--json]):\n", "bench", "benchmarks, see below");
  list(out, true);
  return out == stderr ? 2 : 0;
}

int dispatch(bool bench, int argc, char** argv) {
  for (const auto& c : kCommands)
    if (c.bench == bench && c.name == argv[0]) return c.run(argc, argv);
  std::fprintf(stderr, "granulard: unknown command '%s'\n", argv[0]);
  return usage(stderr);
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) return usage(stderr);
  const std::string_view first = argv[1];
  if (first == "--help" || first == "-h" || first == "help") return usage(stdout);
  if (first == "bench") {
    if (argc < 3) return usage(stderr);
    return dispatch(true, argc - 2, argv + 2);
  }
  return dispatch(false, argc - 1, argv + 1);
}
