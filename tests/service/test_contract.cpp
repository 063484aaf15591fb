// The issue-5 contract against a real daemon on an ephemeral port and a real database file.
#include <regex>
#include <map>
#include <set>
#include <sstream>

#include "granular/scenes/scenario.hpp"
#include "harness.hpp"

namespace granular::testing {
namespace {

class Contract : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new TempDir();
    daemon_ = new TestDaemon(test_options(dir_->file("contract.db")));
    auto c = daemon_->client();
    drum_id_ = submit(c, tiny_drum(0.5, 11));
    heap_id_ = submit(c, tiny_heap(5));
    drum_final_ = wait_terminal(c, drum_id_);
    heap_final_ = wait_terminal(c, heap_id_);
  }
  static void TearDownTestSuite() {
    delete daemon_;
    delete dir_;
  }
  httplib::Client client() { return daemon_->client(); }

  static TempDir* dir_;
  static TestDaemon* daemon_;
  static std::string drum_id_, heap_id_;
  static json drum_final_, heap_final_;
};
TempDir* Contract::dir_ = nullptr;
TestDaemon* Contract::daemon_ = nullptr;
std::string Contract::drum_id_, Contract::heap_id_;
json Contract::drum_final_, Contract::heap_final_;

TEST_F(Contract, SubmitAnswers202WithLocationAndSummary) {
  auto c = client();
  auto r = post_json(c, "/runs", tiny_drum(0.2, 99));
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 202);
  const auto j = body_json(r);
  const std::string id = j.value("id", "");
  ASSERT_FALSE(id.empty());
  EXPECT_EQ(r->get_header_value("Location"), "/runs/" + id);
  EXPECT_TRUE(j["status"] == "queued" || j["status"] == "running") << j.dump();
  EXPECT_EQ(j["params"]["seed"], 99);
  EXPECT_EQ(j["params"]["grains"]["count"], 20);
  // Not given: from the preset "quick" (its sampling default was overridden by us).
  EXPECT_TRUE(j["params"]["material"].contains("Y"));
  EXPECT_EQ(j["param_hash"].get<std::string>().size(), 64u);
  EXPECT_TRUE(j.contains("estimate"));
  wait_terminal(c, id);
}

TEST_F(Contract, FinishedRunsCarrySummaryAndProgress) {
  EXPECT_EQ(drum_final_["status"], "succeeded") << drum_final_.dump();
  EXPECT_EQ(heap_final_["status"], "succeeded") << heap_final_.dump();
  EXPECT_TRUE(drum_final_["summary"].contains("theta_mean_deg")) << drum_final_["summary"].dump();
  const auto& p = drum_final_["progress"];
  for (const char* k : {"step", "sim_time", "fraction", "wall_seconds", "eta_seconds", "sphere_steps_per_second"})
    EXPECT_TRUE(p.contains(k)) << k << " missing in " << p.dump();
  EXPECT_DOUBLE_EQ(p["fraction"].get<double>(), 1.0);
  EXPECT_GT(p["step"].get<std::int64_t>(), 0);
  EXPECT_EQ(drum_final_["scenario"], "drum");
  EXPECT_EQ(drum_final_["grain_model"], "composite");
  EXPECT_EQ(heap_final_["grain_model"], "sphere");
}

TEST_F(Contract, StatusHasETagAndIfNoneMatchGives304) {
  auto c = client();
  auto r = c.Get(("/runs/" + drum_id_).c_str());
  ASSERT_TRUE(r);
  ASSERT_EQ(r->status, 200);
  const auto tag = r->get_header_value("ETag");
  ASSERT_FALSE(tag.empty());
  auto r2 = c.Get(("/runs/" + drum_id_).c_str(), {{"If-None-Match", tag}});
  ASSERT_TRUE(r2);
  EXPECT_EQ(r2->status, 304);
  EXPECT_TRUE(r2->body.empty());
  auto r3 = c.Get(("/runs/" + drum_id_).c_str(), {{"If-None-Match", "\"stale\""}});
  ASSERT_TRUE(r3);
  EXPECT_EQ(r3->status, 200);
}

