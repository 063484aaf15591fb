// granulard worker: one run of a Slurm job. It asks the daemon's worker endpoint for the run
// (parameters, status, the daemon's recording options), resumes from the newest checkpoint
// when the run was interrupted, and drives it with the local executor's loop (run_driver),
// posting every record back. While the daemon cannot be reached it keeps computing and
// spools the records to the shared folder, delivering them in order once the daemon answers
// again (the daemon also ingests what is left when the job has ended). SIGTERM (time limit,
// preemption) checkpoints and records "interrupted"; the daemon then resubmits.
#include <pthread.h>
#include <signal.h>

#include <cerrno>
#include <algorithm>
#include <charconv>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <thread>

#include <httplib.h>
#include <nlohmann/json.hpp>

#include "commands.hpp"
#include "frames.hpp"
#include "run_driver.hpp"
#include "slurm_internal.hpp"

namespace granular::service {
namespace {

using nlohmann::json;
namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

/// The daemon refused the attempt (superseded, cancelled, unknown run, bad token): stop.
struct Refused : std::runtime_error {
  using std::runtime_error::runtime_error;
};

/// A one-line file (token, daemon address) without its line end.
std::string read_text(const fs::path& p) {
  std::string s = read_whole_file(p);
  while (!s.empty() && (s.back() == '\n' || s.back() == '\r' || s.back() == ' ')) s.pop_back();
  return s;
}

json frame_json(const storage::TrajectoryFrame& f) {
  return {{"step", f.step}, {"t", f.t}, {"x", f.x}, {"y", f.y}, {"vx", f.vx}, {"vy", f.vy}, {"wz", f.wz},
          {"radius", f.radius}, {"grain", f.grain}, {"kind", f.kind}};
}

class Channel {
 public:
  Channel(std::string run, int attempt, std::string token, fs::path url_file, std::string url, fs::path spool)
      : run_(std::move(run)), attempt_(attempt), token_(std::move(token)), url_file_(std::move(url_file)),
        fixed_url_(std::move(url)), spool_(std::move(spool)) {}

  /// One HTTP exchange; nullopt when the daemon could not be reached (or answered 5xx).
  std::optional<httplib::Result> exchange(const WorkerOp& op) {
    const std::string url = fixed_url_.empty() ? read_text(url_file_) : fixed_url_;
    if (url.empty()) return std::nullopt;
    httplib::Client cli(url);
    cli.set_connection_timeout(5, 0);
    cli.set_read_timeout(120, 0);
    cli.set_write_timeout(120, 0);
    httplib::Headers h = {{"Authorization", "Bearer " + token_}, {"X-Granulard-Attempt", std::to_string(attempt_)}};
    std::string path = "/worker/v1/runs/" + run_ + "/";
    std::string query;
    auto q = [&](const std::string& k, const std::string& v) { query += (query.empty() ? "?" : "&") + k + "=" + v; };
    if (op.k >= 0) q("k", std::to_string(op.k));
    for (const auto& [k, v] : op.query) q(k, v);
    httplib::Result r = [&] {
      if (op.kind == "start") return cli.Get((path + "start" + query).c_str(), h);
      if (op.kind == "get_checkpoint") return cli.Get((path + "checkpoint" + query).c_str(), h);
      const std::string tail = op.kind == "event" ? "events" : op.kind;
      const char* type = op.kind == "checkpoint" ? "application/octet-stream" : "application/json";
      return cli.Post((path + tail + query).c_str(), h, op.body, type);
    }();
    if (!r || r->status >= 500) return std::nullopt;
    return r;
  }

  /// A read the run cannot go on without: retried until `patience` runs out.
  httplib::Result must(const WorkerOp& op, double patience) {
    const auto t0 = Clock::now();
    for (double wait = 0.5;; wait = std::min(wait * 2, 15.0)) {
      if (auto r = exchange(op)) return std::move(*r);
      if (std::chrono::duration<double>(Clock::now() - t0).count() > patience)
        throw std::runtime_error("the daemon's worker endpoint did not answer for " + std::to_string(patience) + " s");
      std::this_thread::sleep_for(std::chrono::duration<double>(wait));
    }
  }

  /// A record: posted, or spooled while the daemon is unreachable (or records wait in the spool).
  void deliver(WorkerOp op) {
    const bool numbered = op.kind == "event" || op.kind == "samples" || op.kind == "checkpoint";
    if (numbered) op.k = next_k_++;
    if (!spooled_.empty()) drain(false);
    if (spooled_.empty()) {
      if (auto r = exchange(op)) {
        // A record over the endpoint's body limit is refused (413) each time it is sent:
        // the run fails instead, naming the limit (the record is not spooled or resent).
        if ((*r)->status == 413) {
          if (numbered) --next_k_;  // not taken: the failure takes its place
          too_large(op);
        }
        return check(**r);
      }
    }
    spool(op);
  }
  /// The live picture: posted when the daemon answers and no record waits in the spool (a
  /// picture is not a record: never spooled, never retried), at most one per `live_gap_`,
  /// which grows with the frame so that pictures take at most ~4 MB/s of the link.
  void post_live(std::string body) {
    const auto now = Clock::now();
    if (now < next_live_ || !spooled_.empty()) return;
    if (max_body_ > 0 && body.size() > max_body_) return;
    next_live_ = now + std::chrono::duration_cast<Clock::duration>(
                           std::chrono::duration<double>(std::max(0.25, static_cast<double>(body.size()) / 4e6)));
    WorkerOp op;
    op.kind = "live";
    op.body = std::move(body);
    exchange(op);
  }
  /// The worker endpoint's body limit (from the start answer; 0 = not known): live pictures
  /// over it are not sent, and a record's failure names it.
  void set_max_body(std::size_t bytes) { max_body_ = bytes; }

