// Checkpoints written by an earlier engine (fixtures/, blob v3 of engine 1.3.0) still load
// and resume bit for bit: the stored state after K more steps is compared exactly.
#include <gtest/gtest.h>

#include <cinttypes>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <iterator>
#include <map>
#include <string>

#include "granular/engine/simulation.hpp"
#include "helpers.hpp"

using namespace granular::engine;
using granular::engine::testing::turning_ring_scene;

namespace {

const std::string kDir = GRANULAR_ENGINE_FIXTURES;
constexpr std::uint64_t kSaveStep = 5000;  // mid-run: springs loaded, a grain removed, one inserted
constexpr std::uint64_t kResumeSteps = 300;

// Composite and round grains, Cundall-Strack springs, rotation, a rotating drum wall,
// gravity; grain 3 removed at step 1000, a round grain inserted at step 2000, user data.
Simulation fixture_scene(Scheme scheme) {
  SimulationConfig c;
  c.integrator.scheme = scheme;
  c.effects.friction = FrictionModel::cundall_strack;
  Simulation s = turning_ring_scene(c);
  // Rows of round grains just touching (1.098 apart, radius 0.55) that land on the
  // composite grains, and a row on the turning wall: Cundall-Strack springs loaded at the save.
  for (int k = 0; k < 30; ++k)
    s.add_sphere_grain({-6.5 + 1.098 * (k % 12), 5.35 + 1.098 * (k / 12)}, {0.02 * ((k * 7) % 5 - 2), 0.01 * (k % 3)}, 0.55, 1.0);
  for (int k = 0; k < 9; ++k) {
    const double a = -2.2 + 0.0957 * k, d = 12.0 - 0.55 + 0.002;
    s.add_sphere_grain({d * std::cos(a), d * std::sin(a)}, {0.0, 0.0}, 0.55, 1.0);
  }
  EXPECT_FALSE(s.prepare().has_value());
  const std::uint8_t user[] = {1, 2, 3, 250};
  s.set_user_data(user);
  return s;
}

std::uint64_t fnv1a(std::uint64_t h, std::span<const double> v) {
  const auto* p = reinterpret_cast<const unsigned char*>(v.data());
  for (std::size_t i = 0; i < v.size_bytes(); ++i) h = (h ^ p[i]) * 0x100000001b3ull;
  return h;
}

// What is compared after resuming: a hash of the whole state, and readable values.
std::map<std::string, std::string> observed(const Simulation& s) {
  std::uint64_t h = 0xcbf29ce484222325ull;
  for (auto v : {s.x(), s.y(), s.vx(), s.vy(), s.omega(), s.angle(), s.wall_x(), s.wall_y()}) h = fnv1a(h, v);
  auto hex = [](double v) {
    char b[64];
    std::snprintf(b, sizeof b, "%a", v);
    return std::string(b);
  };
  const EnergyLedger e = s.energy();
  const std::size_t last = s.sphere_count() - 1;
  std::map<std::string, std::string> out{
      {"state_hash", std::to_string(h)},
      {"step", std::to_string(s.step_count())},
      {"spheres", std::to_string(s.sphere_count())},
      {"contacts", std::to_string(s.contact_count())},
      {"time", hex(s.time())},
      {"dt", hex(s.dt())},
      {"x0", hex(s.x()[0])},
      {"vy0", hex(s.vy()[0])},
      {"omega_last", hex(s.omega()[last])},
      {"x_last", hex(s.x()[last])},
      {"kinetic", hex(e.kinetic)},
      {"rotational", hex(e.rotational)},
      {"elastic_contact", hex(e.elastic_contact)},
      {"elastic_spring", hex(e.elastic_spring)},
      {"gravitational", hex(e.gravitational)},
      {"dissipated", hex(e.dissipated)},
      {"wall_work", hex(e.wall_work)},
      {"inserted", hex(e.inserted)},
      {"removed", hex(e.removed)},
      {"max_overlap_fraction", hex(s.max_overlap_fraction())},
  };
  return out;
}

std::vector<std::uint8_t> read_bytes(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>()};
}

std::map<std::string, std::string> read_expected(const std::string& path) {
  std::ifstream f(path);
  std::map<std::string, std::string> out;
  std::string k, v;
  while (f >> k >> v) out[k] = v;
  return out;
}

class CheckpointFixture : public ::testing::TestWithParam<Scheme> {};

TEST_P(CheckpointFixture, BlobOfTheEarlierEngineResumesBitForBit) {
  const std::string name = kDir + "/" + std::string(scheme_name(GetParam()));
  const std::vector<std::uint8_t> blob = read_bytes(name + ".blob");
  const auto expected = read_expected(name + ".expected");
  ASSERT_GT(blob.size(), 1000u) << name;
  ASSERT_EQ(expected.size(), 20u) << name;
  for (int threads : {1, 2}) {
    Simulation s = Simulation::load(blob);
    s.set_threads(threads);
    EXPECT_EQ(s.step_count(), kSaveStep);
    EXPECT_EQ(std::vector<std::uint8_t>(s.user_data().begin(), s.user_data().end()), (std::vector<std::uint8_t>{1, 2, 3, 250}));
    const StepStatus st = s.advance(kResumeSteps);
    ASSERT_TRUE(st.ok) << st.reason;
    EXPECT_EQ(observed(s), expected) << name << ", threads " << threads;
  }
}

INSTANTIATE_TEST_SUITE_P(Schemes, CheckpointFixture, ::testing::Values(Scheme::velocity_verlet, Scheme::gear6),
                         [](const ::testing::TestParamInfo<Scheme>& p) { return std::string(scheme_name(p.param)); });

// Writes the fixtures with the engine this is built from. Run only by hand, on purpose:
// engine_tests --gtest_also_run_disabled_tests --gtest_filter='CheckpointFixture*DISABLED_*'
// (the committed fixtures come from engine 1.3.0; regenerating them with a later engine
// would no longer test that old checkpoints load).
TEST(CheckpointFixtureWriter, DISABLED_WriteFixtures) {
  for (Scheme scheme : {Scheme::velocity_verlet, Scheme::gear6}) {
    Simulation s = fixture_scene(scheme);
    for (std::uint64_t k = 0; k < kSaveStep; ++k) {
      if (k == 1000) s.remove_grain(3);
      if (k == 2000) s.add_sphere_grain({0.3, 10.5}, {0.0, -1.0}, 0.5, 1.0);
      ASSERT_TRUE(s.advance(1).ok);
    }
    const std::string name = kDir + "/" + std::string(scheme_name(scheme));
    EXPECT_GT(s.contact_count(), 5u);  // springs loaded at the save
    const std::vector<std::uint8_t> blob = s.save();
    std::ofstream(name + ".blob", std::ios::binary).write(reinterpret_cast<const char*>(blob.data()),
                                                          static_cast<std::streamsize>(blob.size()));
    ASSERT_TRUE(s.advance(kResumeSteps).ok);
    std::ofstream out(name + ".expected");
    for (const auto& [k, v] : observed(s)) out << k << ' ' << v << '\n';
  }
}

}  // namespace
