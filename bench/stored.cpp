// `granulard bench stored --db FILE [--run ID] [--back K] [--steps N] [--threads T] [--json]`
//
// The cost of a stored run's own state: restores a run's checkpoint from a database (the
// newest, or K before it) and times N steps of it, as its scene drives them (walls turning,
// observables sampled), on T threads. A turning bed of fig. 2's drum is hours of pouring and
// settling away from any packing the throughput bench builds, and its cost a step (contacts,
// solver iterations) is not theirs; this times exactly that state, repeatably, for profilers
// and for A/B comparisons of two builds. Nothing is written to the database.
#include <algorithm>
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <exception>
#include <filesystem>
#include <optional>
#include <string>

#include <nlohmann/json.hpp>

#include "granular/api/request.hpp"
#include "granular/bench/bench.hpp"
#include "granular/engine/simulation.hpp"
#include "granular/scenes/scenario.hpp"
#include "granular/storage/store.hpp"
#include "cli.hpp"

namespace granular::bench {

namespace {

// The newest run of the database that has a checkpoint (the listing is newest first).
std::optional<std::string> newest_run_with_checkpoint(storage::Store& store) {
  storage::RunFilter filter;
  filter.page_size = 200;
  for (;;) {
    const storage::RunPage page = store.list_runs(filter);
    for (const storage::RunRow& r : page.runs)
      if (store.latest_checkpoint(r.id)) return r.id;
    if (page.next_page_token.empty()) return std::nullopt;
    filter.page_token = page.next_page_token;
  }
}

// FNV-1a over the bytes of the grain spheres' positions and velocities at the end: two
// builds that print the same hash ran the same bits (a change meant to keep them, checked).
std::uint64_t state_hash(const engine::Simulation& sim) {
  std::uint64_t h = 1469598103934665603ull;
  for (auto span : {sim.x(), sim.y(), sim.vx(), sim.vy()})
    for (const double v : span) {
      unsigned char bytes[sizeof(double)];
      std::memcpy(bytes, &v, sizeof v);
      for (unsigned char b : bytes) h = (h ^ b) * 1099511628211ull;
    }
  return h;
}

}  // namespace

int bench_stored(int argc, char** argv) {
  std::string db, run_id;
  int back = 0, threads = 0;
  std::uint64_t steps = 1000;
  bool json = false;
  auto usage = [](std::FILE* f) {
    std::fprintf(f,
                 "usage: granulard bench stored --db FILE [--run ID] [--back K (0)] [--steps N (1000)]\n"
                 "         [--threads T (the run's)] [--json]\n"
                 "  restores a stored run from its newest checkpoint (or K before it) and times N steps of\n"
                 "  it as its scene runs them: the cost a step of that very state (e.g. a turning bed),\n"
                 "  with implicit_damping's CG iterations. Without --run: the newest run with a\n"
                 "  checkpoint. The database is only read. The state hash (FNV-1a of the grain spheres'\n"
                 "  positions and velocities at the end) tells whether two builds ran the same bits.\n");
  };
  if (auto stop = parse_cli(argc, argv, "stored",
                            {text_option("--db", db), text_option("--run", run_id), number_option("--back", back),
                             number_option("--steps", steps), number_option("--threads", threads),
                             flag_option("--json", json)},
                            usage))
    return *stop;
  auto fail = [](const std::string& why) {
    std::fprintf(stderr, "granulard bench stored: %s\n", why.c_str());
    return 2;
  };
  if (db.empty()) return fail("--db FILE is required");
  if (back < 0) return fail("--back must be >= 0");
  if (threads < 0 || threads > 256) return fail("--threads must be in [1, 256]");
  if (steps == 0 || steps > 100000000) return fail("--steps must be in [1, 1e8]");
  if (!std::filesystem::exists(db)) return fail("no database at '" + db + "'");
  try {
    auto store = storage::Store::open(db);
    if (run_id.empty()) {
      auto newest = newest_run_with_checkpoint(*store);
      if (!newest) return fail("no run in '" + db + "' has a checkpoint");
      run_id = *newest;
    }
    const auto row = store->run(run_id);
    if (!row) return fail("no run '" + run_id + "' in '" + db + "'");
    const auto cp = store->checkpoint_back(run_id, back);
    if (!cp) return fail("run '" + run_id + "' has no checkpoint " + std::to_string(back) + " back");
    auto params = api::params_from_json(nlohmann::json::parse(row->params));
    if (threads > 0) params.threads = threads;
    scenes::ScenarioRun run = scenes::ScenarioRun::restore(params, cp->blob);
    if (run.finished())
      return fail("run '" + run_id + "' had ended at this checkpoint (step " + std::to_string(cp->step) +
                  "): --back 1 takes the one before");
    const engine::Simulation& sim = run.simulation();
    const engine::SolverStats before = sim.solver_stats();
    const std::uint64_t step0 = sim.step_count();
    const std::size_t rebuilds0 = sim.neighbor_rebuilds();
    const auto t0 = std::chrono::steady_clock::now();
    const std::clock_t c0 = std::clock();
    std::string stopped;
    while (sim.step_count() - step0 < steps && !run.finished()) {
      const auto st = run.advance(steps - (sim.step_count() - step0));
      if (!st.ok) {
        stopped = st.reason;
        break;
      }
      run.drain_samples(), run.drain_events(), run.drain_frames();  // as a driver would: bounded
    }
    const double cpu = static_cast<double>(std::clock() - c0) / CLOCKS_PER_SEC;
    const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    const engine::SolverStats after = sim.solver_stats();
    const std::uint64_t ran = sim.step_count() - step0;
    const double per_step = ran > 0 ? secs / static_cast<double>(ran) : 0.0;
    const double cg = ran > 0 ? static_cast<double>(after.cg_iterations - before.cg_iterations) / static_cast<double>(ran) : 0.0;
    nlohmann::json out = {{"benchmark", "stored"},
                          {"engine", std::string(engine::engine_version())},
                          {"note", "wall-clock timings on a shared machine"},
                          {"run", run_id},
                          {"scenario", row->scenario},
                          {"checkpoint_step", cp->step},
                          {"checkpoint_sim_time", cp->sim_time},
                          {"scheme", std::string(engine::scheme_name(sim.config().integrator.scheme))},
                          {"threads", params.threads},
                          {"spheres", sim.sphere_count()},
                          {"wall_spheres", sim.wall_sphere_count()},
                          {"dt", sim.dt()},
                          {"steps", ran},
                          {"seconds", secs},
                          {"cpu_seconds", cpu},
                          {"ms_per_step", 1e3 * per_step},
                          {"cpu_ms_per_step", ran > 0 ? 1e3 * cpu / static_cast<double>(ran) : 0.0},
                          {"cg_per_step", cg},
                          {"contacts_per_sphere",
                           static_cast<double>(sim.contact_count()) / std::max<double>(1.0, static_cast<double>(sim.sphere_count()))},
                          {"neighbor_rebuilds", sim.neighbor_rebuilds() - rebuilds0},
                          {"state_hash", [&] {
                             char hex[17];
                             std::snprintf(hex, sizeof hex, "%016llx", static_cast<unsigned long long>(state_hash(sim)));
                             return std::string(hex);
                           }()},
                          {"stopped", stopped}};
    if (json) {
      std::printf("%s\n", out.dump(2).c_str());
    } else {
      std::printf("run %s (%s) from step %lld, t = %.6g: %llu steps of %s on %d thread(s), %zu spheres\n"
                  "  %.3f ms a step (CPU %.3f ms), %.2f CG iterations a step, %.2f contacts a sphere, state %s\n",
                  run_id.c_str(), row->scenario.c_str(), static_cast<long long>(cp->step), cp->sim_time,
                  static_cast<unsigned long long>(ran), out["scheme"].get<std::string>().c_str(), params.threads,
                  sim.sphere_count(), 1e3 * per_step, out["cpu_ms_per_step"].get<double>(), cg,
                  out["contacts_per_sphere"].get<double>(), out["state_hash"].get<std::string>().c_str());
      if (!stopped.empty()) std::printf("  stopped: %s\n", stopped.c_str());
    }
    return stopped.empty() ? 0 : 1;
  } catch (const std::exception& e) {
    return fail(e.what());
  }
}

}  // namespace granular::bench
