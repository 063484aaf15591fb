// The setup pool: the threads that build scenes for estimates (dry runs and submits), off
// the HTTP threads, a few at a time, with a bounded queue, so no number of requests can run
// more than `threads` builds at once or keep the daemon from stopping.
#pragma once

#include <condition_variable>
#include <deque>
#include <functional>
#include <mutex>
#include <thread>
#include <vector>

namespace granular::service {

class SetupPool {
 public:
  SetupPool(int threads, std::size_t max_waiting);
  ~SetupPool();
  SetupPool(const SetupPool&) = delete;
  SetupPool& operator=(const SetupPool&) = delete;

  /// Queues `job`; false when the queue is full or the pool is stopping (the job is dropped).
  bool post(std::function<void()> job);
  /// Drops the queued jobs (their owners see them abandoned) and joins the threads once
  /// their current builds end.
  void stop();

 private:
  void loop();

  std::mutex mu_;
  std::condition_variable cv_;
  std::deque<std::function<void()>> jobs_;
  std::vector<std::thread> threads_;
  std::size_t max_waiting_;
  bool stopping_ = false;
};

}  // namespace granular::service
