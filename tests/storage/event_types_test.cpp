// Event types declared by their emitters: a new kind of event (a silo's clog, a worker's
// death) is accepted, projected and rebuilt with no edit of the store.
#include <gtest/gtest.h>

#include "granular/storage/inspect.hpp"
#include "granular/storage/store.hpp"
#include "temp_db.hpp"

namespace granular::storage {
namespace {

using testing::TempDb;

constexpr const char* kSubmitted =
    R"({"params":{"scenario":"silo","grains":{"model":"sphere"}},"seed":1,"engine_version":"x","param_hash":"h"})";

StoreOptions with_new_types() {
  StoreOptions o;
  o.event_types = {{"clog", "the flow stopped", {"running"}, "", false, Projection::none, {}, {}},
                   // A job's death ends the run as failed, with its reason, like "failed".
                   {"worker_lost", "the worker died", {"queued", "running"}, "failed", true, Projection::reason, {}, {}}};
  return o;
}

TEST(EventTypes, UndeclaredTypesAreRefusedDeclaredOnesAccepted) {
  TempDb db;
  {
    auto plain = Store::open(db.path());
    plain->append("r", 0, "submitted", kSubmitted);
    plain->append("r", 1, "started", "{}");
    EXPECT_THROW(plain->append("r", 2, "clog", R"({"t": 1.0})"), InvalidInputError);
    EXPECT_FALSE(plain->event_types().find("clog"));
  }
  auto store = Store::open(db.path(), with_new_types());
  ASSERT_TRUE(store->event_types().find("clog"));
  EXPECT_EQ(store->append("r", 2, "clog", R"({"t": 1.0})").version, 3);
  EXPECT_EQ(store->run("r")->status, "running");
  // Its declared statuses hold: not before the run started.
  store->append("q", 0, "submitted", kSubmitted);
  EXPECT_THROW(store->append("q", 1, "clog", "{}"), ConflictError);
  // A declared type that ends a run: status and reason from its declaration.
  store->append("r", 3, "worker_lost", R"({"reason": "worker process died"})");
  const auto r = store->run("r");
  EXPECT_EQ(r->status, "failed");
  EXPECT_EQ(r->failure_reason, "worker process died");
  EXPECT_THROW(store->append("r", 4, "clog", "{}"), ConflictError);  // nothing after a terminal status
  // The rebuild replays them to the same projections.
  const auto live = dump_projections(db.path());
  store->rebuild_projections();
  EXPECT_EQ(dump_projections(db.path()), live);
}

TEST(EventTypes, BadDeclarationsAreRefusedAtOpen) {
  TempDb db;
  auto open_with = [&](EventType t) {
    StoreOptions o;
    o.event_types = {std::move(t)};
    return Store::open(db.path(), o);
  };
  EXPECT_THROW(open_with({"completed", "", {"running"}, "", true, Projection::none, {}, {}}), StoreError);  // lifecycle
  EXPECT_THROW(open_with({"x", "", {"running"}, "paused", true, Projection::none, {}, {}}), StoreError);    // status
  EXPECT_THROW(open_with({"x", "", {}, "queued", true, Projection::none, {}, {}}), StoreError);             // 2nd first event
  EXPECT_THROW(open_with({"x", "", {"running"}, "", true, Projection::row, "avalanches", {"volume"}}), StoreError);
  EXPECT_THROW(open_with({"x", "", {"running"}, "", true, Projection::row, "no_such_table", {}}), StoreError);
  EXPECT_NO_THROW(open_with({"x", "", {"running"}, "", true, Projection::row, "avalanches", {"mass"}}));
}

}  // namespace
}  // namespace granular::storage