TEST_F(Contract, ListFiltersNewestFirstAndPaginates) {
  auto c = client();
  std::vector<std::string> ids;
  for (int i = 0; i < 3; ++i) ids.push_back(submit(c, tiny_drum(0.05, 200 + i)));
  for (const auto& id : ids) wait_terminal(c, id);

  auto r = c.Get("/runs?scenario=drum&page_size=2");
  ASSERT_TRUE(r);
  ASSERT_EQ(r->status, 200) << r->body;
  auto page = body_json(r);
  ASSERT_EQ(page["runs"].size(), 2u);
  EXPECT_EQ(page["runs"][0]["id"], ids[2]);  // newest first
  EXPECT_EQ(page["runs"][1]["id"], ids[1]);
  ASSERT_FALSE(page["next_page_token"].get<std::string>().empty());
  EXPECT_NE(r->get_header_value("Link").find("rel=\"next\""), std::string::npos);

  // Walk all pages: every drum run exactly once.
  std::set<std::string> seen;
  std::string token;
  int pages = 0;
  do {
    auto pr = c.Get(("/runs?scenario=drum&page_size=2" + (token.empty() ? "" : "&page_token=" + token)).c_str());
    ASSERT_TRUE(pr);
    ASSERT_EQ(pr->status, 200) << pr->body;
    auto pj = body_json(pr);
    for (const auto& run : pj["runs"]) {
      EXPECT_EQ(run["scenario"], "drum");
      EXPECT_TRUE(seen.insert(run["id"].get<std::string>()).second) << "duplicate across pages";
    }
    token = pj["next_page_token"].get<std::string>();
    ASSERT_LT(++pages, 50);
  } while (!token.empty());
  for (const auto& id : ids) EXPECT_TRUE(seen.count(id));
  EXPECT_TRUE(seen.count(drum_id_));
  EXPECT_FALSE(seen.count(heap_id_));

  auto heap = body_json(c.Get("/runs?scenario=heap&grain_model=sphere&status=succeeded"));
  ASSERT_FALSE(heap["runs"].empty());
  for (const auto& run : heap["runs"]) EXPECT_EQ(run["scenario"], "heap");

  // Numeric ranges on parameters and on summary values.
  auto seeds = body_json(c.Get("/runs?min.seed=201&max.seed=202"));
  std::set<std::int64_t> got;
  for (const auto& run : seeds["runs"]) got.insert(run["params"]["seed"].get<std::int64_t>());
  EXPECT_EQ(got, (std::set<std::int64_t>{201, 202}));
  auto none = body_json(c.Get("/runs?min.summary.theta_mean_deg=1000"));
  EXPECT_TRUE(none["runs"].empty()) << none.dump();
}

TEST_F(Contract, EventsAsJsonPages) {
  auto c = client();
  auto all = body_json(c.Get(("/runs/" + drum_id_ + "/events?limit=1000").c_str()));
  ASSERT_FALSE(all["events"].empty());
  EXPECT_EQ(all["events"][0]["type"], "submitted");
  EXPECT_EQ(all["events"].back()["type"], "completed");
  std::int64_t prev = 0;
  std::set<std::string> types;
  for (const auto& e : all["events"]) {
    EXPECT_GT(e["seq"].get<std::int64_t>(), prev);
    prev = e["seq"].get<std::int64_t>();
    types.insert(e["type"].get<std::string>());
  }
  for (const char* t : {"submitted", "started", "progress", "samples", "checkpoint", "completed"})
    EXPECT_TRUE(types.count(t)) << t;
  // Paging with after= gives the same sequence.
  std::vector<std::int64_t> paged;
  std::int64_t after = 0;
  for (int i = 0; i < 1000; ++i) {
    auto pj = body_json(c.Get(("/runs/" + drum_id_ + "/events?limit=3&after=" + std::to_string(after)).c_str()));
    if (pj["events"].empty()) break;
    for (const auto& e : pj["events"]) paged.push_back(e["seq"].get<std::int64_t>());
    after = pj["next_after"].get<std::int64_t>();
  }
  ASSERT_EQ(paged.size(), all["events"].size());
  auto only = body_json(c.Get(("/runs/" + drum_id_ + "/events?types=completed").c_str()));
  ASSERT_EQ(only["events"].size(), 1u);
  EXPECT_TRUE(only["events"][0]["payload"]["summary"].is_object());
}

