#include "granular/service/daemon.hpp"

#include <arpa/inet.h>

#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <stdexcept>

#include "granular/service/event_types.hpp"
#include "slurm_internal.hpp"

namespace granular::service {

bool is_loopback(const std::string& host) {
  if (host == "localhost" || host == "::1") return true;
  in_addr a{};
  if (inet_pton(AF_INET, host.c_str(), &a) == 1) return (ntohl(a.s_addr) >> 24) == 127;
  return false;
}

Daemon::Daemon(DaemonOptions options) : options_(std::move(options)) {
  if (!is_loopback(options_.host) && options_.api.token.empty())
    throw std::runtime_error("binding to " + options_.host +
                             " (beyond loopback) requires a token: --token T or GRANULARD_TOKEN");
  options_.api.max_queued = options_.scheduler.max_queued;
  options_.scheduler.max_trajectory_bytes = options_.api.max_trajectory_bytes;
  options_.api.run_limits.max_threads = options_.scheduler.threads_per_run;
  options_.api.run_limits.slurm_executor = options_.executor == "slurm";
  // The running run's bound is the submission's unless a test sets a lower one.
  if (options_.scheduler.max_samples_per_series <= 0)
    options_.scheduler.max_samples_per_series = options_.api.run_limits.max_samples_per_series;
  if (options_.scheduler.max_run_bytes <= 0) options_.scheduler.max_run_bytes = options_.api.run_limits.max_run_bytes;
  auto so = store_options();
  so.busy_timeout_ms = options_.busy_timeout_ms;
  options_.scheduler.busy_timeout_ms = options_.busy_timeout_ms;
  if (options_.executor == "slurm") {
    auto& sl = options_.slurm;
    namespace fs = std::filesystem;
    if (sl.spool.empty()) sl.spool = options_.db + ".slurm";  // beside the database, on the shared folder
    sl.spool = fs::absolute(sl.spool).string();
    fs::create_directories(sl.spool);
    if (sl.worker_command.empty()) sl.worker_command = fs::read_symlink("/proc/self/exe").string();
    options_.scheduler.slurm = std::make_shared<const SlurmOptions>(sl);
  } else if (options_.executor != "local") {
    throw std::runtime_error("--executor must be local or slurm, not " + options_.executor);
  }
  store_ = storage::Store::open(options_.db, so);
  scheduler_ = std::make_unique<Scheduler>(*store_, options_.scheduler);
  scheduler_->recover();
  scheduler_->start();
  api_ = std::make_unique<api::Api>(*scheduler_, options_.api);
  api_->install(server_);
  if (options_.scheduler.slurm) start_worker_endpoint();
}

void Daemon::start_worker_endpoint() {
  const auto& sl = *options_.scheduler.slurm;
  worker_server_ = std::make_unique<httplib::Server>();
  install_worker_endpoint(*worker_server_, *scheduler_, sl);
  const int port = sl.worker_port == 0 ? worker_server_->bind_to_any_port(sl.worker_host)
                                       : (worker_server_->bind_to_port(sl.worker_host, sl.worker_port) ? sl.worker_port : -1);
  if (port <= 0)
    throw std::runtime_error("cannot bind the worker endpoint to " + sl.worker_host + ":" + std::to_string(sl.worker_port));
  worker_listener_ = std::thread([this] { worker_server_->listen_after_bind(); });
  // Jobs read the endpoint's address from the shared folder each time they connect, so a
  // restarted daemon on another port is found again.
  const std::string url = sl.worker_url.empty() ? "http://" + sl.worker_host + ":" + std::to_string(port) : sl.worker_url;
  replace_file(std::filesystem::path(sl.spool) / "daemon-url", url + "\n");
}

Daemon::~Daemon() { stop(); }

int Daemon::start() {
  if (options_.port == 0) {
    port_ = server_.bind_to_any_port(options_.host);
    if (port_ <= 0) throw std::runtime_error("cannot bind to " + options_.host);
  } else {
    if (!server_.bind_to_port(options_.host, options_.port))
      throw std::runtime_error("cannot bind to " + options_.host + ":" + std::to_string(options_.port) +
                               " (in use? try --port 0)");
    port_ = options_.port;
  }
  api_->set_address(options_.host, port_);
  listener_ = std::thread([this] { server_.listen_after_bind_backlog(); });
  // 0.11.4 has no wait_until_ready(): poll is_running().
  for (int i = 0; i < 500 && !server_.is_running(); ++i) std::this_thread::sleep_for(std::chrono::milliseconds(2));
  return port_;
}

void Daemon::stop() {
  if (stopped_) return;
  stopped_ = true;
  // Streams see the flag within one poll interval and end; then the workers checkpoint.
  scheduler_->begin_stop();
  scheduler_->stop();
  server_.stop();
  if (listener_.joinable()) listener_.join();
  if (worker_server_) worker_server_->stop();
  if (worker_listener_.joinable()) worker_listener_.join();
}

}  // namespace granular::service
