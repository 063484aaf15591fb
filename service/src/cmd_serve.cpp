// granulard serve: the daemon until SIGTERM/SIGINT, which checkpoint running runs, record
// them as interrupted and exit 0; the next start resumes them.
#include <pthread.h>
#include <signal.h>

#include <cstdio>
#include <exception>

#include "commands.hpp"
#include "granular/service/daemon.hpp"
#include "options.hpp"

namespace granular::service {

int cmd_serve(int argc, char** argv) {
  DaemonOptions options;
  bool help = false;
  if (const auto err = parse_serve_args(argc, argv, options, help)) {
    std::fprintf(stderr, "granulard serve: %s\n", err->c_str());
    return 2;
  }
  if (help) {
    std::fputs(kServeUsage, stdout);
    return 0;
  }
  // A client that leaves mid-answer must not kill the daemon.
  signal(SIGPIPE, SIG_IGN);
  // Block the stop signals in every thread (they inherit the mask) and take them here.
  sigset_t stop_signals;
  sigemptyset(&stop_signals);
  sigaddset(&stop_signals, SIGTERM);
  sigaddset(&stop_signals, SIGINT);
  pthread_sigmask(SIG_BLOCK, &stop_signals, nullptr);
  try {
    Daemon daemon(options);
    const int port = daemon.start();
    std::printf("granulard: listening on http://%s:%d (database %s)\n", options.host.c_str(), port, options.db.c_str());
    std::fflush(stdout);
    int sig = 0;
    sigwait(&stop_signals, &sig);
    std::fprintf(stderr, "granulard: %s received; checkpointing running runs\n", sig == SIGINT ? "SIGINT" : "SIGTERM");
    daemon.stop();
    std::fprintf(stderr, "granulard: stopped cleanly\n");
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "granulard serve: %s\n", e.what());
    return 1;
  }
}

}  // namespace granular::service
