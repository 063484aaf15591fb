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
#include "frames.hpp"

namespace granular::service {
namespace {

using nlohmann::json;
using Clock = std::chrono::steady_clock;

double seconds_since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

json finite_or_null(double v) { return std::isfinite(v) ? json(v) : json(); }

}  // namespace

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

Scheduler::Scheduler(storage::Store& store, SchedulerOptions options) : store_(store), options_(options) {
  if (options_.workers < 1) options_.workers = 1;
  live_ = std::make_unique<LiveFrames>();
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
  auto rec = store_.append(id, st.version, type, payload);
  st.version = rec.version;
  committed(id, rec.seq);
  return rec;
}

void Scheduler::recover() {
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
      const auto rec = store_.append(row.id, st->version, "cancelled", json{{"reason", "cancelled by request"}}.dump());
      st->version = rec.version;
      runs_.erase(row.id);
      committed(row.id, rec.seq);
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
    if (q != queue_.end()) {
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
    const auto rec = store_.append(run_id, st->version, "cancel_requested", json{{"source", "api"}}.dump());
    st->version = rec.version;
    committed(run_id, rec.seq);
  }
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

void Scheduler::skipped_checkpoint(RunState& st, const std::string& id, int back, std::int64_t step,
                                   const std::string& reason) {
  std::fprintf(stderr, "granulard: run %s: checkpoint %d back unusable (%s); trying the one before\n", id.c_str(), back,
               reason.c_str());
  json payload = {{"back", back}, {"reason", reason.substr(0, 300)}};
  if (step >= 0) payload["step"] = step;
  append(st, id, "checkpoint_skipped", payload.dump());
}

void Scheduler::execute(const std::string& id, const std::shared_ptr<RunState>& st) {
  const auto row = store_.run(id);
  if (!row) return;
  auto params = api::params_from_json(json::parse(row->params));
  params.threads = std::max(1, std::min(params.threads, options_.threads_per_run));

  const json old_progress = json::parse(row->progress.empty() ? "{}" : row->progress, nullptr, false);
  double wall_before = 0.0;  // wall time of earlier sessions of this run
  if (old_progress.is_object() && old_progress.contains("wall_seconds") && old_progress["wall_seconds"].is_number())
    wall_before = old_progress["wall_seconds"].get<double>();

  std::optional<scenes::ScenarioRun> run;
  if (row->status == "interrupted") {
    // The newest usable checkpoint: one that fails its checksum or does not restore is
    // recorded as skipped and the one before it is tried; with none left, start over.
    for (int back = 0; !run; ++back) {
      std::optional<storage::Checkpoint> cp;
      try {
        cp = store_.checkpoint_back(id, back);
      } catch (const storage::CorruptCheckpointError& e) {
        skipped_checkpoint(*st, id, back, -1, e.what());
        continue;
      }
      if (!cp) break;
      try {
        run.emplace(scenes::ScenarioRun::restore(params, cp->blob));
      } catch (const std::exception& e) {
        skipped_checkpoint(*st, id, back, cp->step, e.what());
        run.reset();
        continue;
      }
      store_.discard_frames_after(id, cp->step);  // the resumed run records them again
      append(*st, id, "resumed", json{{"step", cp->step}, {"sim_time", cp->sim_time}}.dump());
    }
    if (!run) wall_before = 0.0;
  }
  if (!run) {
    // The scene is built here, once (the submit estimated it from the parameters alone);
    // cancel() and begin_stop() stop its placement loops through stop_build.
    auto built = scenes::ScenarioRun::build(params, &st->stop_build);
    if (auto* err = std::get_if<scenes::BuildError>(&built)) {
      if (err->message == scenes::kBuildCancelled) {
        if (st->cancel)
          append(*st, id, "cancelled", json{{"reason", "cancelled by request while the scene was built"}}.dump());
        return;  // stopping: the run is still queued in the store and starts again next time
      }
      append(*st, id, "failed", json{{"reason", err->message}, {"pointer", err->pointer}}.dump());
      return;
    }
    run.emplace(std::move(std::get<scenes::ScenarioRun>(built)));
    store_.discard_frames_after(id, -1);  // a run started over keeps no frame of before
    const auto& sim = run->simulation();
    append(*st, id, "started",
           json{{"dt", sim.dt()}, {"spheres", sim.sphere_count()}, {"threads", params.threads},
                {"engine_version", std::string(engine::engine_version())}}
               .dump());
  }

  std::vector<storage::SampleRow> buffer;
  double trajectory_bytes = static_cast<double>(store_.trajectory_info(id).bytes);
  bool trajectory_full = false;
  // Past its volume bound a run fails with the reason; its samples are never thinned.
  api::VolumeMeter meter(options_.max_samples_per_series, options_.max_run_bytes);
  std::optional<std::string> over_volume;
  auto flush = [&] {
    if (buffer.empty()) return;
    std::lock_guard lock(st->m);
    const auto rec = store_.append_samples(id, st->version, buffer);
    st->version = rec.version;
    committed(id, rec.seq);
    buffer.clear();
  };
  auto collect = [&] {
    for (auto& s : run->drain_samples())
      if (std::isfinite(s.t) && std::isfinite(s.value) && !over_volume && !(over_volume = meter.add(s.name)))
        buffer.push_back({std::move(s.name), s.t, s.value});
    for (const auto& e : run->drain_events()) {
      json payload = {{"t", e.t}};
      for (const auto& [k, v] : e.fields) payload[k] = finite_or_null(v);
      if (is_domain_event_type(e.type)) {
        flush();  // keep samples and domain events in time order in the log
        append(*st, id, e.type, payload.dump());
      } else {
        payload["type"] = e.type;
        append(*st, id, "warning", payload.dump());
      }
    }
    if (buffer.size() >= options_.sample_batch) flush();
    if (auto frames = run->drain_frames(); !frames.empty() && !trajectory_full) {
      // The submit was refused if its estimate passed the limit; a run whose frames come
      // out larger than estimated (a heap that waits longer) stops recording at it.
      std::vector<storage::TrajectoryFrame> stored;
      for (auto& f : frames) {
        trajectory_bytes += static_cast<double>(f.x.size()) * storage::kTrajectoryBytesPerSphere;
        if (trajectory_bytes > options_.max_trajectory_bytes) {
          trajectory_full = true;
          append(*st, id, "warning", json{{"type", "trajectory_limit"}, {"t", f.t},
                                         {"reason", "the trajectory reached --max-trajectory-bytes; later frames are not recorded"}}.dump());
          break;
        }
        stored.push_back(stored_frame(std::move(f)));
      }
      store_.put_frames(id, stored);
    }
  };
  // The live frame at the sampling interval of simulated time (at most once per chunk).
  const double live_interval = params.sampling.interval;
  double next_live = -1.0;
  auto publish_live = [&] {
    const double t = run->simulation().time();
    if (t < next_live) return;
    live_->publish(id, run->frame());
    next_live = (std::floor(t / live_interval) + 1.0) * live_interval;
  };
  auto checkpoint = [&] {
    flush();  // samples up to the checkpoint must be stored before it
    const auto p = run->progress();
    storage::Checkpoint cp{id, static_cast<std::int64_t>(p.step), p.sim_time, run->checkpoint()};
    std::lock_guard lock(st->m);
    const auto rec = store_.put_checkpoint(id, st->version, cp);
    st->version = rec.version;
    committed(id, rec.seq);
  };

  const auto session_start = Clock::now();
  auto last_progress = Clock::now(), last_checkpoint = Clock::now();
  const double fraction_start = run->progress().fraction;
  std::uint64_t steps_since_checkpoint = 0, steps_interval = 0;
  auto interval_start = Clock::now();
  double rate = 0.0;  // sphere-steps per second over the last progress interval
  auto progress = [&] {
    const auto p = run->progress();
    const double interval = seconds_since(interval_start);
    if (interval > 0 && steps_interval > 0)
      rate = static_cast<double>(steps_interval) * static_cast<double>(run->simulation().sphere_count()) / interval;
    steps_interval = 0;
    interval_start = Clock::now();
    const double session = seconds_since(session_start);
    json eta;  // from this session's pace
    if (p.fraction > fraction_start && p.fraction < 1.0)
      eta = session * (1.0 - p.fraction) / (p.fraction - fraction_start);
    else if (p.fraction >= 1.0)
      eta = 0.0;
    append(*st, id, "progress",
           json{{"phase", p.phase}, {"step", p.step}, {"sim_time", p.sim_time},
                {"sim_time_end", finite_or_null(p.sim_time_end)}, {"fraction", finite_or_null(p.fraction)},
                {"wall_seconds", wall_before + session}, {"eta_seconds", eta},
                {"sphere_steps_per_second", rate}}
               .dump());
    last_progress = Clock::now();
  };

  std::uint64_t chunk = 20;
  std::string phase = run->progress().phase;
  progress();
  publish_live();
  for (;;) {
    if (st->cancel) {
      collect();
      flush();
      append(*st, id, "cancelled", json{{"reason", "cancelled by request"}, {"step", run->progress().step}}.dump());
      return;
    }
    if (stopping_) {
      collect();
      checkpoint();
      const auto p = run->progress();
      append(*st, id, "interrupted",
             json{{"reason", "daemon shutdown"}, {"step", p.step}, {"sim_time", p.sim_time}}.dump());
      return;
    }
    const auto t0 = Clock::now();
    const auto step_before = run->simulation().step_count();
    const auto status = run->advance(chunk);
    const double took = seconds_since(t0);
    const auto advanced = run->simulation().step_count() - step_before;
    steps_interval += advanced;
    steps_since_checkpoint += advanced;
    // Keep each advance() near chunk_seconds so cancel and shutdown answer quickly.
    if (took < options_.chunk_seconds * 0.5 && chunk < (1u << 24))
      chunk *= 2;
    else if (took > options_.chunk_seconds * 2 && chunk > 1)
      chunk /= 2;
    collect();
    publish_live();
    if (over_volume) {
      flush();
      append(*st, id, "failed", json{{"reason", *over_volume}, {"step", run->progress().step}}.dump());
      return;
    }
    if (!status.ok) {
      flush();
      append(*st, id, "failed", json{{"reason", status.reason}, {"step", run->progress().step}}.dump());
      return;
    }
    if (run->finished()) {
      collect();
      progress();
      checkpoint();  // the final state, for snapshots
      json summary = json::object();
      for (const auto& [k, v] : run->summary()) summary[k] = finite_or_null(v);
      append(*st, id, "completed", json{{"summary", summary}}.dump());
      return;
    }
    const auto p_phase = run->progress().phase;
    if (seconds_since(last_progress) >= options_.progress_seconds || p_phase != phase) {
      phase = p_phase;
      flush();
      progress();
    }
    if ((options_.checkpoint_steps > 0 && steps_since_checkpoint >= options_.checkpoint_steps) ||
        seconds_since(last_checkpoint) >= options_.checkpoint_seconds) {
      checkpoint();
      steps_since_checkpoint = 0;
      last_checkpoint = Clock::now();
    }
  }
}

}  // namespace granular::service
