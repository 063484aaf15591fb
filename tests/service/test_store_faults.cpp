// The store under faults from outside (issue 18.5, 18.7): a write lock another process holds
// (retried up to --busy-timeout, then the run fails naming the lock) and a corrupt newest
// checkpoint (the run resumes from the one before, recorded as checkpoint_skipped).
#include <memory>
#include <sqlite3.h>

#include "harness.hpp"

namespace granular::testing {
namespace {

/// Another process's connection to the daemon's database file.
struct OtherConnection {
  sqlite3* db = nullptr;
  explicit OtherConnection(const std::string& path) {
    EXPECT_EQ(sqlite3_open(path.c_str(), &db), SQLITE_OK);
    sqlite3_busy_timeout(db, 10000);
  }
  ~OtherConnection() { sqlite3_close(db); }
  int exec(const std::string& sql) { return sqlite3_exec(db, sql.c_str(), nullptr, nullptr, nullptr); }
};

TEST(StoreFaults, BusyTimeoutDefaultsToAMinuteOrMore) {
  // A named object: GCC 12 warns of a maybe-uninitialized string in the temporary's copy.
  const auto defaults = std::make_unique<service::DaemonOptions>();
  EXPECT_GE(defaults->busy_timeout_ms, 60000);
  EXPECT_GE(storage::StoreOptions{}.busy_timeout_ms, 60000);
}

TEST(StoreFaults, AShortLockIsWaitedOutALongOneFailsTheRunNamingIt) {
  TempDir dir;
  const auto db = dir.file("busy.db");
  auto o = test_options(db);
  o.busy_timeout_ms = 600;  // short for the test; the default is 60 s
  o.scheduler.workers = 1;
  TestDaemon d(o);
  auto c = d.client();
  OtherConnection other(db);

  // Held for half the timeout: the run's writes wait and it succeeds.
  const auto ok_id = submit(c, tiny_drum(1.0, 11));
  ASSERT_TRUE(eventually([&] { return body_json(c.Get(("/runs/" + ok_id).c_str()))["status"] == "running"; }));
  ASSERT_EQ(other.exec("BEGIN IMMEDIATE"), SQLITE_OK);
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  ASSERT_EQ(other.exec("COMMIT"), SQLITE_OK);
  EXPECT_EQ(wait_terminal(c, ok_id)["status"], "succeeded");

  // Held for three times the timeout: the run fails with a reason that names the lock; reads
  // answer meanwhile (WAL readers do not wait for the writer).
  const auto id = submit(c, tiny_drum(50.0, 12));
  ASSERT_TRUE(eventually([&] { return body_json(c.Get(("/runs/" + id).c_str()))["status"] == "running"; }));
  ASSERT_EQ(other.exec("BEGIN IMMEDIATE"), SQLITE_OK);
  std::this_thread::sleep_for(std::chrono::milliseconds(1800));
  EXPECT_EQ(c.Get("/health")->status, 200);
  ASSERT_EQ(other.exec("COMMIT"), SQLITE_OK);
  const auto fin = wait_terminal(c, id);
  EXPECT_EQ(fin["status"], "failed");
  const std::string reason = fin.value("failure_reason", "");
  EXPECT_NE(reason.find("locked"), std::string::npos) << reason;
  EXPECT_NE(reason.find("--busy-timeout"), std::string::npos) << reason;
}

// Long enough to be running still after two checkpoints (one every 0.2 s of wall time): at
// 8 T the faster kernel sometimes finished first on an idle machine.
constexpr double kCorruptRunTime = 30.0;

TEST(StoreFaults, CorruptNewestCheckpointFallsBackToTheOneBefore) {
  TempDir dir;
  const auto db = dir.file("corrupt.db");
  std::string id;
  {
    auto o = test_options(db);
    o.scheduler.workers = 1;
    TestDaemon d(o);
    auto c = d.client();
    id = submit(c, tiny_drum(kCorruptRunTime, 13));
    // Two checkpoints at least before the stop adds its own (one every 0.2 s).
    ASSERT_TRUE(eventually([&] {
      auto ev = body_json(c.Get(("/runs/" + id + "/events?types=checkpoint").c_str()));
      return ev["events"].size() >= 2;
    }, 60));
    d.stop();  // checkpoints and records the run as interrupted
  }
  {
    OtherConnection other(db);
    ASSERT_EQ(other.exec("UPDATE checkpoints SET blob = zeroblob(64) WHERE seq = (SELECT max(seq) FROM checkpoints WHERE "
                         "run_id = '" + id + "')"),
              SQLITE_OK);
  }
  TestDaemon d2(test_options(db));
  auto c = d2.client();
  const auto fin = wait_terminal(c, id, 120);
  EXPECT_EQ(fin["status"], "succeeded") << fin.dump();
  std::vector<std::string> types;
  const auto ev = body_json(c.Get(("/runs/" + id + "/events?limit=1000&types=interrupted,checkpoint_skipped,resumed,completed").c_str()));
  for (const auto& e : ev["events"]) types.push_back(e["type"]);
  EXPECT_EQ(types, (std::vector<std::string>{"interrupted", "checkpoint_skipped", "resumed", "completed"}));
  // The same run on an idle daemon ends with the same summary: resuming from the older
  // checkpoint repeats the steps after it exactly.
  TempDir dir2;
  TestDaemon ref(test_options(dir2.file("ref.db")));
  auto rc = ref.client();
  const auto ref_fin = wait_terminal(rc, submit(rc, tiny_drum(kCorruptRunTime, 13)), 120);
  auto physics = [](json summary) {  // wall-clock values differ between any two runs
    summary.erase("wall_seconds");
    summary.erase("sphere_steps_per_second");
    return summary;
  };
  ASSERT_EQ(ref_fin["status"], "succeeded");
  EXPECT_EQ(physics(fin["summary"]), physics(ref_fin["summary"]));
}

}  // namespace
}  // namespace granular::testing