TEST_F(Contract, FinishedRunStreamReplaysAndEnds) {
  auto c = client();
  auto r = c.Get(("/runs/" + drum_id_ + "/events").c_str(), {{"Accept", "text/event-stream"}, {"Accept-Encoding", "gzip"}});
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 200);
  EXPECT_EQ(r->get_header_value("Content-Type"), "text/event-stream");
  EXPECT_FALSE(r->has_header("Content-Encoding"));  // compression would buffer the stream
  EXPECT_NE(r->body.find("event: submitted"), std::string::npos);
  EXPECT_NE(r->body.find("event: completed"), std::string::npos);
  EXPECT_NE(r->body.find("retry: "), std::string::npos);
}

TEST_F(Contract, ObservablesListSeriesCsvAndDownsampling) {
  auto c = client();
  auto list = body_json(c.Get(("/runs/" + drum_id_ + "/observables").c_str()));
  std::map<std::string, std::string> units;
  for (const auto& o : list["observables"]) units[o["name"]] = o["unit"];
  ASSERT_TRUE(units.count("theta")) << list.dump();
  EXPECT_FALSE(units["theta"].empty());

  auto series = body_json(c.Get(("/runs/" + drum_id_ + "/observables/kinetic_energy").c_str()));
  ASSERT_GT(series["points"].size(), 5u) << series.dump();
  EXPECT_EQ(series["downsampled"], false);
  EXPECT_EQ(series["unit"], units["kinetic_energy"]);
  const auto n = series["points"].size();
  double prev = -1e300;
  for (const auto& p : series["points"]) {
    EXPECT_GT(p["t"].get<double>(), prev);
    prev = p["t"].get<double>();
  }

  auto csv = c.Get(("/runs/" + drum_id_ + "/observables/kinetic_energy?format=csv").c_str());
  ASSERT_TRUE(csv);
  EXPECT_EQ(csv->get_header_value("Content-Type"), "text/csv");
  std::istringstream is(csv->body);
  std::string line;
  std::getline(is, line);
  EXPECT_EQ(line, "t,value");
  std::size_t rows = 0;
  while (std::getline(is, line)) ++rows;
  EXPECT_EQ(rows, n);

  // Window in simulated time.
  const double t_mid = series["points"][n / 2]["t"].get<double>();
  auto window = body_json(c.Get(("/runs/" + drum_id_ + "/observables/kinetic_energy?from=" + std::to_string(t_mid)).c_str()));
  EXPECT_LT(window["points"].size(), n);
  for (const auto& p : window["points"]) EXPECT_GE(p["t"].get<double>(), t_mid - 1e-9);

  // Buckets: at most max_points, counts add up, min <= mean <= max.
  auto b = body_json(c.Get(("/runs/" + drum_id_ + "/observables/kinetic_energy?max_points=4").c_str()));
  EXPECT_EQ(b["downsampled"], true);
  ASSERT_LE(b["buckets"].size(), 4u);
  ASSERT_GE(b["buckets"].size(), 1u);
  std::int64_t total = 0;
  for (const auto& k : b["buckets"]) {
    total += k["count"].get<std::int64_t>();
    EXPECT_LE(k["min"].get<double>(), k["mean"].get<double>() + 1e-12);
    EXPECT_LE(k["mean"].get<double>(), k["max"].get<double>() + 1e-12);
  }
  EXPECT_EQ(total, static_cast<std::int64_t>(n));
  auto bcsv = c.Get(("/runs/" + drum_id_ + "/observables/kinetic_energy?max_points=4&format=csv").c_str());
  ASSERT_TRUE(bcsv);
  EXPECT_EQ(bcsv->body.substr(0, bcsv->body.find('\n')), "t_start,t_end,min,max,mean,last,count");
}

