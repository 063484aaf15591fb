#include "granular/service/scheduler.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <random>

#include "granular/service/event_types.hpp"
#include "granular/api/api.hpp"
#include "granular/api/volume.hpp"
#include "granular/engine/simulation.hpp"
#include "granular/scenes/scenario.hpp"
#include "granular/service/slurm.hpp"
#include "frames.hpp"
#include "run_driver.hpp"

namespace granular::service {
namespace {

using nlohmann::json;

}  // namespace

/// The local executor's sink: the run's records go straight into the store.
class StoreSink final : public RunSink {
 public:
  StoreSink(Scheduler& s, Scheduler::RunState& st, const std::string& id) : s_(s), st_(st), id_(id) {}
  std::optional<storage::Checkpoint> checkpoint_back(int back) override { return s_.store_.checkpoint_back(id_, back); }
  void discard_frames_after(std::int64_t step) override { s_.store_.discard_frames_after(id_, step); }
  double trajectory_bytes() override { return static_cast<double>(s_.store_.trajectory_info(id_).bytes); }
  void append(const std::string& type, const std::string& payload) override { s_.append(st_, id_, type, payload); }
  void append_samples(const std::vector<storage::SampleRow>& samples) override {
    std::lock_guard lock(st_.m);
    s_.took(st_, id_, s_.store_.append_samples(id_, st_.version, samples));
  }
  void put_checkpoint(const storage::Checkpoint& cp) override {
    std::lock_guard lock(st_.m);
    s_.took(st_, id_, s_.store_.put_checkpoint(id_, st_.version, cp));
  }
  void put_frames(const std::vector<storage::TrajectoryFrame>& frames) override { s_.store_.put_frames(id_, frames); }
  void publish_live(scenes::Frame frame) override { s_.live_->publish(id_, std::move(frame)); }

