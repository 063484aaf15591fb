// A table of bad requests against a real daemon: each with its expected status and the
// JSON pointer (body field) or parameter name (query/header/path) the problem must name.
#include "harness.hpp"

namespace granular::testing {
namespace {

struct BadRequest {
  std::string name;
  std::string method;
  std::string path;  ///< "{run}" is replaced by a finished run's id
  std::string body;  ///< raw body, or a JSON patch onto tiny_drum() when it starts with '+'
  int status;
  std::optional<std::string> pointer;    ///< expected "pointer"
  std::optional<std::string> parameter;  ///< expected "parameter"
  httplib::Headers headers = {};
  std::string content_type = "application/json";
};

// '+{...}' = tiny drum with these fields merged in (so only one thing is wrong).
std::string drum_with(const json& patch) {
  json j = tiny_drum();
  j.merge_patch(patch);
  return j.dump();
}

std::vector<BadRequest> table() {
  using P = std::optional<std::string>;
  const P none;
  auto ptr = [](std::string s) { return P(std::move(s)); };
  std::vector<BadRequest> t = {
      {"truncated json", "POST", "/runs", "{\"scenario\": \"drum\"", 400, ptr(""), none},
      {"not an object", "POST", "/runs", "[1, 2]", 400, ptr(""), none},
      {"empty body", "POST", "/runs", "", 400, ptr(""), none},
      {"null body", "POST", "/runs", "null", 400, ptr(""), none},
      {"trailing garbage", "POST", "/runs", "{\"scenario\":\"drum\"} x", 400, ptr(""), none},
      {"scenario missing", "POST", "/runs", "{}", 400, ptr("/scenario"), none},
      {"scenario wrong type", "POST", "/runs", "{\"scenario\": 3}", 400, ptr("/scenario"), none},
      {"scenario unknown", "POST", "/runs", "{\"scenario\": \"hopper\"}", 422, ptr("/scenario"), none},
      {"preset unknown", "POST", "/runs", drum_with({{"preset", "fast"}}), 422, ptr("/preset"), none},
      {"preset wrong type", "POST", "/runs", drum_with({{"preset", 7}}), 400, ptr("/preset"), none},
      {"unknown top-level field", "POST", "/runs", drum_with({{"bogus", 1}}), 400, ptr("/bogus"), none},
      {"unknown nested field", "POST", "/runs", drum_with({{"grains", {{"colour", "red"}}}}), 400, ptr("/grains/colour"), none},
      {"heap section on a drum", "POST", "/runs", drum_with({{"heap", {{"platform_length", 10}}}}), 400, ptr("/heap"), none},
      {"drum section on a heap", "POST", "/runs", "{\"scenario\":\"heap\",\"drum\":{\"diameter\":10}}", 400, ptr("/drum"), none},
      {"group not an object", "POST", "/runs", drum_with({{"grains", 5}}), 400, ptr("/grains"), none},
      {"count wrong type", "POST", "/runs", drum_with({{"grains", {{"count", "many"}}}}), 400, ptr("/grains/count"), none},
      {"count fractional", "POST", "/runs", drum_with({{"grains", {{"count", 2.5}}}}), 400, ptr("/grains/count"), none},
      {"count zero", "POST", "/runs", drum_with({{"grains", {{"count", 0}}}}), 422, ptr("/grains/count"), none},
      {"count negative", "POST", "/runs", drum_with({{"grains", {{"count", -5}}}}), 422, ptr("/grains/count"), none},
      {"count beyond daemon limit", "POST", "/runs", drum_with({{"grains", {{"count", 6000}}}}), 422, ptr("/grains/count"), none},
      {"model unknown", "POST", "/runs", drum_with({{"grains", {{"model", "cube"}}}}), 422, ptr("/grains/model"), none},
      {"model wrong type", "POST", "/runs", drum_with({{"grains", {{"model", true}}}}), 400, ptr("/grains/model"), none},
      {"size mean negative", "POST", "/runs", drum_with({{"grains", {{"size_mean", -1}}}}), 422, ptr("/grains/size_mean"), none},
      {"size distribution reaching zero", "POST", "/runs", drum_with({{"grains", {{"size_min", 0}}}}), 422, ptr("/grains/size_min"), none},
      {"size_min above mean", "POST", "/runs", drum_with({{"grains", {{"size_min", 4}}}}), 422, ptr("/grains/size_min"), none},
      {"size_max below mean", "POST", "/runs", drum_with({{"grains", {{"size_max", 2}}}}), 422, ptr("/grains/size_max"), none},
      {"boolean as string", "POST", "/runs", drum_with({{"grains", {{"fixed_mass", "yes"}}}}), 400, ptr("/grains/fixed_mass"), none},
      {"mu negative", "POST", "/runs", drum_with({{"material", {{"mu", -0.1}}}}), 422, ptr("/material/mu"), none},
      {"stiffness as string", "POST", "/runs", drum_with({{"material", {{"Y", "stiff"}}}}), 400, ptr("/material/Y"), none},
      {"stiffness out of bounds", "POST", "/runs", drum_with({{"material", {{"Y", 1e13}}}}), 422, ptr("/material/Y"), none},
      {"null value", "POST", "/runs", "{\"scenario\":\"drum\",\"material\":{\"mu\":null}}", 400, ptr("/material/mu"), none},
      {"array value", "POST", "/runs", drum_with({{"material", {{"mu", {1, 2}}}}}), 400, ptr("/material/mu"), none},
      {"drum too small", "POST", "/runs", drum_with({{"drum", {{"diameter", 0.5}}}}), 422, ptr("/drum/diameter"), none},
      {"omega negative", "POST", "/runs", drum_with({{"drum", {{"omega", -1}}}}), 422, ptr("/drum/omega"), none},
      {"diameter wrong type", "POST", "/runs", drum_with({{"drum", {{"diameter", "big"}}}}), 400, ptr("/drum/diameter"), none},
      {"duration negative", "POST", "/runs", drum_with({{"duration", {{"sim_time", -1}}}}), 422, ptr("/duration/sim_time"), none},
      {"drum at rest without duration", "POST", "/runs",
       drum_with({{"duration", {{"sim_time", 0}, {"revolutions", 0}}}, {"drum", {{"omega", 0}}}}), 422, ptr("/duration/sim_time"), none},
      {"steady-state protocol capped below its measurement", "POST", "/runs",
       drum_with({{"duration", {{"sim_time", 0}, {"max_revolutions", 0.5}}}}), 422, ptr("/duration/max_revolutions"), none},
      {"heap predicted to crush its base", "POST", "/runs?dry_run=true",
       R"({"scenario": "heap", "preset": "quick", "grains": {"count": 1000}, "heap": {"platform_length": 0}})", 422,
       ptr("/material/Y"), none},
      {"too many steps", "POST", "/runs", drum_with({{"duration", {{"sim_time", 1e6}}}}), 422, ptr("/duration/sim_time"), none},
      {"scheme unknown", "POST", "/runs", drum_with({{"integrator", {{"scheme", "rk4"}}}}), 422, ptr("/integrator/scheme"), none},
      {"dt above stability limit", "POST", "/runs", drum_with({{"integrator", {{"dt", 0.5}}}}), 422, ptr("/integrator/dt"), none},
      {"sampling interval zero", "POST", "/runs", drum_with({{"sampling", {{"interval", 0}}}}), 422, ptr("/sampling/interval"), none},
      {"seed negative", "POST", "/runs", drum_with({{"seed", -1}}), 422, ptr("/seed"), none},
      {"seed string", "POST", "/runs", drum_with({{"seed", "x"}}), 400, ptr("/seed"), none},
      {"seed fractional", "POST", "/runs", drum_with({{"seed", 1.5}}), 400, ptr("/seed"), none},
      {"threads beyond grant", "POST", "/runs", drum_with({{"threads", 8}}), 422, ptr("/threads"), none},
      {"grains do not fit the drum", "POST", "/runs",
       drum_with({{"grains", {{"count", 3000}}}, {"drum", {{"diameter", 50}}}}), 422, ptr("/grains/count"), none},
      {"drum walls beyond --max-wall-spheres", "POST", "/runs",
       drum_with({{"grains", {{"model", "sphere"}, {"count", 10}, {"size_mean", 0.01}, {"size_min", 0.01}, {"size_max", 0.01}, {"size_sd", 0}}},
                  {"drum", {{"diameter", 1000}}}}),
       422, ptr("/drum/diameter"), none},
      {"heap floor beyond --max-wall-spheres", "POST", "/runs",
       "{\"scenario\":\"heap\",\"preset\":\"quick\",\"grains\":{\"model\":\"sphere\",\"count\":10},\"heap\":{\"platform_length\":1e6}}",
       422, ptr("/heap/platform_length"), none},
      {"duplicate top-level key", "POST", "/runs", "{\"scenario\":\"drum\",\"seed\":1,\"seed\":2}", 400, ptr("/seed"), none},
      {"duplicate nested key", "POST", "/runs", "{\"scenario\":\"drum\",\"grains\":{\"count\":5,\"count\":6}}", 400,
       ptr("/grains/count"), none},
      {"explicit dt that makes too many steps", "POST", "/runs", drum_with({{"integrator", {{"dt", 1e-300}}}}), 422,
       ptr("/integrator/dt"), none},
      {"wrong content type", "POST", "/runs", drum_with(json::object()), 415, none, P("Content-Type"), {}, "text/plain"},
      {"dry_run not boolean", "POST", "/runs?dry_run=maybe", drum_with(json::object()), 400, none, P("dry_run")},
      {"unknown query on submit", "POST", "/runs?foo=1", drum_with(json::object()), 400, none, P("foo")},
      {"bad idempotency key", "POST", "/runs", drum_with(json::object()), 400, none, P("Idempotency-Key"),
       {{"Idempotency-Key", std::string(300, 'k')}}},
      {"list: unknown status", "GET", "/runs?status=done", "", 400, none, P("status")},
      {"list: page_size zero", "GET", "/runs?page_size=0", "", 400, none, P("page_size")},
      {"list: page_size text", "GET", "/runs?page_size=abc", "", 400, none, P("page_size")},
      {"list: range not a number", "GET", "/runs?min.drum.omega=abc", "", 400, none, P("min.drum.omega")},
      {"list: range on unknown field", "GET", "/runs?min.nonsense=1", "", 400, none, P("min.nonsense")},
      {"list: forged page token", "GET", "/runs?page_token=garbage", "", 400, none, P("page_token")},
      {"list: unknown scenario", "GET", "/runs?scenario=hopper", "", 400, none, P("scenario")},
      {"list: unknown parameter", "GET", "/runs?colour=red", "", 400, none, P("colour")},
      {"status: unknown run", "GET", "/runs/r0000000000000000", "", 404, none, P("id")},
      {"status: bad id characters", "GET", "/runs/..%2Fetc", "", 404, none, none},
      {"events: negative after", "GET", "/runs/{run}/events?after=-1", "", 400, none, P("after")},
      {"events: bad Last-Event-ID", "GET", "/runs/{run}/events", "", 400, none, P("Last-Event-ID"),
       {{"Last-Event-ID", "abc"}}},
      {"events: unknown type", "GET", "/runs/{run}/events?types=bogus", "", 400, none, P("types")},
      {"events: limit too large", "GET", "/runs/{run}/events?limit=5000", "", 400, none, P("limit")},
      {"observable unknown", "GET", "/runs/{run}/observables/nope", "", 404, none, P("name")},
      {"observable max_points zero", "GET", "/runs/{run}/observables/theta?max_points=0", "", 400, none, P("max_points")},
      {"observable from after to", "GET", "/runs/{run}/observables/theta?from=5&to=1", "", 400, none, P("from")},
      {"observable from not a number", "GET", "/runs/{run}/observables/theta?from=soon", "", 400, none, P("from")},
      {"observable format unknown", "GET", "/runs/{run}/observables/theta?format=xml", "", 400, none, P("format")},
      {"plot of unknown observable", "GET", "/runs/{run}/plots/nope.svg", "", 404, none, P("name")},
      {"snapshot t not a number", "GET", "/runs/{run}/snapshot.svg?t=abc", "", 400, none, P("t")},
      {"snapshot of unknown run", "GET", "/runs/r0000000000000000/snapshot.xyz", "", 404, none, P("id")},
      {"cancel unknown run", "POST", "/runs/r0000000000000000/cancel", "", 404, none, P("id")},
      {"cancel finished run", "POST", "/runs/{run}/cancel", "", 409, none, none},
      {"scenario unknown (GET)", "GET", "/scenarios/hopper", "", 404, none, P("name")},
      {"unknown route", "GET", "/nothing/here", "", 404, none, none},
      {"method not allowed", "DELETE", "/runs", "", 405, none, none},
      {"method not allowed on run", "PUT", "/runs/{run}", "{}", 405, none, none},
  };
  return t;
}

class BadRequests : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new TempDir();
    daemon_ = new TestDaemon(test_options(dir_->file("bad.db")));
    auto c = daemon_->client();
    run_ = submit(c, tiny_drum(0.05, 1));
    wait_terminal(c, run_);
  }
  static void TearDownTestSuite() {
    delete daemon_;
    delete dir_;
  }
  static TempDir* dir_;
  static TestDaemon* daemon_;
  static std::string run_;
};
TempDir* BadRequests::dir_ = nullptr;
TestDaemon* BadRequests::daemon_ = nullptr;
std::string BadRequests::run_;

