// Request parsing and validation without a server: precedence (defaults, preset, user),
// strictness, canonical hashing, problem documents, the router.
#include <gtest/gtest.h>

#include "granular/api/api.hpp"
#include "granular/api/request.hpp"
#include "granular/api/router.hpp"
#include "drum/drum.hpp"
#include "heap/heap.hpp"

namespace granular::api {
namespace {

using nlohmann::json;

const RunLimits kLimits{};

ParsedRequest ok(const json& body) {
  auto r = parse_run_request(body.dump(), kLimits);
  if (auto* p = std::get_if<Problem>(&r)) {
    ADD_FAILURE() << p->to_json().dump();
    return {};
  }
  return std::get<ParsedRequest>(r);
}

Problem bad(std::string_view body) {
  auto r = parse_run_request(body, kLimits);
  if (auto* p = std::get_if<Problem>(&r)) return *p;
  ADD_FAILURE() << "accepted: " << body;
  return {};
}

TEST(Sha256, KnownVectors) {
  EXPECT_EQ(sha256_hex(""), "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855");
  EXPECT_EQ(sha256_hex("abc"), "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
  EXPECT_EQ(sha256_hex("abcdbcdecdefdefgefghfghighijhijkijkljklmklmnlmnomnopnopq"),
            "248d6a61d20638b8e5c026930c3e6039a33ce45964ff2167f6ecedd419db06c1");
  EXPECT_EQ(sha256_hex(std::string(1000000, 'a')), "cdc76e5c9914fb9281a1c7e284d73e67f1809a48a497200e046d39ccc7112cd0");
}

TEST(Request, DefaultsThenPresetThenUser) {
  const auto defaults = ok({{"scenario", "drum"}});
  const auto quick = ok({{"scenario", "drum"}, {"preset", "quick"}});
  const auto user = ok({{"scenario", "drum"}, {"preset", "quick"}, {"drum", {{"diameter", 77}}}});
  const auto expected_quick = *scenes::preset("drum", "quick");
  EXPECT_EQ(scenes::drum_spec(quick.params).diameter, scenes::drum_spec(expected_quick).diameter);
  EXPECT_EQ(scenes::drum_spec(defaults.params).diameter, scenes::drum_spec(*scenes::preset("drum", "paper")).diameter);
  EXPECT_EQ(scenes::drum_spec(user.params).diameter, 77.0);
  EXPECT_EQ(user.params.grains.count, expected_quick.grains.count);  // untouched field from the preset
  EXPECT_EQ(user.resolved["drum"]["diameter"], 77.0);
  EXPECT_EQ(user.resolved["preset"], "quick");
}

TEST(Request, SphereModelGetsThePapersSpheresInEveryPreset) {
  // Issue 15.7: {"grains": {"model": "sphere"}} is the paper's sphere (Haff-Werner friction,
  // R ~ N(1, 1) on [0.5, 2]) whatever the preset; fields given still win.
  for (const char* preset : {"paper", "quick"}) {
    const auto r = ok({{"scenario", "drum"}, {"preset", preset}, {"grains", {{"model", "sphere"}}}});
    EXPECT_EQ(r.params.grains.friction, engine::FrictionModel::haff_werner) << preset;
    EXPECT_EQ(r.params.grains.size_mean, 1.0);
    EXPECT_EQ(r.params.grains.size_sd, 1.0);
    EXPECT_EQ(r.params.grains.size_min, 0.5);
    EXPECT_EQ(r.params.grains.size_max, 2.0);
  }
  const auto given = ok({{"scenario", "heap"},
                         {"grains", {{"model", "sphere"}, {"friction", "none"}, {"size_mean", 1.5}, {"size_min", 1.0}}}});
  EXPECT_EQ(given.params.grains.friction, engine::FrictionModel::none);
  EXPECT_EQ(given.params.grains.size_mean, 1.5);
  EXPECT_EQ(given.params.grains.size_min, 1.0);
  EXPECT_EQ(given.params.grains.size_max, 2.0);
  const auto composite = ok({{"scenario", "drum"}, {"grains", {{"model", "composite"}}}});
  EXPECT_EQ(composite.params.grains.size_mean, 3.0);
  EXPECT_EQ(composite.params.grains.friction, engine::FrictionModel::none);
}

TEST(Request, ResolvedJsonRoundTrips) {
  const auto r = ok({{"scenario", "heap"}, {"seed", 9}, {"grains", {{"model", "sphere"}, {"count", 12}}},
                     {"heap", {{"platform_length", 60}}}});
  const auto back = params_from_json(r.resolved);
  EXPECT_EQ(params_to_json(back), r.resolved);
  EXPECT_EQ(back.seed, 9u);
  EXPECT_EQ(back.grains.model, scenes::GrainModel::sphere);
  EXPECT_EQ(scenes::heap_spec(back).platform_length, 60.0);
}

TEST(Request, HashIgnoresFormattingPresetNameAndThreadsButNotPhysics) {
  const auto a = ok({{"scenario", "drum"}, {"seed", 1}, {"drum", {{"omega", 0.01}}}});
  const auto b = parse_run_request(R"({ "drum": {"omega": 0.01}, "seed": 1, "scenario": "drum" })", kLimits);
  ASSERT_TRUE(std::holds_alternative<ParsedRequest>(b));
  EXPECT_EQ(a.param_hash, std::get<ParsedRequest>(b).param_hash);
  const auto c = ok({{"scenario", "drum"}, {"seed", 2}, {"drum", {{"omega", 0.01}}}});
  const auto d = ok({{"scenario", "drum"}, {"seed", 1}, {"drum", {{"omega", 0.02}}}});
  EXPECT_NE(a.param_hash, c.param_hash);
  EXPECT_NE(a.param_hash, d.param_hash);
  // Spelling out the preset's own values gives the same identity as naming the preset.
  auto spelled = params_to_json(*scenes::preset("drum", "quick"));
  spelled.erase("preset");
  const auto named = ok({{"scenario", "drum"}, {"preset", "quick"}});
  EXPECT_EQ(ok(spelled).param_hash, named.param_hash);
}

TEST(Request, StructuralErrorsAre400AndValueErrors422) {
  EXPECT_EQ(bad("{").status, 400);
  EXPECT_EQ(bad(R"({"scenario":"drum","x":1})").status, 400);
  EXPECT_EQ(bad(R"({"scenario":"drum","grains":{"count":"3"}})").status, 400);
  EXPECT_EQ(bad(R"({"scenario":"drum","grains":{"count":0}})").status, 422);
  const auto p = bad(R"({"scenario":"drum","material":{"mu":-1}})");
  EXPECT_EQ(p.status, 422);
  ASSERT_EQ(p.errors.size(), 1u);
  EXPECT_EQ(p.errors[0].pointer, "/material/mu");
  EXPECT_NE(p.detail.find("/material/mu"), std::string::npos);
}

TEST(Request, PointerEscapesOddKeys) {
  const auto p = bad(R"({"scenario":"drum","a/b~c":1})");
  ASSERT_EQ(p.errors.size(), 1u);
  EXPECT_EQ(p.errors[0].pointer, "/a~1b~0c");
}

TEST(Request, LimitsApply) {
  RunLimits tight;
  tight.max_grains = 10;
  auto r = parse_run_request(R"({"scenario":"drum","grains":{"count":11}})", tight);
  ASSERT_TRUE(std::holds_alternative<Problem>(r));
  EXPECT_EQ(std::get<Problem>(r).errors[0].pointer, "/grains/count");
}

TEST(Request, NegativeZeroIsZero) {
  // Issue 18.9: dt -0.0 and 0 hashed differently although they are the same run.
  const auto a = parse_run_request(R"({"scenario":"drum","integrator":{"dt":0}})", kLimits);
  const auto b = parse_run_request(R"({"scenario":"drum","integrator":{"dt":-0.0}})", kLimits);
  ASSERT_TRUE(std::holds_alternative<ParsedRequest>(a));
  ASSERT_TRUE(std::holds_alternative<ParsedRequest>(b));
  EXPECT_EQ(std::get<ParsedRequest>(a).param_hash, std::get<ParsedRequest>(b).param_hash);
  EXPECT_EQ(std::get<ParsedRequest>(a).resolved.dump(), std::get<ParsedRequest>(b).resolved.dump());
}

TEST(Request, DuplicateKeysAreRefusedWithTheirPointer) {
  auto p = bad(R"({"scenario":"drum","seed":1,"seed":2})");
  EXPECT_EQ(p.status, 400);
  ASSERT_FALSE(p.errors.empty());
  EXPECT_EQ(p.errors[0].pointer, "/seed");
  p = bad(R"({"scenario":"drum","drum":{"omega":0.1},"grains":{"count":5,"count":6}})");
  ASSERT_FALSE(p.errors.empty());
  EXPECT_EQ(p.errors[0].pointer, "/grains/count");
  // The same key in two objects is no duplicate.
  ok(json::parse(R"({"scenario":"drum","grains":{"count":5},"drum":{"diameter":80}})"));
}

TEST(Request, DeepNestingIsRefusedAsItIsRead) {
  // A megabyte of '[' under --max-body: the duplicate-key check kept a JSON pointer per open
  // level, quadratic in the depth (1e5 levels: 11 s and 2.2 GB under ASan). 65 levels are
  // refused; 64 parse (and fail later, on the field, as any wrong value does).
  auto p = bad(std::string(1000000, '['));
  EXPECT_EQ(p.status, 400);
  ASSERT_FALSE(p.errors.empty());
  EXPECT_NE(p.errors[0].detail.find("deeper than 64 levels"), std::string::npos) << p.errors[0].detail;
  const auto nested = [](int levels) {
    return R"({"scenario":"drum","seed":)" + std::string(static_cast<std::size_t>(levels - 1), '[') +
           std::string(static_cast<std::size_t>(levels - 1), ']') + "}";
  };
  EXPECT_NE(bad(nested(65)).errors[0].detail.find("deeper than 64"), std::string::npos);
  EXPECT_EQ(bad(nested(64)).errors[0].detail.find("deeper than"), std::string::npos);
}

TEST(Request, UnknownFieldListsEachKnownNameOnce) {
  const auto p = bad(R"({"scenario":"drum","bogus":1})");
  ASSERT_FALSE(p.errors.empty());
  const auto& d = p.errors[0].detail;
  const auto first = d.find("preset");
  ASSERT_NE(first, std::string::npos) << d;
  EXPECT_EQ(d.find("preset", first + 1), std::string::npos) << d;
}

TEST(Request, OfflineThreadsAreBoundByTheCoresNotADaemonFlag) {
  RunLimits offline;
  offline.max_threads = 2;
  offline.default_threads = 1;
  offline.threads_source = "the cores of this machine";
  auto r = parse_run_request(R"({"scenario":"drum","threads":2})", offline);
  ASSERT_TRUE(std::holds_alternative<ParsedRequest>(r));
  EXPECT_EQ(std::get<ParsedRequest>(r).params.threads, 2);
  r = parse_run_request(R"({"scenario":"drum"})", offline);
  EXPECT_EQ(std::get<ParsedRequest>(r).params.threads, 1);
  r = parse_run_request(R"({"scenario":"drum","threads":3})", offline);
  ASSERT_TRUE(std::holds_alternative<Problem>(r));
  EXPECT_EQ(std::get<Problem>(r).errors[0].detail.find("--threads-per-run"), std::string::npos);
}

TEST(Request, IntegralFloatAcceptedForIntegers) {
  const auto r = ok({{"scenario", "drum"}, {"grains", {{"count", 30.0}}}});
  EXPECT_EQ(r.params.grains.count, 30);
}

TEST(Problem, RendersRfc9457) {
  const auto p = field_problem(422, "Invalid parameters", {{"/drum/omega", "", "out of bounds"}});
  const auto j = p.to_json();
  EXPECT_EQ(j["status"], 422);
  EXPECT_EQ(j["type"], "about:blank");
  EXPECT_EQ(j["pointer"], "/drum/omega");
  EXPECT_EQ(j["errors"][0]["detail"], "out of bounds");
}

TEST(Router, MatchesTemplatesAndReportsAllowedMethods) {
  Router r;
  int hit = 0;
  r.add("GET", "/runs/{id}", [&](const auto&, auto&, const PathParams&) { hit = 1; });
  r.add("GET", "/runs/{id}/plots/{name}.svg", [&](const auto&, auto&, const PathParams&) { hit = 2; });
  auto m = r.match("GET", "/runs/r1/plots/theta.svg");
  ASSERT_NE(m.route, nullptr);
  EXPECT_EQ(m.route->pattern, "/runs/{id}/plots/{name}.svg");
  EXPECT_EQ(m.params, (PathParams{"r1", "theta"}));
  auto head = r.match("HEAD", "/runs/r1");
  EXPECT_NE(head.route, nullptr);
  auto post = r.match("POST", "/runs/r1");
  EXPECT_EQ(post.route, nullptr);
  EXPECT_EQ(post.allowed, (std::vector<std::string>{"GET"}));
  EXPECT_TRUE(r.match("GET", "/runs/r1/plots/theta.png").allowed.empty());
}

TEST(OpenApi, IsVersion31WithProblemSchema) {
  const auto doc = openapi_document();
  EXPECT_EQ(doc["openapi"], "3.1.0");
  EXPECT_TRUE(doc["components"]["schemas"].contains("Problem"));
  EXPECT_TRUE(doc["paths"].contains("/runs/{id}/events"));
}

}  // namespace
}  // namespace granular::api
