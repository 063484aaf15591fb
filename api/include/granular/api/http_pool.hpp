// Replacement for cpp-httplib's fixed ThreadPool (0.11.4: max(8, cores-1) workers, each held
// by one connection for its whole life). This pool grows a thread whenever no worker is
// idle, up to `max_threads`, so live streams and idle keep-alive connections never leave
// ordinary requests waiting; extra threads retire after a quiet spell.
#pragma once

#include <condition_variable>
#include <cstddef>
#include <deque>
#include <functional>
#include <mutex>
#include <thread>
#include <vector>

#include <httplib.h>

namespace granular::api {

class ElasticPool : public httplib::TaskQueue {
 public:
  ElasticPool(std::size_t min_threads, std::size_t max_threads);
  ~ElasticPool() override;
  void enqueue(std::function<void()> fn) override;
  void shutdown() override;

  std::size_t threads() const;

 private:
  void spawn_locked();
  void worker(bool permanent);

  mutable std::mutex mutex_;
  std::condition_variable cond_;
  std::deque<std::function<void()>> jobs_;
  std::vector<std::thread> threads_;
  std::vector<std::thread::id> finished_;
  std::size_t min_, max_;
  std::size_t live_ = 0, idle_ = 0;
  bool shutdown_ = false;
};

}  // namespace granular::api
