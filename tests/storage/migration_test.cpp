// Schema migrations: an old (v1) database is migrated, a newer one is refused.
#include <gtest/gtest.h>
#include <sqlite3.h>

#include "granular/storage/inspect.hpp"
#include "granular/storage/store.hpp"
#include "temp_db.hpp"

namespace granular::storage {
namespace {

using testing::TempDb;

void exec(sqlite3* db, const char* sql) {
  char* err = nullptr;
  ASSERT_EQ(sqlite3_exec(db, sql, nullptr, nullptr, &err), SQLITE_OK) << (err ? err : "");
}

int user_version(const std::string& path) {
  sqlite3* db = nullptr;
  sqlite3_open(path.c_str(), &db);
  sqlite3_stmt* st = nullptr;
  sqlite3_prepare_v2(db, "PRAGMA user_version", -1, &st, nullptr);
  sqlite3_step(st);
  const int v = sqlite3_column_int(st, 0);
  sqlite3_finalize(st);
  sqlite3_close(db);
  return v;
}

// What a schema-v1 granulard left on disk: v1 tables (no checkpoints, no idempotency
// keys, no cancel flag) holding one running run with a pending cancel request.
void make_v1_database(const std::string& path) {
  sqlite3* db = nullptr;
  ASSERT_EQ(sqlite3_open(path.c_str(), &db), SQLITE_OK);
  exec(db, R"sql(
    PRAGMA journal_mode = WAL;
    CREATE TABLE events (seq INTEGER PRIMARY KEY, run_id TEXT NOT NULL,
      version INTEGER NOT NULL CHECK (version >= 1), type TEXT NOT NULL,
      payload TEXT NOT NULL CHECK (json_valid(payload)), timestamp_ms INTEGER NOT NULL,
      UNIQUE (run_id, version));
    CREATE INDEX events_run_seq ON events (run_id, seq);
    CREATE TABLE runs (id TEXT PRIMARY KEY, scenario TEXT, status TEXT NOT NULL, grain_model TEXT,
      params TEXT NOT NULL DEFAULT '{}', progress TEXT NOT NULL DEFAULT '{}',
      summary TEXT NOT NULL DEFAULT '{}', failure_reason TEXT NOT NULL DEFAULT '',
      param_hash TEXT NOT NULL DEFAULT '', seed, engine_version, version INTEGER NOT NULL,
      last_seq INTEGER NOT NULL, created_ms INTEGER NOT NULL, updated_ms INTEGER NOT NULL);
    CREATE INDEX runs_created ON runs (created_ms DESC, id DESC);
    CREATE INDEX runs_status ON runs (status, created_ms);
    CREATE INDEX runs_scenario ON runs (scenario, created_ms);
    CREATE INDEX runs_hash ON runs (param_hash);
    CREATE TABLE series (id INTEGER PRIMARY KEY, run_id TEXT NOT NULL, name TEXT NOT NULL,
      t_last REAL, UNIQUE (run_id, name));
    CREATE TABLE samples (series_id INTEGER NOT NULL, t REAL NOT NULL, value REAL NOT NULL,
      PRIMARY KEY (series_id, t)) WITHOUT ROWID;
    CREATE TABLE sample_blocks (series_id INTEGER NOT NULL, t_first REAL NOT NULL,
      t_last REAL NOT NULL, n INTEGER NOT NULL, vmin REAL NOT NULL, vmax REAL NOT NULL,
      vsum REAL NOT NULL, PRIMARY KEY (series_id, t_first)) WITHOUT ROWID;
    CREATE TABLE avalanches (seq INTEGER PRIMARY KEY, run_id TEXT NOT NULL, t REAL,
      size_grains INTEGER, mass REAL);
    CREATE INDEX avalanches_run ON avalanches (run_id, t);

    INSERT INTO events VALUES
      (1, 'old', 1, 'submitted', '{"params":{"scenario":"heap","grains":{"model":"sphere"}},"seed":3,"engine_version":"0.0.9","param_hash":"p"}', 1000),
      (2, 'old', 2, 'started', '{}', 1001),
      (3, 'old', 3, 'samples', '{"series":{"h":[[0.5,1.25],[1.5,2.5]]}}', 1002),
      (4, 'old', 4, 'cancel_requested', '{}', 1003);
    INSERT INTO runs (id, scenario, status, grain_model, params, param_hash, seed, engine_version,
                      version, last_seq, created_ms, updated_ms)
      VALUES ('old', 'heap', 'running', 'sphere', '{"scenario":"heap","grains":{"model":"sphere"}}',
              'p', 3, '0.0.9', 4, 4, 1000, 1003);
    INSERT INTO series VALUES (1, 'old', 'h', 1.5);
    INSERT INTO samples VALUES (1, 0.5, 1.25), (1, 1.5, 2.5);
    INSERT INTO sample_blocks VALUES (1, 0.5, 1.5, 2, 1.25, 2.5, 3.75);
    PRAGMA user_version = 1;
  )sql");
  sqlite3_close(db);
}

TEST(Migration, V1DatabaseIsMigratedAndKeepsItsRuns) {
  TempDb db;
  make_v1_database(db.path());
  auto store = Store::open(db.path());
  EXPECT_EQ(store->schema_version(), 3);
  EXPECT_EQ(user_version(db.path()), 3);
  const auto r = store->run("old");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, "running");
  EXPECT_EQ(r->scenario, "heap");
  EXPECT_EQ(r->version, 4);
  EXPECT_TRUE(r->cancel_requested);  // filled in by the post-migration rebuild
  const auto s = store->series("old", "h", std::nullopt, std::nullopt);
  ASSERT_EQ(s.size(), 2u);
  EXPECT_EQ(s[1].value, 2.5);
  // v2 features work on the migrated file.
  const auto e = store->put_checkpoint("old", 4, {"old", 10, 1.5, {1, 2, 3}});
  EXPECT_EQ(e.seq, 5);
  EXPECT_EQ(store->latest_checkpoint("old")->blob, (std::vector<std::uint8_t>{1, 2, 3}));
  store->put_idempotency("key", "body", "old");
  EXPECT_EQ(store->idempotency("key")->first, "old");
  const auto live = dump_projections(db.path());
  store->rebuild_projections();
  EXPECT_EQ(dump_projections(db.path()), live);
  // Re-opening a migrated file migrates nothing more.
  store.reset();
  EXPECT_EQ(Store::open(db.path())->schema_version(), 3);
}

TEST(Migration, NewerDatabaseIsRefusedNamingBothVersions) {
  TempDb db;
  {
    sqlite3* raw = nullptr;
    sqlite3_open(db.path().c_str(), &raw);
    exec(raw, "CREATE TABLE events (seq INTEGER PRIMARY KEY); PRAGMA user_version = 7;");
    sqlite3_close(raw);
  }
  try {
    Store::open(db.path());
    FAIL() << "opened a newer database";
  } catch (const StoreError& e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find("schema version 7"), std::string::npos) << msg;
    EXPECT_NE(msg.find("schema version 3"), std::string::npos) << msg;
    EXPECT_NE(msg.find("newer"), std::string::npos) << msg;
  }
  EXPECT_EQ(user_version(db.path()), 7);  // left untouched
}

TEST(Migration, NotAFilePathIsRefused) {
  EXPECT_THROW(Store::open(":memory:"), StoreError);
  EXPECT_THROW(Store::open("/nonexistent-dir/x/y.db"), StoreError);
}

}  // namespace
}  // namespace granular::storage
