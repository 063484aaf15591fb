// Two-sphere collisions against the analytic spring-dashpot solution (physics.md).
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <numbers>
#include <random>
#include <vector>

#include "granular/engine/error_model.hpp"
#include "granular/engine/integrator.hpp"
#include "granular/engine/simulation.hpp"
#include "helpers.hpp"

using namespace granular::engine;
using granular::engine::testing::mechanical;

namespace {

struct Measured {
  double e = 0.0;    // restitution
  double t_c = 0.0;  // contact time (unit: T)
};

// Head-on collision of two unit disks (rho = 1) at relative speed 2. Contact start and end
// are located by linear interpolation of the gap between steps (error O(dt^2)).
Measured collide(const SimulationConfig& c) {
  Simulation s(c);
  s.add_sphere_grain({-1.05, 0.0}, {1.0, 0.0}, 1.0, 1.0);
  s.add_sphere_grain({1.05, 0.0}, {-1.0, 0.0}, 1.0, 1.0);
  EXPECT_FALSE(s.prepare().has_value());
  double prev_gap = s.x()[1] - s.x()[0] - 2.0, prev_t = 0.0, t_in = -1.0, t_out = -1.0;
  for (int k = 0; k < 100000 && t_out < 0.0; ++k) {
    EXPECT_TRUE(s.advance(1).ok);
    const double gap = s.x()[1] - s.x()[0] - 2.0, t = s.time();
    if (t_in < 0.0 && gap < 0.0) t_in = prev_t + (t - prev_t) * prev_gap / (prev_gap - gap);
    if (t_in >= 0.0 && gap >= 0.0) t_out = prev_t + (t - prev_t) * (-prev_gap) / (gap - prev_gap);
    prev_gap = gap;
    prev_t = t;
  }
  s.advance(5);  // free flight: velocities are final
  return {(s.vx()[1] - s.vx()[0]) / 2.0, t_out - t_in};
}

SimulationConfig head_on_config(Scheme scheme, double Y, double gamma) {
  SimulationConfig c;
  c.effects.gravity = false;
  c.contact.Y = Y;
  c.contact.gamma = gamma;
  c.integrator.scheme = scheme;
  return c;
}

Measured collide(Scheme scheme, double Y, double gamma, double dt_over_tc) {
  SimulationConfig c = head_on_config(scheme, Y, gamma);
  const double meff = std::numbers::pi / 2.0;
  const double w0 = std::sqrt(Y / meff), w = std::sqrt(w0 * w0 - gamma * gamma / 4.0);
  c.integrator.dt = dt_over_tc * std::numbers::pi / w;
  return collide(c);
}

// The largest dt the engine accepts for the head-on pair, over the contact time.
double limit_over_tc(Scheme scheme, double Y, double gamma, double t_c) {
  Simulation probe(head_on_config(scheme, Y, gamma));
  probe.add_sphere_grain({-1.05, 0.0}, {1.0, 0.0}, 1.0, 1.0);
  probe.add_sphere_grain({1.05, 0.0}, {-1.0, 0.0}, 1.0, 1.0);
  return probe.stability().dt_limit / t_c;
}

class HeadOn : public ::testing::TestWithParam<Scheme> {};

TEST_P(HeadOn, RestitutionAndContactTimeMatchAnalyticAndConverge) {
  const Scheme scheme = GetParam();
  const double Y = 1e4, gamma = 20.0, meff = std::numbers::pi / 2.0;
  const double w = std::sqrt(Y / meff - gamma * gamma / 4.0);
  const double t_c = std::numbers::pi / w, e = std::exp(-gamma * t_c / 2.0);
  // dt does not divide t_c (24.37 steps per contact, then halved twice), so the contact
  // starts and ends at an arbitrary phase of the step grid, as in a real packing; capped at
  // 0.9 of the scheme's stability limit (Gear 5 must take smaller steps).
  const double coarsest = std::min(1.0 / 24.37, 0.9 * limit_over_tc(scheme, Y, gamma, t_c));
  double err_e[3], err_t[3];
  const double frac[3] = {coarsest, coarsest / 2, coarsest / 4};
  for (int k = 0; k < 3; ++k) {
    const Measured m = collide(scheme, Y, gamma, frac[k]);
    err_e[k] = std::abs(m.e - e);
    err_t[k] = std::abs(m.t_c - t_c) / t_c;
  }
  // Accuracy at >= 97 steps per contact: 0.5% on e and t_c. The force switches on and off
  // between steps, an error of order dt/t_c (about 1% at 100 steps if the phase is the worst;
  // measured 0.09-0.3% on e, below 3e-5 on t_c), which bounds every scheme to about first order (docs/stability.md).
  EXPECT_LT(err_e[2], 5e-3) << scheme_name(scheme);
  EXPECT_LT(err_t[2], 5e-3) << scheme_name(scheme);
  // The error falls as dt halves: at least at first order overall (factor 4 over two halvings,
  // with 20% slack for the phase of the step grid against the contact start).
  EXPECT_LT(err_e[2], err_e[0] / 3.2) << err_e[0] << " " << err_e[1] << " " << err_e[2];
  EXPECT_LT(err_t[2], err_t[0] / 3.2 + 1e-6) << err_t[0] << " " << err_t[1] << " " << err_t[2];
  RecordProperty("err_e", std::to_string(err_e[0]) + " " + std::to_string(err_e[1]) + " " + std::to_string(err_e[2]));
  RecordProperty("err_t", std::to_string(err_t[0]) + " " + std::to_string(err_t[1]) + " " + std::to_string(err_t[2]));
}

INSTANTIATE_TEST_SUITE_P(AllSchemes, HeadOn,
                         ::testing::Values(Scheme::velocity_verlet, Scheme::gear3, Scheme::gear4,
                                           Scheme::gear5, Scheme::gear6, Scheme::implicit_damping));

// Damped collisions never gain mechanical energy: random masses, radii, oblique impacts,
// both friction models, clipping on and off, damping from weak to the paper's overdamped.
// integrator.tolerance through the engine: the dt it picks is the error model's choice for
// the run's rates, and the collision it runs (Y = 3e3, zeta = 0.4: the model was fitted on
// Y = 1e4, zeta = 0 and 0.125) meets the tolerance in restitution and contact time.
TEST(ToleranceDrivenDt, MeetsItsToleranceOnAnUnfittedHeadOnCollision) {
  const double Y = 3e3, meff = std::numbers::pi / 2.0, w0 = std::sqrt(Y / meff), gamma = 2.0 * 0.4 * w0;
  const double w = std::sqrt(w0 * w0 - gamma * gamma / 4.0);
  const double t_c = std::numbers::pi / w, e = std::exp(-gamma * t_c / 2.0);
  for (Scheme scheme : {Scheme::velocity_verlet, Scheme::gear3, Scheme::gear4, Scheme::gear5, Scheme::gear6}) {
    for (double tol : {1e-2, 1e-3}) {
      SimulationConfig c = head_on_config(scheme, Y, gamma);
      c.integrator.tolerance = tol;
      Simulation probe(c);
      probe.add_sphere_grain({-1.05, 0.0}, {1.0, 0.0}, 1.0, 1.0);
      probe.add_sphere_grain({1.05, 0.0}, {-1.0, 0.0}, 1.0, 1.0);
      ASSERT_FALSE(probe.prepare().has_value());
      EXPECT_EQ(probe.dt_source(), "tolerance");
      const auto choice = dt_for_tolerance(c.integrator.scheme, c.integrator.corrector, probe.stability(), tol);
      EXPECT_EQ(probe.dt(), choice.dt);
      EXPECT_LE(probe.predicted_error(), tol);
      const Measured m = collide(c);
      // The contact start and end are interpolated linearly between steps; that O(dt^2)
      // timing error is part of what the tolerance must cover.
      EXPECT_LE(std::fabs(m.e - e) / e, tol) << scheme_name(scheme) << " tol " << tol << " dt " << probe.dt();
      EXPECT_LE(std::fabs(m.t_c - t_c) / t_c, tol) << scheme_name(scheme) << " tol " << tol << " dt " << probe.dt();
    }
  }
}

TEST(DampedCollision, NeverGainsEnergy) {
  std::mt19937_64 rng(12345);
  std::uniform_real_distribution<double> U(0.0, 1.0);
  int runs = 0;
  for (FrictionModel fr : {FrictionModel::none, FrictionModel::haff_werner, FrictionModel::cundall_strack})
    for (bool clip : {false, true})
      for (double gamma : {5.0, 200.0, 1.5e4})
        for (Scheme scheme : {Scheme::velocity_verlet, Scheme::gear6}) {
          SimulationConfig c;
          c.effects.gravity = false;
          c.effects.friction = fr;
          c.effects.rotation = fr != FrictionModel::none;
          c.contact.gamma = gamma;
          c.contact.gamma_s = 2.0 * gamma;
          c.contact.clip_attractive = clip;
      c.spring.gamma_sp = 50.0;
          c.integrator.scheme = scheme;
          const double r1 = 0.5 + 1.5 * U(rng), r2 = 0.5 + 1.5 * U(rng);
          const double b = (r1 + r2) * 0.8 * U(rng);  // impact parameter
          const double v = 0.5 + 4.0 * U(rng);
          const double rho1 = 0.5 + 1.5 * U(rng), rho2 = 0.5 + 1.5 * U(rng);
          // The automatic dt depends on the masses only: place the spheres so that they
          // touch after 400 of the 2000 steps, whatever the damping (at the paper's
          // damping dt is ~1e-6, and spheres a fraction of a radius apart never met).
          auto build = [&](double half_gap) {
            Simulation s(c);
            s.add_sphere_grain({-half_gap, 0.0}, {v, 0.0}, r1, rho1);
            s.add_sphere_grain({half_gap, b}, {-v, 0.0}, r2, rho2);
            return s;
          };
          const double dt = build(r1 + r2).stability().dt_default;
          Simulation s = build(0.5 * std::sqrt((r1 + r2) * (r1 + r2) - b * b) + v * 400.0 * dt);
          ASSERT_FALSE(s.prepare().has_value());
          const std::string what = std::string(friction_name(fr)) + " clip " + std::to_string(clip) + " gamma " +
                                   std::to_string(gamma) + " " + std::string(scheme_name(scheme));
          const double E0 = mechanical(s.energy());
          double E_max = E0, max_overlap = 0.0;
          for (int k = 0; k < 400; ++k) {
            const StepStatus st = s.advance(5);
            ASSERT_TRUE(st.ok) << st.reason << " " << what;
            E_max = std::max(E_max, mechanical(s.energy()));
            max_overlap = std::max(max_overlap, s.max_overlap_fraction());
          }
          ASSERT_GT(max_overlap, 0.0) << "the spheres never touched: " << what;
          const double E_end = mechanical(s.energy());
          // After the collision: never above the start (1e-12 relative: round-off of the sum).
          EXPECT_LE(E_end, E0 * (1.0 + 1e-12)) << what;
          // During the contact the discrete energy may wobble by the integrator's error;
          // at the automatic dt that stays below 0.5% of the energy.
          EXPECT_LE(E_max, E0 * (1.0 + 5e-3)) << what;
          ++runs;
        }
  EXPECT_EQ(runs, 36);
}

}  // namespace

