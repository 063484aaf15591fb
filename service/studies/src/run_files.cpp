// Run files: what a finished run leaves for the report, as JSON, named by the hash of its
// parameters, so that a study split over several sessions resumes where it stopped.
#include "run_files.hpp"

#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <map>
#include <sstream>

#include <nlohmann/json.hpp>

#include "granular/api/request.hpp"
#include "granular/engine/simulation.hpp"

namespace granular::studies {

using nlohmann::json;

namespace {

constexpr const char* kFormat = "granulard-reproduce-run/1";
/// The series the report's figures and fits read (report_drum.cpp, report_heap.cpp).
constexpr const char* kSeriesRead[] = {"theta", "v_bar", "phi", "grains_on_platform", "heap_mass"};
/// Points kept per series: a figure 760 px wide draws no more. A standard drum at Omega_0
/// samples 70,000 times (4 revolutions of 1740 T every 0.1 T): 3 MB a run unthinned.
constexpr std::size_t kMaxSeriesPoints = 2000;

/// 9 significant digits: far below every error the report quotes, and a third of the bytes.
double round9(double v) {
  if (!std::isfinite(v) || v == 0.0) return v;
  char b[32];
  std::snprintf(b, sizeof b, "%.9g", v);
  return std::strtod(b, nullptr);
}

/// JSON has no NaN or infinity: null stands for them and reads back as NaN.
json number(double v) { return std::isfinite(v) ? json(v) : json(nullptr); }
double number_of(const json& v) { return v.is_number() ? v.get<double>() : std::nan(""); }

std::string canonical_params(const Job& job) { return api::params_to_json(job.params).dump(); }

}  // namespace

std::string run_identity(const Job& job) { return job.tag + "\n" + canonical_params(job); }

std::string run_key(const Job& job) { return api::sha256_hex(run_identity(job)).substr(0, 16); }

std::string built_here() { return std::string(build_id()) + ", " + std::string(engine::engine_version()); }

void trim_for_report(RunOutput& r, bool keep_series, bool keep_frame) {
  for (auto& [k, v] : r.summary) v = round9(v);
  std::erase_if(r.samples, [&](const scenes::Sample& s) {
    if (!keep_series) return true;
    for (const char* n : kSeriesRead)
      if (s.name == n) return false;
    return true;
  });
  // Every k-th sample of each series (the first kept), k the least that keeps at most
  // kMaxSeriesPoints; the fits read the summary, never the thinned series.
  std::map<std::string, std::size_t> count, seen;
  for (const auto& s : r.samples) ++count[s.name];
  std::erase_if(r.samples, [&](const scenes::Sample& s) {
    const std::size_t k = (count[s.name] + kMaxSeriesPoints - 1) / kMaxSeriesPoints;
    return seen[s.name]++ % std::max<std::size_t>(k, 1) != 0;
  });
  for (auto& s : r.samples) s.t = round9(s.t), s.value = round9(s.value);
  std::erase_if(r.events, [](const scenes::DomainEvent& e) { return e.type != "avalanche"; });
  for (auto& e : r.events) {
    e.t = round9(e.t);
    for (auto& [k, v] : e.fields) v = round9(v);
  }
  auto& f = r.final_frame;
  if (!keep_frame) {
    f = {};
  } else {
    f.vx.clear(), f.vy.clear(), f.wz.clear(), f.kind.clear();
    for (auto* v : {&f.x, &f.y, &f.radius})
      for (auto& x : *v) x = round9(x);
  }
  r.wall_seconds = round9(r.wall_seconds);
  r.cpu_seconds = round9(r.cpu_seconds);
}

bool replace_file(const std::filesystem::path& path, std::initializer_list<std::string_view> parts) {
  auto tmp = path;
  tmp += ".tmp";
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) return false;
  bool ok = true;
  for (auto part : parts)
    while (ok && !part.empty()) {
      const auto n = ::write(fd, part.data(), part.size());
      if (n < 0 && errno == EINTR) continue;
      ok = n > 0;
      if (ok) part.remove_prefix(static_cast<std::size_t>(n));
    }
  // On the disk before the rename: a power cut then leaves the old file, not an empty new one.
  ok = ::fsync(fd) == 0 && ok;
  ok = ::close(fd) == 0 && ok;
  std::error_code ec;
  if (ok) std::filesystem::rename(tmp, path, ec);
  if (!ok || ec) std::filesystem::remove(tmp, ec);  // a full disk keeps no half temp file
  return ok && !ec;
}

std::optional<std::string> read_file(const std::filesystem::path& path, std::uintmax_t max_bytes, std::string* why) {
  if (why) why->clear();
  std::error_code ec;
  const auto size = std::filesystem::file_size(path, ec);
  if (ec) return std::nullopt;  // no file
  if (size > max_bytes) {
    if (why) *why = "is too large (" + std::to_string(size) + " bytes, at most " + std::to_string(max_bytes) + ")";
    return std::nullopt;
  }
  std::ifstream in(path, std::ios::binary);
  std::string all(static_cast<std::size_t>(size), '\0');
  if (!in.read(all.data(), static_cast<std::streamsize>(size))) {
    if (why) *why = "does not read";
    return std::nullopt;
  }
  return all;
}