 private:
  Scheduler& s_;
  Scheduler::RunState& st_;
  const std::string& id_;
};

std::string new_run_id() {
  static std::mutex m;
  static std::mt19937_64 rng{std::random_device{}()};
  static std::uint64_t last_ms = 0;
  std::lock_guard lock(m);
  const auto ms = static_cast<std::uint64_t>(
      std::chrono::duration_cast<std::chrono::milliseconds>(std::chrono::system_clock::now().time_since_epoch()).count());
  last_ms = std::max(last_ms, ms);
  // 40 bits of milliseconds (sortable for ~35 years) and 24 random bits.
  const std::uint64_t v = ((last_ms & 0xFFFFFFFFFFULL) << 24) | (rng() & 0xFFFFFFULL);
  char buf[24];
  std::snprintf(buf, sizeof buf, "r%016llx", static_cast<unsigned long long>(v));
  return buf;
}

namespace {
/// Calls f(name, member) for each recording option: the one list of recording_options_*.
template <class Options, class F>
void each_recording_option(Options& o, F&& f) {
  f("checkpoint_steps", o.checkpoint_steps), f("checkpoint_seconds", o.checkpoint_seconds);
  f("progress_seconds", o.progress_seconds), f("sample_batch", o.sample_batch), f("chunk_seconds", o.chunk_seconds);
  f("max_trajectory_bytes", o.max_trajectory_bytes), f("max_samples_per_series", o.max_samples_per_series);
  f("max_run_bytes", o.max_run_bytes);
}
}  // namespace

json recording_options_to_json(const SchedulerOptions& o) {
  json j = json::object();
  each_recording_option(o, [&](const char* name, const auto& v) { j[name] = v; });
  return j;
}

void recording_options_from_json(const json& j, SchedulerOptions& o) {
  each_recording_option(o, [&](const char* name, auto& v) { j.at(name).get_to(v); });
}

Scheduler::Scheduler(storage::Store& store, SchedulerOptions options) : store_(store), options_(options) {
  if (options_.workers < 1) options_.workers = 1;
  live_ = std::make_unique<LiveFrames>();
  if (options_.slurm) jobs_ = std::make_unique<JobWatcher>(options_.slurm->poll_seconds);
}

std::shared_ptr<const scenes::Frame> Scheduler::live_frame(const std::string& run_id, bool& running) {
  return live_->get(run_id, running);
}

Scheduler::~Scheduler() { stop(); }

std::shared_ptr<Scheduler::RunState> Scheduler::track(const std::string& id, std::int64_t version,
                                                      std::int64_t last_seq) {
  auto st = std::make_shared<RunState>();
  st->version = version;
  runs_[id] = st;
  std::lock_guard lock(ev_mu_);
  last_seq_[id] = last_seq;
  return st;
}

void Scheduler::committed(const std::string& id, std::int64_t seq) {
  {
    std::lock_guard lock(ev_mu_);
    auto& s = last_seq_[id];
    s = std::max(s, seq);
  }
  ev_cv_.notify_all();
}

storage::EventRecord Scheduler::append(RunState& st, const std::string& id, const std::string& type,
                                       const std::string& payload) {
  std::lock_guard lock(st.m);
  return append_locked(st, id, type, payload);
}

storage::EventRecord Scheduler::append_locked(RunState& st, const std::string& id, const std::string& type,
                                              const std::string& payload) {
  return took(st, id, store_.append(id, st.version, type, payload));
}

const storage::EventRecord& Scheduler::took(RunState& st, const std::string& id, const storage::EventRecord& rec) {
  st.version = rec.version;
  committed(id, rec.seq);
  return rec;
}

void Scheduler::recover() {
  if (options_.slurm) return recover_slurm();
  std::lock_guard lock(mu_);
  for (const auto& id : store_.runs_with_status("running")) {
    const auto row = store_.run(id);
    if (!row) continue;
    const auto rec = store_.append(id, row->version, "interrupted",
                                   json{{"reason", "the daemon stopped without checkpointing (crash or kill)"}}.dump());
    std::fprintf(stderr, "granulard: run %s was left running; recorded as interrupted (seq %lld)\n", id.c_str(),
                 static_cast<long long>(rec.seq));
  }
  std::vector<storage::RunRow> pending;
  for (const char* status : {"interrupted", "queued"})
    for (const auto& id : store_.runs_with_status(status))
      if (auto row = store_.run(id)) pending.push_back(*row);
  std::sort(pending.begin(), pending.end(), [](const auto& a, const auto& b) {
    return a.created_ms != b.created_ms ? a.created_ms < b.created_ms : a.id < b.id;
  });
  for (const auto& row : pending) {
    auto st = track(row.id, row.version, row.last_seq);
    if (row.cancel_requested) {
      // The user asked for a cancel before the stop: honour it rather than resume.
      took(*st, row.id, store_.append(row.id, st->version, "cancelled", json{{"reason", "cancelled by request"}}.dump()));
      runs_.erase(row.id);
      continue;
    }
    queue_.push_back(row.id);
  }
  if (!queue_.empty()) std::fprintf(stderr, "granulard: %zu run(s) queued again after restart\n", queue_.size());
}

void Scheduler::start() {
  std::lock_guard lock(mu_);
  if (!workers_.empty()) return;
  for (int i = 0; i < options_.workers; ++i) workers_.emplace_back([this] { worker_loop(); });
  if (options_.probe_cost)
    cost_probe_ = std::thread([this] {
      auto m = scenes::probe_cost_model(&stopping_);
      if (!m) return;  // stopped while probing: the built-in model stays
      std::lock_guard cost_lock(cost_mu_);
      cost_ = *m;
    });
}

scenes::CostModel Scheduler::cost_model() {
  std::lock_guard lock(cost_mu_);
  return cost_ ? *cost_ : scenes::builtin_cost_model();
}

void Scheduler::begin_stop() {
  stopping_ = true;
  {
    std::lock_guard lock(mu_);
    for (auto& [id, st] : runs_) st->stop_build = true;  // a scene being built stops placing
  }
  cv_.notify_all();
  ev_cv_.notify_all();
}

void Scheduler::stop() {
  begin_stop();
  std::vector<std::thread> workers;
  {
    std::lock_guard lock(mu_);
    workers.swap(workers_);
  }
  for (auto& w : workers) w.join();
  if (cost_probe_.joinable()) cost_probe_.join();
}

std::optional<std::string> Scheduler::submit(const api::ParsedRequest& request) {
  std::lock_guard lock(mu_);
  if (queue_.size() >= options_.max_queued) return std::nullopt;
  const std::string id = new_run_id();
  auto st = track(id, 0, 0);
  const json payload = {{"params", request.resolved},
                        {"seed", request.params.seed},
                        {"engine_version", std::string(engine::engine_version())},
                        {"param_hash", request.param_hash}};
  try {
    append(*st, id, "submitted", payload.dump(-1, ' ', false, json::error_handler_t::replace));
  } catch (...) {
    runs_.erase(id);
    throw;
  }
  queue_.push_back(id);
  cv_.notify_one();
  return id;
}

api::CancelOutcome Scheduler::cancel(const std::string& run_id) {
  std::shared_ptr<RunState> st;
  {
    std::lock_guard lock(mu_);
    auto it = runs_.find(run_id);
    if (it == runs_.end()) {
      const auto row = store_.run(run_id);
      if (!row) return api::CancelOutcome::not_found;
      return api::CancelOutcome::already_terminal;  // not tracked = not queued nor running
    }
    st = it->second;
    auto q = std::find(queue_.begin(), queue_.end(), run_id);
    bool has_job = false;  // reattached after a restart, waiting for a thread: scancel first
    {
      std::lock_guard run_lock(st->m);
      has_job = !st->job_id.empty();
    }
    if (q != queue_.end() && !has_job) {
      // Still queued: it never runs, so it is cancelled right here.
      queue_.erase(q);
      append(*st, run_id, "cancel_requested", json{{"source", "api"}}.dump());
      append(*st, run_id, "cancelled", json{{"reason", "cancelled by request before it started"}}.dump());
      runs_.erase(run_id);
      return api::CancelOutcome::requested;
    }
  }
  std::lock_guard run_lock(st->m);
  const auto row = store_.run(run_id);
  if (!row) return api::CancelOutcome::not_found;
  if (api::is_terminal_status(row->status)) return api::CancelOutcome::already_terminal;
  st->stop_build = true;
  if (!st->cancel.exchange(true)) {
    took(*st, run_id, store_.append(run_id, st->version, "cancel_requested", json{{"source", "api"}}.dump()));
  }
  if (options_.slurm) cv_.notify_all();  // the run's thread scancels its job now
  return api::CancelOutcome::requested;
}

std::int64_t Scheduler::wait_for_event(const std::string& run_id, std::int64_t after_seq,
                                       std::chrono::milliseconds timeout) {
  std::unique_lock lock(ev_mu_);
  auto it = last_seq_.find(run_id);
  if (it == last_seq_.end()) {
    // Not tracked (finished before this daemon started): nothing will arrive.
    ev_cv_.wait_for(lock, timeout, [&] { return stopping_.load(); });
    return -1;
  }
  ev_cv_.wait_for(lock, timeout, [&] { return stopping_.load() || last_seq_[run_id] > after_seq; });
  return last_seq_[run_id];
}

json Scheduler::stats() {
  bool probed = false;
  {
    std::lock_guard lock(cost_mu_);
    probed = cost_.has_value();
  }
  std::lock_guard lock(mu_);
  return {{"queued", queue_.size()}, {"running", running_.load()}, {"workers", options_.workers},
          {"max_queued", options_.max_queued}, {"threads_per_run", options_.threads_per_run},
          {"cost_model", probed ? "probed" : "builtin"}};
}

void Scheduler::worker_loop() {
  for (;;) {
    std::string id;
    std::shared_ptr<RunState> st;
    {
      std::unique_lock lock(mu_);
      cv_.wait(lock, [&] { return stopping_.load() || !queue_.empty(); });
      if (stopping_) return;  // queued runs stay queued in the store for the next start
      id = queue_.front();
      queue_.pop_front();
      st = runs_[id];
      st->running = true;
    }
    ++running_;
    try {
      execute(id, st);
    } catch (const storage::BusyError& e) {
      // Another process held the database's write lock through every retry.
      std::fprintf(stderr, "granulard: run %s: %s\n", id.c_str(), e.what());
      char limit[32];
      std::snprintf(limit, sizeof limit, "%g", options_.busy_timeout_ms / 1000.0);
      const std::string reason = "the database stayed locked by another process (its write lock) for longer than "
                                 "--busy-timeout (" + std::string(limit) + " s): " + e.what();
      // Recording it needs the same lock: keep trying (each try waits --busy-timeout) until
      // the other process lets go or the daemon stops, so the run does not stay "running".
      for (;;) {
        try {
          append(*st, id, "failed", json{{"reason", reason}}.dump());
          break;
        } catch (const storage::BusyError&) {
          if (stopping_) break;
        } catch (const std::exception& e2) {
          std::fprintf(stderr, "granulard: run %s: could not record the failure: %s\n", id.c_str(), e2.what());
          break;
        }
      }
    } catch (const std::exception& e) {
      std::fprintf(stderr, "granulard: run %s: internal error: %s\n", id.c_str(), e.what());
      try {
        append(*st, id, "failed", json{{"reason", "internal error in the daemon while running; see its log"}}.dump());
      } catch (const std::exception& e2) {
        std::fprintf(stderr, "granulard: run %s: could not record the failure: %s\n", id.c_str(), e2.what());
      }
    }
    --running_;
    live_->retire(id);
    std::lock_guard lock(mu_);
    runs_.erase(id);
  }
}

void Scheduler::execute(const std::string& id, const std::shared_ptr<RunState>& st) {
  if (options_.slurm) return execute_slurm(id, st);
  const auto row = store_.run(id);
  if (!row) return;
  StoreSink sink(*this, *st, id);
  drive_run(sink, {id, json::parse(row->params), row->status, row->progress, options_.threads_per_run}, options_,
            {&st->cancel, &stopping_, &st->stop_build});
}

}  // namespace granular::service
