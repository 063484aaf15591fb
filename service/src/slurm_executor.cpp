// The Slurm executor: one worker thread per job in Slurm (--workers of them). A thread submits
// its run's job, watches it through the JobWatcher, and when the job ends without the run
// having ended (node failure, kill, time limit, preemption) records job_lost and resubmits,
// the new worker resuming from the run's newest checkpoint, up to max_attempts jobs. Every
// job gets a fresh attempt number and token: the worker endpoint takes records only from the
// current attempt, so no run executes twice at once even if an old job's worker lingers.
#include <sys/stat.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <random>

#include "granular/api/request.hpp"
#include "granular/service/scheduler.hpp"
#include "granular/service/slurm.hpp"
#include "slurm_internal.hpp"

namespace granular::service {
namespace {

using nlohmann::json;
namespace fs = std::filesystem;

std::string random_token() {
  std::random_device rd;
  std::string out;
  char buf[9];
  for (int i = 0; i < 8; ++i) {
    std::snprintf(buf, sizeof buf, "%08x", static_cast<unsigned>(rd()));
    out += buf;
  }
  return out;
}

// Single quotes for the job script's shell; a quote inside becomes '\''.
std::string shell_quote(const std::string& s) {
  std::string out = "'";
  for (char c : s) out += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return out + "'";
}

}  // namespace

std::vector<storage::EventType> slurm_event_types() {
  using P = storage::Projection;
  return {
      {"job_submitted",
       "the Slurm executor submitted a batch job for the run (attempt, job_id, cpus, time_limit_minutes, partition, "
       "account, qos, token_sha256)",
       {"queued", "running", "interrupted"}, "", true, P::none, {}, {}},
      {"job_lost",
       "the run's Slurm job ended before the run did (attempt, job_id, state, reason); it is resubmitted from the "
       "newest checkpoint or, past the attempts allowed, failed",
       {"queued", "running", "interrupted"}, "interrupted", true, P::none, {}, {}},
  };
}

fs::path run_spool(const SlurmOptions& o, const std::string& id) { return fs::path(o.spool) / id; }

bool Scheduler::submit_job(const std::string& id, RunState& st) {
  const auto& o = *options_.slurm;
  const auto row = store_.run(id);
  if (!row) return false;
  const json params = json::parse(row->params);
  const auto p = api::params_from_json(params);
  const int cpus = std::max(1, std::min(p.threads, options_.threads_per_run));
  // The run's own job options (/execution/slurm, checked at submit) over the daemon's flags.
  const json own = params.value(json::json_pointer("/execution/slurm"), json::object());
  const std::string partition = own.value("partition", o.partition), account = own.value("account", o.account),
                    qos = own.value("qos", o.qos);
  int minutes = own.value("time_limit_minutes", o.time_limit_minutes);
  if (minutes <= 0) {
    double wall = 0;
    const auto est = scenes::estimate_validated(p, cost_model());
    if (const auto* e = std::get_if<scenes::Estimate>(&est)) wall = e->wall_seconds;
    minutes = std::max(o.min_time_minutes, static_cast<int>(std::ceil(o.time_margin * wall / 60.0)));
  }
  const int attempt = st.attempt + 1;
  const std::string token = random_token();
  const auto dir = run_spool(o, id);
  fs::create_directories(dir);
  ::chmod(dir.c_str(), 0700);  // the token and the spool are the run's own
  const auto token_file = dir / ("token-a" + std::to_string(attempt));
  replace_file(token_file, token, 0600);
  const auto script = dir / ("job-a" + std::to_string(attempt) + ".sh");
  replace_file(script,
                "#!/bin/sh\n# granulard run " + id + ", attempt " + std::to_string(attempt) + "\nexec " +
                    shell_quote(o.worker_command) + " worker --run " + shell_quote(id) + " --attempt " +
                    std::to_string(attempt) + " --token-file " + shell_quote(token_file.string()) + " --spool " +
                    shell_quote(dir.string()) + " --url-file " + shell_quote((fs::path(o.spool) / "daemon-url").string()) +
                    " --drain-seconds " + std::to_string(o.drain_seconds) + "\n",
                0700);
  std::vector<std::string> argv = {"sbatch", "--parsable", "--job-name=granulard-" + id, "--ntasks=1",
                                   "--cpus-per-task=" + std::to_string(cpus), "--time=" + std::to_string(minutes),
                                   "--output=" + (dir / ("job-a" + std::to_string(attempt) + "-%j.log")).string(),
                                   "--chdir=" + dir.string()};
  if (!partition.empty()) argv.push_back("--partition=" + partition);
  if (!account.empty()) argv.push_back("--account=" + account);
  if (!qos.empty()) argv.push_back("--qos=" + qos);
  argv.push_back(script.string());
  const auto r = run_command(argv);
  std::string job = r.output.substr(0, r.output.find_first_of(";\n"));
  if (r.status != 0 || job.empty() || job.find_first_not_of("0123456789") != std::string::npos) {
    std::fprintf(stderr, "granulard: run %s: sbatch failed: %s\n", id.c_str(), r.output.c_str());
    append(st, id, "failed", json{{"reason", "sbatch failed: " + r.output.substr(0, 500)}}.dump());
    return false;
  }
  const std::string token_sha256 = api::sha256_hex(token);
  std::lock_guard lock(st.m);
  append_locked(st, id, "job_submitted",
                json{{"attempt", attempt}, {"job_id", job}, {"cpus", cpus}, {"time_limit_minutes", minutes},
                     {"partition", partition}, {"account", account}, {"qos", qos},
                     {"token_sha256", token_sha256}}
                    .dump());
  st.attempt = attempt;
  st.job_id = job;
  st.token_sha256 = token_sha256;
  st.worker_records = 0;
  return true;
}

void Scheduler::execute_slurm(const std::string& id, const std::shared_ptr<RunState>& st) {
  const auto& o = *options_.slurm;
  const auto poll = std::chrono::milliseconds(static_cast<long>(o.poll_seconds * 1000));
  for (;;) {
    std::string job;
    {
      std::lock_guard lock(st->m);
      job = st->job_id;
    }
    if (job.empty()) {
      if (st->cancel) {
        append(*st, id, "cancelled", json{{"reason", "cancelled by request before its job was submitted"}}.dump());
        return;
      }
      if (st->attempt >= o.max_attempts) {
        append(*st, id, "failed",
               json{{"reason", "its Slurm job ended " + std::to_string(st->attempt) + " times before the run did (" +
                                   "--slurm-max-attempts); the last: " + st->last_end}}
                   .dump());
        return;
      }
      if (!submit_job(id, *st)) return;
      continue;
    }
    // Wait for the job to end, or for a cancel or the daemon's stop.
    for (;;) {
      if (stopping_) return;  // the job runs on; the next daemon reattaches to it
      if (st->cancel) {
        run_command({"scancel", job});
        for (int i = 0; i < 300 && jobs_->state(job).phase != JobPhase::ended && !stopping_; ++i)
          std::this_thread::sleep_for(std::chrono::milliseconds(100));
        const auto row = store_.run(id);
        if (row && !storage::is_terminal_status(row->status)) {
          json payload = {{"reason", "cancelled by request"}, {"job_id", job}};
          const json prog = json::parse(row->progress.empty() ? "{}" : row->progress, nullptr, false);
          if (prog.is_object() && prog.contains("step")) payload["step"] = prog["step"];
          append(*st, id, "cancelled", payload.dump());
        }
        return;
      }
      const auto js = jobs_->state(job);
      if (js.phase == JobPhase::ended) {
        int attempt = 0;
        {
          std::lock_guard lock(st->m);
          attempt = st->attempt;
        }
        ingest_spool(id, attempt);  // what the worker could not deliver
        const auto row = store_.run(id);
        if (!row || storage::is_terminal_status(row->status)) return;
        std::lock_guard lock(st->m);
        st->last_end = "job " + job + " " + js.state + (js.reason.empty() || js.reason == "None" ? "" : " (" + js.reason + ")");
        append_locked(*st, id, "job_lost",
                      json{{"attempt", st->attempt}, {"job_id", job}, {"state", js.state}, {"reason", js.reason},
                           {"status", row->status}}
                          .dump());
        std::fprintf(stderr, "granulard: run %s: %s before the run ended; %s\n", id.c_str(), st->last_end.c_str(),
                     st->attempt < o.max_attempts ? "resubmitting" : "no attempts left");
        st->job_id.clear();
        break;
      }
      std::unique_lock lock(mu_);
      cv_.wait_for(lock, poll, [&] { return stopping_.load() || st->cancel.load(); });
    }
  }
}

void Scheduler::recover_slurm() {
  std::lock_guard lock(mu_);
  std::vector<storage::RunRow> pending;
  for (const char* status : {"running", "interrupted", "queued"})
    for (const auto& id : store_.runs_with_status(status))
      if (auto row = store_.run(id)) pending.push_back(*row);
  std::sort(pending.begin(), pending.end(), [](const auto& a, const auto& b) {
    return a.created_ms != b.created_ms ? a.created_ms < b.created_ms : a.id < b.id;
  });
  int reattached = 0;
  for (const auto& row : pending) {
    auto st = track(row.id, row.version, row.last_seq);
    // The newest job of the run and the worker records after it (the daemon's own events
    // in an attempt are cancel_requested only).
    bool current = false;
    for (const auto& e : store_.events(row.id, 0, 0)) {
      if (e.type == "job_submitted") {
        const json p = json::parse(e.payload, nullptr, false);
        st->attempt = p.value("attempt", 0);
        st->job_id = p.value("job_id", "");
        st->token_sha256 = p.value("token_sha256", "");
        st->worker_records = 0;
        current = true;
      } else if (e.type == "job_lost") {
        const json p = json::parse(e.payload, nullptr, false);
        st->job_id.clear();
        st->last_end = "job " + p.value("job_id", "") + " " + p.value("state", "");
        current = false;
      } else if (current && e.type != "cancel_requested") {
        ++st->worker_records;
      }
    }
    if (st->job_id.empty() && row.status == "running") {
      // Left running by a local daemon: no job behind it.
      took(*st, row.id, store_.append(row.id, st->version, "interrupted",
                                      json{{"reason", "the daemon stopped without checkpointing (crash or kill)"}}.dump()));
    }
    if (row.cancel_requested) st->cancel = true;  // the thread scancels its job, or records the cancel
    if (!st->job_id.empty()) ++reattached;
    queue_.push_back(row.id);
  }
  if (!queue_.empty())
    std::fprintf(stderr, "granulard: %zu run(s) taken up after restart, %d with a Slurm job to reattach to\n",
                 queue_.size(), reattached);
}

}  // namespace granular::service
