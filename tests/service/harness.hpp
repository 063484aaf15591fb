// Test harness: a real daemon (store file, scheduler, HTTP server) on an ephemeral
// loopback port in this process, and a few HTTP helpers.
#pragma once

#include <gtest/gtest.h>
#include <httplib.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <memory>
#include <string>
#include <thread>

#include <nlohmann/json.hpp>

#include "granular/service/daemon.hpp"

namespace granular::testing {

using nlohmann::json;

/// A temporary directory removed at the end of the test.
class TempDir {
 public:
  TempDir() {
    std::string tmpl = (std::filesystem::temp_directory_path() / "granulard-test-XXXXXX").string();
    if (!mkdtemp(tmpl.data())) throw std::runtime_error("mkdtemp failed");
    path_ = tmpl;
  }
  ~TempDir() {
    std::error_code ec;
    std::filesystem::remove_all(path_, ec);
  }
  std::string file(const std::string& name) const { return (path_ / name).string(); }

 private:
  std::filesystem::path path_;
};

/// Tiny drum: 20 composite grains, short settling. `sim_time` sets the length
/// (about 0.1 s of wall time per simulated time unit on one core).
inline json tiny_drum(double sim_time = 0.5, std::uint64_t seed = 7) {
  return {{"scenario", "drum"},
          {"preset", "quick"},
          {"seed", seed},
          {"grains", {{"model", "composite"}, {"count", 20}}},
          {"drum", {{"diameter", 50}, {"omega", 0.05}, {"settle_max_time", 0.5}}},
          {"duration", {{"sim_time", sim_time}}},
          {"sampling", {{"interval", 0.05}}}};
}

inline json tiny_heap(std::uint64_t seed = 3) {
  return {{"scenario", "heap"},
          {"preset", "quick"},
          {"seed", seed},
          {"grains", {{"model", "sphere"}, {"count", 5}}},
          {"heap", {{"platform_length", 40}, {"max_wait", 0.5}}},
          {"duration", {{"sim_time", 1.0}}}};
}

inline service::DaemonOptions test_options(const std::string& db) {
  service::DaemonOptions o;
  o.host = "127.0.0.1";
  o.port = 0;
  o.db = db;
  o.scheduler.workers = 2;
  o.scheduler.checkpoint_seconds = 0.2;
  o.scheduler.progress_seconds = 0.1;
  o.api.heartbeat = std::chrono::milliseconds(100);
  o.api.stream_poll = std::chrono::milliseconds(50);
  o.api.run_limits.max_grains = 5000;
  o.api.run_limits.max_steps = 50'000'000;
  return o;
}

class TestDaemon {
 public:
  explicit TestDaemon(service::DaemonOptions options) : daemon_(std::make_unique<service::Daemon>(std::move(options))) {
    port_ = daemon_->start();
  }
  ~TestDaemon() { stop(); }
  void stop() {
    if (daemon_) daemon_->stop();
  }
  int port() const { return port_; }
  service::Daemon& daemon() { return *daemon_; }
  httplib::Client client() const {
    httplib::Client c("127.0.0.1", port_);
    c.set_read_timeout(20, 0);
    c.set_connection_timeout(5, 0);
    return c;
  }

 private:
  std::unique_ptr<service::Daemon> daemon_;
  int port_ = 0;
};

inline json body_json(const httplib::Result& r) {
  if (!r) return json();
  return json::parse(r->body, nullptr, false);
}

inline httplib::Result post_json(httplib::Client& c, const std::string& path, const json& body,
                                 httplib::Headers headers = {}) {
  return c.Post(path.c_str(), headers, body.dump(), "application/json");
}

/// Submits and returns the run id (fails the test on anything but 202).
inline std::string submit(httplib::Client& c, const json& body) {
  auto r = post_json(c, "/runs", body);
  EXPECT_TRUE(r);
  if (!r) return "";
  EXPECT_EQ(r->status, 202) << r->body;
  return body_json(r).value("id", "");
}

/// The status code of a raw HTTP answer (0 when it is not one).
inline int status_of(const std::string& response) {
  if (response.rfind("HTTP/1.", 0) != 0 || response.size() < 12) return 0;
  return std::atoi(response.substr(9, 3).c_str());
}

inline bool terminal(const std::string& s) { return s == "succeeded" || s == "failed" || s == "cancelled"; }

/// Polls GET /runs/{id} until the run ends (or `timeout`); returns the last representation.
inline json wait_terminal(httplib::Client& c, const std::string& id, double timeout_s = 60) {
  const auto until = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
  json j;
  while (std::chrono::steady_clock::now() < until) {
    auto r = c.Get(("/runs/" + id).c_str());
    if (r && r->status == 200) {
      j = body_json(r);
      if (terminal(j.value("status", ""))) return j;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(25));
  }
  ADD_FAILURE() << "run " << id << " did not finish within " << timeout_s << " s; last: " << j.dump();
  return j;
}

template <class Pred>
bool eventually(Pred pred, double timeout_s = 30) {
  const auto until = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
  while (std::chrono::steady_clock::now() < until) {
    if (pred()) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  return pred();
}

}  // namespace granular::testing
