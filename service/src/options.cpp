#include "options.hpp"

#include <charconv>
#include <cmath>
#include <cstdlib>
#include <cstring>

namespace granular::service {

const char* const kServeUsage =
    "usage: granulard serve [options]\n"
    "  --host H              address to bind (default 127.0.0.1; beyond loopback needs --token)\n"
    "  --port P              port (default 8080; 0 = any free port, printed on stdout)\n"
    "  --db FILE             SQLite database (default granulard.db)\n"
    "  --workers N           runs executed concurrently (default 1)\n"
    "  --threads-per-run M   engine threads per run (default 1)\n"
    "  --token T             bearer token required on every route but /health (env GRANULARD_TOKEN)\n"
    "  --max-body BYTES      request body limit, 413 beyond (default 1048576)\n"
    "  --allow-host NAME[:PORT]  another Host/Origin name to answer for (repeatable; default: only\n"
    "                        localhost, 127.0.0.1, [::1] and --host, with the daemon's port)\n"
    "  --max-grains N        grains per run (default 20000)\n"
    "  --max-steps N         steps per run (default 200000000)\n"
    "  --max-wall-spheres N  wall spheres a scene may need (default 20000), checked before building\n"
    "  --max-spheres N       wall and grain spheres of a scene (default 120000)\n"
    "  --max-setup-seconds S estimated build time of a scene (default 5)\n"
    "  --max-setup-bytes B   estimated memory of a built scene (default 256000000)\n"
    "  --max-trajectory-bytes B  stored trajectory frames of a run (default 256000000; 422 beyond)\n"
    "  --max-samples-per-series N  estimated samples of one observable (default 1e6), 422 beyond\n"
    "  --max-run-bytes B     estimated bytes a run adds to the database (default 2e9), 422 beyond\n"
    "  --max-wall-seconds S  estimated wall time of a run on one thread (default 86400), 422 beyond\n"
    "  --max-queued N        queued runs, 429 beyond (default 64)\n"
    "  --max-streams N       live event streams, 503 beyond (default 32)\n"
    "  --max-large-reads N   full-series reads (no max_points, over 4096 samples) streamed at\n"
    "                        once, 429 beyond (default 2)\n"
    "  --request-timeout S   seconds for a whole request's headers and body, 408 beyond (default 10)\n"
    "  --max-pending-per-client N  connections of one client address waiting for or reading a\n"
    "                        request, 429 beyond (default 16)\n"
    "  --max-pending N       such connections of all addresses; beyond, the oldest is closed\n"
    "                        (default 32)\n"
    "  --busy-timeout S      seconds a write waits for a database lock held by another process,\n"
    "                        retried with backoff, before the run fails (default 60)\n"
    "  --checkpoint-steps K  checkpoint every K steps (default 0 = by time only)\n"
    "  --checkpoint-seconds T  checkpoint every T s of wall time (default 30)\n"
    "  --heartbeat-ms MS     SSE heartbeat while idle (default 15000)\n"
    "  --executor local|slurm  where runs execute: the daemon's threads (default), or one Slurm\n"
    "                        batch job per run running `granulard worker` (docs/cluster.md);\n"
    "                        with slurm, --workers is the most jobs in Slurm at once\n"
    "  --slurm-partition P, --slurm-account A, --slurm-qos Q  sbatch -p / -A / --qos\n"
    "  --slurm-time-limit M  sbatch --time in minutes (default: the run's estimated wall time on\n"
    "                        one thread times --slurm-time-margin, at least 5 minutes)\n"
    "  --slurm-time-margin X the default time limit's margin over the estimate (default 3)\n"
    "  --slurm-max-attempts N  jobs per run: one that ends before its run is resubmitted from\n"
    "                        the newest checkpoint until N, then the run fails (default 3)\n"
    "  --slurm-spool DIR     shared folder for job scripts, tokens, logs and the workers' spool\n"
    "                        (default DB.slurm; must be the same path on the compute nodes)\n"
    "  --slurm-poll S        seconds between job-state reads (squeue; default 1)\n"
    "  --slurm-drain-seconds S  how long a job whose run has ended waits for an unreachable daemon\n"
    "                        before it leaves its records spooled for the daemon (default 120)\n"
    "  --worker-host H, --worker-port N  the worker endpoint's address (default 127.0.0.1, any port)\n"
    "  --worker-url U        the address jobs connect to (default http://H:N)\n"
    "  --worker-command PATH the granulard a job runs (default this binary)\n"
    "  --worker-max-body B   worker endpoint body limit (default 67108864; checkpoints ~10 MB)\n";

namespace {

template <class T>
bool parse_num(const char* s, T& out) {
  const auto* end = s + std::strlen(s);
  const auto r = std::from_chars(s, end, out);
  return r.ec == std::errc() && r.ptr == end;
}

bool parse_positive(const char* s, double& out) {
  char* end = nullptr;
  out = std::strtod(s, &end);
  return end && end != s && *end == '\0' && std::isfinite(out) && out > 0;
}

}  // namespace

std::optional<std::string> parse_serve_args(int argc, char** argv, DaemonOptions& o, bool& help) {
  help = false;
  if (const char* t = std::getenv("GRANULARD_TOKEN")) o.api.token = t;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--help" || a == "-h") {
      help = true;
      return std::nullopt;
    }
    if (i + 1 >= argc) return "option " + a + " needs a value (see --help)";
    const char* v = argv[++i];
    bool ok = true;
    if (a == "--host") o.host = v;
    else if (a == "--db") o.db = v;
    else if (a == "--token") o.api.token = v;
    else if (a == "--allow-host") o.api.allowed_hosts.emplace_back(v);
    else if (a == "--port") ok = parse_num(v, o.port) && o.port >= 0 && o.port < 65536;
    else if (a == "--workers") ok = parse_num(v, o.scheduler.workers) && o.scheduler.workers >= 1 && o.scheduler.workers <= 256;
    else if (a == "--threads-per-run") ok = parse_num(v, o.scheduler.threads_per_run) && o.scheduler.threads_per_run >= 1 && o.scheduler.threads_per_run <= 64;
    else if (a == "--max-body") ok = parse_num(v, o.api.max_body_bytes) && o.api.max_body_bytes >= 64;
    else if (a == "--max-grains") ok = parse_num(v, o.api.run_limits.max_grains) && o.api.run_limits.max_grains >= 1;
    else if (a == "--max-steps") ok = parse_num(v, o.api.run_limits.max_steps) && o.api.run_limits.max_steps >= 1;
    else if (a == "--max-wall-spheres") ok = parse_positive(v, o.api.run_limits.max_wall_spheres);
    else if (a == "--max-spheres") ok = parse_positive(v, o.api.run_limits.max_spheres);
    else if (a == "--max-setup-seconds") ok = parse_positive(v, o.api.run_limits.max_setup_seconds);
    else if (a == "--max-setup-bytes") ok = parse_positive(v, o.api.run_limits.max_setup_bytes);
    else if (a == "--max-trajectory-bytes") ok = parse_positive(v, o.api.max_trajectory_bytes);
    else if (a == "--max-samples-per-series") ok = parse_positive(v, o.api.run_limits.max_samples_per_series);
    else if (a == "--max-run-bytes") ok = parse_positive(v, o.api.run_limits.max_run_bytes);
    else if (a == "--max-wall-seconds") ok = parse_positive(v, o.api.run_limits.max_wall_seconds);
    else if (a == "--max-queued") ok = parse_num(v, o.scheduler.max_queued);
    else if (a == "--max-streams") ok = parse_num(v, o.api.max_streams) && o.api.max_streams >= 0;
    else if (a == "--max-large-reads") ok = parse_num(v, o.api.max_large_reads) && o.api.max_large_reads >= 1;
    else if (a == "--max-pending-per-client") ok = parse_num(v, o.api.max_pending_per_client) && o.api.max_pending_per_client >= 1;
    else if (a == "--max-pending") ok = parse_num(v, o.api.max_pending) && o.api.max_pending >= 1 && o.api.max_pending <= 4096;
    else if (a == "--request-timeout") {
      double s = 0;
      ok = parse_positive(v, s) && s <= 3600;
      o.api.request_deadline = std::chrono::milliseconds(static_cast<long>(s * 1000));
    } else if (a == "--checkpoint-steps") ok = parse_num(v, o.scheduler.checkpoint_steps);
    else if (a == "--busy-timeout") {
      double s = 0;
      ok = parse_positive(v, s) && s <= 86400;
      o.busy_timeout_ms = static_cast<int>(s * 1000);
    } else if (a == "--checkpoint-seconds") ok = parse_positive(v, o.scheduler.checkpoint_seconds);
    else if (a == "--heartbeat-ms") {
      long ms = 0;
      ok = parse_num(v, ms) && ms >= 10;
      o.api.heartbeat = std::chrono::milliseconds(ms);
    } else if (a == "--executor") {
      o.executor = v;
      ok = o.executor == "local" || o.executor == "slurm";
    } else if (a == "--slurm-partition") o.slurm.partition = v;
    else if (a == "--slurm-account") o.slurm.account = v;
    else if (a == "--slurm-qos") o.slurm.qos = v;
    else if (a == "--slurm-time-limit") ok = parse_num(v, o.slurm.time_limit_minutes) && o.slurm.time_limit_minutes >= 1;
    else if (a == "--slurm-time-margin") ok = parse_positive(v, o.slurm.time_margin);
    else if (a == "--slurm-max-attempts") ok = parse_num(v, o.slurm.max_attempts) && o.slurm.max_attempts >= 1 && o.slurm.max_attempts <= 100;
    else if (a == "--slurm-spool") o.slurm.spool = v;
    else if (a == "--slurm-poll") ok = parse_positive(v, o.slurm.poll_seconds) && o.slurm.poll_seconds <= 600;
    else if (a == "--slurm-drain-seconds") ok = parse_num(v, o.slurm.drain_seconds) && o.slurm.drain_seconds >= 0 && o.slurm.drain_seconds <= 86400;
    else if (a == "--worker-host") o.slurm.worker_host = v;
    else if (a == "--worker-port") ok = parse_num(v, o.slurm.worker_port) && o.slurm.worker_port >= 0 && o.slurm.worker_port < 65536;
    else if (a == "--worker-url") o.slurm.worker_url = v;
    else if (a == "--worker-command") o.slurm.worker_command = v;
    else if (a == "--worker-max-body") ok = parse_num(v, o.slurm.worker_max_body) && o.slurm.worker_max_body >= 1024;
    else
      return "unknown option " + a + " (see --help)";
    if (!ok) return "bad value for " + a + ": " + v;
  }
  return std::nullopt;
}

}  // namespace granular::service