TEST_F(Contract, PlotAndSnapshots) {
  auto c = client();
  auto plot = c.Get(("/runs/" + drum_id_ + "/plots/theta.svg").c_str());
  ASSERT_TRUE(plot);
  ASSERT_EQ(plot->status, 200) << plot->body;
  EXPECT_EQ(plot->get_header_value("Content-Type"), "image/svg+xml");
  EXPECT_NE(plot->body.find("<svg"), std::string::npos);
  EXPECT_NE(plot->body.find("</svg>"), std::string::npos);
  EXPECT_NE(plot->body.find("theta"), std::string::npos);

  auto svg = c.Get(("/runs/" + drum_id_ + "/snapshot.svg").c_str());
  ASSERT_TRUE(svg);
  ASSERT_EQ(svg->status, 200) << svg->body;
  EXPECT_NE(svg->body.find("<circle"), std::string::npos);

  auto xyz = c.Get(("/runs/" + drum_id_ + "/snapshot.xyz").c_str());
  ASSERT_TRUE(xyz);
  ASSERT_EQ(xyz->status, 200) << xyz->body;
  std::istringstream is(xyz->body);
  std::size_t n = 0;
  is >> n;
  std::string comment;
  std::getline(is, comment);
  std::getline(is, comment);
  EXPECT_NE(comment.find("Properties=species:S:1:pos:R:3:radius:R:1:velo:R:3:grain_id:I:1"), std::string::npos);
  std::size_t lines = 0, grains = 0;
  std::string line;
  std::set<std::int64_t> grain_ids;
  while (std::getline(is, line)) {
    if (line.empty()) continue;
    ++lines;
    std::istringstream ls(line);
    std::string sp;
    double x, y, z, r, vx, vy, vz;
    std::int64_t gid;
    ls >> sp >> x >> y >> z >> r >> vx >> vy >> vz >> gid;
    ASSERT_FALSE(ls.fail()) << line;
    if (sp == "G") {
      ++grains;
      grain_ids.insert(gid);
    }
  }
  EXPECT_EQ(lines, n);
  EXPECT_EQ(grains, 20u * 5u);  // composite grains as their five disks
  EXPECT_EQ(grain_ids.size(), 20u);

  // ?t= picks the checkpoint nearest that time (still a valid frame).
  auto early = c.Get(("/runs/" + drum_id_ + "/snapshot.xyz?t=0").c_str());
  ASSERT_TRUE(early);
  EXPECT_EQ(early->status, 200);
}

TEST_F(Contract, DryRunValidatesAndRunsNothing) {
  auto c = client();
  const auto before = body_json(c.Get("/runs?page_size=500"))["runs"].size();
  auto r = post_json(c, "/runs?dry_run=true", tiny_drum(3.0, 1234));
  ASSERT_TRUE(r);
  ASSERT_EQ(r->status, 200) << r->body;
  auto j = body_json(r);
  EXPECT_EQ(j["dry_run"], true);
  EXPECT_EQ(j["params"]["seed"], 1234);
  for (const char* k : {"dt", "steps", "wall_seconds", "memory_bytes", "dt_limit"})
    EXPECT_TRUE(j["estimate"].contains(k)) << k;
  EXPECT_GT(j["estimate"]["steps"].get<std::int64_t>(), 0);
  EXPECT_LE(j["estimate"]["dt"].get<double>(), j["estimate"]["dt_limit"].get<double>());
  EXPECT_EQ(body_json(c.Get("/runs?page_size=500"))["runs"].size(), before);
}

// A tolerance instead of a dt: the dry run shows the error model's choice; a tolerance
// too tight for the daemon's step limit is refused naming the tolerance, not the duration.
TEST_F(Contract, DryRunWithATolerance) {
  auto c = client();
  json body = tiny_drum(3.0, 77);
  body["integrator"] = {{"scheme", "gear6"}, {"tolerance", 1e-2}};
  auto j = body_json(post_json(c, "/runs?dry_run=true", body));
  ASSERT_TRUE(j.contains("estimate")) << j.dump();
  EXPECT_EQ(j["estimate"]["dt_source"], "tolerance");
  EXPECT_EQ(j["estimate"]["tolerance"], 1e-2);
  EXPECT_LE(j["estimate"]["predicted_error"].get<double>(), 1e-2);
  EXPECT_LT(j["estimate"]["dt_over_limit"].get<double>(), 1.0);
  body["integrator"]["tolerance"] = 1e-6;
  body["duration"]["sim_time"] = 1e5;
  auto r = post_json(c, "/runs?dry_run=true", body);
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 422) << r->body;
  EXPECT_EQ(body_json(r)["errors"][0]["pointer"], "/integrator/tolerance") << r->body;
}