TEST_F(BadRequests, TableHasAtLeastForty) { EXPECT_GE(table().size(), 40u); }

TEST_F(BadRequests, EachAnswersProblemJsonNamingTheField) {
  auto c = daemon_->client();
  const auto runs_before = body_json(c.Get("/runs?page_size=500"))["runs"].size();
  for (const auto& t : table()) {
    SCOPED_TRACE(t.name);
    std::string path = t.path;
    if (const auto at = path.find("{run}"); at != std::string::npos) path.replace(at, 5, run_);
    auto send = [&] {
      if (t.method == "POST") return c.Post(path.c_str(), t.headers, t.body, t.content_type.c_str());
      if (t.method == "PUT") return c.Put(path.c_str(), t.headers, t.body, t.content_type.c_str());
      if (t.method == "DELETE") return c.Delete(path.c_str(), t.headers);
      return c.Get(path.c_str(), t.headers);
    };
    const auto r = send();
    ASSERT_TRUE(r) << "no answer";
    EXPECT_EQ(r->status, t.status) << r->body;
    EXPECT_EQ(r->get_header_value("Content-Type"), "application/problem+json");
    const auto j = body_json(r);
    ASSERT_TRUE(j.is_object()) << r->body;
    EXPECT_EQ(j["status"], t.status);
    EXPECT_FALSE(j.value("title", "").empty());
    EXPECT_FALSE(j.value("detail", "").empty());
    EXPECT_EQ(j.value("type", ""), "about:blank");
    if (t.pointer) {
      EXPECT_EQ(j.value("pointer", "<none>"), *t.pointer) << r->body;
      ASSERT_TRUE(j.contains("errors"));
      EXPECT_EQ(j["errors"][0].value("pointer", "<none>"), *t.pointer);
    }
    if (t.parameter) {
      EXPECT_EQ(j.value("parameter", "<none>"), *t.parameter) << r->body;
    }
    // No library or exception wording reaches the user.
    for (const char* leak : {"json.exception", "std::", "what()", "basic_string", "parse_error", "SQLITE"})
      EXPECT_EQ(r->body.find(leak), std::string::npos) << leak << " in " << r->body;
    EXPECT_FALSE(r->has_header("EXCEPTION_WHAT"));
    if (t.status == 405) {
      EXPECT_FALSE(r->get_header_value("Allow").empty());
    }
  }
  // None of the bad submits created a run.
  EXPECT_EQ(body_json(c.Get("/runs?page_size=500"))["runs"].size(), runs_before);
}

TEST_F(BadRequests, SeveralMistakesAreAllListed) {
  auto c = daemon_->client();
  auto r = c.Post("/runs", drum_with({{"grains", {{"colour", 1}, {"shade", 2}}}}), "application/json");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 400);
  EXPECT_EQ(body_json(r)["errors"].size(), 2u) << r->body;
}

}  // namespace
}  // namespace granular::testing
