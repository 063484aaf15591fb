// Trajectory frames in the store: exact round trip of every array, paged and windowed reads,
// frame by index, sizes, the drop a resumed run makes; and list_runs' sort keys and equality
// filters that the web page's table uses.
#include <gtest/gtest.h>

#include <cmath>

#include "granular/storage/store.hpp"
#include "temp_db.hpp"

namespace granular::storage {
namespace {

using testing::TempDb;

TrajectoryFrame frame(std::int64_t step, std::size_t n) {
  TrajectoryFrame f;
  f.step = step;
  f.t = 0.1 * static_cast<double>(step);
  for (std::size_t i = 0; i < n; ++i) {
    const double v = std::sqrt(2.0) * static_cast<double>(i + 1) + static_cast<double>(step);  // not round in binary
    f.x.push_back(v), f.y.push_back(-v), f.vx.push_back(v / 3), f.vy.push_back(-v / 7), f.wz.push_back(v / 11);
    f.radius.push_back(0.5 + 1e-3 * static_cast<double>(i));
    f.grain.push_back(i % 4 == 3 ? -1 : static_cast<std::int64_t>(i / 5));
    f.kind.push_back(i % 4 == 3 ? 1 : 0);
  }
  return f;
}

class FramesTest : public ::testing::Test {
 protected:
  TempDb db_;
  std::unique_ptr<Store> store_ = Store::open(db_.path(), testing::declared_types());
};

TEST_F(FramesTest, ArraysComeBackBitForBitWithGrowingCounts) {
  std::vector<TrajectoryFrame> in = {frame(0, 3), frame(10, 7), frame(20, 12)};
  store_->put_frames("r1", in);
  store_->put_frames("r2", {frame(5, 2)});
  const auto out = store_->frames("r1", -1, 100, -INFINITY, INFINITY);
  ASSERT_EQ(out.size(), 3u);
  for (std::size_t k = 0; k < 3; ++k) {
    EXPECT_EQ(out[k].step, in[k].step);
    EXPECT_EQ(out[k].t, in[k].t);
    EXPECT_EQ(out[k].x, in[k].x);
    EXPECT_EQ(out[k].y, in[k].y);
    EXPECT_EQ(out[k].vx, in[k].vx);
    EXPECT_EQ(out[k].vy, in[k].vy);
    EXPECT_EQ(out[k].wz, in[k].wz);
    EXPECT_EQ(out[k].radius, in[k].radius);
    EXPECT_EQ(out[k].grain, in[k].grain);
    EXPECT_EQ(out[k].kind, in[k].kind);
  }
  const auto info = store_->trajectory_info("r1");
  EXPECT_EQ(info.frames, 3);
  EXPECT_EQ(info.max_spheres, 12);
  EXPECT_EQ(info.bytes, (3 + 7 + 12) * kTrajectoryBytesPerSphere);
}

TEST_F(FramesTest, PagesWindowsIndexAndDiscard) {
  std::vector<TrajectoryFrame> in;
  for (int k = 0; k < 10; ++k) in.push_back(frame(100 * k, 4));
  store_->put_frames("r1", in);
  // Pages of 3 after a cursor cover every frame once.
  std::int64_t after = -1;
  std::vector<std::int64_t> steps;
  for (;;) {
    const auto page = store_->frames("r1", after, 3, -INFINITY, INFINITY);
    if (page.empty()) break;
    EXPECT_LE(page.size(), 3u);
    for (const auto& f : page) steps.push_back(f.step), after = f.step;
  }
  ASSERT_EQ(steps.size(), 10u);
  EXPECT_EQ(steps.front(), 0);
  EXPECT_EQ(steps.back(), 900);
  // t = step / 10: the window [20, 50] holds steps 200..500.
  const auto window = store_->frames("r1", -1, 100, 20.0, 50.0);
  ASSERT_EQ(window.size(), 4u);
  EXPECT_EQ(window.front().step, 200);
  ASSERT_TRUE(store_->frame_at("r1", 4));
  EXPECT_EQ(store_->frame_at("r1", 4)->step, 400);
  EXPECT_FALSE(store_->frame_at("r1", 10));
  // What a run resumed from the checkpoint at step 500 records again is dropped.
  store_->discard_frames_after("r1", 500);
  EXPECT_EQ(store_->trajectory_info("r1").frames, 6);
  store_->discard_frames_after("r1", -1);
  EXPECT_EQ(store_->trajectory_info("r1").frames, 0);
}

TEST_F(FramesTest, ArraysOfDifferentLengthsAreRefused) {
  auto f = frame(0, 3);
  f.radius.pop_back();
  EXPECT_THROW(store_->put_frames("r1", {f}), InvalidInputError);
}

std::string submitted(const std::string& friction, double omega, int seed) {
  return "{\"params\":{\"scenario\":\"drum\",\"grains\":{\"model\":\"sphere\",\"friction\":\"" + friction +
         "\",\"count\":10},\"drum\":{\"omega\":" + std::to_string(omega) + "}},\"seed\":" + std::to_string(seed) +
         ",\"engine_version\":\"x\",\"param_hash\":\"h" + std::to_string(seed) + "\"}";
}

TEST_F(FramesTest, RunsSortByAnyKeyAndFilterByEquality) {
  const double omegas[] = {0.3, 0.1, 0.2, 0.5};
  const char* frictions[] = {"none", "haff_werner", "none", "cundall_strack"};
  for (int i = 0; i < 4; ++i) store_->append("r" + std::to_string(i), 0, "submitted", submitted(frictions[i], omegas[i], i));
  RunFilter f;
  f.sort = "$.drum.omega";
  f.descending = false;
  f.page_size = 3;
  auto page = store_->list_runs(f);
  ASSERT_EQ(page.runs.size(), 3u);
  EXPECT_EQ(page.runs[0].id, "r1");
  EXPECT_EQ(page.runs[1].id, "r2");
  EXPECT_EQ(page.runs[2].id, "r0");
  ASSERT_FALSE(page.next_page_token.empty());
  f.page_token = page.next_page_token;
  page = store_->list_runs(f);
  ASSERT_EQ(page.runs.size(), 1u);
  EXPECT_EQ(page.runs[0].id, "r3");
  EXPECT_TRUE(page.next_page_token.empty());
  // An offset token is not a key token and the other way round.
  RunFilter keyed;
  keyed.page_token = f.page_token;
  EXPECT_THROW(store_->list_runs(keyed), InvalidInputError);

  RunFilter eq;
  eq.equals.push_back({"$.grains.friction", "none", std::nullopt});
  eq.sort = "$.drum.omega";
  eq.descending = true;
  page = store_->list_runs(eq);
  ASSERT_EQ(page.runs.size(), 2u);
  EXPECT_EQ(page.runs[0].id, "r0");  // omega 0.3
  EXPECT_EQ(page.runs[1].id, "r2");  // omega 0.2
  RunFilter bad;
  bad.sort = "$.drum.omega); DROP TABLE runs; --";
  EXPECT_THROW(store_->list_runs(bad), InvalidInputError);
}

}  // namespace
}  // namespace granular::storage
