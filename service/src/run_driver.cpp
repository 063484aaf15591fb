// The run loop shared by the local executor and `granulard worker` (run_driver.hpp).
#include "run_driver.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>

#include "granular/api/request.hpp"
#include "granular/api/volume.hpp"
#include "granular/engine/simulation.hpp"
#include "granular/service/event_types.hpp"
#include "frames.hpp"

namespace granular::service {
namespace {

using nlohmann::json;
using Clock = std::chrono::steady_clock;

double seconds_since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

json finite_or_null(double v) { return std::isfinite(v) ? json(v) : json(); }

}  // namespace

void drive_run(RunSink& sink, const RunInput& input, const SchedulerOptions& options, const RunFlags& flags) {
  const std::string& id = input.id;
  auto params = api::params_from_json(input.params);
  params.threads = std::max(1, std::min(params.threads, input.max_threads));
  auto skipped_checkpoint = [&](int back, std::int64_t step, const std::string& reason) {
    std::fprintf(stderr, "granulard: run %s: checkpoint %d back unusable (%s); trying the one before\n", id.c_str(),
                 back, reason.c_str());
    json payload = {{"back", back}, {"reason", reason.substr(0, 300)}};
    if (step >= 0) payload["step"] = step;
    sink.append("checkpoint_skipped", payload.dump());
  };

  const json old_progress = json::parse(input.progress.empty() ? "{}" : input.progress, nullptr, false);
  double wall_before = 0.0;  // wall time of earlier sessions of this run
  if (old_progress.is_object() && old_progress.contains("wall_seconds") && old_progress["wall_seconds"].is_number())
    wall_before = old_progress["wall_seconds"].get<double>();

  std::optional<scenes::ScenarioRun> run;
  if (input.status == "interrupted") {
    // The newest usable checkpoint: one that fails its checksum or does not restore is
    // recorded as skipped and the one before it is tried; with none left, start over.
    for (int back = 0; !run; ++back) {
      std::optional<storage::Checkpoint> cp;
      try {
        cp = sink.checkpoint_back(back);
      } catch (const storage::CorruptCheckpointError& e) {
        skipped_checkpoint(back, -1, e.what());
        continue;
      }
      if (!cp) break;
      try {
        run.emplace(scenes::ScenarioRun::restore(params, cp->blob));
      } catch (const std::exception& e) {
        skipped_checkpoint(back, cp->step, e.what());
        run.reset();
        continue;
      }
      sink.discard_frames_after(cp->step);  // the resumed run records them again
      sink.append("resumed", json{{"step", cp->step}, {"sim_time", cp->sim_time}}.dump());
    }
    if (!run) wall_before = 0.0;
  }
  if (!run) {
    // The scene is built here, once (the submit estimated it from the parameters alone);
    // cancel() and begin_stop() stop its placement loops through stop_build.
    auto built = scenes::ScenarioRun::build(params, flags.stop_build);
    if (auto* err = std::get_if<scenes::BuildError>(&built)) {
      if (err->message == scenes::kBuildCancelled) {
        if (*flags.cancel)
          sink.append("cancelled", json{{"reason", "cancelled by request while the scene was built"}}.dump());
        return;  // stopping: the run is still queued in the store and starts again next time
      }
      sink.append("failed", json{{"reason", err->message}, {"pointer", err->pointer}}.dump());
      return;
    }
    run.emplace(std::move(std::get<scenes::ScenarioRun>(built)));
    sink.discard_frames_after(-1);  // a run started over keeps no frame of before
    const auto& sim = run->simulation();
    sink.append("started",
           json{{"dt", sim.dt()}, {"spheres", sim.sphere_count()}, {"threads", params.threads},
                {"engine_version", std::string(engine::engine_version())}}
               .dump());
  }

  std::vector<storage::SampleRow> buffer;
  double trajectory_bytes = sink.trajectory_bytes();
  bool trajectory_full = false;
  // Past its volume bound a run fails with the reason; its samples are never thinned.
  api::VolumeMeter meter(options.max_samples_per_series, options.max_run_bytes);
  std::optional<std::string> over_volume;
  auto flush = [&] {
    if (buffer.empty()) return;
    sink.append_samples(buffer);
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
        sink.append(e.type, payload.dump());
      } else {
        payload["type"] = e.type;
        sink.append("warning", payload.dump());
      }
    }
    if (buffer.size() >= options.sample_batch) flush();
    if (auto frames = run->drain_frames(); !frames.empty() && !trajectory_full) {
      // The submit was refused if its estimate passed the limit; a run whose frames come
      // out larger than estimated (a heap that waits longer) stops recording at it.
      std::vector<storage::TrajectoryFrame> stored;
      for (auto& f : frames) {
        trajectory_bytes += static_cast<double>(f.x.size()) * storage::kTrajectoryBytesPerSphere;
        if (trajectory_bytes > options.max_trajectory_bytes) {
          trajectory_full = true;
          sink.append("warning", json{{"type", "trajectory_limit"}, {"t", f.t},
                                         {"reason", "the trajectory reached --max-trajectory-bytes; later frames are not recorded"}}.dump());
          break;
        }
        stored.push_back(stored_frame(std::move(f)));
      }
      sink.put_frames(stored);
    }
  };
  // The live frame at the sampling interval of simulated time (at most once per chunk).
  const double live_interval = params.sampling.interval;
  double next_live = -1.0;
  auto publish_live = [&] {
    const double t = run->simulation().time();
    if (t < next_live) return;
    sink.publish_live(run->frame());
    next_live = (std::floor(t / live_interval) + 1.0) * live_interval;
  };
  auto checkpoint = [&] {
    flush();  // samples up to the checkpoint must be stored before it
    const auto p = run->progress();
    storage::Checkpoint cp{id, static_cast<std::int64_t>(p.step), p.sim_time, run->checkpoint()};
    sink.put_checkpoint(cp);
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
    sink.append("progress",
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
    if (*flags.cancel) {
      collect();
      flush();
      sink.append("cancelled", json{{"reason", "cancelled by request"}, {"step", run->progress().step}}.dump());
      return;
    }
    if (*flags.stopping) {
      collect();
      checkpoint();
      const auto p = run->progress();
      sink.append("interrupted",
             json{{"reason", flags.stop_reason}, {"step", p.step}, {"sim_time", p.sim_time}}.dump());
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
    if (took < options.chunk_seconds * 0.5 && chunk < (1u << 24))
      chunk *= 2;
    else if (took > options.chunk_seconds * 2 && chunk > 1)
      chunk /= 2;
    collect();
    publish_live();
    if (over_volume) {
      flush();
      sink.append("failed", json{{"reason", *over_volume}, {"step", run->progress().step}}.dump());
      return;
    }
    if (!status.ok) {
      flush();
      sink.append("failed", json{{"reason", status.reason}, {"step", run->progress().step}}.dump());
      return;
    }
    if (run->finished()) {
      collect();
      progress();
      checkpoint();  // the final state, for snapshots
      json summary = json::object();
      for (const auto& [k, v] : run->summary()) summary[k] = finite_or_null(v);
      sink.append("completed", json{{"summary", summary}}.dump());
      return;
    }
    const auto p_phase = run->progress().phase;
    if (seconds_since(last_progress) >= options.progress_seconds || p_phase != phase) {
      phase = p_phase;
      flush();
      progress();
    }
    if ((options.checkpoint_steps > 0 && steps_since_checkpoint >= options.checkpoint_steps) ||
        seconds_since(last_checkpoint) >= options.checkpoint_seconds) {
      checkpoint();
      steps_since_checkpoint = 0;
      last_checkpoint = Clock::now();
    }
  }
}
}  // namespace granular::service