RunsLock::RunsLock(const std::filesystem::path& dir) : fd_(::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC)) {
  if (fd_ >= 0 && ::flock(fd_, LOCK_EX | LOCK_NB) != 0) ::close(fd_), fd_ = -1;
}
RunsLock::~RunsLock() {
  if (fd_ >= 0) ::close(fd_);  // closing drops the lock (a kill drops it too)
}

bool save_run(const std::filesystem::path& runs_dir, const Job& job, const RunOutput& r) {
  json summary = json::array();
  for (const auto& [k, v] : r.summary) summary.push_back({k, number(v)});
  // Series by name, in time order: the report reads them by name (samples_of).
  json series = json::object();
  for (const auto& s : r.samples) {
    auto& e = series[s.name];
    if (e.is_null()) e = {{"t", json::array()}, {"v", json::array()}};
    e["t"].push_back(number(s.t)), e["v"].push_back(number(s.value));
  }
  json events = json::array();
  for (const auto& e : r.events) {
    json fields = json::array();
    for (const auto& [k, v] : e.fields) fields.push_back({k, number(v)});
    events.push_back({{"type", e.type}, {"t", number(e.t)}, {"fields", fields}});
  }
  json frame = nullptr;
  if (!r.final_frame.x.empty()) {
    const auto& f = r.final_frame;
    frame = {{"t", f.t}, {"step", f.step}, {"x", f.x}, {"y", f.y}, {"radius", f.radius}, {"grain", f.grain}};
  }
  json doc = {{"format", kFormat},
                    {"key", run_key(job)},
                    {"tag", job.tag},
                    {"params", api::params_to_json(job.params)},
                    {"build", std::string(build_id())},
                    {"engine_version", std::string(engine::engine_version())},
                    {"error", r.error},
                    {"wall_seconds", number(r.wall_seconds)},
                    {"cpu_seconds", number(r.cpu_seconds)},
                    {"summary", summary},
                    {"series", series},
                    {"events", events},
                    {"final_frame", frame}};
  if (!r.resumed_from.empty()) doc["resumed_from"] = r.resumed_from;  // only a run resumed from a partial has it
  std::filesystem::create_directories(runs_dir);
  return replace_file(runs_dir / (run_key(job) + ".json"), {doc.dump(), "\n"});  // false: a full disk, the run's file lost
}

std::optional<RunOutput> load_run(const std::filesystem::path& runs_dir, const Job& job, std::string* why) {
  const auto path = runs_dir / (run_key(job) + ".json");
  const auto say = [&](std::string s) -> std::optional<RunOutput> {
    if (why) *why = std::move(s);
    return std::nullopt;
  };
  const auto text = read_file(path, kMaxStudyFileBytes, why);
  if (!text) return std::nullopt;  // not run yet (nothing to say), or too large
  const json doc = json::parse(*text, nullptr, false);
  if (doc.is_discarded() || !doc.is_object()) return say("does not parse as JSON");
  try {
    if (doc.value("format", "") != kFormat) return say("is not a run file of format " + std::string(kFormat));
    if (doc.at("tag").get<std::string>() != job.tag) return say("belongs to experiment '" + doc.at("tag").get<std::string>() + "'");
    // The stored parameters must be the job's, field for field: a hash prefix alone could collide.
    if (doc.at("params").dump() != canonical_params(job)) return say("holds other parameters than the plan's run");
    RunOutput r;
    r.params = job.params;
    r.tag = job.tag;
    r.built_by = doc.value("build", "?") + ", " + doc.value("engine_version", "?");
    r.error = doc.at("error").get<std::string>();
    r.wall_seconds = number_of(doc.at("wall_seconds"));
    r.cpu_seconds = doc.contains("cpu_seconds") ? number_of(doc.at("cpu_seconds")) : std::nan("");  // files before it had none
    for (const auto& kv : doc.at("summary")) r.summary.emplace_back(kv.at(0).get<std::string>(), number_of(kv.at(1)));
    for (const auto& [name, s] : doc.at("series").items()) {
      const auto &t = s.at("t"), &v = s.at("v");
      if (t.size() != v.size()) return say("series '" + name + "' has " + std::to_string(t.size()) + " times and " +
                                           std::to_string(v.size()) + " values");
      for (std::size_t i = 0; i < t.size(); ++i) r.samples.push_back({name, number_of(t[i]), number_of(v[i])});
    }
    for (const auto& e : doc.at("events")) {
      scenes::DomainEvent ev{e.at("type").get<std::string>(), number_of(e.at("t")), {}};
      for (const auto& kv : e.at("fields")) ev.fields.emplace_back(kv.at(0).get<std::string>(), number_of(kv.at(1)));
      r.events.push_back(std::move(ev));
    }
    if (const auto& f = doc.at("final_frame"); !f.is_null()) {
      auto& fr = r.final_frame;
      fr.t = f.at("t").get<double>(), fr.step = f.at("step").get<std::uint64_t>();
      fr.x = f.at("x").get<std::vector<double>>(), fr.y = f.at("y").get<std::vector<double>>();
      fr.radius = f.at("radius").get<std::vector<double>>(), fr.grain = f.at("grain").get<std::vector<std::int64_t>>();
      const auto n = fr.x.size();
      if (fr.y.size() != n || fr.radius.size() != n || fr.grain.size() != n) return say("final frame's arrays differ in length");
    }
    return r;
  } catch (const std::exception& e) {
    return say(std::string("is incomplete: ") + e.what());
  }
}

}  // namespace granular::studies