TEST_F(Contract, IdenticalParametersShareTheHash) {
  auto c = client();
  auto a = body_json(post_json(c, "/runs?dry_run=true", tiny_drum(0.5, 11)));
  EXPECT_EQ(a["param_hash"], drum_final_["param_hash"]);
  EXPECT_EQ(a["identical_run"], drum_id_);
  auto b = body_json(post_json(c, "/runs?dry_run=true", tiny_drum(0.5, 12)));
  EXPECT_NE(b["param_hash"], a["param_hash"]);
}

TEST_F(Contract, IdempotentSubmit) {
  auto c = client();
  const json body = tiny_drum(0.05, 4242);
  auto r1 = post_json(c, "/runs", body, {{"Idempotency-Key", "key-abc-1"}});
  ASSERT_TRUE(r1);
  ASSERT_EQ(r1->status, 202);
  const auto id = body_json(r1)["id"];
  // Same key, same body (even reformatted): the same run, nothing new submitted.
  auto r2 = c.Post("/runs", {{"Idempotency-Key", "key-abc-1"}}, body.dump(2), "application/json");
  ASSERT_TRUE(r2);
  EXPECT_EQ(r2->status, 202);
  EXPECT_EQ(body_json(r2)["id"], id);
  EXPECT_EQ(r2->get_header_value("Idempotent-Replayed"), "true");
  // Same key, other body: 422 naming the header.
  auto other = body;
  other["seed"] = 4243;
  auto r3 = post_json(c, "/runs", other, {{"Idempotency-Key", "key-abc-1"}});
  ASSERT_TRUE(r3);
  EXPECT_EQ(r3->status, 422);
  EXPECT_EQ(body_json(r3)["parameter"], "Idempotency-Key");
  // Another key: a new run.
  auto r4 = post_json(c, "/runs", body, {{"Idempotency-Key", "key-abc-2"}});
  ASSERT_TRUE(r4);
  EXPECT_NE(body_json(r4)["id"], id);
  int with_seed = 0;
  const auto listed = c.Get("/runs?min.seed=4242&max.seed=4242");
  ASSERT_TRUE(listed);
  const json runs_doc = body_json(listed);
  for (const auto& run : runs_doc["runs"]) with_seed += run["id"].is_string();
  EXPECT_EQ(with_seed, 2);
  wait_terminal(c, id.get<std::string>());
  wait_terminal(c, body_json(r4)["id"].get<std::string>());
}

TEST_F(Contract, CancelRunningRunAnd409WhenFinished) {
  auto c = client();
  const auto id = submit(c, tiny_drum(500.0, 77));  // long: it must be cancelled
  ASSERT_TRUE(eventually([&] { return body_json(c.Get(("/runs/" + id).c_str()))["status"] == "running"; }));
  const auto t0 = std::chrono::steady_clock::now();
  auto r = c.Post(("/runs/" + id + "/cancel").c_str());  // no body, no Content-Length
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 202) << r->body;
  const auto fin = wait_terminal(c, id, 10);
  EXPECT_EQ(fin["status"], "cancelled");
  (void)t0;
  auto again = c.Post(("/runs/" + id + "/cancel").c_str());
  ASSERT_TRUE(again);
  EXPECT_EQ(again->status, 409);
  EXPECT_EQ(again->get_header_value("Content-Type"), "application/problem+json");
  EXPECT_EQ(body_json(again)["current_state"], "cancelled");
  auto done = c.Post(("/runs/" + drum_id_ + "/cancel").c_str());
  ASSERT_TRUE(done);
  EXPECT_EQ(done->status, 409);
  // The event log tells the story.
  auto ev = body_json(c.Get(("/runs/" + id + "/events?types=cancel_requested,cancelled").c_str()));
  ASSERT_EQ(ev["events"].size(), 2u) << ev.dump();
  EXPECT_EQ(ev["events"][0]["type"], "cancel_requested");
  EXPECT_EQ(ev["events"][1]["type"], "cancelled");
}