namespace {

double angular_momentum(const Simulation& s) {  // about the origin, spins included (I = m r^2/2)
  double L = 0.0;
  for (std::size_t i = 0; i < s.sphere_count(); ++i) {
    const double m = s.mass()[i], r = s.radius()[i];
    L += m * (s.x()[i] * s.vy()[i] - s.y()[i] * s.vx()[i]) + 0.5 * m * r * r * s.omega()[i];
  }
  return L;
}

// An oblique frictional collision of unequal disks conserves the total angular momentum.
// The friction force acts at x_i - r_i n on i and at x_j + r_j n on j, points that are the
// overlap xi apart along n, so the exact books are dL/dt = -xi F_t: |dL| is bounded by
// max(xi/r) ~ 2% of the spin angular momentum the friction creates. A wrong torque sign
// on either sphere (or 2/5 instead of 1/2 in I) breaks the balance by O(1) of it.
TEST(FrictionalCollision, ConservesAngularMomentumAndSpinsBothDisksAlike) {
  for (FrictionModel fr : {FrictionModel::haff_werner, FrictionModel::cundall_strack}) {
    SimulationConfig c;
    c.effects.gravity = false;
    c.effects.friction = fr;
    c.effects.rotation = true;
    c.contact.gamma = 50.0;
    c.contact.gamma_s = 200.0;
    Simulation s(c);
    s.add_sphere_grain({-1.5, 0.0}, {2.0, 0.0}, 1.0, 1.0);
    s.add_sphere_grain({1.2, 1.0}, {-2.0, 0.3}, 0.6, 2.0);
    ASSERT_FALSE(s.prepare().has_value());
    const double L0 = angular_momentum(s);
    double max_ovl = 0.0;
    for (int k = 0; k < 150; ++k) {
      ASSERT_TRUE(s.advance(100).ok);
      max_ovl = std::max(max_ovl, s.max_overlap_fraction());
    }
    ASSERT_EQ(s.contact_count(), 0u);  // the collision is over
    double spin_L = 0.0;
    for (std::size_t i = 0; i < 2; ++i) spin_L += std::abs(0.5 * s.mass()[i] * s.radius()[i] * s.radius()[i] * s.omega()[i]);
    EXPECT_GT(spin_L, 0.2 * std::abs(L0)) << friction_name(fr);  // friction acted
    // Torque -r F_t on both: j is hit on the side opposite to i, so both spin the same way.
    EXPECT_GT(s.omega()[0] * s.omega()[1], 0.0) << friction_name(fr);
    EXPECT_GT(max_ovl, 0.0);
    EXPECT_LT(std::abs(angular_momentum(s) - L0), 2.0 * max_ovl * spin_L) << friction_name(fr) << " max overlap " << max_ovl;
  }
}

}  // namespace

