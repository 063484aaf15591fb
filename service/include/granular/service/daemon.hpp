// The daemon as an object: store, scheduler, HTTP server. cmd_serve runs one until a
// signal; tests and the API benchmark run one in-process on an ephemeral port.
#pragma once

#include <memory>
#include <string>
#include <thread>

#include <httplib.h>

#include "granular/api/api.hpp"
#include "granular/api/http_server.hpp"
#include "granular/storage/store.hpp"
#include "granular/service/scheduler.hpp"
#include "granular/service/slurm.hpp"

namespace granular::service {

struct DaemonOptions {
  std::string host = "127.0.0.1";
  int port = 8080;  ///< 0 = any free port (see Daemon::port())
  std::string db = "granulard.db";
  SchedulerOptions scheduler;
  int busy_timeout_ms = 60000;  ///< --busy-timeout: a write waits this long for another process's lock
  api::ApiConfig api;
  std::string executor = "local";  ///< --executor: local (runs on the daemon's threads) or slurm
  SlurmOptions slurm;              ///< --slurm-* and --worker-* (executor slurm)
};

/// True for 127.0.0.0/8, ::1 and "localhost": no token needed there.
bool is_loopback(const std::string& host);

class Daemon {
 public:
  /// Opens the store, recovers runs left over by the previous daemon, starts the workers.
  /// Throws std::runtime_error (store errors, token missing for a non-loopback host).
  explicit Daemon(DaemonOptions options);
  ~Daemon();
  Daemon(const Daemon&) = delete;
  Daemon& operator=(const Daemon&) = delete;

  /// Binds and serves in a background thread; returns the port. Throws if it cannot bind.
  int start();
  /// Streams end, running runs checkpoint and are recorded as interrupted, server stops.
  void stop();
  int port() const { return port_; }
  Scheduler& scheduler() { return *scheduler_; }
  storage::Store& store() { return *store_; }
  api::Api& api() { return *api_; }
  api::HttpServer& server() { return server_; }

 private:
  void start_worker_endpoint();
  DaemonOptions options_;
  std::unique_ptr<storage::Store> store_;
  std::unique_ptr<Scheduler> scheduler_;
  std::unique_ptr<api::Api> api_;
  api::HttpServer server_;
  std::thread listener_;
  // The Slurm executor's worker endpoint (worker_endpoint.cpp): a server of its own.
  std::unique_ptr<httplib::Server> worker_server_;
  std::thread worker_listener_;
  int port_ = 0;
  bool stopped_ = false;
};

}  // namespace granular::service
