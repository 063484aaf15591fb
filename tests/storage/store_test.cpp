// Unit tests of the SQLite run store: lifecycle, transitions, samples, buckets,
// checkpoints, listing, idempotency, rebuild equality, concurrency.
#include <gtest/gtest.h>
#include <sqlite3.h>

#include <cmath>
#include <limits>
#include <set>
#include <thread>

#include "granular/storage/inspect.hpp"
#include "granular/storage/store.hpp"
#include "temp_db.hpp"

namespace granular::storage {
namespace {

using testing::TempDb;

std::string submitted_payload(const std::string& scenario, const std::string& model, double omega,
                              const std::string& hash = "h") {
  return "{\"params\":{\"scenario\":\"" + scenario + "\",\"grains\":{\"model\":\"" + model +
         "\",\"count\":300},\"drum\":{\"diameter\":80,\"omega\":" + std::to_string(omega) +
         "}},\"seed\":7,\"engine_version\":\"0.1.0\",\"param_hash\":\"" + hash + "\"}";
}

// Submits and starts a run; returns its version (2).
std::int64_t start_run(Store& s, const std::string& id, const std::string& scenario = "drum") {
  s.append(id, 0, "submitted", submitted_payload(scenario, "composite", 0.05));
  return s.append(id, 1, "started", "{}").version;
}

class StoreTest : public ::testing::Test {
 protected:
  TempDb db_;
  std::unique_ptr<Store> store_ = Store::open(db_.path(), testing::declared_types());
};

TEST_F(StoreTest, FreshDatabaseHasLatestSchemaInWalMode) {
  EXPECT_EQ(store_->schema_version(), 3);
  sqlite3* raw = nullptr;
  ASSERT_EQ(sqlite3_open(db_.path().c_str(), &raw), SQLITE_OK);
  sqlite3_stmt* st = nullptr;
  sqlite3_prepare_v2(raw, "PRAGMA journal_mode", -1, &st, nullptr);
  ASSERT_EQ(sqlite3_step(st), SQLITE_ROW);
  EXPECT_STREQ(reinterpret_cast<const char*>(sqlite3_column_text(st, 0)), "wal");
  sqlite3_finalize(st);
  sqlite3_close(raw);
}

TEST_F(StoreTest, LifecycleUpdatesTheRunProjection) {
  const auto e1 = store_->append("r1", 0, "submitted", submitted_payload("drum", "composite", 0.05, "abc"));
  EXPECT_EQ(e1.version, 1);
  EXPECT_EQ(e1.type, "submitted");
  auto r = store_->run("r1");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, "queued");
  EXPECT_EQ(r->scenario, "drum");
  EXPECT_EQ(r->grain_model, "composite");
  EXPECT_EQ(r->param_hash, "abc");
  EXPECT_EQ(r->params, R"({"scenario":"drum","grains":{"model":"composite","count":300},"drum":{"diameter":80,"omega":0.050000}})");
  EXPECT_EQ(r->progress, "{}");
  EXPECT_EQ(r->summary, "{}");
  EXPECT_EQ(r->created_ms, e1.timestamp_ms);

