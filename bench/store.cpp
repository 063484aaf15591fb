// `granulard bench store [--json] [--samples N] [--batch B] [--dir D]`: event append
// rate (durable and not, one and four writers), sample write rate with batching, and
// reads of an N-sample series, raw and downsampled to 1000 buckets.
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <filesystem>
#include <string>
#include <thread>
#include <vector>

#include "granular/bench/bench.hpp"
#include "granular/storage/inspect.hpp"
#include "granular/storage/store.hpp"

namespace granular::bench {
namespace {

using Clock = std::chrono::steady_clock;
using storage::SampleRow;
using storage::Store;

double seconds_since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

std::int64_t start_run(Store& s, const std::string& id) {
  s.append(id, 0, "submitted",
           R"({"params":{"scenario":"drum","grains":{"model":"composite","count":300}},"seed":1,"engine_version":"bench","param_hash":"bench"})");
  return s.append(id, 1, "started", "{}").version;
}

// Process CPU time (all threads): less sensitive than wall time to other load.
double cpu_seconds() { return static_cast<double>(std::clock()) / CLOCKS_PER_SEC; }

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

}  // namespace

int bench_store(int argc, char** argv) {
  bool json = false;
  long n_samples = 1000000, batch = 10000;
  std::string dir_arg;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--json") json = true;
    else if (a == "--samples" && i + 1 < argc) n_samples = std::atol(argv[++i]);
    else if (a == "--batch" && i + 1 < argc) batch = std::atol(argv[++i]);
    else if (a == "--dir" && i + 1 < argc) dir_arg = argv[++i];
    else {
      std::fprintf(stderr, "usage: granulard bench store [--json] [--samples N] [--batch B] [--dir D]\n");
      return a == "--help" ? 0 : 2;
    }
  }
  if (n_samples < 1000 || batch < 1) {
    std::fprintf(stderr, "granulard bench store: need --samples >= 1000 and --batch >= 1\n");
    return 2;
  }
  std::string templ = ((dir_arg.empty() ? std::filesystem::temp_directory_path() : std::filesystem::path(dir_arg)) /
                       "granular-bench-store-XXXXXX").string();
  if (!::mkdtemp(templ.data())) {
    std::perror("granulard bench store: mkdtemp");
    return 1;
  }
  const std::filesystem::path dir = templ;
  const std::string path = (dir / "bench.db").string();
  int rc = 0;
  try {
    auto store = Store::open(path);

    // 1. Events: progress (synchronous=NORMAL) and cancel_requested (durable, FULL).
    constexpr int kEvents = 2000, kDurable = 200;
    auto v = start_run(*store, "events");
    auto t0 = Clock::now();
    for (int i = 0; i < kEvents; ++i)
      v = store->append("events", v, "progress", "{\"step\":" + std::to_string(i) + ",\"fraction\":0.5}").version;
    const double progress_rate = kEvents / seconds_since(t0);
    t0 = Clock::now();
    for (int i = 0; i < kDurable; ++i) v = store->append("events", v, "cancel_requested", "{}").version;
    const double durable_rate = kDurable / seconds_since(t0);
    // Four writers at once: the writer thread commits what queued up together.
    constexpr int kThreads = 4;
    std::vector<std::thread> threads;
    t0 = Clock::now();
    for (int t = 0; t < kThreads; ++t)
      threads.emplace_back([&, t] {
        const std::string id = "events" + std::to_string(t);
        auto w = start_run(*store, id);
        for (int i = 0; i < kEvents / kThreads; ++i) w = store->append(id, w, "progress", "{\"step\":1}").version;
      });
    for (auto& th : threads) th.join();
    const double grouped_rate = (kEvents + 2 * kThreads) / seconds_since(t0);

    // 2. Samples: one observable, n_samples in batches, t = i * dt.
    v = start_run(*store, "samples");
    std::vector<SampleRow> rows;
    rows.reserve(static_cast<std::size_t>(batch));
    t0 = Clock::now();
    const double cpu0 = cpu_seconds();
    for (long i = 0; i < n_samples;) {
      rows.clear();
      for (long j = 0; j < batch && i < n_samples; ++j, ++i)
        rows.push_back({"theta_deg", static_cast<double>(i) * 1e-3, 30.0 + 5.0 * std::sin(static_cast<double>(i) * 1e-4)});
      v = store->append_samples("samples", v, rows).version;
    }
    const double write_s = seconds_since(t0);
    const double write_cpu_s = cpu_seconds() - cpu0;
    // Small batches, for contrast: 100 samples per event.
    auto vs = start_run(*store, "small");
    constexpr long kSmall = 100000;
    t0 = Clock::now();
    for (long i = 0; i < kSmall;) {
      rows.clear();
      for (long j = 0; j < 100; ++j, ++i) rows.push_back({"x", static_cast<double>(i), 1.0});
      vs = store->append_samples("small", vs, rows).version;
    }
    const double small_rate = kSmall / seconds_since(t0);

    // 3. Reads (median of 5).
    std::vector<double> raw_ms, bucket_ms, bucket_cpu_ms;
    std::size_t raw_n = 0, bucket_n = 0;
    for (int rep = 0; rep < 5; ++rep) {
      t0 = Clock::now();
      raw_n = store->series("samples", "theta_deg", std::nullopt, std::nullopt).size();
      raw_ms.push_back(1e3 * seconds_since(t0));
      t0 = Clock::now();
      const double c0 = cpu_seconds();
      bucket_n = store->series_buckets("samples", "theta_deg", std::nullopt, std::nullopt, 1000).size();
      bucket_ms.push_back(1e3 * seconds_since(t0));
      bucket_cpu_ms.push_back(1e3 * (cpu_seconds() - c0));
    }
    // 4. Rebuild of everything above from the events.
    t0 = Clock::now();
    store->rebuild_projections();
    const double rebuild_s = seconds_since(t0);
    store.reset();
    const auto db_bytes = std::filesystem::file_size(path);

    const double sample_rate = static_cast<double>(n_samples) / write_s;
    if (json) {
      std::printf(
          "{\"bench\":\"store\",\"sqlite\":\"%s\",\"events_per_s\":%.0f,\"durable_events_per_s\":%.0f,"
          "\"events_per_s_4_writers\":%.0f,\"samples\":%ld,\"batch\":%ld,\"samples_per_s\":%.0f,"
          "\"samples_per_s_batch_100\":%.0f,\"read_series_ms\":%.1f,\"read_series_points\":%zu,"
          "\"read_buckets_ms\":%.2f,\"read_buckets_cpu_ms\":%.2f,\"samples_per_cpu_s\":%.0f,\"buckets\":%zu,\"rebuild_s\":%.2f,\"db_bytes\":%ju,"
          "\"targets\":{\"samples_per_s_min\":100000,\"read_buckets_ms_max\":50},"
          "\"targets_met\":%s}\n",
          storage::sqlite_version().c_str(), progress_rate, durable_rate, grouped_rate, n_samples, batch, sample_rate,
          small_rate, median(raw_ms), raw_n, median(bucket_ms), median(bucket_cpu_ms),
          static_cast<double>(n_samples) / write_cpu_s, bucket_n, rebuild_s,
          static_cast<std::uintmax_t>(db_bytes),
          sample_rate >= 1e5 && median(bucket_ms) < 50 ? "true" : "false");
    } else {
      std::printf("store bench (SQLite %s, %s)\n", storage::sqlite_version().c_str(), path.c_str());
      std::printf("  events/s, progress (synchronous=NORMAL)  %10.0f\n", progress_rate);
      std::printf("  events/s, durable (synchronous=FULL)     %10.0f\n", durable_rate);
      std::printf("  events/s, 4 writers (group commit)       %10.0f\n", grouped_rate);
      std::printf("  samples/s, batches of %-6ld             %10.0f   (target >= 1e5)\n", batch, sample_rate);
      std::printf("  samples per CPU second (all threads)     %10.0f\n", static_cast<double>(n_samples) / write_cpu_s);
      std::printf("  samples/s, batches of 100                %10.0f\n", small_rate);
      std::printf("  read %zu-sample series                %8.1f ms\n", raw_n, median(raw_ms));
      std::printf("  read it in %zu buckets (min/max/mean/last) %6.2f ms (target < 50), %.2f ms CPU\n", bucket_n,
                  median(bucket_ms), median(bucket_cpu_ms));
      std::printf("  rebuild all projections                  %8.2f s\n", rebuild_s);
      std::printf("  database size                            %8.1f MB\n", static_cast<double>(db_bytes) / 1e6);
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "granulard bench store: %s\n", e.what());
    rc = 1;
  }
  std::error_code ec;
  std::filesystem::remove_all(dir, ec);
  return rc;
}

}  // namespace granular::bench
