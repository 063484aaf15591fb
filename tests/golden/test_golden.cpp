// Golden series: bit-exact samples, events and summaries of small fixed-dt drum and heap runs,
// recorded with the build before the redesign, so that a refactor that moves any bit shows here.
// A change that moves results on purpose regenerates them (GRANULAR_GOLDEN_WRITE=1) in its own commit.
#include <gtest/gtest.h>

#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <iterator>
#include <sstream>
#include <string>
#include <vector>

#include "drum/drum.hpp"
#include "granular/scenes/scenario.hpp"
#include "heap/heap.hpp"

using namespace granular;
using namespace granular::scenes;

namespace {

struct Case {
  const char* name;
  const char* scenario;
  GrainModel model;
  engine::FrictionModel friction;
  engine::Scheme scheme;
  engine::Corrector corrector;
  int threads;
};

// Both grain models, every friction law, drum and heap, every scheme and corrector, 1 and 2 threads.
const Case kCases[] = {
    {"drum_composite_gear6_t1", "drum", GrainModel::composite, engine::FrictionModel::none,
     engine::Scheme::gear6, engine::Corrector::velocity_dependent, 1},
    {"drum_composite_gear6_t2", "drum", GrainModel::composite, engine::FrictionModel::none,
     engine::Scheme::gear6, engine::Corrector::velocity_dependent, 2},
    {"drum_sphere_hw_verlet_t1", "drum", GrainModel::sphere, engine::FrictionModel::haff_werner,
     engine::Scheme::velocity_verlet, engine::Corrector::velocity_dependent, 1},
    {"drum_sphere_cs_gear3_t2", "drum", GrainModel::sphere, engine::FrictionModel::cundall_strack,
     engine::Scheme::gear3, engine::Corrector::velocity_dependent, 2},
    {"drum_sphere_none_gear6pos_t1", "drum", GrainModel::sphere, engine::FrictionModel::none,
     engine::Scheme::gear6, engine::Corrector::position_only, 1},
    {"heap_composite_gear4_t1", "heap", GrainModel::composite, engine::FrictionModel::none,
     engine::Scheme::gear4, engine::Corrector::velocity_dependent, 1},
    {"heap_composite_gear5pos_t2", "heap", GrainModel::composite, engine::FrictionModel::none,
     engine::Scheme::gear5, engine::Corrector::position_only, 2},
    {"heap_sphere_hw_gear5_t1", "heap", GrainModel::sphere, engine::FrictionModel::haff_werner,
     engine::Scheme::gear5, engine::Corrector::velocity_dependent, 1},
    {"heap_sphere_cs_verlet_t2", "heap", GrainModel::sphere, engine::FrictionModel::cundall_strack,
     engine::Scheme::velocity_verlet, engine::Corrector::velocity_dependent, 2},
};

ScenarioParams params_of(const Case& c) {
  ScenarioParams p = *preset(c.scenario, "quick");
  use_model(p, c.model);
  p.seed = 7;
  p.threads = c.threads;
  p.grains.friction = c.friction;
  p.integrator.scheme = c.scheme;
  p.integrator.corrector = c.corrector;
  // Fixed dt, well below every scheme's limit on the quick material, so the series do not
  // depend on how the limits are computed.
  p.integrator.dt = 2e-5;
  p.sampling.interval = 0.02;
  const bool composite = c.model == GrainModel::composite;
  p.grains.size_mean = composite ? 2.0 : 0.8;
  p.grains.size_sd = composite ? 0.4 : 0.15;
  p.grains.size_min = composite ? 1.5 : 0.6;
  p.grains.size_max = composite ? 2.5 : 1.0;
  if (std::string(c.scenario) == "drum") {
    p.grains.count = composite ? 14 : 24;
    drum_spec(p).diameter = composite ? 30.0 : 16.0;
    drum_spec(p).omega = 0.3;
    // Strong gravity pours the rows (one per fall time of a row) quickly, so the drum
    // reaches its rotating phase within a short run.
    p.material.g = 200.0;
    drum_spec(p).settle_max_time = 0.6;
    p.duration.sim_time = 0.3;
    p.duration.revolutions = 0.0;
  } else {
    p.grains.count = composite ? 5 : 7;
    heap_spec(p).platform_length = composite ? 14.0 : 6.0;
    heap_spec(p).drop_height = 0.3;
    heap_spec(p).v_max = 1.0;
    heap_spec(p).max_wait = 0.3;
  }
  return p;
}

// Hex floats: exact and readable in a diff.
std::string hex(double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%a", v);
  return buf;
}

// Summary keys that measure the machine, not the physics.
bool is_timing(const std::string& key) { return key == "wall_seconds" || key == "sphere_steps_per_second"; }

void record(ScenarioRun& run, std::ostringstream& out, std::uint64_t max_steps) {
  std::uint64_t done = 0;
  while (!run.finished() && done < max_steps) {
    const auto status = run.advance(500);
    if (!status.ok) {
      out << "failed " << status.reason << "\n";
      break;
    }
    done += 500;
    for (const auto& s : run.drain_samples()) out << "sample " << s.name << ' ' << hex(s.t) << ' ' << hex(s.value) << '\n';
    for (const auto& e : run.drain_events()) {
      out << "event " << e.type << ' ' << hex(e.t);
      for (const auto& [k, v] : e.fields) out << ' ' << k << '=' << hex(v);
      out << '\n';
    }
  }
}

std::string summary_text(const ScenarioRun& run) {
  std::ostringstream out;
  for (const auto& [k, v] : run.summary())
    if (!is_timing(k)) out << "summary " << k << ' ' << hex(v) << '\n';
  return out.str();
}

ScenarioRun build(const ScenarioParams& p) {
  auto built = ScenarioRun::build(p);
  if (auto* e = std::get_if<BuildError>(&built)) throw std::runtime_error(e->pointer + ": " + e->message);
  return std::move(std::get<ScenarioRun>(built));
}

std::string fixture_path(const std::string& name) { return std::string(GOLDEN_DIR) + "/" + name; }

bool writing() {
  const char* w = std::getenv("GRANULAR_GOLDEN_WRITE");
  return w != nullptr && std::string(w) == "1";
}

std::string read_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return {};
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

void write_file(const std::string& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary);
  out << text;
}

