// granulard run SCENE.json [--db FILE]: one run offline. With --db it is recorded like a
// daemon run (events, samples, checkpoints); without, it runs in memory. Prints the
// summary JSON on stdout; exit 0 when the run succeeded, 1 when it failed, 2 on bad input.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <thread>

#include "commands.hpp"
#include "granular/api/request.hpp"
#include "granular/engine/simulation.hpp"
#include "granular/service/daemon.hpp"
#include "granular/service/event_types.hpp"

namespace granular::service {

int cmd_run(int argc, char** argv) {
  using nlohmann::json;
  std::string scene, db;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--help" || a == "-h") {
      std::puts("usage: granulard run SCENE.json [--db FILE]\n"
                "  SCENE.json is a POST /runs body, e.g. {\"scenario\": \"drum\", \"preset\": \"quick\"}");
      return 0;
    }
    if (a == "--db" && i + 1 < argc)
      db = argv[++i];
    else if (scene.empty() && a.rfind("--", 0) != 0)
      scene = a;
    else {
      std::fprintf(stderr, "granulard run: unexpected argument %s (see --help)\n", a.c_str());
      return 2;
    }
  }
  if (scene.empty()) {
    std::fprintf(stderr, "granulard run: missing SCENE.json (see --help)\n");
    return 2;
  }
  std::ifstream in(scene, std::ios::binary);
  if (!in) {
    std::fprintf(stderr, "granulard run: cannot read %s\n", scene.c_str());
    return 2;
  }
  std::stringstream buf;
  buf << in.rdbuf();
  api::RunLimits limits;
  limits.max_grains = 1 << 30;
  // Offline the machine is the user's own: its cores are the thread limit (one by default),
  // and no setup bound stands between a user and the scene they asked for.
  limits.max_threads = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  limits.default_threads = 1;
  limits.threads_source = "the cores of this machine";
  limits.max_wall_spheres = limits.max_spheres = limits.max_setup_seconds = limits.max_setup_bytes = 1e300;
  const auto parsed = api::parse_run_request(buf.str(), limits);
  if (const auto* p = std::get_if<api::Problem>(&parsed)) {
    std::fprintf(stderr, "granulard run: %s: %s\n", scene.c_str(), p->detail.c_str());
    return 2;
  }
  const auto& request = std::get<api::ParsedRequest>(parsed);

  try {
    if (!db.empty()) {
      auto store = storage::Store::open(db, store_options());
      SchedulerOptions so;
      so.probe_cost = false;  // nothing here is estimated
      // The scheduler grants a run at most threads_per_run (the daemon's flag, default 1): the
      // request's own threads, already bounded by the cores, or it ran on one thread while its
      // stored params said more.
      so.threads_per_run = limits.max_threads;
      Scheduler sched(*store, so);
      sched.start();
      const auto id = sched.submit(request);
      if (!id) return 1;
      for (;;) {
        const auto row = store->run(*id);
        if (row && api::is_terminal_status(row->status)) {
          sched.stop();
          const json out = {{"id", *id}, {"status", row->status}, {"param_hash", row->param_hash},
                            {"summary", json::parse(row->summary.empty() ? "{}" : row->summary)},
                            {"failure_reason", row->failure_reason}};
          std::puts(out.dump(2).c_str());
          return row->status == "succeeded" ? 0 : 1;
        }
        std::this_thread::sleep_for(std::chrono::milliseconds(100));
      }
    }
    auto built = scenes::ScenarioRun::build(request.params);
    if (auto* e = std::get_if<scenes::BuildError>(&built)) {
      std::fprintf(stderr, "granulard run: %s: %s\n", e->pointer.c_str(), e->message.c_str());
      return 2;
    }
    auto& run = std::get<scenes::ScenarioRun>(built);
    const auto t0 = std::chrono::steady_clock::now();
    engine::StepStatus status;
    while (!run.finished() && status.ok) {
      status = run.advance(10000);
      run.drain_samples();
      run.drain_events();
    }
    json summary = json::object();
    for (const auto& [k, v] : run.summary()) summary[k] = v;
    json out = {{"status", status.ok ? "succeeded" : "failed"},
                {"param_hash", request.param_hash},
                {"params", request.resolved},
                {"summary", summary},
                {"wall_seconds", std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count()}};
    if (!status.ok) out["failure_reason"] = status.reason;
    std::puts(out.dump(2, ' ', false, json::error_handler_t::replace).c_str());
    return status.ok ? 0 : 1;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "granulard run: %s\n", e.what());
    return 1;
  }
}

}  // namespace granular::service
