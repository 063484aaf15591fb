// Frames over HTTP: the live frame of a running run, the recorded trajectory as JSON frames,
// extended XYZ and LAMMPS dump (the numbers read back to the stored doubles), recording that
// changes no result, the trajectory limit, and GET /runs' sort keys and equality filters.
#include <cstdlib>
#include <sstream>

#include "harness.hpp"

namespace granular::testing {
namespace {

json with_trajectory(json body, double interval) {
  body["output"] = {{"trajectory_interval", interval}};
  return body;
}

int count_of(const std::string& text, const std::string& what) {
  int n = 0;
  for (auto p = text.find(what); p != std::string::npos; p = text.find(what, p + 1)) ++n;
  return n;
}

TEST(Frames, TrajectoryIsRecordedAndServedInBothFormats) {
  TempDir dir;
  TestDaemon d(test_options(dir.file("t.db")));
  auto c = d.client();
  const json body = with_trajectory(tiny_drum(0.5), 0.1);
  auto dry = post_json(c, "/runs?dry_run=true", body);
  ASSERT_EQ(dry->status, 200) << dry->body;
  EXPECT_GT(body_json(dry)["estimate"]["trajectory"]["frames"].get<double>(), 2);
  const auto id = submit(c, body);
  ASSERT_EQ(wait_terminal(c, id).value("status", ""), "succeeded");

  const json info = body_json(c.Get(("/runs/" + id + "/trajectory").c_str()));
  const int frames = info["frames"].get<int>();
  ASSERT_GT(frames, 2) << info.dump();
  const json first = body_json(c.Get(("/runs/" + id + "/trajectory/frames/0").c_str()));
  EXPECT_EQ(first["t"].get<double>(), 0.0);
  EXPECT_EQ(c.Get(("/runs/" + id + "/trajectory/frames/" + std::to_string(frames)).c_str())->status, 404);

  auto xyz = c.Get(("/runs/" + id + "/trajectory.xyz").c_str());
  ASSERT_EQ(xyz->status, 200);
  EXPECT_EQ(count_of(xyz->body, "Properties=species:S:1:pos:R:3:radius:R:1:velo:R:3:omega:R:3:grain_id:I:1:kind:S:1"), frames);
  // The first sphere of the first frame reads back to the stored doubles.
  std::istringstream is(xyz->body);
  std::string count, comment, species, kind;
  std::getline(is, count), std::getline(is, comment);
  EXPECT_EQ(std::stoul(count), first["spheres"].get<std::size_t>());
  double x, y, z, r;
  is >> species >> x >> y >> z >> r;
  EXPECT_EQ(x, first["x"][0].get<double>());
  EXPECT_EQ(y, first["y"][0].get<double>());
  EXPECT_EQ(r, first["radius"][0].get<double>());
  EXPECT_TRUE(species == "C" || species == "Fe") << species;

  auto dump = c.Get(("/runs/" + id + "/trajectory.lammpstrj").c_str());
  ASSERT_EQ(dump->status, 200);
  EXPECT_EQ(count_of(dump->body, "ITEM: TIMESTEP\n"), frames);
  EXPECT_EQ(count_of(dump->body, "ITEM: ATOMS id type mol x y z radius vx vy vz omegax omegay omegaz\n"), frames);
  // A window of simulated time picks fewer frames; a bad bound names its parameter.
  auto late = c.Get(("/runs/" + id + "/trajectory.lammpstrj?from=0.2").c_str());
  EXPECT_LT(count_of(late->body, "ITEM: TIMESTEP\n"), frames);
  auto bad = c.Get(("/runs/" + id + "/trajectory.xyz?from=soon").c_str());
  EXPECT_EQ(bad->status, 400);
  EXPECT_EQ(body_json(bad)["parameter"], "from");
}

TEST(Frames, RecordingATrajectoryChangesNoResult) {
  TempDir dir;
  TestDaemon d(test_options(dir.file("t.db")));
  auto c = d.client();
  const auto plain = submit(c, tiny_drum(0.5, 11));
  const auto recorded = submit(c, with_trajectory(tiny_drum(0.5, 11), 0.05));
  const json a = wait_terminal(c, plain), b = wait_terminal(c, recorded);
  ASSERT_EQ(a.value("status", ""), "succeeded");
  ASSERT_EQ(b.value("status", ""), "succeeded");
  for (const char* k : {"theta_mean_deg", "steps", "sim_time", "energy_residual", "max_overlap"})
    EXPECT_EQ(a["summary"][k], b["summary"][k]) << k;
  const auto sa = c.Get(("/runs/" + plain + "/observables/theta?format=csv").c_str());
  const auto sb = c.Get(("/runs/" + recorded + "/observables/theta?format=csv").c_str());
  EXPECT_EQ(sa->body, sb->body);
}

TEST(Frames, TrajectoryBeyondTheLimitIsRefusedNamingThePointer) {
  TempDir dir;
  auto o = test_options(dir.file("t.db"));
  o.api.max_trajectory_bytes = 1e5;
  TestDaemon d(o);
  auto c = d.client();
  auto r = post_json(c, "/runs", with_trajectory(tiny_drum(5.0), 0.01));
  ASSERT_EQ(r->status, 422) << r->body;
  EXPECT_EQ(body_json(r)["pointer"], "/output/trajectory_interval");
  EXPECT_NE(r->body.find("--max-trajectory-bytes"), std::string::npos);
  const json limits = body_json(c.Get("/limits"));
  EXPECT_EQ(limits["max_trajectory_bytes"]["value"].get<double>(), 1e5);
  EXPECT_EQ(limits["max_trajectory_bytes"]["flag"], "--max-trajectory-bytes");
}

TEST(Frames, LiveFrameMovesOnWhileTheRunRuns) {
  TempDir dir;
  TestDaemon d(test_options(dir.file("t.db")));
  auto c = d.client();
  const auto id = submit(c, tiny_drum(50.0));
  json f1;
  ASSERT_TRUE(eventually([&] {
    auto r = c.Get(("/runs/" + id + "/frame.json").c_str());
    if (!r || r->status != 200) return false;
    f1 = body_json(r);
    return f1["t"].get<double>() > 0.1;
  }));
  EXPECT_EQ(f1["source"], "live");
  EXPECT_EQ(f1["x"].size(), f1["spheres"].get<std::size_t>());
  EXPECT_EQ(f1["kind"].size(), f1["spheres"].get<std::size_t>());
  ASSERT_TRUE(eventually([&] {
    const json f2 = body_json(c.Get(("/runs/" + id + "/frame.json").c_str()));
    return f2.value("t", 0.0) >= f1["t"].get<double>() + 0.05;  // a sampling interval later
  }));
  c.Post(("/runs/" + id + "/cancel").c_str());
  wait_terminal(c, id);
}

TEST(Frames, RunsSortAndFilterByChoiceParameters) {
  TempDir dir;
  TestDaemon d(test_options(dir.file("t.db")));
  auto c = d.client();
  for (int seed : {5, 3, 9}) wait_terminal(c, submit(c, tiny_drum(0.1, static_cast<std::uint64_t>(seed))));
  auto seeds = [&](const std::string& q) {
    std::vector<int> out;
    const json page = body_json(c.Get(("/runs?" + q).c_str()));
    EXPECT_TRUE(page.contains("runs")) << q << ": " << page.dump();
    for (const auto& r : page["runs"]) out.push_back(r["params"]["seed"].get<int>());
    return out;
  };
  EXPECT_EQ(seeds("sort=seed"), (std::vector<int>{3, 5, 9}));
  EXPECT_EQ(seeds("sort=-seed"), (std::vector<int>{9, 5, 3}));
  EXPECT_EQ(seeds("sort=seed&page_size=2").size(), 2u);
  EXPECT_EQ(seeds("grains.friction=none").size(), 3u);  // composite grains carry no friction law
  EXPECT_TRUE(seeds("grains.friction=haff_werner").empty());
  EXPECT_EQ(seeds("integrator.scheme=gear6").size() + seeds("integrator.scheme=velocity_verlet").size(), 3u);
  for (const std::string q : {"sort=colour", "grains.friction=sticky", "material.clip_attractive=maybe"}) {
    auto r = c.Get(("/runs?" + q).c_str());
    EXPECT_EQ(r->status, 400) << q;
    EXPECT_EQ(body_json(r)["parameter"], q.substr(0, q.find('='))) << r->body;
  }
}

}  // namespace
}  // namespace granular::testing