TEST_F(Contract, ScenariosHealthAndOpenApi) {
  auto c = client();
  auto all = body_json(c.Get("/scenarios"));
  ASSERT_EQ(all["scenarios"].size(), granular::scenes::scene_names().size());  // every registered scene
  auto drum = body_json(c.Get("/scenarios/drum"));
  bool found = false;
  for (const auto& p : drum["parameters"]) {
    EXPECT_TRUE(p.contains("default") && p.contains("unit") && p.contains("description")) << p.dump();
    if (p["pointer"] == "/drum/diameter") {
      found = true;
      EXPECT_EQ(p["unit"], "L");
      EXPECT_LT(p["min"].get<double>(), p["max"].get<double>());
    }
  }
  EXPECT_TRUE(found);
  std::set<std::string> presets;
  for (const auto& p : drum["presets"]) presets.insert(p["name"]);
  EXPECT_TRUE(presets.count("quick"));
  // What each grain model gets by default: the sphere is the paper's (issue 15.7).
  std::map<std::string, json> models;
  for (const auto& m : drum["models"]) models[m["name"]] = m["defaults"];
  ASSERT_EQ(models.size(), 2u) << drum["models"].dump();
  EXPECT_EQ(models["sphere"]["/grains/friction"], "haff_werner");
  EXPECT_EQ(models["sphere"]["/grains/size_mean"], 1.0);
  EXPECT_EQ(models["sphere"]["/grains/size_min"], 0.5);
  EXPECT_EQ(models["sphere"]["/grains/size_max"], 2.0);
  EXPECT_EQ(models["sphere"]["/grains/size_sd"], 1.0);  // R ~ N(1, 1): the sd was not listed (equal in both models)
  EXPECT_EQ(models["composite"]["/grains/friction"], "none");
  EXPECT_EQ(models["composite"]["/grains/size_mean"], 3.0);
  EXPECT_EQ(models["composite"]["/grains/size_sd"], 1.0);
  std::map<std::string, std::string> said;
  for (const auto& m : drum["models"]) said[m["name"]] = m["description"];
  EXPECT_EQ(said["sphere"], "spheres of radius R ~ N(1, 1) truncated to [0.5, 2] (unit: L), friction haff_werner (the paper's spheres)");
  // The heap lists the same models (every scene gets them from scenes::use_model).
  auto heap = body_json(c.Get("/scenarios/heap"));
  std::map<std::string, json> heap_models;
  for (const auto& m : heap["models"]) heap_models[m["name"]] = m["defaults"];
  EXPECT_EQ(heap_models["sphere"], models["sphere"]) << heap["models"].dump();
  // Every scheme says whether it has a strictly stable region, and what it enforces if not.
  std::map<std::string, bool> strict;
  for (const auto& v : drum["integrators"]) {
    strict[v["name"]] = v["strictly_stable"];
    EXPECT_EQ(v["growth_per_step_max"].get<double>() > 0.0, !v["strictly_stable"].get<bool>()) << v.dump();
  }
  EXPECT_EQ(strict.size(), 8u);
  EXPECT_TRUE(strict["velocity_verlet"] && strict["gear4"] && strict["gear6_vel"] && strict["implicit_damping"]);
  EXPECT_FALSE(strict["gear5_pos"] || strict["gear5_vel"] || strict["gear6_pos"]);
  auto health = c.Get("/health");
  ASSERT_TRUE(health);
  EXPECT_EQ(health->status, 200);
  EXPECT_EQ(body_json(health)["status"], "ok");
  auto doc = body_json(c.Get("/openapi.json"));
  EXPECT_EQ(doc["openapi"], "3.1.0");
}

TEST_F(Contract, OpenApiListsEveryRouterRoute) {
  const auto doc = api::openapi_document();
  for (const auto& route : daemon_->daemon().api().router().routes()) {
    std::string method = route.method;
    for (auto& ch : method) ch = static_cast<char>(std::tolower(static_cast<unsigned char>(ch)));
    ASSERT_TRUE(doc["paths"].contains(route.pattern)) << route.pattern;
    EXPECT_TRUE(doc["paths"][route.pattern].contains(method)) << route.method << " " << route.pattern;
  }
  // And nothing documented that the router does not serve.
  std::size_t documented = 0;
  for (auto& [path, ops] : doc["paths"].items()) documented += ops.size();
  EXPECT_EQ(documented, daemon_->daemon().api().router().routes().size());
}

