// Issue 14 item 3 with the real engine: a disk held between two fixed wall disks by two linear
// spring-dashpot contacts, every scheme at 0.95 of its enforced limit for 1e6 steps.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <ostream>
#include <numbers>
#include <string>
#include <vector>

#include "granular/engine/stability_region.hpp"

using namespace granular::engine;

namespace {

using Variant = SchemeVariant;
const auto kVariants = scheme_variants();

// The disk (R = 1, rho = 1, m = pi) sits between wall disks at x = -/+ (2 - xi0), both
// contacts compressed by xi0; displaced by u along x it feels -2 Y u - 2 gamma m v as long
// as |u| < xi0: the test equation with omega^2 = 2Y/m and damping rate 2 gamma. These are
// also the rates the engine's stability() reports for it (the lightest pair's
// m_eff = m/2 gives sqrt(Y/m_eff); the packing factor 2 on gamma), so 0.95 of the enforced
// limit for the system is 0.95 of the engine's limit.
constexpr double kY = 1e4, kXi0 = 0.01, kU0 = 0.5 * kXi0;

struct Case {
  Variant v;
  double zeta;
};

std::vector<Case> cases() {
  std::vector<Case> out;
#if defined(GRANULAR_STABILITY_ALL_CASES)
  for (const auto& v : kVariants)
    for (double zeta : {0.0, 0.1, 1.0, 10.0, 70.0}) out.push_back({v, zeta});
#else
  // Verlet near its undamped limit, the growth budget of a scheme with no strictly stable
  // region (gear5_vel, zeta = 0), the paper's overdamping on its scheme and on implicit_damping,
  // whose limit is the springs' alone (omega dt = 1.9 there, gamma dt = 266); the long suite
  // runs all 40.
  out = {{kVariants[0], 0.1}, {kVariants[4], 0.0}, {kVariants[6], 70.0}, {kVariants[7], 70.0}};
#endif
  return out;
}

class StabilityEngine : public ::testing::TestWithParam<Case> {};

TEST_P(StabilityEngine, TwoBodiesOnASpringDashpotAtNinetyFivePercentOfTheLimitKeepTheirEnergyOver1e6Steps) {
  constexpr std::uint64_t kSteps = 1000000;
  const auto [v, zeta] = GetParam();
  const double m = std::numbers::pi;
  const double omega = std::sqrt(2.0 * kY / m);
  const double rate = 2.0 * zeta * omega;  // the system's damping rate 2 gamma
  SimulationConfig c;
  c.effects.gravity = false;
  c.contact.Y = kY;
  c.contact.gamma = 0.5 * rate;
  c.integrator.scheme = v.scheme;
  c.integrator.corrector = v.corrector;
  c.integrator.dt = 0.95 * stable_dt(v.scheme, v.corrector, omega, rate);
  Simulation s(c);
  s.add_wall_sphere({-(2.0 - kXi0), 0.0}, 1.0);
  s.add_wall_sphere({2.0 - kXi0, 0.0}, 1.0);
  s.add_sphere_grain({kU0, 0.0}, {0.0, 0.0}, 1.0, 1.0);
  const StabilityInfo st = s.stability();
  ASSERT_NEAR(st.omega_max, omega, 1e-12 * omega);
  ASSERT_NEAR(st.gamma_max, rate, 1e-12 * rate);
  ASSERT_FALSE(s.prepare().has_value());
  // Energy of the oscillation: all but the contacts' energy at rest, 2 (Y xi0^2/2).
  const auto oscillation = [&] {
    const EnergyLedger e = s.energy();
    return e.kinetic + e.elastic_contact - kY * kXi0 * kXi0;
  };
  const double E0 = oscillation();
  ASSERT_NEAR(E0, kY * kU0 * kU0, 1e-9 * E0);
  double E_max = E0;
  for (std::uint64_t n = 0; n < kSteps; ++n) {
    const StepStatus st_n = s.advance(1);
    ASSERT_TRUE(st_n.ok) << st_n.reason;
    E_max = std::max(E_max, oscillation());
  }
  EXPECT_LE(E_max, 1.01 * E0) << "dt " << s.dt();
  RecordProperty("max_energy_over_initial", std::to_string(E_max / E0));
}

std::string zeta_text(double zeta) {
  char b[16];
  std::snprintf(b, sizeof b, "%g", zeta);
  std::string t = b;
  std::replace(t.begin(), t.end(), '.', '_');
  return t;
}
void PrintTo(const Case& c, std::ostream* os) { *os << c.v.name << " zeta " << c.zeta; }
std::string case_name(const ::testing::TestParamInfo<Case>& info) {
  return std::string(info.param.v.name) + "_zeta" + zeta_text(info.param.zeta);
}

INSTANTIATE_TEST_SUITE_P(Cases, StabilityEngine, ::testing::ValuesIn(cases()), case_name);

}  // namespace
