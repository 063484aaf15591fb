// A run request's /execution/slurm (its own Slurm job options): checked at submit, kept in
// the resolved parameters for the executor, outside the parameter hash, and refused by a
// daemon whose executor is local.
#include <gtest/gtest.h>

#include "granular/api/request.hpp"

namespace granular::api {
namespace {

using nlohmann::json;

RunLimits limits(bool slurm) {
  RunLimits l;
  l.slurm_executor = slurm;
  return l;
}

json drum() { return {{"scenario", "drum"}, {"preset", "quick"}, {"seed", 3}}; }

json with_slurm(const json& slurm) {
  json b = drum();
  b["execution"]["slurm"] = slurm;
  return b;
}

/// The one issue of a refused body: its status and pointer.
std::pair<int, std::string> refused(const json& body, bool slurm = true) {
  auto r = parse_run_request(body.dump(), limits(slurm));
  const auto* p = std::get_if<Problem>(&r);
  if (!p) return {0, "accepted"};
  if (p->errors.size() != 1) return {p->status, p->to_json().dump()};
  return {p->status, p->errors[0].pointer};
}

TEST(Execution, SlurmOptionsAreKeptAndLeaveTheHashAlone) {
  const json opts = {{"partition", "debug"}, {"account", "phys-42"}, {"qos", "normal.long"}, {"time_limit_minutes", 90}};
  auto r = parse_run_request(with_slurm(opts).dump(), limits(true));
  ASSERT_TRUE(std::holds_alternative<ParsedRequest>(r)) << std::get<Problem>(r).to_json().dump();
  const auto& p = std::get<ParsedRequest>(r);
  EXPECT_EQ(p.resolved.at("execution").at("slurm"), opts);
  auto plain = parse_run_request(drum().dump(), limits(true));
  ASSERT_TRUE(std::holds_alternative<ParsedRequest>(plain));
  EXPECT_FALSE(std::get<ParsedRequest>(plain).resolved.contains("execution"));
  // Where a run executes changes nothing it computes.
  EXPECT_EQ(p.param_hash, std::get<ParsedRequest>(plain).param_hash);
  // A whole number written as 90.0 is the integer 90.
  auto f = parse_run_request(with_slurm({{"time_limit_minutes", 90.0}}).dump(), limits(true));
  ASSERT_TRUE(std::holds_alternative<ParsedRequest>(f));
  EXPECT_EQ(std::get<ParsedRequest>(f).resolved.at("/execution/slurm/time_limit_minutes"_json_pointer), 90);
}

TEST(Execution, ALocalDaemonRefusesSlurmOptionsNamingThem) {
  const auto [status, pointer] = refused(with_slurm({{"partition", "debug"}}), false);
  EXPECT_EQ(status, 422);
  EXPECT_EQ(pointer, "/execution/slurm");
  auto r = parse_run_request(with_slurm({{"partition", "debug"}}).dump(), limits(false));
  EXPECT_NE(std::get<Problem>(r).errors[0].detail.find("executor is local"), std::string::npos);
}

TEST(Execution, BadValuesAreRefusedByPointer) {
  // Values of the right type that sbatch must not see: 422.
  EXPECT_EQ(refused(with_slurm({{"partition", "a b"}})), std::make_pair(422, std::string("/execution/slurm/partition")));
  EXPECT_EQ(refused(with_slurm({{"partition", "x --uid=0"}})).second, "/execution/slurm/partition");
  EXPECT_EQ(refused(with_slurm({{"account", ""}})), std::make_pair(422, std::string("/execution/slurm/account")));
  EXPECT_EQ(refused(with_slurm({{"qos", std::string(65, 'q')}})), std::make_pair(422, std::string("/execution/slurm/qos")));
  EXPECT_EQ(refused(with_slurm({{"qos", "a,b"}})).second, "/execution/slurm/qos");
  EXPECT_EQ(refused(with_slurm({{"time_limit_minutes", 0}})),
            std::make_pair(422, std::string("/execution/slurm/time_limit_minutes")));
  EXPECT_EQ(refused(with_slurm({{"time_limit_minutes", 527041}})).first, 422);
  // 64 characters is the longest name taken.
  auto ok64 = parse_run_request(with_slurm({{"qos", std::string(64, 'q')}}).dump(), limits(true));
  EXPECT_TRUE(std::holds_alternative<ParsedRequest>(ok64));
}

TEST(Execution, WrongShapesAndUnknownFieldsAre400) {
  EXPECT_EQ(refused(with_slurm({{"partition", 3}})), std::make_pair(400, std::string("/execution/slurm/partition")));
  EXPECT_EQ(refused(with_slurm({{"time_limit_minutes", 1.5}})),
            std::make_pair(400, std::string("/execution/slurm/time_limit_minutes")));
  EXPECT_EQ(refused(with_slurm({{"time_limit_minutes", "60"}})).first, 400);
  EXPECT_EQ(refused(with_slurm({{"nodes", 2}})), std::make_pair(400, std::string("/execution/slurm/nodes")));
  EXPECT_EQ(refused(with_slurm(json::array())), std::make_pair(400, std::string("/execution/slurm")));
  json b = drum();
  b["execution"] = {{"pbs", json::object()}};
  EXPECT_EQ(refused(b), std::make_pair(400, std::string("/execution/pbs")));
  b["execution"] = 1;
  EXPECT_EQ(refused(b), std::make_pair(400, std::string("/execution")));
}

}  // namespace
}  // namespace granular::api
