// Crash safety, measured: a real child process writes runs (events, sample batches,
// checkpoints) to a real database file from two threads and is SIGKILLed at varied
// moments; after each kill the file must pass integrity_check, hold every event the
// child had seen committed, hold no partial event, and equal its own rebuild.
#include <gtest/gtest.h>
#include <poll.h>
#include <signal.h>
#include <sqlite3.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <thread>

#include "granular/storage/inspect.hpp"
#include "granular/storage/store.hpp"
#include "temp_db.hpp"

namespace granular::storage {
namespace {

using testing::TempDb;

// What the child reports after each append returned (i.e. after its commit).
struct Committed {
  std::int64_t seq;
  std::int64_t version;
  std::int32_t kill_point;
  std::int32_t type;  // index into kTypes
  char run_id[16];
};
static_assert(sizeof(Committed) <= PIPE_BUF, "pipe writes must be atomic");

constexpr const char* kTypes[] = {"submitted", "started", "samples", "progress", "avalanche", "checkpoint", "completed"};

std::vector<std::uint8_t> blob_for(int step) {
  std::vector<std::uint8_t> b(24 * 1024 + step % 1000);
  for (std::size_t i = 0; i < b.size(); ++i) b[i] = static_cast<std::uint8_t>(i * 31 + step);
  return b;
}

void report(int fd, const EventRecord& e, int kill_point, int type) {
  Committed c{e.seq, e.version, kill_point, type, {}};
  std::snprintf(c.run_id, sizeof c.run_id, "%s", e.run_id.c_str());
  if (::write(fd, &c, sizeof c) != static_cast<ssize_t>(sizeof c)) _exit(4);
}

// Child: runs until killed. Each thread writes one run after another.
[[noreturn]] void child_main(const std::string& path, int fd, int kill_point) {
  try {
    auto store = Store::open(path, testing::declared_types(StoreOptions{5000, 2, {}}));
    auto writer = [&](int thread) {
      for (int n = 0;; ++n) {
        char id[16];
        std::snprintf(id, sizeof id, "k%d-%d-%d", kill_point, thread, n);
        auto e = store->append(id, 0, "submitted",
                               R"({"params":{"scenario":"drum","grains":{"model":"sphere"}},"seed":1,"param_hash":"x"})");
        report(fd, e, kill_point, 0);
        e = store->append(id, e.version, "started", "{}");
        report(fd, e, kill_point, 1);
        for (int step = 0; step < 40; ++step) {
          std::vector<SampleRow> batch;
          // Thread 1 writes big batches, so kills often land inside a long commit.
          const int n_samples = thread == 0 ? 100 : 400;
          for (int i = 0; i < n_samples; ++i) {
            const double t = step * n_samples + i;
            batch.push_back({"theta_deg", t, t * 0.5});
            if (i % 4 == 0) batch.push_back({"ekin", t, -t});
          }
          e = store->append_samples(id, e.version, batch);
          report(fd, e, kill_point, 2);
          e = store->append(id, e.version, "progress", "{\"step\":" + std::to_string(step) + "}");
          report(fd, e, kill_point, 3);
          if (step % 7 == 3) {
            e = store->append(id, e.version, "avalanche", R"({"t": 1.5, "size_grains": 9, "mass": 2.25})");
            report(fd, e, kill_point, 4);
          }
          if (step % 5 == 4) {
            e = store->put_checkpoint(id, e.version, {id, step, step * 100.0, blob_for(step)});
            report(fd, e, kill_point, 5);
          }
        }
        e = store->append(id, e.version, "completed", R"({"summary":{"theta_mean_deg":30}})");
        report(fd, e, kill_point, 6);
        // Rebuilds too are one transaction: a kill inside one must leave the old tables.
        if (thread == 0) store->rebuild_projections();
      }
    };
    std::thread other(writer, 1);
    writer(0);
    other.join();
  } catch (const std::exception& ex) {
    std::fprintf(stderr, "crash child: %s\n", ex.what());
    _exit(3);
  }
  _exit(0);
}

struct KillResult {
  std::vector<Committed> committed;
  bool killed = false;
};

// Kills the child `delay_ms` after the fork, or after its first commit report when
// `after_first_commit` (so the kill lands while it writes, not while it starts up).
KillResult run_and_kill(const std::string& path, int kill_point, int delay_ms, bool after_first_commit) {
  int fds[2];
  EXPECT_EQ(::pipe(fds), 0);
  const pid_t pid = ::fork();
  if (pid == 0) {
    ::close(fds[0]);
    child_main(path, fds[1], kill_point);
  }
  ::close(fds[1]);
  KillResult out;
  auto drain = [&](int timeout_ms) {
    pollfd p{fds[0], POLLIN, 0};
    if (::poll(&p, 1, timeout_ms) <= 0) return false;
    Committed c;
    std::size_t got = 0;
    while (got < sizeof c) {  // records are written atomically, so only EOF interrupts one
      const ssize_t r = ::read(fds[0], reinterpret_cast<char*>(&c) + got, sizeof c - got);
      if (r <= 0) return false;
      got += static_cast<std::size_t>(r);
    }
    out.committed.push_back(c);
    return true;
  };
  if (after_first_commit) drain(5000);
  // Read while the child writes (a full pipe would stall it), until the kill time.
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::milliseconds(delay_ms);
  while (std::chrono::steady_clock::now() < deadline) {
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - std::chrono::steady_clock::now());
    drain(static_cast<int>(std::max<std::int64_t>(0, left.count())));
  }
  ::kill(pid, SIGKILL);
  int status = 0;
  ::waitpid(pid, &status, 0);
  out.killed = WIFSIGNALED(status) && WTERMSIG(status) == SIGKILL;
  while (drain(1000)) {
  }
  ::close(fds[0]);
  return out;
}

std::int64_t scalar(sqlite3* db, const std::string& sql) {
  sqlite3_stmt* st = nullptr;
  EXPECT_EQ(sqlite3_prepare_v2(db, sql.c_str(), -1, &st, nullptr), SQLITE_OK) << sql;
  std::int64_t v = -1;
  if (sqlite3_step(st) == SQLITE_ROW) v = sqlite3_column_int64(st, 0);
  sqlite3_finalize(st);
  return v;
}

// Checks a database after a kill; returns the number of events it holds.
std::int64_t verify_after_kill(const std::string& path, const std::vector<Committed>& committed) {
  if (!std::filesystem::exists(path)) {  // killed before SQLite created the file
    EXPECT_TRUE(committed.empty());
    return 0;
  }
  EXPECT_EQ(integrity_check(path), "ok");
  sqlite3* db = nullptr;
  EXPECT_EQ(sqlite3_open_v2(path.c_str(), &db, SQLITE_OPEN_READONLY, nullptr), SQLITE_OK);
  if (scalar(db, "SELECT count(*) FROM sqlite_master WHERE name = 'events'") == 0) {
    // Killed before the first migration committed: an empty file, which opens fine.
    sqlite3_close(db);
    EXPECT_TRUE(committed.empty());
    EXPECT_EQ(Store::open(path)->schema_version(), 3);
    return 0;
  }
  const std::int64_t events = scalar(db, "SELECT count(*) FROM events");
  if (events > 0) {
    // Gapless global order and gapless per-run versions: no event lost in the middle.
    EXPECT_EQ(scalar(db, "SELECT max(seq) FROM events"), events);
    EXPECT_EQ(scalar(db, "SELECT count(*) FROM (SELECT run_id FROM events GROUP BY run_id HAVING count(*) <> max(version))"), 0);
    EXPECT_EQ(scalar(db, "SELECT count(*) FROM events WHERE NOT json_valid(payload)"), 0);
    // Every run starts with its submission.
    EXPECT_EQ(scalar(db, "SELECT count(*) FROM events WHERE version = 1 AND type <> 'submitted'"), 0);
  }
  // Every event the child saw committed is there, with the type and version it reported.
  sqlite3_stmt* st = nullptr;
  sqlite3_prepare_v2(db, "SELECT run_id, version, type FROM events WHERE seq = ?1", -1, &st, nullptr);
  int missing = 0;
  for (const auto& c : committed) {
    sqlite3_bind_int64(st, 1, c.seq);
    if (sqlite3_step(st) != SQLITE_ROW ||
        std::string(reinterpret_cast<const char*>(sqlite3_column_text(st, 0))) != c.run_id ||
        sqlite3_column_int64(st, 1) != c.version ||
        std::string(reinterpret_cast<const char*>(sqlite3_column_text(st, 2))) != kTypes[c.type])
      ++missing;
    sqlite3_reset(st);
  }
  sqlite3_finalize(st);
  EXPECT_EQ(missing, 0);
  // Checkpoint blobs are whole: size and content as written, at most K per run.
  if (scalar(db, "SELECT count(*) FROM sqlite_master WHERE name = 'checkpoints'") == 1) {
    EXPECT_EQ(scalar(db, "SELECT count(*) FROM (SELECT run_id FROM checkpoints GROUP BY run_id HAVING count(*) > 2)"), 0);
    sqlite3_prepare_v2(db, "SELECT c.step, c.blob, e.payload ->> '$.bytes' FROM checkpoints c JOIN events e ON e.seq = c.seq", -1, &st, nullptr);
    int bad = 0;
    while (sqlite3_step(st) == SQLITE_ROW) {
      const auto want = blob_for(static_cast<int>(sqlite3_column_int64(st, 0)));
      const auto n = static_cast<std::size_t>(sqlite3_column_bytes(st, 1));
      if (n != want.size() || std::memcmp(sqlite3_column_blob(st, 1), want.data(), n) != 0 ||
          sqlite3_column_int64(st, 2) != static_cast<std::int64_t>(n))
        ++bad;
    }
    sqlite3_finalize(st);
    EXPECT_EQ(bad, 0);
  }
  sqlite3_close(db);
  // Projections equal a rebuild from the events alone; then the restart a daemon would do.
  const auto live = dump_projections(path);
  auto store = Store::open(path, testing::declared_types());
  store->rebuild_projections();
  const auto rebuilt = dump_projections(path);
  EXPECT_EQ(live.size(), rebuilt.size());
  if (live.size() == rebuilt.size()) {
    for (std::size_t i = 0; i < live.size(); ++i) {
      if (live[i] != rebuilt[i]) {
        ADD_FAILURE() << "projection row " << i << " differs after rebuild:\n  live:    " << live[i]
                      << "\n  rebuilt: " << rebuilt[i];
        break;
      }
    }
  }
  for (const auto& id : store->runs_with_status("running")) {
    const auto r = store->run(id);
    store->append(id, r->version, "interrupted", "{}");
    if (const auto cp = store->latest_checkpoint(id)) {
      EXPECT_EQ(cp->blob, blob_for(static_cast<int>(cp->step)));
    }
  }
  EXPECT_TRUE(store->runs_with_status("running").empty());
  return events;
}

// A process that dies inside a write transaction in rollback-journal mode (as a daemon
// killed during its first migration, before WAL is on) leaves a hot journal. The integrity
// check must roll it back, not fail with "attempt to write a readonly database" (the
// kill-point test above hit that once, killed 6 ms after the fork).
TEST(CrashSafety, IntegrityCheckRollsBackAHotJournal) {
  TempDb db;
  const pid_t pid = ::fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    sqlite3* c = nullptr;
    if (sqlite3_open(db.path().c_str(), &c) != SQLITE_OK) ::_exit(2);
    // A tiny page cache makes the transaction spill pages into the file before commit.
    const char* sql =
        "PRAGMA journal_mode=DELETE; PRAGMA cache_size=2; CREATE TABLE t(x);"
        "BEGIN; WITH RECURSIVE n(i) AS (SELECT 1 UNION ALL SELECT i + 1 FROM n WHERE i < 2000)"
        " INSERT INTO t SELECT randomblob(500) FROM n;";
    if (sqlite3_exec(c, sql, nullptr, nullptr, nullptr) != SQLITE_OK) ::_exit(3);
    ::_exit(0);  // dies in the transaction: no rollback, no close
  }
  int status = 0;
  ::waitpid(pid, &status, 0);
  ASSERT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << "child status " << status;
  ASSERT_TRUE(std::filesystem::exists(db.path() + "-journal")) << "no hot journal: the case is not set up";
  EXPECT_EQ(integrity_check(db.path()), "ok");
  EXPECT_FALSE(std::filesystem::exists(db.path() + "-journal"));  // rolled back
  sqlite3* c = nullptr;
  ASSERT_EQ(sqlite3_open_v2(db.path().c_str(), &c, SQLITE_OPEN_READONLY, nullptr), SQLITE_OK);
  EXPECT_EQ(scalar(c, "SELECT count(*) FROM t"), 0);  // the uncommitted rows are gone
  sqlite3_close(c);
}

