// SqliteStore: the Store on one SQLite file, declared once; its members are defined by
// concern in store.cpp (writer thread, reader pool), store_events.cpp, store_runs.cpp,
// store_samples.cpp and store_checkpoints.cpp.
#pragma once

#include <condition_variable>
#include <deque>
#include <exception>
#include <functional>
#include <future>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "granular/storage/store.hpp"
#include "sqlite.hpp"

namespace granular::storage::detail {

std::int64_t now_ms();

class SqliteStore final : public Store {
 public:
  SqliteStore(const std::string& path, const StoreOptions& options);
  ~SqliteStore() override;

  // events (store_events.cpp)
  EventRecord append(const std::string& run_id, std::int64_t expected_version, const std::string& type,
                     const std::string& payload) override;
  std::vector<EventRecord> events(const std::string& run_id, std::int64_t after_seq, int limit) override;

  // samples (store_samples.cpp)
  EventRecord append_samples(const std::string& run_id, std::int64_t expected_version,
                             const std::vector<SampleRow>& samples) override;
  std::vector<std::string> observable_names(const std::string& run_id) override;
  std::vector<SamplePoint> series(const std::string& run_id, const std::string& name, std::optional<double> from,
                                  std::optional<double> to) override;
  std::vector<Bucket> series_buckets(const std::string& run_id, const std::string& name, std::optional<double> from,
                                     std::optional<double> to, int buckets) override;
  SeriesExtent series_extent(const std::string& run_id, const std::string& name, std::optional<double> from,
                             std::optional<double> to, std::int64_t cap = 0) override;
  std::vector<SamplePoint> series_page(const std::string& run_id, const std::string& name, double after, double to,
                                       int limit) override;

  // checkpoints (store_checkpoints.cpp)
  EventRecord put_checkpoint(const std::string& run_id, std::int64_t expected_version,
                             const Checkpoint& checkpoint) override;
  std::optional<Checkpoint> latest_checkpoint(const std::string& run_id) override;
  std::optional<Checkpoint> checkpoint_back(const std::string& run_id, int n) override;
  std::optional<Checkpoint> checkpoint_nearest(const std::string& run_id, double sim_time) override;

  // trajectory frames (store_frames.cpp)
  void put_frames(const std::string& run_id, const std::vector<TrajectoryFrame>& frames) override;
  void discard_frames_after(const std::string& run_id, std::int64_t step) override;
  std::vector<TrajectoryFrame> frames(const std::string& run_id, std::int64_t after_step, int limit, double t_from,
                                      double t_to) override;
  TrajectoryInfo trajectory_info(const std::string& run_id) override;
  std::optional<TrajectoryFrame> frame_at(const std::string& run_id, std::int64_t index) override;

  // runs and idempotency keys (store_runs.cpp)
  std::optional<RunRow> run(const std::string& run_id) override;
  RunPage list_runs(const RunFilter& filter) override;
  std::optional<std::string> find_by_hash(const std::string& param_hash) override;
  std::vector<std::string> runs_with_status(const std::string& status) override;
  std::optional<std::pair<std::string, std::string>> idempotency(const std::string& key) override;
  void put_idempotency(const std::string& key, const std::string& body_hash, const std::string& run_id) override;

  // maintenance (store.cpp)
  void rebuild_projections() override;
  int schema_version() override;
  const EventTypes& event_types() const override { return types_; }

 private:
  // A reader connection borrowed from the pool for one call; returned on destruction.
  class Lease {
   public:
    Lease(SqliteStore& s, std::unique_ptr<Conn> c) : s_(s), c_(std::move(c)) {}
    ~Lease() { s_.release(std::move(c_)); }
    Lease(const Lease&) = delete;
    Lease& operator=(const Lease&) = delete;
    Conn* operator->() { return c_.get(); }
    Conn& operator*() { return *c_; }

   private:
    SqliteStore& s_;
    std::unique_ptr<Conn> c_;
  };

  struct Job {
    std::function<void(Conn&)> fn;
    bool durable = true;
    std::exception_ptr error;
    std::promise<void> done;
  };

  Lease reader();
  void release(std::unique_ptr<Conn> c);
  std::optional<Checkpoint> read_checkpoint(const char* sql, const std::string& run_id, double t);

  /// Appends one event inside the writer's transaction: checks the expected version and
  /// the transition, inserts, and updates the projections.
  EventRecord insert_event(Conn& c, const std::string& run_id, std::int64_t expected_version,
                           const std::string& type, const std::string& payload);
  void set_sync(bool durable);
  /// Blocks the caller until its job has committed (or failed).
  void submit(bool durable, std::function<void(Conn&)> fn);
  void writer_loop();
  void run_group(std::vector<Job*>& group);

  std::string path_;
  StoreOptions options_;
  EventTypes types_;
  std::unique_ptr<Conn> writer_;
  int sync_ = -1;
  std::thread thread_;
  std::mutex mu_;
  std::condition_variable cv_;
  std::deque<Job*> queue_;
  bool stopping_ = false;
  std::mutex pool_mu_;
  std::vector<std::unique_ptr<Conn>> readers_;
};

}  // namespace granular::storage::detail