// Compares line by line so that a failure names the first line that moved.
void expect_same(const std::string& expected, const std::string& actual, const std::string& what) {
  std::istringstream a(expected), b(actual);
  std::string la, lb;
  int line = 0;
  while (true) {
    ++line;
    const bool ga = static_cast<bool>(std::getline(a, la)), gb = static_cast<bool>(std::getline(b, lb));
    if (!ga && !gb) return;
    ASSERT_EQ(la, lb) << what << ": first difference at line " << line;
  }
}

constexpr std::uint64_t kMaxSteps = 200000;  // caps each run at 4 T of simulated time

class Golden : public ::testing::TestWithParam<Case> {};

TEST_P(Golden, SeriesAreBitForBitTheRecordedOnes) {
  const Case& c = GetParam();
  auto run = build(params_of(c));
  std::ostringstream out;
  record(run, out, kMaxSteps);
  const std::string text = out.str() + summary_text(run);
  const std::string path = fixture_path(std::string(c.name) + ".txt");
  if (writing()) {
    write_file(path, text);
    GTEST_SKIP() << "wrote " << path;
  }
  const std::string expected = read_file(path);
  ASSERT_FALSE(expected.empty()) << "missing fixture " << path << " (GRANULAR_GOLDEN_WRITE=1 writes it)";
  // The runs must have got through every phase.
  EXPECT_TRUE(run.finished()) << c.name;
  expect_same(expected, text, c.name);
}

INSTANTIATE_TEST_SUITE_P(Runs, Golden, ::testing::ValuesIn(kCases),
                         [](const ::testing::TestParamInfo<Case>& case_info) { return std::string(case_info.param.name); });

// A scene checkpoint written by the build before the redesign still restores, and the run
// continues bit for bit as it did then.
TEST(GoldenCheckpoint, CheckpointOfTheRecordedBuildResumesBitForBit) {
  for (const Case* c : {&kCases[0], &kCases[8]}) {
    const auto p = params_of(*c);
    const std::string blob_path = fixture_path(std::string(c->name) + ".ckpt");
    const std::string series_path = fixture_path(std::string(c->name) + ".resumed.txt");
    // Writing keeps a blob that exists: it is the recorded build's, and what it tests is that
    // an old checkpoint still restores. Only the expected continuation is regenerated.
    if (writing() && read_file(blob_path).empty()) {
      auto run = build(p);
      std::ostringstream ignored;
      record(run, ignored, 3000);  // mid-run: past the first phase change in both scenes
      const auto blob = run.checkpoint();
      write_file(blob_path, std::string(blob.begin(), blob.end()));
    }
    const std::string blob = read_file(blob_path);
    ASSERT_FALSE(blob.empty()) << "missing fixture " << blob_path;
    const std::vector<std::uint8_t> bytes(blob.begin(), blob.end());
    auto run = ScenarioRun::restore(p, bytes);
    std::ostringstream out;
    record(run, out, kMaxSteps);
    if (writing()) {
      write_file(series_path, out.str() + summary_text(run));
      continue;
    }
    expect_same(read_file(series_path), out.str() + summary_text(run), c->name);
  }
  if (writing()) GTEST_SKIP() << "wrote checkpoint fixtures";
}

}  // namespace
