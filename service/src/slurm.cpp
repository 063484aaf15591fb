// Calls into Slurm: a command runner (no shell, so run ids and paths need no quoting) and the
// job-state watcher over squeue.
#include "granular/service/slurm.hpp"

#include <poll.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <sstream>

extern char** environ;

namespace granular::service {

CommandResult run_command(const std::vector<std::string>& argv) {
  CommandResult r;
  if (argv.empty()) return r;
  int fds[2];
  if (pipe(fds) != 0) return r;
  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  posix_spawn_file_actions_adddup2(&fa, fds[1], 1);
  posix_spawn_file_actions_adddup2(&fa, fds[1], 2);
  posix_spawn_file_actions_addclose(&fa, fds[0]);
  posix_spawn_file_actions_addopen(&fa, 0, "/dev/null", 0, 0);
  std::vector<char*> args;
  for (const auto& a : argv) args.push_back(const_cast<char*>(a.c_str()));
  args.push_back(nullptr);
  pid_t pid = -1;
  const int err = posix_spawnp(&pid, args[0], &fa, nullptr, args.data(), environ);
  posix_spawn_file_actions_destroy(&fa);
  close(fds[1]);
  if (err != 0) {
    close(fds[0]);
    r.output = argv[0] + ": cannot start it (is Slurm installed and on PATH?)";
    return r;
  }
  char buf[4096];
  for (;;) {
    const ssize_t n = read(fds[0], buf, sizeof buf);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) break;
    if (r.output.size() < (1u << 20)) r.output.append(buf, static_cast<std::size_t>(n));
  }
  close(fds[0]);
  int status = 0;
  while (waitpid(pid, &status, 0) < 0 && errno == EINTR) {
  }
  r.status = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + (WIFSIGNALED(status) ? WTERMSIG(status) : 0);
  return r;
}

JobState JobWatcher::state(const std::string& job_id) {
  std::lock_guard lock(mu_);
  const auto now = std::chrono::steady_clock::now();
  if (!listed_ || std::chrono::duration<double>(now - last_).count() >= poll_) refresh();
  if (!listed_) return {};  // squeue failed: unknown, keep waiting
  auto it = states_.find(job_id);
  if (it == states_.end() && last_ <= asked_.try_emplace(job_id, now).first->second) {
    // Listed before this job was first asked about (submitted since): list again.
    refresh();
    if (!listed_) return {};
    it = states_.find(job_id);
  }
  if (it == states_.end()) {
    // squeue lists every job the controller knows; it was listed after sbatch returned,
    // so one missing now ended and was purged.
    JobState gone;
    gone.phase = JobPhase::ended;
    gone.state = "GONE";
    gone.reason = "Slurm no longer lists the job";
    return gone;
  }
  return it->second;
}

void JobWatcher::refresh() {
  last_ = std::chrono::steady_clock::now();
  const auto r = run_command({"squeue", "--me", "-h", "-t", "all", "-o", "%i|%T|%r"});
  if (r.status != 0) {
    listed_ = false;
    return;
  }
  listed_ = true;
  states_.clear();
  std::istringstream in(r.output);
  std::string line;
  while (std::getline(in, line)) {
    const auto a = line.find('|');
    const auto b = a == std::string::npos ? a : line.find('|', a + 1);
    if (b == std::string::npos) continue;
    JobState s;
    s.state = line.substr(a + 1, b - a - 1);
    s.reason = line.substr(b + 1);
    if (s.state == "PENDING" || s.state == "CONFIGURING" || s.state == "REQUEUED" || s.state == "RESV_DEL_HOLD" ||
        s.state == "REQUEUE_HOLD" || s.state == "REQUEUE_FED" || s.state == "SUSPENDED")
      s.phase = JobPhase::pending;
    else if (s.state == "RUNNING" || s.state == "COMPLETING" || s.state == "STAGE_OUT" || s.state == "SIGNALING" ||
             s.state == "RESIZING" || s.state == "STOPPED")
      s.phase = JobPhase::running;
    else
      s.phase = JobPhase::ended;
    states_[line.substr(0, a)] = s;
  }
}

}  // namespace granular::service
