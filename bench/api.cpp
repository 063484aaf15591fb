// granulard bench api [--json] [--requests N]: HTTP latency of GET /runs/{id} with 0 and 32
// live SSE streams, submit rate, paper-preset dry runs, and observable fetches (raw and
// downsampled) from an in-process daemon on a loopback port with a temporary database.
// Targets: status p99 < 5 ms with 32 streams; dry run p99 < 50 ms.
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <limits>
#include <string>
#include <thread>
#include <vector>

#include <httplib.h>
#include <nlohmann/json.hpp>

#include "granular/bench/bench.hpp"
#include "granular/service/daemon.hpp"
#include "granular/engine/simulation.hpp"

namespace granular::bench {
namespace {

using nlohmann::json;
using Clock = std::chrono::steady_clock;

json stats_ms(std::vector<double> ms) {
  if (ms.empty()) return json{{"n", 0}};
  std::sort(ms.begin(), ms.end());
  auto q = [&](double p) { return ms[std::min(ms.size() - 1, static_cast<std::size_t>(p * static_cast<double>(ms.size())))]; };
  double sum = 0;
  for (double v : ms) sum += v;
  return {{"n", ms.size()}, {"p50", q(0.50)}, {"p99", q(0.99)}, {"max", ms.back()},
          {"mean", sum / static_cast<double>(ms.size())}};
}

double since_ms(Clock::time_point t) { return std::chrono::duration<double, std::milli>(Clock::now() - t).count(); }

json tiny_drum(double sim_time, std::uint64_t seed) {
  return {{"scenario", "drum"},
          {"preset", "quick"},
          {"seed", seed},
          {"grains", {{"model", "composite"}, {"count", 20}}},
          {"drum", {{"diameter", 50}, {"omega", 0.05}, {"settle_max_time", 0.5}}},
          {"duration", {{"sim_time", sim_time}}}};
}

std::vector<double> time_gets(httplib::Client& c, const std::string& path, int n) {
  std::vector<double> ms;
  ms.reserve(static_cast<std::size_t>(n));
  for (int i = 0; i < n; ++i) {
    const auto t0 = Clock::now();
    auto r = c.Get(path.c_str());
    const double dt = since_ms(t0);
    if (!r || r->status != 200) {
      std::fprintf(stderr, "bench api: GET %s failed\n", path.c_str());
      continue;
    }
    ms.push_back(dt);
  }
  return ms;
}

// A finished run with `n` samples of one observable, written straight into the store.
std::string seed_series(storage::Store& store, std::size_t n) {
  const std::string id = service::new_run_id();
  const auto parsed = api::parse_run_request(tiny_drum(1.0, 1).dump(), api::RunLimits{});
  const auto& req = std::get<api::ParsedRequest>(parsed);
  const json submitted = {{"params", req.resolved}, {"seed", 1}, {"engine_version", std::string(engine::engine_version())},
                          {"param_hash", req.param_hash}};
  auto v = store.append(id, 0, "submitted", submitted.dump()).version;
  v = store.append(id, v, "started", "{}").version;
  std::vector<storage::SampleRow> batch;
  for (std::size_t i = 0; i < n; ++i) {
    const double t = 0.001 * static_cast<double>(i);
    batch.push_back({"theta", t, 30.0 + 5.0 * std::sin(t)});
    if (batch.size() == 10000) {
      v = store.append_samples(id, v, batch).version;
      batch.clear();
    }
  }
  if (!batch.empty()) v = store.append_samples(id, v, batch).version;
  store.append(id, v, "completed", R"({"summary":{}})");
  return id;
}

}  // namespace

int bench_api(int argc, char** argv) {
  bool as_json = false;
  int requests = 1000;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--json") as_json = true;
    else if (a == "--requests" && i + 1 < argc) requests = std::max(10, std::atoi(argv[++i]));
    else if (a == "--help" || a == "-h") {
      std::puts("usage: granulard bench api [--json] [--requests N]");
      return 0;
    } else {
      std::fprintf(stderr, "granulard bench api: unknown argument %s\n", a.c_str());
      return 2;
    }
  }
  std::string tmpl = (std::filesystem::temp_directory_path() / "granulard-bench-api-XXXXXX").string();
  if (!mkdtemp(tmpl.data())) return 1;
  const std::filesystem::path dir = tmpl;
  json out;
  try {
    service::DaemonOptions o;
    o.port = 0;
    o.db = (dir / "bench.db").string();
    o.scheduler.workers = 1;
    o.scheduler.max_queued = 100000;
    o.api.max_streams = 32;
    o.api.heartbeat = std::chrono::milliseconds(1000);
    // The paper presets need more steps than the default --max-steps; a dry run over the
    // limit is refused only after its estimate, so lift it to time the whole answer.
    o.api.run_limits.max_steps = std::numeric_limits<std::uint64_t>::max();
    service::Daemon daemon(o);
    const int port = daemon.start();
    httplib::Client c("127.0.0.1", port);
    c.set_read_timeout(30, 0);

    // A run that stays live for the stream phase (the one worker runs it; cancelled later).
    const auto live = json::parse(c.Post("/runs", tiny_drum(1e4, 2).dump(), "application/json")->body)["id"].get<std::string>();
    for (int i = 0; i < 500; ++i) {
      auto r = c.Get(("/runs/" + live).c_str());
      if (r && json::parse(r->body)["status"] == "running") break;
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    const std::string status_path = "/runs/" + live;
    time_gets(c, status_path, 50);  // warm-up
    const auto s0 = time_gets(c, status_path, requests);

    std::atomic<bool> stop{false};
    std::atomic<int> connected{0};
    std::vector<std::thread> streams;
    for (int i = 0; i < 32; ++i)
      streams.emplace_back([&] {
        httplib::Client sc("127.0.0.1", port);
        sc.set_read_timeout(30, 0);
        bool first = true;
        sc.Get(("/runs/" + live + "/events").c_str(), {{"Accept", "text/event-stream"}}, [&](const char*, std::size_t) {
          if (first) {
            first = false;
            ++connected;
          }
          return !stop.load();
        });
      });
    for (int i = 0; i < 1000 && connected.load() < 32; ++i) std::this_thread::sleep_for(std::chrono::milliseconds(10));
    const int live_streams = connected.load();
    const auto s32 = time_gets(c, status_path, requests);
    stop = true;
    c.Post(("/runs/" + live + "/cancel").c_str());
    for (auto& t : streams) t.join();

    // Submit rate: queued runs (each is validated and estimated, then recorded durably).
    const int submits = std::max(20, requests / 20);
    std::vector<std::string> submitted;
    const auto t_submit = Clock::now();
    for (int i = 0; i < submits; ++i) {
      auto r = c.Post("/runs", tiny_drum(0.05, static_cast<std::uint64_t>(100 + i)).dump(), "application/json");
      if (r && r->status == 202) submitted.push_back(json::parse(r->body)["id"]);
    }
    const double submit_s = since_ms(t_submit) / 1000.0;
    for (const auto& id : submitted) c.Post(("/runs/" + id + "/cancel").c_str());

    // Dry runs of the paper presets (the estimate reads the parameters; nothing is built, no
    // engine step: target p99 < 50 ms), as many as --requests so the p99 is a 99th percentile.
    json dry;
    bool dry_met = true;
    for (const char* scenario : {"drum", "heap", "silo"}) {
      const std::string body = json{{"scenario", scenario}, {"preset", "paper"}}.dump();
      std::vector<double> ms;
      for (int i = 0; i < std::max(100, requests); ++i) {
        const auto t0 = Clock::now();
        auto r = c.Post("/runs?dry_run=true", body, "application/json");
        if (r && r->status == 200) ms.push_back(since_ms(t0));
      }
      dry[scenario] = stats_ms(ms);
      dry_met = dry_met && dry[scenario].value("p99", 1e9) < 50.0;
    }

    // Observable fetches over a 1e5-sample series.
    const std::size_t samples = 100000;
    const auto series_id = seed_series(daemon.store(), samples);
    const auto down = time_gets(c, "/runs/" + series_id + "/observables/theta?max_points=1000", std::max(20, requests / 10));
    const auto down_csv =
        time_gets(c, "/runs/" + series_id + "/observables/theta?max_points=1000&format=csv", std::max(20, requests / 10));
    const auto raw = time_gets(c, "/runs/" + series_id + "/observables/theta?format=csv", 10);
    daemon.stop();

    const json s32j = stats_ms(s32);
    out = {{"benchmark", "api"},
           {"requests_per_phase", requests},
           {"status_latency_ms", {{"streams_0", stats_ms(s0)}, {"streams_32", s32j}}},
           {"live_streams", live_streams},
           {"submit", {{"runs", submitted.size()}, {"seconds", submit_s},
                       {"per_second", submit_s > 0 ? static_cast<double>(submitted.size()) / submit_s : 0.0}}},
           {"observable_fetch_ms",
            {{"samples", samples},
             {"downsampled_1000_json", stats_ms(down)},
             {"downsampled_1000_csv", stats_ms(down_csv)},
             {"raw_csv", stats_ms(raw)}}},
           {"dry_run_paper_ms", dry},
           {"target", {{"p99_ms_with_32_streams", 5.0},
                       {"met", s32j.contains("p99") && s32j["p99"].get<double>() < 5.0 && live_streams == 32},
                       {"dry_run_p99_ms", 50.0},
                       {"dry_run_met", dry_met}}},
           {"hardware_concurrency", std::thread::hardware_concurrency()},
           {"engine_version", std::string(engine::engine_version())}};
  } catch (const std::exception& e) {
    std::fprintf(stderr, "granulard bench api: %s\n", e.what());
    std::filesystem::remove_all(dir);
    return 1;
  }
  std::filesystem::remove_all(dir);
  if (as_json) {
    std::puts(out.dump(2).c_str());
  } else {
    const auto& l = out["status_latency_ms"];
    std::printf("status GET p50/p99: %.3f/%.3f ms (0 streams), %.3f/%.3f ms (%d streams)\n",
                l["streams_0"].value("p50", 0.0), l["streams_0"].value("p99", 0.0), l["streams_32"].value("p50", 0.0),
                l["streams_32"].value("p99", 0.0), out["live_streams"].get<int>());
    std::printf("submit: %.1f runs/s\n", out["submit"]["per_second"].get<double>());
    const auto& d = out["dry_run_paper_ms"];
    std::printf("dry run, paper preset p50/p99: drum %.2f/%.2f ms, heap %.2f/%.2f ms, silo %.2f/%.2f ms\n",
                d["drum"].value("p50", 0.0), d["drum"].value("p99", 0.0), d["heap"].value("p50", 0.0),
                d["heap"].value("p99", 0.0), d["silo"].value("p50", 0.0), d["silo"].value("p99", 0.0));
    const auto& f = out["observable_fetch_ms"];
    std::printf("observable (1e5 samples): downsampled to 1000 p50 %.2f ms, raw CSV p50 %.1f ms\n",
                f["downsampled_1000_json"].value("p50", 0.0), f["raw_csv"].value("p50", 0.0));
  }
  return 0;
}

}  // namespace granular::bench