TEST_F(Contract, NoExceptionTextInHeaders) {
  auto c = client();
  auto r = c.Get("/runs/does-not-exist/snapshot.svg");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 404);
  EXPECT_FALSE(r->has_header("EXCEPTION_WHAT"));
}

TEST(Auth, TokenRequiredWhenConfigured) {
  TempDir dir;
  auto o = test_options(dir.file("auth.db"));
  o.api.token = "s3cret";
  TestDaemon d(o);
  auto c = d.client();
  auto r = c.Get("/runs");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 401);
  EXPECT_EQ(body_json(r)["parameter"], "Authorization");
  EXPECT_FALSE(r->get_header_value("WWW-Authenticate").empty());
  auto wrong = c.Get("/runs", {{"Authorization", "Bearer nope"}});
  ASSERT_TRUE(wrong);
  EXPECT_EQ(wrong->status, 401);
  auto ok = c.Get("/runs", {{"Authorization", "Bearer s3cret"}});
  ASSERT_TRUE(ok);
  EXPECT_EQ(ok->status, 200);
  auto health = c.Get("/health");  // probes need no token
  ASSERT_TRUE(health);
  EXPECT_EQ(health->status, 200);
}

TEST(Auth, NonLoopbackWithoutTokenRefused) {
  TempDir dir;
  auto o = test_options(dir.file("open.db"));
  o.host = "0.0.0.0";
  EXPECT_THROW(service::Daemon d(o), std::runtime_error);
  EXPECT_TRUE(service::is_loopback("127.0.0.1"));
  EXPECT_TRUE(service::is_loopback("127.1.2.3"));
  EXPECT_FALSE(service::is_loopback("10.0.0.1"));
}

TEST(Limits, QueueFullAnswers429) {
  TempDir dir;
  auto o = test_options(dir.file("queue.db"));
  o.scheduler.workers = 1;
  o.scheduler.max_queued = 2;
  TestDaemon d(o);
  auto c = d.client();
  const auto running = submit(c, tiny_drum(500, 1));
  ASSERT_TRUE(eventually([&] { return body_json(c.Get(("/runs/" + running).c_str()))["status"] == "running"; }));
  const auto q1 = submit(c, tiny_drum(0.1, 2));
  const auto q2 = submit(c, tiny_drum(0.1, 3));
  auto r = post_json(c, "/runs", tiny_drum(0.1, 4));
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 429);
  EXPECT_FALSE(r->get_header_value("Retry-After").empty());
  EXPECT_EQ(r->get_header_value("Content-Type"), "application/problem+json");
  // Cancelling a queued run frees its place.
  auto cr = c.Post(("/runs/" + q1 + "/cancel").c_str());
  ASSERT_TRUE(cr);
  EXPECT_EQ(cr->status, 202);
  EXPECT_EQ(body_json(c.Get(("/runs/" + q1).c_str()))["status"], "cancelled");
  auto again = post_json(c, "/runs", tiny_drum(0.1, 4));
  ASSERT_TRUE(again);
  EXPECT_EQ(again->status, 202);
  c.Post(("/runs/" + running + "/cancel").c_str());
  wait_terminal(c, running);
  wait_terminal(c, q2);
}

TEST(Limits, BodyTooLargeAnswers413) {
  TempDir dir;
  auto o = test_options(dir.file("body.db"));
  o.api.max_body_bytes = 1000;
  TestDaemon d(o);
  auto c = d.client();
  json big = tiny_drum();
  big["padding"] = std::string(5000, 'x');
  auto r = post_json(c, "/runs", big);
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 413);
  EXPECT_EQ(r->get_header_value("Content-Type"), "application/problem+json");
  EXPECT_EQ(body_json(r)["status"], 413);
}

}  // namespace
}  // namespace granular::testing
