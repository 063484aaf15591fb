// The daemon's bounds on what one request can cost (issue 18): setup cost refused from the
// parameters before anything is built, and GET /limits listing every bound with its flag.
#include "harness.hpp"

namespace granular::testing {
namespace {

using Clock = std::chrono::steady_clock;

// The example: a drum 1e5 grain sizes across (about 1.6e5 wall spheres), which the
// starting build spent seconds of the request thread and ~100 MB placing.
json huge_drum() {
  return {{"scenario", "drum"},
          {"preset", "quick"},
          {"grains", {{"model", "sphere"}, {"count", 10}, {"size_mean", 0.01}, {"size_min", 0.01}, {"size_max", 0.01}, {"size_sd", 0}}},
          {"drum", {{"diameter", 1000}}},
          {"duration", {{"sim_time", 0.001}}}};
}

TEST(Limits, SetupCostIsRefusedFromTheParametersAtOnce) {
  TempDir dir;
  TestDaemon d(test_options(dir.file("limits.db")));
  auto c = d.client();
  for (const char* path : {"/runs?dry_run=true", "/runs"}) {
    const auto t0 = Clock::now();
    auto r = post_json(c, path, huge_drum());
    const double took = std::chrono::duration<double>(Clock::now() - t0).count();
    ASSERT_TRUE(r);
    EXPECT_EQ(r->status, 422) << r->body;
    const auto j = body_json(r);
    EXPECT_EQ(j.value("pointer", ""), "/drum/diameter");
    const std::string detail = j["errors"][0].value("detail", "");
    EXPECT_NE(detail.find("20000"), std::string::npos) << detail;
    EXPECT_NE(detail.find("--max-wall-spheres"), std::string::npos) << detail;
    // Nothing is built: the starting build took 6 s for this request. 1 s leaves room for a
    // loaded CI machine; the check itself is microseconds.
    EXPECT_LT(took, 1.0) << path;
  }
}

TEST(Limits, EachSetupBoundIsItsOwnFlag) {
  TempDir dir;
  auto o = test_options(dir.file("limits.db"));
  o.api.run_limits.max_spheres = 50;  // tiny_drum: 20 composite grains (100 spheres) and its ring
  TestDaemon d(o);
  auto c = d.client();
  auto r = post_json(c, "/runs?dry_run=true", tiny_drum());
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 422) << r->body;
  EXPECT_EQ(body_json(r).value("pointer", ""), "/grains/count");
  EXPECT_NE(r->body.find("--max-spheres"), std::string::npos) << r->body;

  TempDir dir2;
  auto o2 = test_options(dir2.file("limits.db"));
  o2.api.run_limits.max_setup_bytes = 1000;
  TestDaemon d2(o2);
  auto c2 = d2.client();
  r = post_json(c2, "/runs?dry_run=true", tiny_drum());
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 422) << r->body;
  EXPECT_NE(r->body.find("--max-setup-bytes"), std::string::npos) << r->body;

  TempDir dir3;
  auto o3 = test_options(dir3.file("limits.db"));
  o3.api.run_limits.max_setup_seconds = 1e-4;  // tiny_drum's ring alone is estimated above it
  TestDaemon d3(o3);
  auto c3 = d3.client();
  r = post_json(c3, "/runs?dry_run=true", tiny_drum());
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 422) << r->body;
  EXPECT_NE(r->body.find("--max-setup-seconds"), std::string::npos) << r->body;
  // Within its bounds the same request is estimated.
  EXPECT_EQ(post_json(c, "/runs?dry_run=true", tiny_heap())->status, 200);
}

TEST(Limits, ListedWithTheirFlags) {
  TempDir dir;
  auto o = test_options(dir.file("limits.db"));
  o.api.run_limits.max_wall_spheres = 1234;
  TestDaemon d(o);
  auto c = d.client();
  auto r = c.Get("/limits");
  ASSERT_TRUE(r);
  ASSERT_EQ(r->status, 200);
  const auto j = body_json(r);
  EXPECT_EQ(j["max_wall_spheres"]["value"], 1234);
  EXPECT_EQ(j["max_wall_spheres"]["flag"], "--max-wall-spheres");
  for (const char* k : {"max_body_bytes", "max_grains", "max_steps", "threads_per_run", "max_spheres", "max_setup_seconds",
                        "max_setup_bytes", "max_queued", "max_streams"}) {
    ASSERT_TRUE(j.contains(k)) << k;
    EXPECT_TRUE(j[k]["value"].is_number()) << k;
    EXPECT_EQ(j[k]["flag"].get<std::string>().rfind("--", 0), 0u) << k;
  }
}

// The estimate is read from the parameters (nothing is built on the request path, so there
// is no setup queue to be full: no 503), and checks that need no construction (the setup
// bounds, whether the grains fit by area) answer 422 at once.
TEST(Limits, EstimatesNeedNoSceneBuild) {
  TempDir dir;
  auto o = test_options(dir.file("limits.db"));
  TestDaemon d(o);
  auto c = d.client();
  auto r = post_json(c, "/runs?dry_run=true", tiny_drum());
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 200) << r->body;
  EXPECT_GT(body_json(r)["estimate"]["steps"].get<std::int64_t>(), 0);
  EXPECT_EQ(post_json(c, "/runs?dry_run=true", huge_drum())->status, 422);
  auto crowded = tiny_drum();
  crowded["grains"]["count"] = 3000;  // far more than the drum's area holds
  r = post_json(c, "/runs?dry_run=true", crowded);
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 422) << r->body;
  EXPECT_EQ(body_json(r).value("pointer", ""), "/grains/count");
}

}  // namespace
}  // namespace granular::testing
