// granulard reproduce [--preset quick|standard|paper|smoke] [--seeds N] [--workers N | --url URL [--token T]]
//                    [--only TAGS] [--budget-minutes M | --report-only] [--checkpoint-minutes M] [--dry-run] --out DIR
// Thin: parses options and calls granular::studies::reproduce (service/studies), with the
// daemon runner (reproduce_dispatch.cpp) when --url names a daemon.
#include <cstdio>
#include <cstdlib>
#include <iostream>
#include <string>
#include <string_view>

#include "commands.hpp"
#include "granular/studies/reproduce.hpp"
#include "reproduce_dispatch.hpp"

namespace granular::service {

namespace {
int usage(FILE* out) {
  std::fprintf(out,
               "usage: granulard reproduce [--preset quick|standard|paper|smoke] [--seeds N]\n"
               "                          [--workers N | --url URL [--token T]]\n"
               "                          [--only TAGS] [--budget-minutes M | --report-only] [--checkpoint-minutes M]\n"
               "                          [--dry-run] --out DIR\n"
               "  Runs the paper's experiments (drum Theta(t), Theta(Omega), heap growth, heap on a platform with\n"
               "  avalanches, Phi(S) at constant mass, LAMMPS cross-check) and writes SVG figures 2-6, CSV data\n"
               "  and results.md (the paper's numbers beside ours) into DIR. Each finished run is kept at once in\n"
               "  DIR/runs/<key>.json (key: hash of its experiment and every parameter); a later reproduce with the\n"
               "  same --out reuses every run whose file matches and runs only the rest, so a study resumes.\n"
               "  --preset   quick (default; a first look, about half an hour on 2 cores), standard (issue 15's\n"
               "             sizes and at least 5 seeds on the quick material; tens of hours: --dry-run prints\n"
               "             the cost of each part), paper (the paper's sizes; prints its estimated time first) or\n"
               "             smoke (a few runs of seconds that measure nothing: for tests)\n"
               "  --seeds    seeds per experiment point (default 3)\n"
               "  --workers  runs in parallel in this process, one engine thread each (default 2)\n"
               "  --url      submit the runs to the daemon at URL instead (granulard serve; its executor, local\n"
               "             or slurm, runs them and its --workers sets how many at once). Each run carries an\n"
               "             Idempotency-Key from its resolved request and seed, so a rerun after an interruption\n"
               "             reuses the runs submitted before; the report is built from the daemon's store\n"
               "  --token    the daemon's bearer token (default: $GRANULARD_TOKEN)\n"
               "  --only     comma-separated experiments: theta_omega, theta_stiffness, xi_map, heap_growth,\n"
               "             heap_platform, phi_shape, phi_shape_paper_y, lammps, units, paper_drum (standard: fig. 2\n"
               "             on the paper's material, implicit_damping) (default all; the report leaves the others empty)\n"
               "  --budget-minutes M  start no run after M minutes (local runs): the report is then written from\n"
               "             the runs done and says which parts are partial (exit status 3); rerun to go on\n"
               "  --report-only  write the report from DIR/runs/ and start no run (missing runs are listed as\n"
               "             for a budget, exit status 3)\n"
               "  --checkpoint-minutes M  local runs (refused with --url): every run in progress writes its checkpoint to\n"
               "             DIR/runs/<key>.partial every M minutes of wall time (default 5; 0: none), and a later\n"
               "             reproduce with the same --out resumes it from there (\"resumed <key> at t = ...\"), so a\n"
               "             run longer than a session finishes over several; a partial that does not match (other\n"
               "             run, other engine, corrupt) is reported and the run starts again\n"
               "  --dry-run  print the plan, the order the runs start in and the time estimate only\n");
  return out == stderr ? 2 : 0;
}
}  // namespace

int cmd_reproduce(int argc, char** argv) {
  studies::ReproduceOptions o;
  std::string url, token = std::getenv("GRANULARD_TOKEN") ? std::getenv("GRANULARD_TOKEN") : "";
  bool checkpoint_given = false;
  for (int i = 1; i < argc; ++i) {
    const std::string_view a = argv[i];
    auto value = [&](const char* name) -> const char* {
      if (i + 1 >= argc) {
        std::fprintf(stderr, "granulard reproduce: %s needs a value\n", name);
        return nullptr;
      }
      return argv[++i];
    };
    if (a == "--help" || a == "-h") return usage(stdout);
    if (a == "--dry-run") {
      o.dry_run = true;
    } else if (a == "--report-only") {
      o.report_only = true;
    } else if (a == "--budget-minutes") {
      const char* v = value(argv[i]);
      if (!v) return 2;
      char* end = nullptr;
      const double m = std::strtod(v, &end);
      if (!end || *end || !(m > 0) || m > 1e6) {
        std::fprintf(stderr, "granulard reproduce: --budget-minutes must be a number of minutes in (0, 1e6], got '%s'\n", v);
        return 2;
      }
      o.budget_minutes = m;
    } else if (a == "--checkpoint-minutes") {
      const char* v = value(argv[i]);
      if (!v) return 2;
      char* end = nullptr;
      const double m = std::strtod(v, &end);
      if (!end || *end || !(m >= 0) || m > 1e6) {
        std::fprintf(stderr, "granulard reproduce: --checkpoint-minutes must be a number of minutes in [0, 1e6], got '%s'\n", v);
        return 2;
      }
      o.checkpoint_minutes = m;
      checkpoint_given = true;
    } else if (a == "--preset" || a == "--seeds" || a == "--out" || a == "--workers" || a == "--only" ||
               a == "--url" || a == "--token") {
      const char* v = value(argv[i]);
      if (!v) return 2;
      if (a == "--preset") o.preset = v;
      else if (a == "--only") {
        std::string_view list = v;
        while (!list.empty()) {
          const auto comma = list.find(',');
          if (comma != 0) o.only.emplace_back(list.substr(0, comma));
          if (comma == std::string_view::npos) break;
          list.remove_prefix(comma + 1);
        }
      }
      else if (a == "--out") o.out_dir = v;
      else if (a == "--url") url = v;
      else if (a == "--token") token = v;
      else {
        char* end = nullptr;
        const long n = std::strtol(v, &end, 10);
        if (!end || *end || n < 1 || n > 64) {
          std::fprintf(stderr, "granulard reproduce: %s must be an integer in [1, 64], got '%s'\n", a.data(), v);
          return 2;
        }
        (a == "--seeds" ? o.seeds : o.workers) = static_cast<int>(n);
      }
    } else {
      std::fprintf(stderr, "granulard reproduce: unknown option '%s'\n", argv[i]);
      return usage(stderr);
    }
  }
  if (o.out_dir.empty() && !o.dry_run) {
    std::fprintf(stderr, "granulard reproduce: --out DIR is required\n");
    return usage(stderr);
  }
  if (o.out_dir.empty()) o.out_dir = ".";
  if (!url.empty()) {
    // The daemon checkpoints the runs it holds itself (and resumes them after a restart); a
    // period asked here would be silently ignored.
    if (checkpoint_given) {
      std::fprintf(stderr, "granulard reproduce: --checkpoint-minutes is for local runs; with --url the daemon "
                           "checkpoints its runs itself (serve --checkpoint-seconds)\n");
      return 2;
    }
    if (url.rfind("http://", 0) != 0) {  // httplib is built without TLS here
      std::fprintf(stderr, "granulard reproduce: --url must start with http://, got '%s'\n", url.c_str());
      return 2;
    }
    while (url.size() > 8 && url.back() == '/') url.pop_back();
    o.runner = daemon_runner(url, token, std::cout);
  }
  return studies::reproduce(o, std::cout);
}

}  // namespace granular::service