  store_->append("r1", 1, "started", "{}");
  EXPECT_EQ(store_->run("r1")->status, "running");
  store_->append("r1", 2, "progress", R"({"step": 100, "sim_time": 0.5, "fraction": 0.25})");
  EXPECT_EQ(store_->run("r1")->progress, R"({"step":100,"sim_time":0.5,"fraction":0.25})");
  const auto last = store_->append("r1", 3, "completed", R"({"summary": {"theta_mean_deg": 31.5}})");
  r = store_->run("r1");
  EXPECT_EQ(r->status, "succeeded");
  EXPECT_EQ(r->summary, R"({"theta_mean_deg":31.5})");
  EXPECT_EQ(r->version, 4);
  EXPECT_EQ(r->last_seq, last.seq);
  EXPECT_EQ(r->updated_ms, last.timestamp_ms);
  EXPECT_FALSE(store_->run("nope"));
}

TEST_F(StoreTest, ExpectedVersionIsChecked) {
  store_->append("r1", 0, "submitted", submitted_payload("drum", "sphere", 0.1));
  EXPECT_THROW(store_->append("r1", 0, "submitted", submitted_payload("drum", "sphere", 0.1)), ConflictError);
  EXPECT_THROW(store_->append("r1", 2, "started", "{}"), ConflictError);
  EXPECT_THROW(store_->append("r1", 0, "started", "{}"), ConflictError);
  EXPECT_EQ(store_->append("r1", 1, "started", "{}").version, 2);
  // A refused append leaves nothing behind.
  EXPECT_EQ(store_->events("r1", 0, 0).size(), 2u);
}

struct Transition {
  std::vector<std::string> before;  // legal prefix after "submitted"
  std::string type;
  bool legal;
};

void PrintTo(const Transition& t, std::ostream* os) {
  *os << (t.legal ? "legal" : "illegal");
}

// Readable, stable test names ("started_interrupted_then_resumed") for ctest.
std::string transition_name(const ::testing::TestParamInfo<Transition>& info) {
  std::string name;
  for (const auto& b : info.param.before) name += b + "_";
  return name + "then_" + info.param.type;
}

class TransitionTest : public StoreTest, public ::testing::WithParamInterface<Transition> {};

TEST_P(TransitionTest, IsEnforced) {
  const auto& p = GetParam();
  store_->append("r", 0, "submitted", submitted_payload("heap", "sphere", 0));
  std::int64_t v = 1;
  for (const auto& t : p.before) v = store_->append("r", v, t, "{}").version;
  if (p.legal) {
    EXPECT_EQ(store_->append("r", v, p.type, "{}").version, v + 1);
  } else {
    EXPECT_THROW(store_->append("r", v, p.type, "{}"), ConflictError);
    EXPECT_EQ(store_->run("r")->version, v);
  }
}

INSTANTIATE_TEST_SUITE_P(
    Table, TransitionTest,
    ::testing::Values(
        Transition{{}, "started", true}, Transition{{}, "progress", false},
        Transition{{}, "cancel_requested", true}, Transition{{}, "cancelled", true},
        Transition{{}, "completed", false}, Transition{{}, "resumed", false},
        Transition{{"started"}, "started", false}, Transition{{"started"}, "progress", true},
        Transition{{"started"}, "warning", true}, Transition{{"started"}, "avalanche", true},
        Transition{{"started"}, "completed", true}, Transition{{"started"}, "resumed", false},
        Transition{{"started", "failed"}, "completed", false},
        Transition{{"started", "failed"}, "started", false},
        Transition{{"started", "completed"}, "cancel_requested", false},
        Transition{{"started", "completed"}, "failed", false},
        Transition{{"started", "cancelled"}, "progress", false},
        Transition{{"started", "interrupted"}, "progress", false},
        Transition{{"started", "interrupted"}, "resumed", true},
        Transition{{"started", "interrupted"}, "started", true},
        Transition{{"started", "interrupted"}, "completed", false},
        Transition{{"started", "interrupted", "resumed"}, "completed", true},
        Transition{{"started", "interrupted", "resumed"}, "interrupted", true}),
    transition_name);

TEST_F(StoreTest, StatusAfterEachTerminalEvent) {
  const std::pair<const char*, const char*> cases[] = {
      {"completed", "succeeded"}, {"failed", "failed"}, {"cancelled", "cancelled"}, {"interrupted", "interrupted"}};
  int i = 0;
  for (const auto& [type, status] : cases) {
    const std::string id = std::string("t") + std::to_string(i++);
    const auto v = start_run(*store_, id);
    store_->append(id, v, type, R"({"reason": "grains escaped the drum"})");
    EXPECT_EQ(store_->run(id)->status, status) << type;
  }
  EXPECT_EQ(store_->run("t1")->failure_reason, "grains escaped the drum");
  EXPECT_EQ(store_->runs_with_status("interrupted"), std::vector<std::string>{"t3"});
}

TEST_F(StoreTest, CancelRequestSetsTheFlagOnly) {
  const auto v = start_run(*store_, "r");
  EXPECT_FALSE(store_->run("r")->cancel_requested);
  store_->append("r", v, "cancel_requested", "{}");
  const auto r = store_->run("r");
  EXPECT_TRUE(r->cancel_requested);
  EXPECT_EQ(r->status, "running");
}

TEST_F(StoreTest, BadInputIsRefusedAsInvalidInput) {
  EXPECT_THROW(store_->append("r", 0, "submited", "{}"), InvalidInputError);
  EXPECT_THROW(store_->append("r", 0, "submitted", "{\"params\": "), InvalidInputError);
  EXPECT_THROW(store_->append("r", 0, "submitted", "[1]"), InvalidInputError);
  EXPECT_THROW(store_->append("r", 0, "submitted", "{\"seed\": 1}"), InvalidInputError);
  EXPECT_THROW(store_->append("", 0, "submitted", submitted_payload("drum", "sphere", 0)), InvalidInputError);
  const auto v = start_run(*store_, "r");
  EXPECT_THROW(store_->append("r", v, "samples", "{}"), InvalidInputError);
  EXPECT_THROW(store_->append("r", v, "checkpoint", "{}"), InvalidInputError);
  EXPECT_THROW(store_->append_samples("r", v, {}), InvalidInputError);
  EXPECT_THROW(store_->append_samples("r", v, {{"x", 0.0, std::nan("")}}), InvalidInputError);
  EXPECT_THROW(store_->append_samples("r", v, {{"x", HUGE_VAL, 1.0}}), InvalidInputError);
  EXPECT_THROW(store_->append_samples("r", v, {{"x", 1.0, 1.0}, {"x", 1.0, 2.0}}), InvalidInputError);
  EXPECT_EQ(store_->run("r")->version, v);
}

TEST_F(StoreTest, SamplesRoundTripExactly) {
  auto v = start_run(*store_, "r");
  // Doubles whose shortest decimal form is hard to parse back.
  const double hard[] = {0.1, 1.0 / 3.0, 2.0 / 3.0, 5e-324, 2.2250738585072014e-308,
                         1.7976931348623157e308, -2.5, 123456789.12345679, 9007199254740993.0, 0.0};
  std::vector<SampleRow> batch;
  for (int i = 0; i < 10; ++i) batch.push_back({"theta_deg", i * 0.1, hard[i]});
  batch.push_back({"name with \"quotes\"\\", 0.0, 42.0});
  const auto e = store_->append_samples("r", v, batch);
  EXPECT_EQ(e.type, "samples");
  EXPECT_EQ(e.version, v + 1);
  const auto s = store_->series("r", "theta_deg", std::nullopt, std::nullopt);
  ASSERT_EQ(s.size(), 10u);
  for (int i = 0; i < 10; ++i) {
    EXPECT_EQ(s[i].t, i * 0.1);
    EXPECT_EQ(s[i].value, hard[i]) << i;
  }
  EXPECT_EQ(store_->observable_names("r"), (std::vector<std::string>{"theta_deg", "name with \"quotes\"\\"}));
  EXPECT_EQ(store_->series("r", "name with \"quotes\"\\", std::nullopt, std::nullopt)[0].value, 42.0);
  // from/to are inclusive simulated-time bounds.
  const auto part = store_->series("r", "theta_deg", 0.2, 0.5);
  ASSERT_EQ(part.size(), 4u);
  EXPECT_EQ(part.front().t, 0.2);
  EXPECT_EQ(part.back().t, 0.5);
  EXPECT_TRUE(store_->series("r", "missing", std::nullopt, std::nullopt).empty());
}

TEST_F(StoreTest, SampleTimesMustIncreaseAcrossBatches) {
  auto v = start_run(*store_, "r");
  v = store_->append_samples("r", v, {{"a", 1.0, 1.0}, {"a", 2.0, 2.0}}).version;
  EXPECT_THROW(store_->append_samples("r", v, {{"a", 2.0, 3.0}}), ConflictError);
  // Another name has its own clock.
  v = store_->append_samples("r", v, {{"b", 0.5, 1.0}, {"a", 2.5, 3.0}}).version;
  EXPECT_EQ(store_->series("r", "a", std::nullopt, std::nullopt).size(), 3u);
}

// Reference bucketing straight from the definition, for cross-checking the block path.
std::vector<Bucket> naive_buckets(const std::vector<SamplePoint>& pts, double lo, double hi, int n) {
  std::vector<Bucket> out;
  for (int i = 0; i < n; ++i) {
    const double b0 = lo + (hi - lo) * i / n, b1 = lo + (hi - lo) * (i + 1) / n;
    Bucket b{b0, b1, HUGE_VAL, -HUGE_VAL, 0, 0, 0};
    double sum = 0;
    for (const auto& p : pts) {
      if (p.t < b0 || (i + 1 < n ? p.t >= b1 : p.t > hi)) continue;
      b.min = std::min(b.min, p.value), b.max = std::max(b.max, p.value);
      sum += p.value, b.last = p.value, ++b.count;
    }
    if (b.count == 0) continue;
    b.mean = sum / static_cast<double>(b.count);
    out.push_back(b);
  }
  return out;
}

TEST_F(StoreTest, BucketsOfALinearSeries) {
  auto v = start_run(*store_, "r");
  std::vector<SampleRow> batch;
  for (int i = 0; i < 1000; ++i) batch.push_back({"x", double(i), double(i)});
  store_->append_samples("r", v, batch);
  const auto b = store_->series_buckets("r", "x", std::nullopt, std::nullopt, 10);
  ASSERT_EQ(b.size(), 10u);
  for (int i = 0; i < 10; ++i) {
    SCOPED_TRACE(i);
    // Range [0, 999] in ten buckets of width 99.9: bucket i holds t in [99.9 i, 99.9 (i+1)).
    const int first = static_cast<int>(std::ceil(99.9 * i)), last = i == 9 ? 999 : static_cast<int>(std::ceil(99.9 * (i + 1))) - 1;
    EXPECT_EQ(b[i].count, last - first + 1);
    EXPECT_EQ(b[i].min, first);
    EXPECT_EQ(b[i].max, last);
    EXPECT_EQ(b[i].last, last);
    EXPECT_DOUBLE_EQ(b[i].mean, (first + last) / 2.0);
  }
  EXPECT_EQ(b[0].t_start, 0.0);
  EXPECT_EQ(b[9].t_end, 999.0);
  // from/to select [100, 199]: one bucket of 100 samples.
  const auto sub = store_->series_buckets("r", "x", 100.0, 199.0, 1);
  ASSERT_EQ(sub.size(), 1u);
  EXPECT_EQ(sub[0].count, 100);
  EXPECT_DOUBLE_EQ(sub[0].mean, 149.5);
  EXPECT_THROW(store_->series_buckets("r", "x", std::nullopt, std::nullopt, 0), InvalidInputError);
  EXPECT_TRUE(store_->series_buckets("r", "none", std::nullopt, std::nullopt, 5).empty());
}

TEST_F(StoreTest, BucketsMatchTheDefinitionForRaggedBatches) {
  auto v = start_run(*store_, "r");
  // Batches of 37 samples (blocks of <= 64 cut anywhere), irregular t, noisy values.
  std::uint64_t x = 12345;
  double t = 0;
  for (int b = 0; b < 60; ++b) {
    std::vector<SampleRow> batch;
    for (int i = 0; i < 37; ++i) {
      x = x * 6364136223846793005ull + 1442695040888963407ull;
      t += 0.001 + double(x >> 40) * 1e-10;
      batch.push_back({"y", t, double(x >> 11) * 0x1.0p-53 - 0.5});
    }
    v = store_->append_samples("r", v, batch).version;
  }
  const auto pts = store_->series("r", "y", std::nullopt, std::nullopt);
  ASSERT_EQ(pts.size(), 60u * 37u);
  for (const int n : {1, 7, 100, 1000, 5000}) {
    SCOPED_TRACE(n);
    const auto got = store_->series_buckets("r", "y", std::nullopt, std::nullopt, n);
    const auto want = naive_buckets(pts, pts.front().t, pts.back().t, n);
    ASSERT_EQ(got.size(), want.size());
    for (std::size_t i = 0; i < got.size(); ++i) {
      EXPECT_EQ(got[i].count, want[i].count);
      EXPECT_EQ(got[i].min, want[i].min);
      EXPECT_EQ(got[i].max, want[i].max);
      EXPECT_EQ(got[i].last, want[i].last);
      EXPECT_NEAR(got[i].mean, want[i].mean, 1e-12);
    }
  }
  const auto window = store_->series_buckets("r", "y", 0.5, 1.25, 33);
  const auto want = naive_buckets(store_->series("r", "y", 0.5, 1.25), 0.5, 1.25, 33);
  ASSERT_EQ(window.size(), want.size());
  for (std::size_t i = 0; i < window.size(); ++i) EXPECT_EQ(window[i].count, want[i].count);
}

TEST_F(StoreTest, ResumeDiscardsObservablesAfterTheCheckpoint) {
  auto v = start_run(*store_, "r");
  std::vector<SampleRow> batch;
  for (int i = 0; i <= 100; ++i) batch.push_back({"x", i * 0.1, double(i)});
  v = store_->append_samples("r", v, batch).version;
  v = store_->append("r", v, "avalanche", R"({"t": 3.0, "size_grains": 12, "mass": 1.5})").version;
  v = store_->append("r", v, "avalanche", R"({"t": 7.0, "size_grains": 4, "mass": 0.5})").version;
  v = store_->append("r", v, "interrupted", "{}").version;
  v = store_->append("r", v, "resumed", R"({"step": 500, "sim_time": 5.0})").version;
  const auto s = store_->series("r", "x", std::nullopt, std::nullopt);
  ASSERT_EQ(s.size(), 51u);  // t = 0, 0.1, ..., 5.0
  EXPECT_EQ(s.back().value, 50.0);
  // The recomputed tail appends cleanly and buckets see the union exactly once.
  batch.clear();
  for (int i = 51; i <= 100; ++i) batch.push_back({"x", i * 0.1, double(i)});
  store_->append_samples("r", v, batch);
  const auto b = store_->series_buckets("r", "x", std::nullopt, std::nullopt, 1);
  ASSERT_EQ(b.size(), 1u);
  EXPECT_EQ(b[0].count, 101);
  EXPECT_DOUBLE_EQ(b[0].mean, 50.0);
  // Only the avalanche before t = 5 survives.
  sqlite3* raw = nullptr;
  sqlite3_open(db_.path().c_str(), &raw);
  sqlite3_stmt* st = nullptr;
  sqlite3_prepare_v2(raw, "SELECT count(*), sum(size_grains) FROM avalanches", -1, &st, nullptr);
  ASSERT_EQ(sqlite3_step(st), SQLITE_ROW);
  EXPECT_EQ(sqlite3_column_int(st, 0), 1);
  EXPECT_EQ(sqlite3_column_int(st, 1), 12);
  sqlite3_finalize(st);
  sqlite3_close(raw);
}

TEST_F(StoreTest, RestartAfterInterruptionDiscardsAllObservables) {
  auto v = start_run(*store_, "r");
  v = store_->append_samples("r", v, {{"x", 0.0, 1.0}, {"x", 1.0, 2.0}}).version;
  v = store_->append("r", v, "interrupted", "{}").version;
  v = store_->append("r", v, "started", "{}").version;
  EXPECT_TRUE(store_->series("r", "x", std::nullopt, std::nullopt).empty());
  store_->append_samples("r", v, {{"x", 0.0, 1.0}});
  EXPECT_EQ(store_->series("r", "x", std::nullopt, std::nullopt).size(), 1u);
}

TEST_F(StoreTest, CheckpointsKeepTheLastK) {
  auto s = Store::open(db_.path(), testing::declared_types(StoreOptions{5000, 2, {}}));
  auto v = start_run(*s, "r");
  for (int i = 1; i <= 4; ++i) {
    Checkpoint cp{"r", i * 100, i * 1.0, std::vector<std::uint8_t>(1000 + i, std::uint8_t(i))};
    const auto e = s->put_checkpoint("r", v, cp);
    EXPECT_EQ(e.type, "checkpoint");
    v = e.version;
  }
  const auto last = s->latest_checkpoint("r");
  ASSERT_TRUE(last);
  EXPECT_EQ(last->step, 400);
  EXPECT_EQ(last->sim_time, 4.0);
  EXPECT_EQ(last->blob, std::vector<std::uint8_t>(1004, 4));
  EXPECT_EQ(s->checkpoint_nearest("r", 0.0)->step, 300);  // 100 and 200 were pruned
  EXPECT_EQ(s->checkpoint_nearest("r", 3.4)->step, 300);
  EXPECT_EQ(s->checkpoint_nearest("r", 3.6)->step, 400);
  EXPECT_FALSE(s->latest_checkpoint("other"));
  // The event keeps size and checksum of every blob, pruned or not.
  const auto ev = s->events("r", 0, 0);
  EXPECT_EQ(std::count_if(ev.begin(), ev.end(), [](auto& e) { return e.type == "checkpoint"; }), 4);
  EXPECT_NE(ev.back().payload.find("\"bytes\":1004"), std::string::npos);
}

TEST_F(StoreTest, IdempotencyKeys) {
  EXPECT_FALSE(store_->idempotency("k"));
  store_->put_idempotency("k", "body1", "r1");
  store_->put_idempotency("k", "body1", "r1");  // a retry is fine
  EXPECT_EQ(store_->idempotency("k"), std::make_pair(std::string("r1"), std::string("body1")));
  EXPECT_THROW(store_->put_idempotency("k", "body2", "r2"), ConflictError);
  EXPECT_EQ(store_->idempotency("k")->first, "r1");
}

TEST_F(StoreTest, FindByHashPrefersSuccessAndSkipsFailures) {
  store_->append("a", 0, "submitted", submitted_payload("drum", "sphere", 0.1, "H"));
  store_->append("a", 1, "failed", R"({"reason": "x"})");
  EXPECT_FALSE(store_->find_by_hash("H"));
  store_->append("b", 0, "submitted", submitted_payload("drum", "sphere", 0.1, "H"));
  EXPECT_EQ(store_->find_by_hash("H"), "b");
  store_->append("b", 1, "started", "{}");
  store_->append("b", 2, "completed", R"({"summary": {}})");
  store_->append("c", 0, "submitted", submitted_payload("drum", "sphere", 0.1, "H"));
  EXPECT_EQ(store_->find_by_hash("H"), "b");
  EXPECT_FALSE(store_->find_by_hash("other"));
  EXPECT_FALSE(store_->find_by_hash(""));
}

TEST_F(StoreTest, ListRunsFiltersAndPaginatesNewestFirst) {
  // 7 runs; created_ms may tie within a millisecond, ids break ties.
  const char* scen[] = {"drum", "heap", "drum", "drum", "heap", "drum", "drum"};
  const char* model[] = {"composite", "sphere", "sphere", "composite", "sphere", "composite", "composite"};
  for (int i = 0; i < 7; ++i) {
    const std::string id = std::string("run") + std::to_string(i);
    store_->append(id, 0, "submitted", submitted_payload(scen[i], model[i], 0.01 * i));
    if (i % 2 == 0) {
      store_->append(id, 1, "started", "{}");
      store_->append(id, 2, "completed", "{\"summary\": {\"theta_mean_deg\": " + std::to_string(20 + 3 * i) + "}}");
    }
  }
  // Walk all pages of size 2.
  std::vector<std::string> seen;
  RunFilter f;
  f.page_size = 2;
  int pages = 0;
  do {
    const auto page = store_->list_runs(f);
    ++pages;
    for (const auto& r : page.runs) seen.push_back(r.id);
    f.page_token = page.next_page_token;
  } while (!f.page_token.empty());
  EXPECT_EQ(pages, 4);
  EXPECT_EQ(seen, (std::vector<std::string>{"run6", "run5", "run4", "run3", "run2", "run1", "run0"}));

  RunFilter g;
  g.scenario = "drum";
  g.status = "succeeded";
  auto ids = [&](const RunFilter& q) {
    std::vector<std::string> out;
    for (const auto& r : store_->list_runs(q).runs) out.push_back(r.id);
    return out;
  };
  EXPECT_EQ(ids(g), (std::vector<std::string>{"run6", "run2", "run0"}));
  g.grain_model = "composite";
  EXPECT_EQ(ids(g), (std::vector<std::string>{"run6", "run0"}));
  // Mean slope > 25 deg: theta = 20 + 3i, succeeded for even i -> run2 (26), run4 (32), run6 (38).
  RunFilter h;
  h.ranges.push_back({"summary.theta_mean_deg", 25.0, std::nullopt});
  EXPECT_EQ(ids(h), (std::vector<std::string>{"run6", "run4", "run2"}));
  h.ranges.push_back({"$.drum.omega", std::nullopt, 0.04});
  EXPECT_EQ(ids(h), (std::vector<std::string>{"run4", "run2"}));
  RunFilter p;
  p.ranges.push_back({"params.drum.omega", 0.02, 0.03});
  EXPECT_EQ(ids(p), (std::vector<std::string>{"run3", "run2"}));

  RunFilter bad;
  bad.page_token = "zz";
  EXPECT_THROW(store_->list_runs(bad), InvalidInputError);
  bad.page_token = "41";  // hex of "A": no separator
  EXPECT_THROW(store_->list_runs(bad), InvalidInputError);
  RunFilter badkey;
  badkey.ranges.push_back({"summary.x'); DROP TABLE runs; --", 1.0, std::nullopt});
  EXPECT_THROW(store_->list_runs(badkey), InvalidInputError);
  badkey.ranges = {{"omega", 1.0, std::nullopt}};
  EXPECT_THROW(store_->list_runs(badkey), InvalidInputError);
}

TEST_F(StoreTest, EventsPageBySeq) {
  auto v = start_run(*store_, "a");
  start_run(*store_, "b");
  store_->append("a", v, "progress", R"({"step": 1})");
  const auto all_a = store_->events("a", 0, 0);
  ASSERT_EQ(all_a.size(), 3u);
  EXPECT_EQ(all_a[0].type, "submitted");
  EXPECT_EQ(all_a[2].type, "progress");
  EXPECT_EQ(all_a[2].seq, 5);
  const auto after = store_->events("a", all_a[0].seq, 1);
  ASSERT_EQ(after.size(), 1u);
  EXPECT_EQ(after[0].version, 2);
  const auto global = store_->events("", 0, 0);
  ASSERT_EQ(global.size(), 5u);
  for (std::size_t i = 0; i < global.size(); ++i) EXPECT_EQ(global[i].seq, std::int64_t(i + 1));
}

// Fills a store with every kind of event, including truncation and pruning.
void populate(Store& s) {
  for (int r = 0; r < 3; ++r) {
    const std::string id = std::string("run") + std::to_string(r);
    auto v = start_run(s, id, r == 1 ? "heap" : "drum");
    for (int b = 0; b < 5; ++b) {
      std::vector<SampleRow> batch;
      for (int i = 0; i < 150; ++i) {
        const double t = (b * 150 + i) * 0.01;
        batch.push_back({"theta_deg", t, std::sin(t) * 30});
        if (i % 3 == 0) batch.push_back({"ekin", t, t * t});
      }
      v = s.append_samples(id, v, batch).version;
      v = s.append(id, v, "progress", "{\"step\": " + std::to_string(b) + ", \"fraction\": 0.1}").version;
      v = s.append(id, v, "avalanche", "{\"t\": " + std::to_string(b + 0.5) + ", \"size_grains\": 3, \"mass\": 0.25}").version;
      v = s.put_checkpoint(id, v, {id, b * 150, b * 1.5, std::vector<std::uint8_t>(64, std::uint8_t(b))}).version;
    }
    if (r == 0) {
      v = s.append(id, v, "interrupted", "{}").version;
      v = s.append(id, v, "resumed", R"({"step": 300, "sim_time": 3.005})").version;
      v = s.append_samples(id, v, {{"theta_deg", 3.1, 1.0}, {"ekin", 3.2, 2.0}}).version;
      v = s.append(id, v, "cancel_requested", "{}").version;
      s.append(id, v, "cancelled", R"({"reason": "user"})");
    } else if (r == 1) {
      s.append(id, v, "completed", R"({"summary": {"theta_mean_deg": 27.25, "n": 3}})");
    }
  }
}

TEST_F(StoreTest, RebuildReproducesTheLiveProjections) {
  populate(*store_);
  const auto live = dump_projections(db_.path());
  EXPECT_GT(live.size(), 2000u);  // ~2400 samples plus runs, series, blocks
  store_->rebuild_projections();
  const auto rebuilt = dump_projections(db_.path());
  ASSERT_EQ(live.size(), rebuilt.size());
  for (std::size_t i = 0; i < live.size(); ++i) ASSERT_EQ(live[i], rebuilt[i]) << "row " << i;
  // And the store still works on the rebuilt tables.
  EXPECT_EQ(store_->run("run1")->summary, R"({"theta_mean_deg":27.25,"n":3})");
  EXPECT_EQ(store_->run("run0")->status, "cancelled");
  EXPECT_EQ(store_->series("run0", "theta_deg", std::nullopt, std::nullopt).back().t, 3.1);
  EXPECT_EQ(integrity_check(db_.path()), "ok");
}

TEST_F(StoreTest, ConcurrentWritersAndReaders) {
  constexpr int kThreads = 6, kEvents = 150;
  std::vector<std::thread> threads;
  std::atomic<int> failures{0};
  for (int t = 0; t < kThreads; ++t) {
    threads.emplace_back([&, t] {
      try {
        const std::string id = std::string("w") + std::to_string(t);
        auto v = start_run(*store_, id);
        for (int i = 0; i < kEvents; ++i) {
          if (i % 10 == 0) v = store_->append_samples(id, v, {{"x", double(i), double(t)}}).version;
          else v = store_->append(id, v, "progress", "{\"step\": " + std::to_string(i) + "}").version;
          if (store_->run(id)->version != v) ++failures;  // read-your-writes on another connection
        }
      } catch (...) {
        ++failures;
      }
    });
  }
  for (auto& th : threads) th.join();
  EXPECT_EQ(failures.load(), 0);
  const auto all = store_->events("", 0, 0);
  ASSERT_EQ(all.size(), std::size_t(kThreads * (kEvents + 2)));
  std::map<std::string, std::int64_t> version;
  for (std::size_t i = 0; i < all.size(); ++i) {
    EXPECT_EQ(all[i].seq, std::int64_t(i + 1));  // gapless global order
    EXPECT_EQ(all[i].version, ++version[all[i].run_id]);
  }
}

TEST_F(StoreTest, RacingAppendsToOneRunCommitExactlyOne) {
  // Appends queued together share a transaction; a refused one must not undo the others.
  store_->append("race", 0, "submitted", submitted_payload("drum", "sphere", 0.1));
  constexpr int kThreads = 8;
  std::atomic<int> won{0}, conflicts{0}, others{0};
  std::vector<std::thread> threads;
  for (int t = 0; t < kThreads; ++t) {
    threads.emplace_back([&, t] {
      try {
        store_->append("race", 1, "started", "{}");
        ++won;
      } catch (const ConflictError&) {
        ++conflicts;
      }
      const std::string id = std::string("side") + std::to_string(t);
      store_->append(id, 0, "submitted", submitted_payload("heap", "sphere", 0));
      ++others;
    });
  }
  for (auto& th : threads) th.join();
  EXPECT_EQ(won.load(), 1);
  EXPECT_EQ(conflicts.load(), kThreads - 1);
  EXPECT_EQ(others.load(), kThreads);
  EXPECT_EQ(store_->events("race", 0, 0).size(), 2u);
  EXPECT_EQ(store_->run("race")->status, "running");
  EXPECT_EQ(store_->events("", 0, 0).size(), std::size_t(2 + kThreads));
}

}  // namespace
}  // namespace granular::storage
