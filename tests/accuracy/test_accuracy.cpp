// The accuracy study's estimates against the schemes' orders, and the tolerance-driven dt
// (engine/error_model.hpp) on a collision its constants were not fitted on.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "granular/bench/accuracy_study.hpp"
#include "granular/engine/error_model.hpp"
#include "granular/engine/integrator.hpp"

using namespace granular;
namespace acc = granular::bench::accuracy;

namespace {

class PerVariant : public ::testing::TestWithParam<int> {
 protected:
  acc::Variant v() const { return acc::all_variants()[static_cast<std::size_t>(GetParam())]; }
};

std::string name_of(const ::testing::TestParamInfo<int>& info) {
  return acc::all_variants()[static_cast<std::size_t>(info.param)].name;
}

// The oscillator's error `err` at omega dt = 0.1, 0.05, 0.025 (x), each run asserted ok.
void oscillator_errors(const acc::Variant& var, double acc::OscillatorErrors::*err, std::vector<double>& x,
                       std::vector<double>& e) {
  for (double wdt : {0.1, 0.05, 0.025}) {
    const auto r = acc::oscillator(var, wdt);
    ASSERT_TRUE(r.ok);
    x.push_back(wdt);
    e.push_back(r.*err);
  }
}

// Smooth problem: the oscillator. omega dt = 0.1, 0.05, 0.025 lies inside every scheme's
// stability region (smallest limit 0.43, gear5 with 19/90) and the errors stay above
// round-off (checked), so the fitted slope is the scheme's global order.
TEST_P(PerVariant, OscillatorPhaseErrorFallsAtTheSchemesOrder) {
  const auto var = v();
  std::vector<double> x, e;
  ASSERT_NO_FATAL_FAILURE(oscillator_errors(var, &acc::OscillatorErrors::phase_err, x, e));
  ASSERT_GT(e.back(), 1e-13) << "at round-off: the slope would mean nothing";
  const auto f = acc::fit_power(x, e);
  ASSERT_TRUE(f.ok);
  const double p = engine::scheme_order(var.scheme);
  // Slack: 0.4 below the order (the pre-asymptotic range at omega dt = 0.1); a scheme may
  // do better than its order on the phase of a linear oscillator, so no upper bound.
  EXPECT_GT(f.p, p - 0.4) << var.name << " fitted order " << f.p;
  RecordProperty("fitted_order", std::to_string(f.p));
}

// Smooth problem with a velocity-dependent force (zeta = 0.1): the error still falls at
// least at second order for every scheme and corrector (velocity Verlet's order).
TEST_P(PerVariant, DampedOscillatorErrorFalls) {
  const auto var = v();
  std::vector<double> x, e;
  ASSERT_NO_FATAL_FAILURE(oscillator_errors(var, &acc::OscillatorErrors::damped_err, x, e));
  const auto f = acc::fit_power(x, e);
  ASSERT_TRUE(f.ok);
  EXPECT_GT(f.p, 1.8) << var.name << " fitted order " << f.p;
  RecordProperty("fitted_order", std::to_string(f.p));
}

// Not fitted on: unequal disks (r 0.7 and 1.3, densities 1 and 2.5), three times the
// stiffness and zeta = 0.3 (the fit used equal unit disks, Y = 1e4, zeta = 0 and 0.125).
acc::CollisionCase unfitted() {
  acc::CollisionCase c{"unfitted", 3e4, 0.0, 0.7, 1.3, 1.0, 2.5, 1.5};
  c.gamma = 2.0 * 0.3 * c.omega0();
  return c;
}

TEST_P(PerVariant, ToleranceDrivenDtMeetsItsToleranceOnAnUnfittedCollision) {
  const auto var = v();
  const auto c = unfitted();
  engine::StabilityInfo si;
  si.omega_max = c.omega0();
  si.gamma_max = c.gamma;
  si.dt_limit = acc::dt_limit(var, si.omega_max, si.gamma_max);
  si.safety = engine::scheme_limits(var.scheme, var.corrector).default_safety;
  si.dt_default = si.safety * si.dt_limit;
  for (double tol : {3e-2, 3e-3, 3e-4}) {
    const auto ch = engine::dt_for_tolerance(var.scheme, var.corrector, si, tol);
    ASSERT_GT(ch.dt, 0.0);
    ASSERT_LE(ch.dt, si.dt_limit);
    // 8 phases of the step grid against the contact start: the model is a worst case.
    const auto r = acc::collide(var, c, ch.dt, 8);
    ASSERT_TRUE(r.ok) << r.failure;
    const double err = std::max(r.e_err_max, r.tc_err_max);
    EXPECT_LE(err, tol) << var.name << " tol " << tol << " dt " << ch.dt << " predicted " << ch.predicted_error;
    // How much accuracy the choice gives away (recorded, not asserted: the worst-case
    // envelope is pessimistic for gear6_pos, whose contact error varies strongly with the
    // phase; docs/accuracy.md gives the ratios).
    RecordProperty("err_over_tol_" + std::to_string(tol), std::to_string(err / tol));
  }
}

TEST(ToleranceDt, NeverAboveTheDefaultAndTheLimit) {
  for (const auto& var : acc::all_variants()) {
    engine::StabilityInfo si;
    si.omega_max = 300.0, si.gamma_max = 3e4;
    si.dt_limit = acc::dt_limit(var, si.omega_max, si.gamma_max);
    si.safety = engine::scheme_limits(var.scheme, var.corrector).default_safety;
    si.dt_default = si.safety * si.dt_limit;
    const auto ch = engine::dt_for_tolerance(var.scheme, var.corrector, si, 0.5);
    EXPECT_TRUE(ch.limited_by_stability) << var.name;
    EXPECT_DOUBLE_EQ(ch.dt, si.dt_default) << var.name;
    EXPECT_LT(ch.dt, si.dt_limit);
  }
}

INSTANTIATE_TEST_SUITE_P(AllSchemes, PerVariant, ::testing::Range(0, 7), name_of);

}  // namespace
