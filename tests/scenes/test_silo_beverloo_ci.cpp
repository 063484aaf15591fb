// The always-run check of Beverloo's law in the silo: two small discharges of spheres whose
// flow rates, with the exponent fixed at 3/2, put k in [1, 3] (the full fit is "long").
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <string>

#include "granular/scenes/scenario.hpp"
#include "silo/silo.hpp"

using namespace granular::scenes;

namespace {

double value(const Summary& s, const std::string& name) {
  for (const auto& [k, v] : s)
    if (k == name) return v;
  ADD_FAILURE() << "no summary value " << name;
  return NAN;
}

struct Rate {
  double rate = 0, error = 0, window = 0;
};

/// Spheres of the quick preset in a silo of W = 80 L (W/D_o >= 4 at the larger orifice),
/// a bed ~30 L deep rained in fast (100 grains per T, a quarter of the fill's time), 20 T
/// of discharge of which the first 2 are left out.
Rate discharge(double orifice_over_d) {
  ScenarioParams p = *preset("silo", "quick");
  use_model(p, GrainModel::sphere);
  p.seed = 5;
  p.grains.count = 370;
  auto& s = silo_spec(p);
  s.width = 80.0;
  s.fill_rate = 100.0;
  s.orifice = orifice_over_d * silo_grain_width(p.grains);
  s.settle_max_time = 1.0;
  s.transient = 2.0;
  s.blocks = 6;
  s.end_on_clog = false;
  p.duration.sim_time = 20.0;
  p.sampling.interval = 1.0;
  auto built = ScenarioRun::build(p);
  if (auto* e = std::get_if<BuildError>(&built)) {
    ADD_FAILURE() << e->pointer << ": " << e->message;
    return {};
  }
  auto& run = std::get<ScenarioRun>(built);
  while (!run.finished()) {
    run.advance(100000);
    run.drain_samples(), run.drain_events();
  }
  const auto st = run.advance(0);  // a finished run's status: a scene's failure shows here
  EXPECT_TRUE(st.ok) << st.reason;
  const auto sum = run.summary();
  return {value(sum, "flow_rate_mean"), value(sum, "flow_rate_err"),
          value(sum, "flow_window_end") - value(sum, "flow_window_start")};
}

TEST(SiloBeverlooCheck, TwoOrificesPutKBetweenOneAndThree) {
  constexpr double kD1 = 4.0, kD2 = 8.0;  // in units of d: far apart, so k is well defined
  const Rate a = discharge(kD1), b = discharge(kD2);
  // Both flowed for the whole window (a clog would cut it short: the law is for a flowing
  // silo).
  EXPECT_NEAR(a.window, 18.0, 0.01);
  EXPECT_NEAR(b.window, 18.0, 0.01);
  ASSERT_GT(a.rate, 0.0);
  ASSERT_GT(b.rate, a.rate);
  // W = C (D - k d)^(3/2) at two widths: r = (W2/W1)^(2/3) = (D2 - k)/(D1 - k) in units of
  // d, so k = (D2 - r D1)/(1 - r); its error from the two block errors by propagation.
  const double r = std::pow(b.rate / a.rate, 2.0 / 3.0);
  const double r_err = 2.0 / 3.0 * r * std::hypot(a.error / a.rate, b.error / b.rate);
  const double k = (kD2 - r * kD1) / (1.0 - r);
  const double k_err = (kD2 - kD1) / ((1.0 - r) * (1.0 - r)) * r_err;
  std::printf("W(%g d) = %.2f +- %.2f, W(%g d) = %.2f +- %.2f M/T: k = %.3f +- %.3f\n", kD1, a.rate, a.error, kD2, b.rate,
              b.error, k, k_err);
  // The check has teeth only while the errors are small (k = 0.81 +- 0.40 when written):
  // W proportional to D_o would give k = -2.8 and fail, as would any k above ~3.8. Two
  // widths cannot test the exponent; the long test's six can.
  EXPECT_LT(k_err, 0.75);
  // k in [1, 3] within 2 errors (the long test fits it over six orifices, docs/scenes.md).
  EXPECT_GT(k + 2.0 * k_err, 1.0);
  EXPECT_LT(k - 2.0 * k_err, 3.0);
}

}  // namespace
