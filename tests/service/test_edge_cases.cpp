// Issue 18.9's progress item: a finished run's progress.sim_time does not end above its end
// time (it ended up to one dt above), for each scene.
#include "harness.hpp"

namespace granular::testing {
namespace {

json tiny_silo() {
  return {{"scenario", "silo"}, {"preset", "quick"}, {"seed", 2}, {"grains", {{"model", "sphere"}, {"count", 30}}},
          {"silo", {{"transient", 0.1}}}, {"duration", {{"sim_time", 0.3}}}};
}

TEST(EdgeCases, ProgressSimTimeEndsAtTheEndTime) {
  TempDir dir;
  TestDaemon d(test_options(dir.file("edge.db")));
  auto c = d.client();
  for (const auto& body : {tiny_drum(0.3), tiny_heap(), tiny_silo()}) {
    SCOPED_TRACE(body["scenario"].get<std::string>());
    const auto r = post_json(c, "/runs", body);
    ASSERT_TRUE(r);
    if (r->status != 202) {
      ADD_FAILURE() << r->body;
      continue;
    }
    const auto j = wait_terminal(c, body_json(r)["id"]);
    ASSERT_EQ(j["status"], "succeeded") << j.dump();
    const auto& p = j["progress"];
    ASSERT_TRUE(p["sim_time_end"].is_number()) << p.dump();
    EXPECT_LE(p["sim_time"].get<double>(), p["sim_time_end"].get<double>()) << p.dump();
    EXPECT_EQ(p["fraction"], 1.0);
  }
}

}  // namespace
}  // namespace granular::testing
