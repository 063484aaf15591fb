// The Hertz normal law: its force, energy, dissipation and dt rates by hand, through the pair
// kernel, and in runs against the analytic elastic contact time t_c = 3.2180 (m/k)^(2/5) v^(-1/5).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <numbers>
#include <string>
#include <vector>

#include "granular/engine/laws/hertz.hpp"
#include "granular/engine/laws/pair.hpp"
#include "granular/engine/simulation.hpp"
#include "helpers.hpp"

using namespace granular::engine;
using granular::engine::testing::tangential_config;

namespace {

// Sums of a few terms: 1e-12 relative is far above their rounding (~1e-15), far below a wrong term.
constexpr double kRel = 1e-12;
constexpr double kInvPi = 1.0 / std::numbers::pi;  // density of a unit disk of mass 1
#define EXPECT_CLOSE(a, b) EXPECT_NEAR((a), (b), kRel * (1.0 + std::abs(b)))

TEST(HertzLaw, ForceEnergyAndDissipationByHand) {
  const law::Hertz h{1e5, 100.0, 10.0, false};
  // xi = 0.01 (sqrt = 0.1), approaching at v_n = -1, m_eff = 1: 0.1 (1e5 0.01 + 100) = 110.
  EXPECT_CLOSE(h.force(0.01, -1.0, 1.0), 110.0);
  EXPECT_CLOSE(h.force(0.01, 1.0, 1.0), 90.0);  // separating: the damper pulls
  // No jump at first touch: zero force at zero overlap whatever the speed.
  EXPECT_EQ(h.force(0.0, -5.0, 1.0), 0.0);
  EXPECT_CLOSE(h.energy(0.01), 0.4 * 1e5 * 1e-4 * 0.1);
  // (k xi^{3/2} - F) v_n = gamma_n m_eff sqrt(xi) v_n^2 = 100 * 0.1 = 10 either way.
  EXPECT_CLOSE(h.dissipation_rate(0.01, -1.0, 110.0), 10.0);
  EXPECT_CLOSE(h.dissipation_rate(0.01, 1.0, 90.0), 10.0);
  // Clipping: xi = 1e-4 (sqrt 0.01), separating at 1: 0.01 (10 - 100) = -0.9 -> 0.
  const law::Hertz clip{1e5, 100.0, 10.0, true};
  EXPECT_CLOSE(h.force(1e-4, 1.0, 1.0), -0.9);
  EXPECT_EQ(clip.force(1e-4, 1.0, 1.0), 0.0);
  EXPECT_CLOSE(clip.dissipation_rate(1e-4, 1.0, 0.0), 0.1);  // the whole elastic force 1e5 * 1e-6
}

TEST(HertzLaw, TimeStepRatesAtTheOverlapOfTheFastestImpact) {
  const law::Hertz h{1e5, 100.0, 10.0, false};
  const double m_eff = 0.5;
  const double xs = h.impact_overlap(m_eff);
  // The overlap where an undamped head-on impact at v_impact stops: 2/5 k xi^{5/2} = m v^2 / 2.
  EXPECT_NEAR(h.energy(xs), 0.5 * m_eff * 100.0, 1e-12 * 25.0);
  const LawRates r = h.rates(m_eff);
  EXPECT_CLOSE(r.k, 1.5 * 1e5 * std::sqrt(xs));  // dF/dxi there
  EXPECT_CLOSE(r.gamma, 100.0 * std::sqrt(xs));
  // In a run the limit is that of the lightest pair.
  SimulationConfig c;
  c.contact.normal_law = "hertz";
  c.contact.normal_params = {{"k_n", 1e5}, {"gamma_n", 100.0}, {"v_impact", 10.0}};
  c.effects.gravity = false;
  Simulation s(c);
  s.add_sphere_grain({0.0, 0.0}, {0.0, 0.0}, 1.0, kInvPi);  // m = 1
  s.add_sphere_grain({5.0, 0.0}, {0.0, 0.0}, 1.0, kInvPi);
  EXPECT_CLOSE(s.stability().omega_max, std::sqrt(r.k / m_eff));
  // A faster expected impact means a deeper overlap, a stiffer contact and a smaller dt.
  c.contact.normal_params["v_impact"] = 100.0;
  Simulation fast(c);
  fast.add_sphere_grain({0.0, 0.0}, {0.0, 0.0}, 1.0, kInvPi);
  EXPECT_GT(fast.stability().omega_max, s.stability().omega_max);
  // Out of bounds and unknown parameters are refused by name.
  c.contact.normal_params["v_impact"] = -1.0;
  EXPECT_THROW(Simulation{c}, std::invalid_argument);
  c.contact.normal_params.erase("v_impact");
  c.contact.normal_params["Y"] = 1.0;
  EXPECT_THROW(Simulation{c}, std::invalid_argument);
}

// kI at the origin moving at (1, 0.5) with spin 2, kJ at (1.9, 0) at rest with spin -1; r = 1,
// m = 2 (m_eff = 1): n = (-1, 0), xi = 0.1, v_n = -1, v_t = -1.5 (test_laws.cpp).
const PairBody kI{{0.0, 0.0}, {1.0, 0.5}, 1.0, 2.0, 2.0};
const PairBody kJ{{1.9, 0.0}, {0.0, 0.0}, 1.0, 2.0, -1.0};

SimulationConfig hertz_config(FrictionModel friction) {
  SimulationConfig c = tangential_config(friction);
  c.contact.normal_law = "hertz";
  c.contact.normal_params = {{"k_n", 1e4}, {"gamma_n", 200.0}};
  return c;
}

TEST(HertzLaw, ThroughThePairKernelWithEachTangentialLaw) {
  const double f_n = std::sqrt(0.1) * (1e4 * 0.1 + 200.0 * 1.0 * 1.0);  // 379.47
  const PairContact none = evaluate_pair(hertz_config(FrictionModel::none), kI, kJ, 0.0, 1e-3);
  ASSERT_TRUE(none.touching);
  EXPECT_NEAR(none.f_n, f_n, 1e-12 * f_n);
  EXPECT_NEAR(none.force_on_i.x, -f_n, 1e-12 * f_n);
  EXPECT_EQ(none.f_t, 0.0);
  EXPECT_EQ(none.torque_i, 0.0);
  // Haff-Werner: 200 * 1 * 1.5 = 300 > mu F_n = 189.7: at the Coulomb cap, against the slip.
  const PairContact hw = evaluate_pair(hertz_config(FrictionModel::haff_werner), kI, kJ, 0.0, 1e-3);
  EXPECT_NEAR(hw.f_t, 0.5 * f_n, 1e-12 * f_n);
  EXPECT_NEAR(hw.torque_i, -0.5 * f_n, 1e-12 * f_n);
  // Cundall-Strack from s = 0.01: s = 0.0085, F_t = -(8.5 - 300) = 291.5 > cap -> 189.7.
  const PairContact cs = evaluate_pair(hertz_config(FrictionModel::cundall_strack), kI, kJ, 0.01, 1e-3);
  EXPECT_NEAR(cs.spring, 0.0085, 1e-15);
  EXPECT_NEAR(cs.f_t, 0.5 * f_n, 1e-12 * f_n);
  PairBody apart = kJ;
  apart.x = {2.0, 0.0};
  EXPECT_FALSE(evaluate_pair(hertz_config(FrictionModel::haff_werner), kI, apart, 0.0, 1e-3).touching);
}

// Head-on collision of two disks of mass 1 (reduced mass m = 1/2) at relative speed v with an
// undamped Hertz contact of stiffness k; contact start and end found by linear interpolation
// of the overlap between steps.
struct Collision {
  double t_c = 0.0;
  double max_residual = 0.0;  // |energy books residual| / energy moved, over the run
  double e = 0.0;             // restitution
};
Collision collide(Scheme scheme, double v, double k, double dt) {
  SimulationConfig c;
  c.contact.normal_law = "hertz";
  c.contact.normal_params = {{"k_n", k}, {"gamma_n", 0.0}, {"v_impact", 2.0 * v}};
  c.effects.gravity = false;
  c.integrator.scheme = scheme;
  c.integrator.dt = dt;
  Simulation s(c);
  const double gap = 0.2 * v * dt;  // touch within the first step
  s.add_sphere_grain({-1.0 - gap, 0.0}, {0.5 * v, 0.0}, 1.0, kInvPi);
  s.add_sphere_grain({1.0 + gap, 0.0}, {-0.5 * v, 0.0}, 1.0, kInvPi);
  EXPECT_FALSE(s.prepare().has_value());
  auto overlap = [&s] { return 2.0 - (s.x()[1] - s.x()[0]); };
  double prev = overlap(), t_start = -1.0, t_end = -1.0;
  Collision out;
  for (int step = 0; step < 1000000 && t_end < 0.0; ++step) {
    const double t0 = s.time();
    EXPECT_TRUE(s.advance(1).ok);
    const double now = overlap();
    if (prev <= 0.0 && now > 0.0) t_start = t0 + dt * (-prev) / (now - prev);
    if (prev > 0.0 && now <= 0.0) t_end = t0 + dt * prev / (prev - now);
    const EnergyLedger e = s.energy();
    out.max_residual = std::max(out.max_residual, std::abs(e.residual) / e.moved);
    prev = now;
  }
  out.t_c = t_end - t_start;
  out.e = (s.vx()[1] - s.vx()[0]) / v;
  return out;
}

double hertz_contact_time(double m, double k, double v) { return 3.2180 * std::pow(m / k, 0.4) * std::pow(v, -0.2); }

TEST(HertzLaw, ElasticContactTimeOverTwoDecadesOfSpeed) {
  const double k = 1e4;
  std::vector<double> log_v, log_t;
  double worst = 0.0;
  for (double v : {0.1, 0.3, 1.0, 3.0, 10.0}) {
    const double t_c = hertz_contact_time(0.5, k, v);
    // ~237.4 steps per contact: dt does not divide t_c, so start and end fall between steps.
    const double dt = t_c / 237.37;
    const Collision col = collide(Scheme::gear6, v, k, dt);
    // Tolerance 1e-4: 3.2180 is the exact 2 sqrt(pi) Gamma(7/5)/Gamma(9/10) (5/4)^{2/5} =
    // 3.218065 rounded (2.0e-5 low, which is all of the measured deviation: the interpolated
    // crossings and Gear 6 at 237 steps err by much less); a wrong constant or reduced mass
    // is off by >= 1e-2, a linear law by its v^{1/5} over the decade.
    EXPECT_NEAR(col.t_c / t_c, 1.0, 1e-4) << "v = " << v;
    worst = std::max(worst, std::abs(col.t_c / t_c - 1.0));
    EXPECT_NEAR(col.e, 1.0, 1e-4) << "v = " << v;  // undamped: elastic
    // Books balance with the elastic energy 2/5 k xi^{5/2} of the contact.
    EXPECT_LT(col.max_residual, 1e-4) << "v = " << v;
    log_v.push_back(std::log(v));
    log_t.push_back(std::log(col.t_c));
  }
  // Least-squares slope of log t_c over log v: Hertz's -1/5.
  double mv = 0, mt = 0;
  for (std::size_t q = 0; q < log_v.size(); ++q) mv += log_v[q], mt += log_t[q];
  mv /= static_cast<double>(log_v.size());
  mt /= static_cast<double>(log_t.size());
  double sxy = 0, sxx = 0;
  for (std::size_t q = 0; q < log_v.size(); ++q) {
    sxy += (log_v[q] - mv) * (log_t[q] - mt);
    sxx += (log_v[q] - mv) * (log_v[q] - mv);
  }
  EXPECT_NEAR(sxy / sxx, -0.2, 1e-4);
  RecordProperty("worst_t_c_error", std::to_string(worst));
  RecordProperty("exponent", std::to_string(sxy / sxx));
}

TEST(HertzLaw, EverySchemeResolvesTheCollision) {
  const double k = 1e4, v = 1.0, t_c = hertz_contact_time(0.5, k, v);
  std::string errors;
  for (Scheme sc : {Scheme::velocity_verlet, Scheme::gear3, Scheme::gear4, Scheme::gear5, Scheme::gear6}) {
    const Collision col = collide(sc, v, k, t_c / 237.37);
    errors += std::string(scheme_name(sc)) + " " + std::to_string(col.t_c / t_c - 1.0) + " ";
    // Every scheme at 237 steps per contact: 1e-3 leaves room for the lower-order schemes'
    // O(dt^2) phase error (measured: all within 2e-5, the constant's rounding) and still
    // tells 3.2180 from a constant 1% off.
    EXPECT_NEAR(col.t_c / t_c, 1.0, 1e-3) << scheme_name(sc);
    EXPECT_NEAR(col.e, 1.0, 1e-3) << scheme_name(sc);
  }
  RecordProperty("t_c_errors", errors);
}

TEST(HertzLaw, DampingDissipatesAndTheBooksBalance) {
  SimulationConfig c;
  c.contact.normal_law = "hertz";
  c.contact.normal_params = {{"k_n", 1e4}, {"gamma_n", 30.0}};
  c.effects.gravity = false;
  const double safety = scheme_limits(c.integrator.scheme, c.integrator.corrector).default_safety;
  // Restitution of a head-on collision at v, and the worst books residual / energy moved.
  auto collision = [&](double v, double dt_factor, double& worst) {
    c.integrator.safety = safety * dt_factor;
    Simulation s(c);
    s.add_sphere_grain({-1.01, 0.0}, {0.5 * v, 0.0}, 1.0, kInvPi);
    s.add_sphere_grain({1.01, 0.0}, {-0.5 * v, 0.0}, 1.0, kInvPi);
    EXPECT_FALSE(s.prepare().has_value());
    worst = 0.0;
    while (s.time() < 0.05 / v + 3.0 * hertz_contact_time(0.5, 1e4, v)) {
      EXPECT_TRUE(s.advance(4).ok);
      const EnergyLedger e = s.energy();
      worst = std::max(worst, std::abs(e.residual) / e.moved);
    }
    EXPECT_EQ(s.contact_count(), 0u);
    return (s.vx()[1] - s.vx()[0]) / v;
  };
  double worst_slow = 0, worst_fast = 0, worst_fine = 0;
  const double e_slow = collision(0.3, 1.0, worst_slow), e_fast = collision(3.0, 1.0, worst_fast);
  collision(3.0, 0.25, worst_fine);
  // The booked dissipation (power at the predicted velocities, summed per step) carries the
  // integrator's O(dt) error: within 2% of the energy moved at the automatic dt, as for the
  // linear law (test_energy.cpp), and at least 3x less at a quarter of it (first order: 4x).
  EXPECT_LT(worst_slow, 2e-2);
  EXPECT_LT(worst_fast, 2e-2);
  EXPECT_LT(worst_fine, worst_fast / 3.0) << worst_fast << " " << worst_fine;
  EXPECT_LT(e_slow, 1.0);
  EXPECT_GT(e_slow, 0.0);
  // Viscoelastic: 1 - e grows with the impact speed, as v^{1/5} while the damping is weak
  // (1 - e here ~0.1; 5% covers the next order in the damping).
  EXPECT_LT(e_fast, e_slow);
  EXPECT_NEAR((1.0 - e_fast) / (1.0 - e_slow), std::pow(10.0, 0.2), 0.05 * std::pow(10.0, 0.2))
      << e_slow << " " << e_fast;
  RecordProperty("restitution", std::to_string(e_slow) + " " + std::to_string(e_fast));
}

}  // namespace
