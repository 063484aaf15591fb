#include "granular/api/http_pool.hpp"

#include <chrono>

namespace granular::api {

ElasticPool::ElasticPool(std::size_t min_threads, std::size_t max_threads)
    : min_(min_threads), max_(max_threads < min_threads ? min_threads : max_threads) {
  std::lock_guard lock(mutex_);
  for (std::size_t i = 0; i < min_; ++i) spawn_locked();
}

ElasticPool::~ElasticPool() { shutdown(); }

void ElasticPool::spawn_locked() {
  // Reap retired workers: they have released the lock and only have to return.
  for (const auto id : finished_) {
    for (auto it = threads_.begin(); it != threads_.end(); ++it) {
      if (it->get_id() == id) {
        it->join();
        threads_.erase(it);
        break;
      }
    }
  }
  finished_.clear();
  const bool permanent = live_ < min_;
  ++live_;
  threads_.emplace_back([this, permanent] { worker(permanent); });
}

void ElasticPool::enqueue(std::function<void()> fn) {
  {
    std::lock_guard lock(mutex_);
    jobs_.push_back(std::move(fn));
    // Grow when every worker is busy: a connection never waits behind a stream.
    if (idle_ < jobs_.size() && live_ < max_) spawn_locked();
  }
  cond_.notify_one();
}

void ElasticPool::worker(bool permanent) {
  std::unique_lock lock(mutex_);
  for (;;) {
    ++idle_;
    const bool woke = cond_.wait_for(lock, std::chrono::seconds(30), [&] { return shutdown_ || !jobs_.empty(); });
    --idle_;
    if (!woke && !permanent) break;  // quiet: retire a surplus thread
    if (jobs_.empty()) {
      if (shutdown_) break;
      continue;
    }
    auto fn = std::move(jobs_.front());
    jobs_.pop_front();
    lock.unlock();
    fn();
    lock.lock();
  }
  --live_;
  if (!shutdown_) finished_.push_back(std::this_thread::get_id());
}

void ElasticPool::shutdown() {
  std::vector<std::thread> threads;
  {
    std::lock_guard lock(mutex_);
    if (shutdown_ && threads_.empty()) return;
    shutdown_ = true;
    threads.swap(threads_);
  }
  cond_.notify_all();
  for (auto& t : threads) t.join();
}

std::size_t ElasticPool::threads() const {
  std::lock_guard lock(mutex_);
  return live_;
}

}  // namespace granular::api
