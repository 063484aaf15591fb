// The store's machinery: opening (migration, WAL), the one writer thread with group
// commit, and the reader connection pool. All writes go through the writer thread, which
// owns the only write connection (no SQLITE_BUSY between our own writers, and the WAL
// reset bug of SQLite < 3.51.3 needs two writing connections).
#include <chrono>

#include "migrations.hpp"
#include "projection.hpp"
#include "sqlite_store.hpp"

namespace granular::storage {
namespace detail {

std::int64_t now_ms() {
  return std::chrono::duration_cast<std::chrono::milliseconds>(
             std::chrono::system_clock::now().time_since_epoch()).count();
}

SqliteStore::SqliteStore(const std::string& path, const StoreOptions& options)
    : path_(path), options_(options), types_(options.event_types) {
  if (path.empty() || path == ":memory:" || path.rfind("file:", 0) == 0)
    throw StoreError("store needs a database file path (WAL readers share it), got '" + path + "'");
  writer_ = std::make_unique<Conn>(path, SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE, options.busy_timeout_ms);
  refuse_newer(*writer_, path_);  // before anything changes the file
  {
    auto q = writer_->query("PRAGMA journal_mode = WAL");
    const std::string mode = q.step() ? q.text(0) : "";
    if (mode != "wal") throw StoreError("cannot put '" + path + "' in WAL mode (got '" + mode + "')");
  }
  set_sync(true);
  const bool rebuild = migrate(*writer_, path_);
  check_row_tables(*writer_, types_);
  if (rebuild) {
    writer_->exec("BEGIN IMMEDIATE");
    try {
      detail::rebuild_projections(*writer_, types_);
      writer_->exec("COMMIT");
    } catch (...) {
      writer_->exec("ROLLBACK");
      throw;
    }
  }
  thread_ = std::thread([this] { writer_loop(); });
}

SqliteStore::~SqliteStore() {
  {
    std::lock_guard lock(mu_);
    stopping_ = true;
  }
  cv_.notify_all();
  thread_.join();
  readers_.clear();
  writer_.reset();  // closed last, so the final WAL checkpoint happens on the writer
}

void SqliteStore::rebuild_projections() {
  submit(true, [this](Conn& c) { detail::rebuild_projections(c, types_); });
}

int SqliteStore::schema_version() {
  auto lease = reader();
  auto q = lease->query("PRAGMA user_version");
  return q.step() ? static_cast<int>(q.int64(0)) : 0;
}

// ---------------------------------------------------------------- reader pool

SqliteStore::Lease SqliteStore::reader() {
  {
    std::lock_guard lock(pool_mu_);
    if (!readers_.empty()) {
      auto c = std::move(readers_.back());
      readers_.pop_back();
      return Lease(*this, std::move(c));
    }
  }
  auto c = std::make_unique<Conn>(path_, SQLITE_OPEN_READWRITE, options_.busy_timeout_ms);
  // Only the writer checkpoints the WAL (one checkpointing connection).
  sqlite3_db_config(c->handle(), SQLITE_DBCONFIG_NO_CKPT_ON_CLOSE, 1, nullptr);
  c->exec("PRAGMA query_only = ON");
  return Lease(*this, std::move(c));
}

void SqliteStore::release(std::unique_ptr<Conn> c) {
  if (!c) return;
  if (c->in_transaction()) return;  // a failed read left state behind: drop it
  std::lock_guard lock(pool_mu_);
  if (readers_.size() < 16) readers_.push_back(std::move(c));
}

// ---------------------------------------------------------------- writer

void SqliteStore::set_sync(bool durable) {
  const int want = durable ? 2 : 1;
  if (sync_ == want) return;
  writer_->exec(durable ? "PRAGMA synchronous = FULL" : "PRAGMA synchronous = NORMAL");
  sync_ = want;
}

void SqliteStore::submit(bool durable, std::function<void(Conn&)> fn) {
  Job job;
  job.fn = std::move(fn);
  job.durable = durable;
  auto done = job.done.get_future();
  {
    std::lock_guard lock(mu_);
    if (stopping_) throw StoreError("store is closing");
    queue_.push_back(&job);
  }
  cv_.notify_one();
  done.get();
  if (job.error) std::rethrow_exception(job.error);
}

void SqliteStore::writer_loop() {
  std::vector<Job*> group;
  for (;;) {
    {
      std::unique_lock lock(mu_);
      cv_.wait(lock, [&] { return stopping_ || !queue_.empty(); });
      if (queue_.empty()) return;  // stopping and drained
      // Group commit: whatever queued up meanwhile shares one transaction.
      while (!queue_.empty() && group.size() < 256) {
        group.push_back(queue_.front());
        queue_.pop_front();
      }
    }
    run_group(group);
    group.clear();
  }
}

void SqliteStore::run_group(std::vector<Job*>& group) {
  Conn& c = *writer_;
  bool durable = false;
  for (auto* j : group) durable = durable || j->durable;
  std::exception_ptr fatal;
  try {
    set_sync(durable);
    c.exec("BEGIN IMMEDIATE");
    for (auto* j : group) {
      c.exec("SAVEPOINT job");
      try {
        j->fn(c);
        c.exec("RELEASE job");
      } catch (...) {
        j->error = std::current_exception();
        if (!c.in_transaction()) throw StoreError("write transaction aborted by SQLite");
        c.exec("ROLLBACK TO job");
        c.exec("RELEASE job");
      }
    }
    c.exec("COMMIT");
  } catch (...) {
    fatal = std::current_exception();
    if (c.in_transaction()) {
      try {
        c.exec("ROLLBACK");
      } catch (...) {
      }
    }
  }
  for (auto* j : group) {
    if (fatal && !j->error) j->error = fatal;
    j->done.set_value();
  }
}

}  // namespace detail

std::unique_ptr<Store> Store::open(const std::string& path, const StoreOptions& options) {
  return std::make_unique<detail::SqliteStore>(path, options);
}

}  // namespace granular::storage
