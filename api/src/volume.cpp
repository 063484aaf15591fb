// The volume estimate and its limits (see volume.hpp).
#include "granular/api/volume.hpp"

#include <algorithm>
#include <cmath>
#include <charconv>

namespace granular::api {
namespace {

std::string num(double v) {  // three significant digits
  char buf[32];
  const auto r = std::to_chars(buf, buf + sizeof buf, v, std::chars_format::general, 3);
  return std::string(buf, r.ptr);
}

}  // namespace

VolumeEstimate estimate_volume(const scenes::ScenarioParams& params, const scenes::Estimate& e, int checkpoints_kept,
                               double progress_seconds) {
  VolumeEstimate v;
  // The run samples every sample_every steps (RunCore::steps_for: the interval over dt,
  // rounded, at least one step) in every phase.
  const double every = e.dt > 0 ? std::max(1.0, std::round(params.sampling.interval / e.dt)) : 1.0;
  v.samples_per_series = std::floor(static_cast<double>(e.steps) / every) + 1.0;
  v.series = scenes::find_scene(params.scenario) ? scenes::observables(params.scenario).size() : 0;
  v.sample_bytes = v.samples_per_series * static_cast<double>(v.series) * kBytesPerSample;
  v.wall_seconds = e.wall_seconds;
  v.event_bytes = (e.wall_seconds / std::max(progress_seconds, 1e-3) + 8.0) * kBytesPerProgressEvent;
  v.checkpoint_bytes =
      static_cast<double>(std::max(checkpoints_kept, 1)) * (2.0 * static_cast<double>(e.memory_bytes) + kCheckpointOverheadBytes);
  v.disk_bytes = v.sample_bytes + v.event_bytes + v.checkpoint_bytes;
  return v;
}

std::optional<Problem> check_volume(const scenes::ScenarioParams& params, const scenes::Estimate& e,
                                    const RunLimits& limits, nlohmann::json& estimate_json) {
  const auto v = estimate_volume(params, e);
  estimate_json["samples_per_series"] = v.samples_per_series;
  estimate_json["series"] = v.series;
  estimate_json["disk_bytes"] = v.disk_bytes;
  std::vector<Issue> issues;
  if (limits.max_samples_per_series > 0 && v.samples_per_series > limits.max_samples_per_series)
    issues.push_back({"/sampling/interval", "",
                      "the run would record " + num(v.samples_per_series) + " samples per observable (every " +
                          num(params.sampling.interval) + " T over " + num(e.sim_time) + " T); this daemon accepts at most " +
                          num(limits.max_samples_per_series) + " (--max-samples-per-series): a larger interval or a shorter run"});
  if (limits.max_run_bytes > 0 && v.disk_bytes > limits.max_run_bytes)
    issues.push_back({v.sample_bytes > 0.5 * v.disk_bytes ? "/sampling/interval" : "/duration/sim_time", "",
                      "the run would write about " + num(v.disk_bytes) + " bytes to the database (samples " +
                          num(v.sample_bytes) + ", checkpoints " + num(v.checkpoint_bytes) + "); this daemon accepts at most " +
                          num(limits.max_run_bytes) + " (--max-run-bytes)"});
  if (limits.max_wall_seconds > 0 && v.wall_seconds > limits.max_wall_seconds)
    issues.push_back({"/duration/sim_time", "",
                      "the run would take about " + num(v.wall_seconds) + " s of wall time on one thread; this daemon accepts at most " +
                          num(limits.max_wall_seconds) + " s (--max-wall-seconds)"});
  if (issues.empty()) return std::nullopt;
  return field_problem(422, "Limit exceeded", std::move(issues));
}

std::optional<std::string> VolumeMeter::add(const std::string& name) {
  const auto n = ++counts_[name];
  ++total_;
  if (max_samples_ > 0 && static_cast<double>(n) > max_samples_)
    return "observable '" + name + "' passed " + num(max_samples_) +
           " samples, more than its estimate allowed (--max-samples-per-series); the run is stopped rather than thinned";
  if (max_bytes_ > 0 && static_cast<double>(total_) * kBytesPerSample > max_bytes_)
    return "the run's samples passed about " + num(max_bytes_) +
           " bytes (--max-run-bytes); the run is stopped rather than thinned";
  return std::nullopt;
}

}  // namespace granular::api