  /// Delivers the spool in order; `patient` waits (up to `seconds`) for the daemon.
  bool drain(bool patient, double seconds = 0) {
    const auto t0 = Clock::now();
    if (!patient && std::chrono::duration<double>(t0 - last_try_).count() < 2.0) return spooled_.empty();
    last_try_ = t0;
    while (!spooled_.empty()) {
      const auto text = read_whole_file(spooled_.front());
      auto op = decode_spooled(text);
      if (!op) throw std::runtime_error("unreadable spool file " + spooled_.front().string());
      auto r = exchange(*op);
      if (!r) {
        if (!patient || std::chrono::duration<double>(Clock::now() - t0).count() > seconds) return false;
        std::this_thread::sleep_for(std::chrono::seconds(2));
        continue;
      }
      check(**r);
      std::error_code ec;
      fs::remove(spooled_.front(), ec);
      spooled_.erase(spooled_.begin());
    }
    return true;
  }

  std::size_t spooled() const { return spooled_.size(); }
  /// The attempt's records the daemon holds already (a worker restarted within an attempt).
  void set_records(std::int64_t k) { next_k_ = k; }

 private:
  [[noreturn]] void too_large(const WorkerOp& op) {
    const std::string reason = "a " + op.kind + " record of " + std::to_string(op.body.size()) +
                               " bytes is over the worker endpoint's limit of " + std::to_string(max_body_) +
                               " bytes (granulard serve --worker-max-body)";
    WorkerOp failed;
    failed.kind = "event";
    failed.body = json{{"type", "failed"}, {"payload", {{"reason", reason}}}}.dump();
    deliver(failed);
    throw Refused(reason);
  }
  void check(const httplib::Response& r) {
    if (r.status == 200) return;
    throw Refused("the daemon refused a record (" + std::to_string(r.status) + "): " + r.body);
  }
  void spool(const WorkerOp& op) {
    const auto dir = attempt_spool(spool_, attempt_);
    fs::create_directories(dir);
    char name[32];
    std::snprintf(name, sizeof name, "%010lld.op", static_cast<long long>(seq_++));
    const auto path = dir / name;
    replace_file(path, encode_spooled(op));
    if (spooled_.empty()) std::fprintf(stderr, "granulard worker: daemon unreachable; spooling to %s\n", dir.c_str());
    spooled_.push_back(path);
  }

  std::string run_;
  int attempt_;
  std::string token_;
  fs::path url_file_;
  std::string fixed_url_;
  fs::path spool_;
  std::int64_t next_k_ = 0, seq_ = 0;
  std::size_t max_body_ = 0;
  std::vector<fs::path> spooled_;
  Clock::time_point last_try_{}, next_live_{};
};

class HttpSink final : public RunSink {
 public:
  explicit HttpSink(Channel& ch) : ch_(ch) {}
  std::optional<storage::Checkpoint> checkpoint_back(int back) override {
    WorkerOp op;
    op.kind = "get_checkpoint";
    op.query["back"] = std::to_string(back);
    const auto r = ch_.must(op, 600);
    if (r->status == 404) return std::nullopt;
    if (r->status == 422) throw storage::CorruptCheckpointError(r->body);
    if (r->status != 200) throw Refused("checkpoint read refused (" + std::to_string(r->status) + "): " + r->body);
    storage::Checkpoint cp;
    const auto step = r->get_header_value("X-Step");
    std::from_chars(step.data(), step.data() + step.size(), cp.step);
    cp.sim_time = std::strtod(r->get_header_value("X-Sim-Time").c_str(), nullptr);
    cp.blob.assign(r->body.begin(), r->body.end());
    return cp;
  }
  void discard_frames_after(std::int64_t step) override {
    WorkerOp op;
    op.kind = "discard_frames";
    op.query["after"] = std::to_string(step);
    ch_.deliver(op);
  }
  double trajectory_bytes() override { return trajectory_bytes_; }
  void append(const std::string& type, const std::string& payload) override {
    WorkerOp op;
    op.kind = "event";
    op.body = json{{"type", type}, {"payload", json::parse(payload)}}.dump();
    ch_.deliver(op);
  }
  void append_samples(const std::vector<storage::SampleRow>& samples) override {
    json rows = json::array();
    for (const auto& s : samples) rows.push_back(json::array({s.name, s.t, s.value}));
    WorkerOp op;
    op.kind = "samples";
    op.body = json{{"samples", rows}}.dump();
    ch_.deliver(op);
  }
  void put_checkpoint(const storage::Checkpoint& cp) override {
    WorkerOp op;
    op.kind = "checkpoint";
    op.query["step"] = std::to_string(cp.step);
    char t[40];
    std::snprintf(t, sizeof t, "%.17g", cp.sim_time);
    op.query["sim_time"] = t;
    op.body.assign(cp.blob.begin(), cp.blob.end());
    ch_.deliver(op);
  }
  void put_frames(const std::vector<storage::TrajectoryFrame>& frames) override {
    json arr = json::array();
    for (const auto& f : frames) arr.push_back(frame_json(f));
    WorkerOp op;
    op.kind = "frames";
    op.body = json{{"frames", arr}}.dump();
    ch_.deliver(op);
  }
  void publish_live(scenes::Frame frame) override { ch_.post_live(frame_json(stored_frame(std::move(frame))).dump()); }