namespace {

// The pair kernel runs grain-grain pairs two at a time in SIMD lanes; a pair with no
// partner in its block (a lone collision) takes the one-pair law. The lanes must give the
// same numbers bit for bit: many separate collisions in one scene (their pairs share
// lanes) against each collision alone (one pair, or a few, mostly the one-pair law), at
// the same absolute positions so every subtraction rounds alike. Two kinds of
// collision: two unequal disks, oblique; a disk thrown at a composite grain that lies
// against a wall sphere (pairs inside a grain, so no friction in their lanes; rows with
// several partners; wall pairs). Friction off, Haff-Werner and Cundall-Strack (its springs
// go through the lanes too), clipped attraction on and off. A swapped lane or mask shows as
// an O(1) difference.
TEST(PairLanes, ManyCollisionsTogetherEqualEachAloneBitForBit) {
  struct Disk { Vec2 p, v; double r, rho; };
  struct Cluster {
    std::vector<Disk> disks;
    bool composite = false;  // a composite grain at `at` (L = 2, r = 0.5) and a wall sphere below it
    Vec2 at;
  };
  std::vector<Cluster> clusters;
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> U(0.0, 1.0);
  for (int q = 0; q < 25; ++q) {
    const Vec2 at{13.0 * (q % 5), 13.0 * (q / 5)};
    Cluster cl;
    cl.at = at;
    if (q % 3 == 2) {
      cl.composite = true;
      cl.disks.push_back({{at.x - 3.0, at.y + 0.4 * (U(rng) - 0.5)}, {2.0 + U(rng), 0.0}, 0.5 + 0.5 * U(rng), 1.0 + U(rng)});
    } else {
      const double ra = 0.5 + U(rng), rb = 0.5 + U(rng), b = (U(rng) - 0.5) * (ra + rb);  // impact parameter
      cl.disks.push_back({{at.x - ra - 0.3, at.y}, {1.0 + U(rng), 0.2 * U(rng)}, ra, 1.0 + U(rng)});
      cl.disks.push_back({{at.x + rb + 0.3, at.y + b}, {-1.0 - U(rng), -0.2 * U(rng)}, rb, 1.0 + U(rng)});
    }
    clusters.push_back(cl);
  }
  for (FrictionModel fr : {FrictionModel::none, FrictionModel::haff_werner, FrictionModel::cundall_strack})
    for (bool clip : {false, true}) {
      SimulationConfig c;
      c.effects.gravity = false;
      c.effects.friction = fr;
      c.effects.rotation = true;
      c.effects.springs = true;
      c.contact.gamma = 50.0;
      c.contact.gamma_s = 200.0;
      c.contact.clip_attractive = clip;
      c.spring.gamma_sp = 50.0;
      c.integrator.scheme = Scheme::velocity_verlet;
      c.integrator.dt = 1e-4;  // explicit: the solo runs must not derive another dt
      auto build = [&](std::size_t from, std::size_t to) {
        Simulation s(c);
        for (std::size_t q = from; q < to; ++q) {
          const Cluster& cl = clusters[q];
          if (cl.composite) {
            s.add_composite_grain(cl.at, {0.0, 0.0}, 2.0, 0.5, 0.3, 1.0);
            s.add_wall_sphere({cl.at.x + 0.6, cl.at.y - 2.2}, 1.0);  // just below a corner
          }
          for (const Disk& d : cl.disks) s.add_sphere_grain(d.p, d.v, d.r, d.rho);
        }
        const auto err = s.prepare();
        EXPECT_FALSE(err.has_value()) << *err;
        return s;
      };
      const int steps = 8000;
      Simulation all = build(0, clusters.size());
      std::size_t touched = 0;
      for (int k = 0; k < 40; ++k) {
        ASSERT_TRUE(all.advance(steps / 40).ok);
        touched = std::max(touched, all.contact_count());
      }
      ASSERT_GT(touched, 5u);  // collisions overlapped in time: touching pairs shared lanes
      std::size_t first = 0;
      for (std::size_t q = 0; q < clusters.size(); ++q) {
        Simulation one = build(q, q + 1);
        ASSERT_TRUE(one.advance(steps).ok);
        for (std::size_t a = 0; a < one.sphere_count(); ++a) {
          const std::size_t i = first + a;
          EXPECT_EQ(all.x()[i], one.x()[a]) << friction_name(fr) << (clip ? ", clipped" : "") << ", collision " << q;
          EXPECT_EQ(all.y()[i], one.y()[a]);
          EXPECT_EQ(all.vx()[i], one.vx()[a]);
          EXPECT_EQ(all.vy()[i], one.vy()[a]);
          EXPECT_EQ(all.omega()[i], one.omega()[a]);
        }
        // The collision happened: the thrown disk was slowed or turned.
        const std::size_t d = one.sphere_count() - clusters[q].disks.size();
        EXPECT_NE(one.vx()[d], clusters[q].disks[0].v.x);
        first += one.sphere_count();
      }
    }
}

}  // namespace