TEST(CrashSafety, SigkillAtManyPointsLosesNoCommittedEvent) {
  // Kill points 0-3 hit a fresh file 0-6 ms after the fork (schema creation); 4-23
  // accumulate on two files in turn, killing 0-120 ms after the child's first commit,
  // as a daemon restarted many times (two files keep the rebuild comparison cheap).
  TempDb shared[2];
  int kills = 0;
  std::int64_t reported = 0, total_events = 0;  // total: sum over kills of events found
  // GRANULAR_CRASH_KILL_POINTS=N runs a longer campaign by hand (CI uses 24).
  const char* env = std::getenv("GRANULAR_CRASH_KILL_POINTS");
  const int kill_points = env ? std::max(4, std::atoi(env)) : 24;
  for (int kp = 0; kp < kill_points; ++kp) {
    SCOPED_TRACE("kill point " + std::to_string(kp));
    TempDb fresh;
    const bool early = kp < 4;
    const std::string& path = early ? fresh.path() : shared[kp % 2].path();
    const int delay_ms = early ? kp * 2 : (kp * 37) % 121;
    const auto r = run_and_kill(path, kp, delay_ms, !early);
    ASSERT_TRUE(r.killed) << "child exited before it was killed";
    kills += r.killed;
    reported += static_cast<std::int64_t>(r.committed.size());
    const auto events = verify_after_kill(path, r.committed);
    if (!early) total_events += events;
    std::printf("[ crash    ] kill %2d at +%3d ms: %4zu commits reported, %5lld events in the file\n", kp,
                delay_ms, r.committed.size(), static_cast<long long>(events));
    if (::testing::Test::HasFailure()) break;
  }
  RecordProperty("kill_points", kills);
  RecordProperty("committed_events_reported", static_cast<int>(reported));
  std::printf("[ crash    ] %d kill points, %lld committed events reported by children, %lld events checked after kills\n",
              kills, static_cast<long long>(reported), static_cast<long long>(total_events));
  EXPECT_EQ(kills, kill_points);
}

}  // namespace
}  // namespace granular::storage