  double trajectory_bytes_ = 0;

 private:
  Channel& ch_;
};

const char* const kUsage =
    "usage: granulard worker --run ID --attempt N --token-file F --spool DIR (--url-file F | --url U)\n"
    "  Runs one run of a Slurm job for the daemon that submitted it (the Slurm executor writes\n"
    "  this command line into the job's script). --drain-seconds S: how long a worker whose\n"
    "  run has ended waits for an unreachable daemon before leaving its records spooled (120).\n";

}  // namespace

int cmd_worker(int argc, char** argv) {
  std::string run, token_file, spool, url_file, url;
  int attempt = 0;
  double drain_seconds = 120;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--help" || a == "-h") return std::fputs(kUsage, stdout), 0;
    if (i + 1 >= argc) return std::fprintf(stderr, "granulard worker: %s needs a value\n%s", a.c_str(), kUsage), 2;
    const std::string v = argv[++i];
    if (a == "--run") run = v;
    else if (a == "--attempt") attempt = std::atoi(v.c_str());
    else if (a == "--token-file") token_file = v;
    else if (a == "--spool") spool = v;
    else if (a == "--url-file") url_file = v;
    else if (a == "--url") url = v;
    else if (a == "--drain-seconds") drain_seconds = std::atof(v.c_str());
    else return std::fprintf(stderr, "granulard worker: unknown option %s\n%s", a.c_str(), kUsage), 2;
  }
  if (run.empty() || attempt < 1 || token_file.empty() || spool.empty() || (url_file.empty() && url.empty()))
    return std::fprintf(stderr, "%s", kUsage), 2;
  // SIGTERM (the job's time limit, a preemption, a plain scancel) checkpoints and stops.
  sigset_t stop_signals;
  sigemptyset(&stop_signals);
  sigaddset(&stop_signals, SIGTERM);
  sigaddset(&stop_signals, SIGINT);
  pthread_sigmask(SIG_BLOCK, &stop_signals, nullptr);
  signal(SIGPIPE, SIG_IGN);
  std::atomic<bool> stopping{false}, cancel{false}, stop_build{false};
  std::thread([&] {
    int sig = 0;
    sigwait(&stop_signals, &sig);
    std::fprintf(stderr, "granulard worker: signal %d; checkpointing\n", sig);
    stopping = true;
    stop_build = true;
  }).detach();
  try {
    Channel ch(run, attempt, read_text(token_file), url_file, url, spool);
    WorkerOp start;
    start.kind = "start";
    const auto r = ch.must(start, 600);
    if (r->status != 200) throw Refused("the daemon refused the start (" + std::to_string(r->status) + "): " + r->body);
    const json s = json::parse(r->body);
    SchedulerOptions o;
    recording_options_from_json(s.at("options"), o);
    ch.set_records(s.at("records").get<std::int64_t>());
    ch.set_max_body(s.value("max_body", std::size_t{0}));
    HttpSink sink(ch);
    sink.trajectory_bytes_ = s.at("trajectory_bytes").get<double>();
    RunInput in{run, s.at("params"), s.at("status").get<std::string>(), s.at("progress").get<std::string>(),
                s.at("threads_per_run").get<int>()};
    RunFlags flags{&cancel, &stopping, &stop_build, "the Slurm job was signalled (time limit, preemption or scancel)"};
    std::fprintf(stderr, "granulard worker: run %s attempt %d (%s)\n", run.c_str(), attempt, in.status.c_str());
    drive_run(sink, in, o, flags);
    if (!ch.drain(true, drain_seconds))
      std::fprintf(stderr, "granulard worker: %zu record(s) left spooled for the daemon to ingest\n", ch.spooled());
    return 0;
  } catch (const Refused& e) {
    std::fprintf(stderr, "granulard worker: %s\n", e.what());
    return 3;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "granulard worker: %s\n", e.what());
    return 1;
  }
}

}  // namespace granular::service
