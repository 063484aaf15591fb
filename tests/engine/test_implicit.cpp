// implicit_damping (docs/implicit.md): the damped pair against its analytic solution, momentum,
// the energy books, Haff-Werner's Coulomb cap, checkpoint and thread-count bit identity.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cstddef>
#include <cstdio>
#include <cstring>
#include <cmath>
#include <numbers>
#include <random>
#include <stdexcept>
#include <vector>

#include "granular/engine/simulation.hpp"
#include "granular/engine/stability_region.hpp"
#include "helpers.hpp"

using namespace granular::engine;
using namespace granular::engine::testing;

namespace {

constexpr Scheme kImp = Scheme::implicit_damping;

// Exact x(t) of x'' + G x' + w^2 x = 0 from (x0, 0).
double exact(double w, double G, double x0, double t) {
  const double z = G / (2.0 * w);
  if (z < 1.0 - 1e-9) {
    const double wd = w * std::sqrt(1.0 - z * z);
    return x0 * std::exp(-0.5 * G * t) * (std::cos(wd * t) + 0.5 * G / wd * std::sin(wd * t));
  }
  if (z < 1.0 + 1e-9) return x0 * std::exp(-w * t) * (1.0 + w * t);
  const double s = w * std::sqrt(z * z - 1.0), l1 = -0.5 * G + s, l2 = -0.5 * G - s;
  return x0 * (l2 * std::exp(l1 * t) - l1 * std::exp(l2 * t)) / (l2 - l1);
}

// The disk of test_stability_engine.cpp: R = 1, rho = 1 between two wall disks, both contacts
// compressed by xi0, displaced by u0: x'' + 2 gamma x' + (2Y/m) x = 0 while |x| < xi0.
// Largest |x - exact| / u0 over the time `periods` / omega.
double pair_error(double zeta, double omega_dt, double span) {
  constexpr double kY = 1e4, kXi0 = 0.01, kU0 = 0.5 * kXi0;
  const double m = std::numbers::pi, w = std::sqrt(2.0 * kY / m), G = 2.0 * zeta * w;
  SimulationConfig c;
  c.effects.gravity = false;
  c.contact.Y = kY;
  c.contact.gamma = 0.5 * G;
  c.integrator.scheme = kImp;
  c.integrator.dt = omega_dt / w;
  Simulation s(c);
  s.add_wall_sphere({-(2.0 - kXi0), 0.0}, 1.0);
  s.add_wall_sphere({2.0 - kXi0, 0.0}, 1.0);
  s.add_sphere_grain({kU0, 0.0}, {0.0, 0.0}, 1.0, 1.0);
  EXPECT_FALSE(s.prepare().has_value());
  double worst = 0.0;
  const auto steps = static_cast<std::uint64_t>(span / omega_dt);
  for (std::uint64_t k = 0; k < steps; ++k) {
    EXPECT_TRUE(s.advance(1).ok);
    worst = std::max(worst, std::abs(s.x()[0] - exact(w, G, kU0, s.time())) / kU0);
  }
  return worst;
}

TEST(ImplicitDamping, DampedPairFollowsTheAnalyticSolutionAtEveryDampingRatio) {
  // Over 20/omega (ζ <= 1: three periods; ζ = 10, 70: the creep mode, rate ~omega/(2ζ), decays by
  // 1/e and 1/7). The scheme is velocity Verlet on the spring (phase error (omega dt)^2/24 per
  // radian) and backward Euler on the damper (error ~ G dt/2 relative, per unit G t): at
  // omega dt = 0.02 both stay below 1e-2 of u0 here; at ζ = 10, 70 the creep mode's relative
  // rate error is (omega dt)/(2ζ)-small and the fast mode is gone in a step. Halving dt must
  // shrink the error by >= 1.8x (first order at least, second without damping), except at
  // zeta = 70: there both errors (2-3e-5) sit at the floor of the fast mode, which no dt above
  // 1/(2 zeta omega) resolves and whose amplitude from rest is ~u0/(4 zeta^2) = 5e-5; it
  // must stay below that.
  for (double zeta : {0.0, 0.1, 1.0, 10.0, 70.0}) {
    const double e1 = pair_error(zeta, 0.04, 20.0), e2 = pair_error(zeta, 0.02, 20.0);
    EXPECT_LT(e2, 1e-2) << "zeta " << zeta;
    if (zeta < 50.0) EXPECT_GT(e1 / e2, 1.8) << "zeta " << zeta << ": " << e1 << " " << e2;
    else EXPECT_LT(std::max(e1, e2), 0.25 / (zeta * zeta)) << "zeta " << zeta;
    std::printf("zeta %-4g max |x - exact|/u0: %.3e (omega dt 0.04), %.3e (0.02)\n", zeta, e1, e2);
  }
}

// The damped pair of pair_error at zeta = 0.1, stepped by implicit_damping to t = 5/omega, then
// forked (save, load) and the fork continued under another scheme by set_integrator to
// 20/omega: largest |x - exact| / u0 over the fork, exact from the fork's state.
double forked_pair_error(Scheme to, double omega_dt, Simulation* keep = nullptr) {
  constexpr double kY = 1e4, kXi0 = 0.01, kU0 = 0.5 * kXi0;
  const double m = std::numbers::pi, w = std::sqrt(2.0 * kY / m), G = 2.0 * 0.1 * w;
  SimulationConfig c;
  c.effects.gravity = false;
  c.contact.Y = kY;
  c.contact.gamma = 0.5 * G;
  c.integrator.scheme = kImp;
  c.integrator.dt = 0.0025 / w;
  Simulation s(c);
  s.add_wall_sphere({-(2.0 - kXi0), 0.0}, 1.0);
  s.add_wall_sphere({2.0 - kXi0, 0.0}, 1.0);
  s.add_sphere_grain({kU0, 0.0}, {0.0, 0.0}, 1.0, 1.0);
  EXPECT_TRUE(s.advance(2000).ok);
  Simulation f = Simulation::load(s.save());
  IntegratorConfig ic;
  ic.scheme = to;
  ic.dt = omega_dt / w;
  f.set_integrator(ic);
  EXPECT_EQ(f.dt(), ic.dt);
  EXPECT_EQ(f.config().integrator.scheme, to);
  // The exact motion from the fork's own state (x1, v1) at t1: the base's error is not the fork's.
  const double t1 = f.time(), x1 = f.x()[0], v1 = f.vx()[0], wd = w * std::sqrt(1.0 - 0.01);
  const auto from_fork = [&](double t) {
    const double u = t - t1;
    return std::exp(-0.5 * G * u) * (x1 * std::cos(wd * u) + (v1 + 0.5 * G * x1) / wd * std::sin(wd * u));
  };
  double worst = 0.0;
  while (f.time() < 20.0 / w) {
    EXPECT_TRUE(f.advance(1).ok);
    worst = std::max(worst, std::abs(f.x()[0] - from_fork(f.time())) / kU0);
  }
  const EnergyLedger e = f.energy();
  EXPECT_LT(std::abs(e.residual), 1e-3 * e.moved) << scheme_name(to);  // the books carried on across the switch
  if (keep) *keep = std::move(f);
  return worst;
}

TEST(SetIntegrator, AForkedStateFollowsTheAnalyticSolutionUnderEachScheme) {
  // The fork continues from the state under the new scheme, with that scheme's own error: below
  // 1e-2 of u0 at omega dt = 0.02 (as in DampedPair...), and shrinking with dt at least at
  // first order (>= 1.8x for half the step), so the switch adds no error of its own that a
  // smaller step would not remove. Measured e(0.02)/e(0.01): Verlet 4.02 and Gear 6 4.00 (second
  // order: their stored derivatives start again from the forces at the switch, a consistent
  // start), implicit_damping 1.97 (first, its backward-Euler damping).
  for (Scheme to : {Scheme::velocity_verlet, Scheme::gear6, kImp}) {
    const double e1 = forked_pair_error(to, 0.02), e2 = forked_pair_error(to, 0.01);
    std::printf("%s: fork error %.3e at omega dt 0.02, %.3e at 0.01\n", scheme_name(to).data(), e1, e2);
    EXPECT_LT(e1, 1e-2) << scheme_name(to);
    EXPECT_GT(e1 / e2, 1.8) << scheme_name(to) << ": " << e1 << " " << e2;
    if (to != kImp) {
      // Second order needs the consistent start: with the derivatives left at zero the fork was
      // first order (Verlet 1.87e-3 / 9.34e-4), 45x the error at 0.02.
      EXPECT_GT(e1 / e2, 3.5) << scheme_name(to) << ": " << e1 << " " << e2;
      EXPECT_LT(e1, 1e-4) << scheme_name(to);
    }
  }
}

TEST(SetIntegrator, AnAutoDtIsTheNewSchemesAndAnUnsupportedSchemeIsRefused) {
  Simulation f(SimulationConfig{});
  forked_pair_error(Scheme::velocity_verlet, 0.02, &f);
  IntegratorConfig ic;
  ic.scheme = Scheme::velocity_verlet;
  ic.safety = 0.25;
  f.set_integrator(ic);
  EXPECT_EQ(f.dt(), 0.25 * f.stability().dt_limit);
  EXPECT_EQ(f.dt_source(), "default");
  // A run with Cundall-Strack friction cannot go to implicit_damping: refused, state untouched.
  SimulationConfig c;
  c.integrator.scheme = Scheme::velocity_verlet;
  c.effects.friction = FrictionModel::cundall_strack;
  c.effects.rotation = true;
  Simulation s(c);
  s.add_wall_sphere({0.0, -1e5}, 1e5);
  s.add_sphere_grain({0.0, 1.0}, {1.0, 0.0}, 1.0, 1.0);
  ASSERT_TRUE(s.advance(10).ok);
  const double dt = s.dt();
  IntegratorConfig imp;
  imp.scheme = kImp;
  EXPECT_THROW(s.set_integrator(imp), std::invalid_argument);
  EXPECT_EQ(s.config().integrator.scheme, Scheme::velocity_verlet);
  EXPECT_EQ(s.dt(), dt);
  EXPECT_TRUE(s.advance(10).ok);
}

TEST(ImplicitDamping, LimitIsTheSpringsAloneAtAnyDamping) {
  // (omega dt)^2 <= 4 (1 + c^2)/(c (1 + c)), c = 1/(1 + gamma dt/2) (Jury's conditions on the
  // one-step matrix: determinant c^2, trace 1 + c^2 - c (1 + c) (omega dt)^2/2): at least 4, so
  // the undamped axis binds, 2/omega for every gamma.
  for (double q : {0.0, 0.01, 1.0, 140.0, 5000.0}) {
    EXPECT_NEAR(stable_dt(kImp, Corrector::velocity_dependent, 1.0, q) , 2.0, 2e-5) << q;
    EXPECT_LE(spectral_radius(kImp, Corrector::velocity_dependent, 1.999, 1.999 * q), 1.0 + kRoundoffTolerance) << q;
  }
  EXPECT_GT(spectral_radius(kImp, Corrector::velocity_dependent, 2.01, 0.0), 1.0 + 1e-3);
  // The measured boundary where damping is present: just inside and just outside it.
  for (double b : {0.5, 10.0, 300.0}) {
    const double cb = 1.0 / (1.0 + 0.5 * b), a = std::sqrt(4.0 * (1.0 + cb * cb) / (cb * (1.0 + cb)));
    EXPECT_LE(spectral_radius(kImp, Corrector::velocity_dependent, 0.999 * a, b), 1.0 + kRoundoffTolerance) << b;
    EXPECT_GT(spectral_radius(kImp, Corrector::velocity_dependent, 1.001 * a, b), 1.0 + 1e-6) << b;
  }
}

// Disks in free space (no walls, no gravity), random velocities, damped and frictional.
Simulation cloud(int threads, double gamma, FrictionModel fr, int n_side = 12) {
  SimulationConfig c;
  c.effects.gravity = false;
  c.effects.friction = fr;
  c.effects.rotation = fr != FrictionModel::none;
  c.contact.gamma = gamma;
  c.contact.gamma_s = 3e4;
  c.integrator.scheme = kImp;
  c.threads = threads;
  Simulation s(c);
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> U(-1.0, 1.0);
  for (int i = 0; i < n_side; ++i)
    for (int j = 0; j < n_side; ++j)
      s.add_sphere_grain({2.05 * i, 2.05 * j}, {2.0 * U(rng), 2.0 * U(rng)}, 0.8 + 0.2 * std::abs(U(rng)), 1.0);
  EXPECT_FALSE(s.prepare().has_value());
  return s;
}

TEST(ImplicitDamping, MomentumConservedToRoundOffInACollisionalGas) {
  // The solve only sets the pair forces; the kick applies them pairwise, so the momentum
  // moves by round-off (1e-13 of the momentum scale sum m|v|) whatever the solver's residual.
  for (FrictionModel fr : {FrictionModel::none, FrictionModel::haff_werner}) {
    Simulation s = cloud(1, 1.5e4, fr);
    auto momentum = [&] {
      double px = 0.0, py = 0.0, scale = 0.0;
      for (std::size_t i = 0; i < s.sphere_count(); ++i) {
        px += s.mass()[i] * s.vx()[i];
        py += s.mass()[i] * s.vy()[i];
        scale += s.mass()[i] * std::hypot(s.vx()[i], s.vy()[i]);
      }
      return std::array<double, 3>{px, py, scale};
    };
    const auto p0 = momentum();
    const auto st = s.advance(1500);
    ASSERT_TRUE(st.ok) << st.reason;
    const auto p1 = momentum();
    EXPECT_GT(s.solver_stats().cg_iterations, 0u);
    EXPECT_NEAR(p1[0], p0[0], 1e-13 * p0[2]) << friction_name(fr);
    EXPECT_NEAR(p1[1], p0[1], 1e-13 * p0[2]) << friction_name(fr);
    EXPECT_LT(p1[2], 0.9 * p0[2]);  // collisions happened and damped the motion
  }
}

TEST(ImplicitDamping, EnergyBooksCloseOnADampedCollisionalScene) {
  // Disks rained into a box under gravity, the paper's overdamped normal contact and
  // Haff-Werner friction. Dissipation is booked as the damping forces' work on the mean
  // velocity (v + v')/2, which is what the kick changes the kinetic energy by, exactly; what
  // is left is the midpoint rule on the elastic forces: per contact onset at most the
  // elastic energy of the half-step overlap, Y (v dt/2)^2/2 against the m v^2/2 of the
  // impact, i.e. (omega dt)^2/8 = 0.3 % of it at the default omega dt = 0.15. The books
  // close to below 1 % of the energy moved at the default dt and 4x better at dt/2.
  for (double f : {1.0, 0.5}) {
    SimulationConfig c;
    c.effects.friction = FrictionModel::haff_werner;
    c.effects.rotation = true;
    c.integrator.scheme = kImp;
    c.integrator.dt = default_dt(c) * f;
    Simulation s(c);
    add_box(s, 0.0, 20.0, 0.0, 40.0, 0.5);
    std::mt19937_64 rng(3);
    std::uniform_real_distribution<double> U(-1.0, 1.0);
    for (int k = 0; k < 60; ++k)
      s.add_sphere_grain({1.2 + 2.4 * (k % 8), 2.0 + 2.4 * (k / 8)}, {U(rng), U(rng)}, 0.8 + 0.2 * std::abs(U(rng)), 1.0);
    ASSERT_FALSE(s.prepare().has_value());
    double worst = 0.0;
    for (int k = 0; k < 40; ++k) {
      ASSERT_TRUE(s.advance(static_cast<std::uint64_t>(0.05 / s.dt())).ok);
      const EnergyLedger e = s.energy();
      worst = std::max(worst, std::abs(e.residual) / e.moved);
    }
    const EnergyLedger e = s.energy();
    EXPECT_GT(e.dissipated, 0.3 * e.moved);  // most of the fall was dissipated
    EXPECT_LT(worst, f == 1.0 ? 1e-2 : 2.5e-3) << "dt factor " << f;
    std::printf("dt factor %g: worst |residual|/moved %.3e, dissipated/moved %.3f, CG %llu its over %llu steps (max %llu/step, outer max %llu)\n", f,
                worst, e.dissipated / e.moved, static_cast<unsigned long long>(s.solver_stats().cg_iterations),
                static_cast<unsigned long long>(s.solver_stats().steps),
                static_cast<unsigned long long>(s.solver_stats().cg_max_per_step),
                static_cast<unsigned long long>(s.solver_stats().outer_max_per_step));
  }
}

TEST(ImplicitDamping, EnergyBooksCloseWhereContactsSlideAndOrbit) {
  // The first half kick's dashpot acts on the drift's gap change, a target that is no body's
  // velocity: booked against it, a fixed wall did work and a frictionless pair orbiting in
  // contact dissipated. Measured before the books used the wall's own normal velocity: the disk
  // sliding over a fixed disk from 30 to 45 deg (sliding_over_a_disk's scene) wall_work -0.0121,
  // residual 8.9e-4 of the energy moved; two disks orbiting in contact (no gravity, 1 T)
  // dissipated 0.130, residual 7.8e-3 of the energy moved. After: wall_work 0, residuals 1.5e-5
  // and 4.3e-6 (dissipated 5.7e-4 and 0.030). Bounds: no work by a fixed wall at all, and
  // residuals below 2e-4 of the energy moved: no contact opens or closes here, so the midpoint
  // rule's onset error (EnergyBooksCloseOnADampedCollisionalScene) is absent.
  {
    SimulationConfig c;
    c.integrator.scheme = kImp;
    c.integrator.safety = 0.25;
    c.gravity = {0.0, -9.81};
    Simulation s(c);
    s.add_wall_sphere({0.0, 0.0}, 1.0);
    const double th0 = std::numbers::pi / 6.0, d0 = 2.0 - std::numbers::pi * 9.81 * std::cos(th0) / c.contact.Y;
    s.add_sphere_grain({d0 * std::sin(th0), d0 * std::cos(th0)}, {0.0, 0.0}, 1.0, 1.0);
    ASSERT_FALSE(s.prepare().has_value());
    while (std::atan2(s.x()[0], s.y()[0]) < std::numbers::pi / 4.0 && s.time() < 10.0) ASSERT_TRUE(s.advance(1).ok);
    const EnergyLedger e = s.energy();
    EXPECT_EQ(e.wall_work, 0.0) << "a fixed wall does no work";
    EXPECT_LT(std::abs(e.residual), 2e-4 * e.moved) << "residual " << e.residual << " moved " << e.moved;
  }
  {
    SimulationConfig c;
    c.integrator.scheme = kImp;
    c.gravity = {0.0, 0.0};
    Simulation s(c);
    s.add_sphere_grain({-0.999, 0.0}, {0.0, 2.0}, 1.0, 1.0);
    s.add_sphere_grain({0.999, 0.0}, {0.0, -2.0}, 1.0, 1.0);
    ASSERT_FALSE(s.prepare().has_value());
    ASSERT_TRUE(s.advance(static_cast<std::uint64_t>(1.0 / s.dt())).ok);
    const EnergyLedger e = s.energy();
    EXPECT_LT(std::abs(e.residual), 2e-4 * e.moved) << "residual " << e.residual << " moved " << e.moved
                                                    << " dissipated " << e.dissipated;
  }
}

// A pyramid of equal disks (the paper's overdamped material) set down at zero overlap in the
// hollows of a floor of wall disks of the same size, each disk on two below (rows of 12, 11,
// ..., 5), neighbours in a row 2 % of a diameter apart: the pyramid creeps down to its static
// overlaps with no contact opening or closing, the regime of a slowly loaded pile. (Touching
// neighbours would each open or close at the first round-off, a choice a solve's last digits
// decide, and the runs would part by an overlap's size whatever the tolerance.)
Simulation creeping_pyramid(double solver_tolerance, FrictionModel fr) {
  SimulationConfig c;
  c.effects.friction = fr;
  c.effects.rotation = fr != FrictionModel::none;
  c.integrator.scheme = kImp;
  c.integrator.safety = 0.5;
  c.integrator.solver_tolerance = solver_tolerance;
  Simulation s(c);
  constexpr double r = 0.5, a = 2.04 * r;  // centre distance in a row
  constexpr double kPre = 2e-3;  // initial overlap of every contact between rows (L)
  const double rise = std::sqrt((2 * r - kPre) * (2 * r - kPre) - 0.25 * a * a);  // one row above the one below
  constexpr int kBase = 12, kRows = 8;
  for (int k = -2; k <= kBase + 2; ++k) s.add_wall_sphere({a * k, -r}, r);
  for (int j = 0; j < kRows; ++j)
    for (int i = 0; i < kBase - j; ++i)
      s.add_sphere_grain({0.5 * a + a * i + 0.5 * a * j, -r + rise * (j + 1)}, {0.0, 0.0}, r, 1.0);
  EXPECT_FALSE(s.prepare().has_value());
  return s;
}

TEST(ImplicitDamping, SolverToleranceBoundsTheDriftItAllows) {
  // solver_tolerance ends a solve once its residual, as a force per sphere, is below that
  // fraction of the sphere's weight. A force error f on a body moves it by at most f t^2 / (2 m)
  // from where it would be (each mode of the loaded, damped system responds less than a free
  // mass: 1 - cos x <= x^2 / 2), so the mass-weighted RMS distance between the loose run and
  // the tight one (relative criterion alone) stays below tol g t^2 / 2 at every t; taken twice
  // over, as the solve measures its residual in the grain-block norm and the floor in the
  // Jacobi norm. (Measured: about 1e-3 of that bound. Where contacts open or close, as in a
  // pile poured at zero overlap, runs that differ in any digit part by an overlap's size at each
  // onset whatever the tolerance; this scene has none.)
  constexpr double kTol = 1e-3, kG = 9.81;
  for (FrictionModel fr : {FrictionModel::none, FrictionModel::haff_werner}) {
    Simulation tight = creeping_pyramid(0.0, fr), loose = creeping_pyramid(kTol, fr);
    const auto stretch = static_cast<std::uint64_t>(0.05 / tight.dt());
    double rms = 0.0, bound = 0.0, creep = 0.0;
    for (int q = 0; q < 10; ++q) {
      ASSERT_TRUE(tight.advance(stretch).ok);
      ASSERT_TRUE(loose.advance(stretch).ok);
      double m_sum = 0.0, d2 = 0.0;
      creep = 0.0;
      for (std::size_t i = 0; i < tight.sphere_count(); ++i) {
        const double m = tight.mass()[i];
        m_sum += m;
        d2 += m * (std::pow(tight.x()[i] - loose.x()[i], 2) + std::pow(tight.y()[i] - loose.y()[i], 2));
        creep = std::max(creep, std::hypot(tight.vx()[i], tight.vy()[i]));
      }
      const double t = tight.time();
      rms = std::sqrt(d2 / m_sum);
      bound = 2.0 * 0.5 * kTol * kG * t * t;
      EXPECT_LT(rms, bound) << friction_name(fr) << " at t = " << t;
    }
    EXPECT_GT(creep, 1e-3) << friction_name(fr);  // still creeping at the end: the solves had work to do
    const auto its_tight = tight.solver_stats().cg_iterations, its_loose = loose.solver_stats().cg_iterations;
    // Without friction the floor ends the solves long before 1e-6 of their first residual. With
    // Haff-Werner the count is the secant iteration's (up to 4 solves a half kick), which the
    // loose solves' noise keeps from settling where contacts sit at the cap (measured over 0.5 T:
    // 14753 CG iterations at 1e-3, 3087 at 1e-4, 8701 at 0; docs/implicit.md, "The caps").
    if (fr == FrictionModel::none) {
      EXPECT_LT(2 * its_loose, its_tight) << friction_name(fr);
    } else {
      EXPECT_LT(its_loose, 2 * its_tight) << friction_name(fr);  // measured 13022 against 7725: held to it
    }
    std::printf("%.*s, solver_tolerance %g: RMS distance %.3e L (bound %.3e), CG iterations %llu against %llu\n",
                static_cast<int>(friction_name(fr).size()), friction_name(fr).data(), kTol, rms, bound, static_cast<unsigned long long>(its_loose),
                static_cast<unsigned long long>(its_tight));
  }
}

TEST(ImplicitDamping, CoulombCapHoldsOnASlidingDisk) {
  // A disk (R = 1, rho = 1) resting on a flat floor (one wall disk of radius 1e4) at its
  // static overlap m g / Y, sliding at u0 = 1 without spin. With the paper's gamma_s = 3e4
  // the viscous force gamma_s m |v_t| would be ~1e4 times the weight: the cap mu m g must hold
  // exactly. Sliding decelerates the centre by mu g and spins it up by 2 mu g / R until
  // v_t = 0 at u = 2 u0/3 (physics.md), reached at t* = u0/(3 mu g). Without rotation the
  // disk slides to rest at t = u0/(mu g). Tolerances: 1 % (the cap is held exactly at the
  // normal force of the half kick's start, which the overdamped normal contact keeps within
  // O(gamma dt) of the overlap's of the weight).
  constexpr double kR = 1e4, kMu = 0.5, kG = 9.81, kU0 = 1.0;
  for (bool rot : {true, false}) {
    SimulationConfig c;
    c.effects.friction = FrictionModel::haff_werner;
    c.effects.rotation = rot;
    c.contact.mu = kMu;
    c.integrator.scheme = kImp;
    c.integrator.dt = 2e-4;
    Simulation s(c);
    s.add_wall_sphere({0.0, -kR}, kR);
    const double m = std::numbers::pi, xi0 = m * kG / c.contact.Y;
    s.add_sphere_grain({0.0, 1.0 - xi0}, {kU0, 0.0}, 1.0, 1.0);
    ASSERT_FALSE(s.prepare().has_value());
    const double t_mid = 0.5 * kU0 / (3.0 * kMu * kG);
    ASSERT_TRUE(s.advance(static_cast<std::uint64_t>(t_mid / s.dt())).ok);
    const double decel = (kU0 - s.vx()[0]) / s.time();
    EXPECT_NEAR(decel, kMu * kG, 1e-2 * kMu * kG) << "rotation " << rot;
    if (rot) {
      EXPECT_NEAR(s.omega()[0], -2.0 * kMu * kG * s.time(), 1e-2 * 2.0 * kMu * kG * s.time());
      ASSERT_TRUE(s.advance(static_cast<std::uint64_t>(4.0 * t_mid / s.dt())).ok);
      EXPECT_NEAR(s.vx()[0], 2.0 * kU0 / 3.0, 1e-2 * kU0);
      EXPECT_NEAR(s.vx()[0], -s.omega()[0], 1e-3 * kU0);  // rolling: v_t = 0
    }
    EXPECT_LE(s.solver_stats().unconverged_solves, 0u);
  }
}

TEST(ImplicitDamping, SlidingFrictionOnAnInclineIsTheCoulombForce) {
  // A disk (R = 1, rho = 1) on a floor (a wall disk of radius 1e5, so the floor is flat to 1e-4
  // over the run) under gravity tilted by theta: an incline. Started at rest at the static overlap
  // of the normal load m g cos(theta), it slides once tan(theta) exceeds mu (3 mu with rotation:
  // a rolling disk needs m g sin(theta) / 3 of friction) and then accelerates at
  // g (sin(theta) - mu cos(theta)): Haff-Werner's cap mu |F_n| with the paper's gamma_s = 3e4,
  // whose viscous branch would hold the disk at a creep of g sin(theta) / gamma_s. Below mu it
  // sticks: it creeps at that speed. Tolerance on the acceleration: 1 % of the friction mu g
  // cos(theta); the cap is the normal force of the half kick's start, which differs from the
  // static load by the normal contact's creep, and the floor's curvature (v^2 / R = 5e-4 of g at
  // the end) is below it. At 0.5 of the limit too, where the bounded secant fixed point of before
  // held the disk at tan(theta) = 0.6 and put the friction 33 % over the cap at 2 with rotation.
  // At 0.5 the solve runs to solver_tolerance 1e-4: at the default 1e-3 its residual moves the
  // normal force, hence the cap, by up to 1.2 % at tan(theta) = 0.6 (measured: the acceleration
  // 0.791 against 0.841, and 0.820 before the drift's gap rate of every contact; docs/implicit.md),
  // which is the solve's error, not the law's.
  constexpr double kR = 1e5, kMu = 0.5, kG = 9.81;
  struct Case {
    double tan_theta;
    bool rot;
  };
  for (const Case cs : {Case{0.6, false}, Case{2.0, false}, Case{2.0, true}, Case{0.4, false}})
    for (double safety : {0.075, 0.5}) {
      const double th = std::atan(cs.tan_theta), gn = kG * std::cos(th), gt = kG * std::sin(th);
      SimulationConfig c;
      c.effects.friction = FrictionModel::haff_werner;
      c.effects.rotation = cs.rot;
      c.contact.mu = kMu;
      c.gravity = {gt, -gn};
      c.integrator.scheme = kImp;
      c.integrator.safety = safety;
      if (safety > 0.1) c.integrator.solver_tolerance = 1e-4;
      Simulation s(c);
      s.add_wall_sphere({0.0, -kR}, kR);
      const double m = std::numbers::pi;
      s.add_sphere_grain({0.0, 1.0 - m * gn / c.contact.Y}, {0.0, 0.0}, 1.0, 1.0);
      ASSERT_FALSE(s.prepare().has_value());
      const auto steps = [&](double t) { return static_cast<std::uint64_t>(t / s.dt()); };
      ASSERT_TRUE(s.advance(steps(0.2)).ok);
      const double t1 = s.time(), v1 = s.vx()[0];
      ASSERT_TRUE(s.advance(steps(0.8)).ok);
      const double a = (s.vx()[0] - v1) / (s.time() - t1);
      const std::string what = "tan(theta) " + std::to_string(cs.tan_theta) + (cs.rot ? " rotating" : "") +
                               ", safety " + std::to_string(safety);
      if (cs.tan_theta > (cs.rot ? 3.0 : 1.0) * kMu) {
        EXPECT_NEAR(a, gt - kMu * gn, 1e-2 * kMu * gn) << what;
        if (cs.rot) {
          EXPECT_NEAR(-s.omega()[0] / s.time(), 2.0 * kMu * gn, 2e-2 * kMu * gn) << what;
        }
      } else {
        EXPECT_NEAR(s.vx()[0], gt / c.contact.gamma_s, 0.1 * gt / c.contact.gamma_s) << what;  // creep
      }
      EXPECT_LE(s.solver_stats().unconverged_solves, 0u) << what;
    }
}

TEST(ImplicitDamping, LighterGrainAddedLaterLowersDtToTheSafetysFraction) {
  // A drum's first row of grains sets dt; a lighter grain poured later lowers the springs'
  // limit. implicit_damping re-derives dt there whenever dt would exceed safety x the new limit
  // (so a run asked for safety 0.25 runs at <= 0.25 of its limit: the paper drum ran at 0.77);
  // velocity Verlet keeps its first rule (re-derived only past the limit itself).
  for (const Scheme sch : {kImp, Scheme::velocity_verlet}) {
    SimulationConfig c;
    c.integrator.scheme = sch;
    c.integrator.safety = 0.25;
    c.gravity = {0.0, 0.0};
    c.contact.gamma = 1.0;  // the springs bound both schemes (on the paper's damping Verlet's limit is the dashpot's, mass-free)
    Simulation s(c);
    s.add_sphere_grain({0.0, 0.0}, {0.0, 0.0}, 2.0, 1.0);
    ASSERT_TRUE(s.advance(10).ok);
    const double dt0 = s.dt();
    EXPECT_DOUBLE_EQ(dt0, 0.25 * s.stability().dt_limit);
    s.add_sphere_grain({10.0, 0.0}, {0.0, 0.0}, 0.6, 1.0);  // 11x lighter: the limit falls 3.3x
    ASSERT_TRUE(s.advance(10).ok);
    const double f = s.dt() / s.stability().dt_limit;
    if (sch == kImp) {
      EXPECT_DOUBLE_EQ(f, 0.25);
    } else {
      EXPECT_EQ(s.dt(), dt0);  // 3.3 x 0.25 = 0.83 of its limit: not past it
      EXPECT_GT(f, 0.8);
    }
    s.add_sphere_grain({-10.0, 0.0}, {0.0, 0.0}, 1.0, 1.0);  // heavier again: dt is never raised
    const double dt1 = s.dt();
    ASSERT_TRUE(s.advance(10).ok);
    EXPECT_EQ(s.dt(), dt1);
  }
}

// Composite and round grains with Haff-Werner friction and rotation in a rotating drum,
// insertion and removal: everything the scheme supports at once.
// rotation: -1 = with the friction (the default), 0 or 1 = off or on.
Simulation busy(int threads, int grains_side, bool friction = true, int rotation = -1) {
  SimulationConfig c;
  c.integrator.scheme = kImp;
  c.threads = threads;
  c.effects.springs = true;
  c.effects.friction = friction ? FrictionModel::haff_werner : FrictionModel::none;
  c.effects.rotation = rotation < 0 ? friction : rotation == 1;
  c.effects.moving_walls = true;
  c.integrator.safety = 0.5;  // the paper's material (the defaults) at a large step
  Simulation s(c);
  constexpr double kSpacing = 4.2;  // composite grains reach 1.92 from their centre
  const double R = 0.75 * kSpacing * grains_side;
  const int motion = s.add_wall_motion({{0.0, 0.0}, -0.5});
  add_ring(s, {0.0, 0.0}, R, 0.5, motion);
  for (int i = 0; i < grains_side; ++i)
    for (int j = 0; j < grains_side; ++j) {
      const double x = kSpacing * (i - 0.5 * (grains_side - 1)), y = kSpacing * (j - 0.5 * (grains_side - 1));
      if (std::hypot(x, y) > R - 2.5) continue;
      // Thrown at each other (alternate rows up and down), so that contacts form in a few steps.
      const double vy = j % 2 ? -4.0 : 4.0;
      if ((i + j) % 3 == 0) s.add_sphere_grain({x, y}, {0.1, vy}, 0.9, 1.0);
      else s.add_composite_grain({x, y}, {0.0, vy}, 2.0, 0.5, 0.3 * (i + j), 1.0);
    }
  EXPECT_FALSE(s.prepare().has_value());
  return s;
}

void run_events(Simulation& s, std::uint64_t from, std::uint64_t to) { run_with_events(s, from, to, {0.3, 2.0}); }

TEST(ImplicitDamping, CheckpointAndResumeBitForBit) {
  // With and without friction: the frictionless step keeps the first solve's grain blocks for
  // the second, and a resumed run, whose list is built at its load, rebuilds it at other steps
  // than the run it resumed (k = 50 and 300 parted when a rebuild made the second solve invert
  // them again); and its first solve starts from the last step's v_1/2, which the checkpoint
  // carries (version 8; a grain removed at step 100 or added at 150 starts it cold).
  const std::uint64_t N = 400;
  // Rotation without friction too: the checkpoint's v_1/2 then carries u = r omega.
  for (auto [friction, rotation] : {std::pair{true, -1}, std::pair{false, -1}, std::pair{false, 1}}) {
    Simulation a = busy(1, 6, friction, rotation);
    run_events(a, 0, N);
    for (std::uint64_t k : {std::uint64_t{50}, std::uint64_t{100}, std::uint64_t{120}, std::uint64_t{300}}) {
      Simulation b = busy(1, 6, friction, rotation);
      run_events(b, 0, k);
      Simulation c = Simulation::load(b.save());
      run_events(c, k, N);
      EXPECT_TRUE(same_state(a, c)) << "k = " << k << " friction " << friction << " rotation " << rotation;
      const EnergyLedger ea = a.energy(), ec = c.energy();
      EXPECT_EQ(std::memcmp(&ea, &ec, sizeof(EnergyLedger)), 0) << "k = " << k << " friction " << friction;
      EXPECT_TRUE(a.save() == c.save()) << "k = " << k << " friction " << friction << " rotation " << rotation;
    }
  }
}

TEST(ImplicitDamping, SameResultOnOneTwoAndThreeThreads) {
  // Above 2000 spheres, where every loop of the step and the solver goes parallel (from 384
  // grains and 1000 spheres); CG's dot products are summed per block of grains in block order.
  Simulation a = busy(1, 30), b = busy(2, 30), c = busy(3, 30);
  ASSERT_GT(a.sphere_count(), 2000u);
  for (Simulation* s : {&a, &b, &c}) ASSERT_TRUE(s->advance(120).ok);
  std::printf("%zu spheres, %zu contacts, CG %llu iterations in 120 steps\n", a.sphere_count(), a.contact_count(),
              static_cast<unsigned long long>(a.solver_stats().cg_iterations));
  EXPECT_GT(a.contact_count(), 300u);
  EXPECT_TRUE(same_state(a, b));
  EXPECT_TRUE(same_state(a, c));
  EXPECT_EQ(a.energy().dissipated, b.energy().dissipated);
  EXPECT_EQ(a.energy().dissipated, c.energy().dissipated);
  EXPECT_EQ(a.solver_stats().cg_iterations, b.solver_stats().cg_iterations);
}

TEST(ImplicitDamping, CheckpointWithAGrainLargerThanTheSolvesBlockIsRefused) {
  // The grain blocks (kMaxGrainBlock = 5 spheres x 3) and the per-grain force arrays hold at
  // most GrainInfo::kMaxSpheres spheres. The builders make 1 or 5; the one other way a grain
  // table reaches the step is a checkpoint, which load() checks: a grain's count rewritten in
  // the blob (6 for a composite grain, 5 or 0 for a round one) is refused, not stepped.
  SimulationConfig c;
  c.integrator.scheme = kImp;
  Simulation s(c);
  s.add_sphere_grain({0.0, 0.0}, {0.0, 0.0}, 1.0, 1.0);
  s.add_composite_grain({5.0, 0.0}, {0.0, 0.0}, 2.0, 0.5, 0.0, 1.0);
  s.add_sphere_grain({10.0, 0.0}, {0.0, 0.0}, 1.0, 1.0);
  ASSERT_FALSE(s.prepare().has_value());
  const std::vector<std::uint8_t> blob = s.save();
  EXPECT_NO_THROW(Simulation::load(blob));
  // The image put_grains writes: the fields at their offsets, padding zero.
  auto image = [](const GrainInfo& g) {
    std::array<std::uint8_t, sizeof(GrainInfo)> im{};
    std::memcpy(im.data() + offsetof(GrainInfo, id), &g.id, sizeof g.id);
    std::memcpy(im.data() + offsetof(GrainInfo, composite), &g.composite, sizeof g.composite);
    std::memcpy(im.data() + offsetof(GrainInfo, first_sphere), &g.first_sphere, sizeof g.first_sphere);
    std::memcpy(im.data() + offsetof(GrainInfo, sphere_count), &g.sphere_count, sizeof g.sphere_count);
    return im;
  };
  struct Edit {
    GrainInfo grain;
    std::uint32_t count;
  };
  for (const Edit e : {Edit{{1, true, 1, 5}, 6}, Edit{{1, true, 1, 5}, 4}, Edit{{2, false, 6, 1}, 5}, Edit{{0, false, 0, 1}, 0}}) {
    const auto im = image(e.grain);
    const auto at = std::search(blob.begin(), blob.end(), im.begin(), im.end());
    ASSERT_NE(at, blob.end()) << "grain " << e.grain.id;
    std::vector<std::uint8_t> bad = blob;
    std::memcpy(bad.data() + (at - blob.begin()) + offsetof(GrainInfo, sphere_count), &e.count, sizeof e.count);
    EXPECT_THROW(Simulation::load(bad), std::runtime_error) << "grain " << e.grain.id << " with " << e.count << " spheres";
  }
}

TEST(ImplicitDamping, RefusesWhatItsSolveDoesNotCover) {
  SimulationConfig c;
  c.integrator.scheme = kImp;
  c.effects.friction = FrictionModel::cundall_strack;
  c.effects.rotation = true;
  EXPECT_THROW(Simulation{c}, std::invalid_argument);
  c.effects.friction = FrictionModel::none;
  c.contact.clip_attractive = true;
  EXPECT_THROW(Simulation{c}, std::invalid_argument);
  c.contact.clip_attractive = false;
  c.integrator.tolerance = 1e-3;
  Simulation s(c);
  s.add_sphere_grain({0, 0}, {0, 0}, 1.0, 1.0);
  const auto err = s.prepare();
  ASSERT_TRUE(err.has_value());
  EXPECT_NE(err->find("tolerance"), std::string::npos);
}

// A disk (R = 1, rho = 1) thrown at v0 = 3 onto a flat floor from a gap of 0.01, on the paper's
// material (the defaults: Y = 1e4, gamma = 1.5e4), no friction: its overlap 1 T later.
double overlap_after_drop(Scheme scheme, double safety, bool hertz = false) {
  constexpr double kR = 1e4;
  SimulationConfig c;
  c.integrator.scheme = scheme;
  c.integrator.safety = safety;
  if (hertz) c.contact.normal_law = "hertz";
  Simulation s(c);
  s.add_wall_sphere({0.0, -kR}, kR);
  s.add_sphere_grain({0.0, 1.01}, {0.0, -3.0}, 1.0, 1.0);
  EXPECT_FALSE(s.prepare().has_value());
  EXPECT_TRUE(s.advance(static_cast<std::uint64_t>(1.0 / s.dt())).ok);
  return 1.0 - s.y()[0];
}

TEST(ImplicitDamping, ContactOnsetLeavesNoOverlapTheDashpotWouldHaveStopped) {
  // A contact that began inside a step used to get its dashpot only at the next half kick, after
  // the drift had taken it v_n dt deep (up to 0.027 here, nine times the static overlap
  // m g / Y = 3.1e-3), where velocity Verlet's dashpot stops it within v0 m / (gamma m) = 2e-4.
  // The paper's dashpot is overdamped, so that overlap relaxed only over gamma m / Y = 4.7 T:
  // measured 1 T after the impact, 0.0079 against Verlet's 0.00076 (it fell to 0.0023, 0.0017,
  // 0.0009 at safety 0.08, 0.025, 0.008). The speculative dashpot of the first half kick stops
  // the pair at the contact: now 0.00074, 0.00071, 0.00080 at safety 0.25, 0.08, 0.025.
  // Tolerance 10 % of the reference: what is left is the creep's O(dt) phase, those 3-7 %.
  const double ref = overlap_after_drop(Scheme::velocity_verlet, 0.25);
  const double imp = overlap_after_drop(kImp, 0.25);
  EXPECT_NEAR(imp, ref, 0.1 * ref) << "implicit " << imp << " verlet " << ref;
}

// Haff-Werner disks with rotation beside a turning wall: the setting of the two ring tests below.
SimulationConfig turning_wall_config(Scheme scheme, double safety) {
  SimulationConfig c;
  c.integrator.scheme = scheme;
  c.integrator.safety = safety;
  c.effects.friction = FrictionModel::haff_werner;
  c.effects.rotation = true;
  c.effects.moving_walls = true;
  return c;
}

// One unit disk (R = 1, rho = 1, the paper's material, Haff-Werner friction, rotation) set at
// (0, -4.9) into a ring of wall disks (R = 6, r_w = 0.5) turning at Omega = 0.2: the ring
// carries it; its largest overlap (fraction of r_w) at t = 3 T, still creeping towards its
// static value over gamma m / Y = 4.7 T.
double overlap_on_turning_ring(Scheme scheme, double safety) {
  Simulation s(turning_wall_config(scheme, safety));
  const int motion = s.add_wall_motion({{0.0, 0.0}, 0.2});
  add_ring(s, {0.0, 0.0}, 6.0, 0.5, motion);
  s.add_sphere_grain({0.0, -4.9}, {0.0, 0.0}, 1.0, 1.0);
  EXPECT_FALSE(s.prepare().has_value());
  EXPECT_TRUE(s.advance(static_cast<std::uint64_t>(std::llround(3.0 / s.dt()))).ok);
  return s.max_overlap_fraction();
}

TEST(ImplicitDamping, TurningWallCarriesADiskAtVelocityVerletsOverlap) {
  // The first half kick's dashpot used to act on n . (v* - v_wall(t)). The wall turns on an arc
  // while the drift moves the disk on a straight line: for a disk the wall carries that closes
  // the gap by (Omega dt)^2 |r . n| / 2 a step, which the overdamped dashpot took as a normal
  // force error of gamma m Omega^2 |r . n| dt / 2 = 28 (the disk's weight is 31) at safety
  // 0.25. Measured at 3 T: velocity Verlet 0.00288; implicit_damping 0.0062, 0.0040, 0.0032
  // at safety 0.25, 0.08, 0.025 (first order in dt); with the dashpot on the gap's change
  // over the step (the wall at its end position) 0.00283, 0.00299, 0.00287. Tolerance 10 %
  // of Verlet's: what is left is 2-4 %, the old error at 0.25 was 115 % (and 11 % at 0.025).
  const double ref = overlap_on_turning_ring(Scheme::velocity_verlet, 0.25);
  const double imp = overlap_on_turning_ring(kImp, 0.25);
  EXPECT_NEAR(imp, ref, 0.1 * ref) << "implicit " << imp << " verlet " << ref;
}

// A unit disk (R = 1, rho = 1, the paper's material, no rotation) sliding from rest at 30 deg off
// the top of a fixed wall disk of R = 1 under g = 9.81, frictionless or with Haff-Werner friction
// (mu = 0.5); its overlap and speed as it passes `at_deg` (frictionless it leaves the wall near
// 54.7 deg, where cos = 2/3 cos 30).
struct Slide {
  double overlap, speed;
};
Slide sliding_over_a_disk(Scheme scheme, double safety, double at_deg, bool friction) {
  SimulationConfig c;
  c.integrator.scheme = scheme;
  c.integrator.safety = safety;
  c.gravity = {0.0, -9.81};
  if (friction) c.effects.friction = FrictionModel::haff_werner, c.contact.mu = 0.5;
  Simulation s(c);
  s.add_wall_sphere({0.0, 0.0}, 1.0);
  const double th0 = std::numbers::pi / 6.0;
  const double d0 = 2.0 - std::numbers::pi * 9.81 * std::cos(th0) / c.contact.Y;  // the static overlap
  s.add_sphere_grain({d0 * std::sin(th0), d0 * std::cos(th0)}, {0.0, 0.0}, 1.0, 1.0);
  EXPECT_FALSE(s.prepare().has_value());
  const double at = at_deg * std::numbers::pi / 180.0;
  while (std::atan2(s.x()[0], s.y()[0]) < at && s.time() < 20.0) EXPECT_TRUE(s.advance(1).ok);
  return {2.0 - std::hypot(s.x()[0], s.y()[0]), std::hypot(s.vx()[0], s.vy()[0])};
}

TEST(ImplicitDamping, DiskSlidingOverACurvedContactKeepsVerletsOverlap) {
  // The straight drift of a disk sliding over another at v_t opens their gap by v_t^2 dt^2 /
  // (2 d) a step. The first half kick's dashpot on n . v* did not see it, and the overdamped
  // dashpot (gamma h = 27 at safety 0.25) turned it into a pull of gamma m v_t^2 dt / (2 d):
  // measured at 46 and 50 deg, Verlet 0.00262, 0.00260; before 0.00119, 0.00059 at safety 0.25
  // and apart (-0.00025, -0.00033) at 0.5. With the dashpot on the drift's gap change
  // 0.00259, 0.00256 and 0.00250, 0.00244. Its speed was right before too (the error is in the
  // contact's geometry, not its impulse). Tolerance 10 % of Verlet's: what is left is 1-6 %,
  // first order in dt; the old error was 55-125 %.
  for (const double at : {46.0, 50.0}) {
    const double ref = sliding_over_a_disk(Scheme::velocity_verlet, 0.25, at, false).overlap;
    for (const double safety : {0.25, 0.5}) {
      const double imp = sliding_over_a_disk(kImp, safety, at, false).overlap;
      EXPECT_NEAR(imp, ref, 0.1 * ref) << "at " << at << " deg, safety " << safety << ": implicit " << imp
                                       << " verlet " << ref;
    }
  }
}

TEST(ImplicitDamping, DiskSlidingWithFrictionOverACurvedContactKeepsVerletsSpeed) {
  // The caps were read from each half kick's start velocity. At x' that is v_1/2, the chord's
  // velocity, whose component along the turned normal is a separation v^2 dt / d; the overdamped
  // dashpot (c_n dt / m ~ 2 gamma h = 54 at safety 0.25) made it a cap of many weights, and the
  // disk was braked to a terminal speed. Speed at 60 deg: Verlet 2.9625 (at 0.25 and 0.1 of its
  // limit alike); before 0.834, 1.345, 2.494 at safety 0.25, 0.1, 0.025 (0.954, 1.482, 2.591 with
  // the first half kick's dashpot on the drift's gap change); with the second half kick's cap
  // from the first's normal force 2.9557, 2.9574, 2.9721, 2.9635 at 0.5, 0.25, 0.1, 0.025 (with
  // it read from the overlap's change over the drift, 83ed099: 2.9465, 3.0523, 2.9797, 2.9669).
  // Tolerance 2 % of Verlet's: what is left is within 0.4 %, the error was 68-77 %.
  const double ref = sliding_over_a_disk(Scheme::velocity_verlet, 0.25, 60.0, true).speed;
  for (const double safety : {0.5, 0.25, 0.1}) {
    const double imp = sliding_over_a_disk(kImp, safety, 60.0, true).speed;
    EXPECT_NEAR(imp, ref, 0.02 * ref) << "safety " << safety << ": implicit " << imp << " verlet " << ref;
  }
}

// A Haff-Werner disk (R = 1, rho = 1, mu = 0.5, rotation) set down at v_t on the top of a fixed
// wall disk of R = 1, `gap` above it, under g = 9.81: its spin, speed and overlap at the first
// step's end at or past t, and that time.
struct Landing {
  double spin, speed, overlap, t;  // overlap < 0: a gap
};
Landing landing_on_a_disk(Scheme scheme, double safety, double vt, double gap, double t,
                          FrictionModel friction = FrictionModel::haff_werner) {
  SimulationConfig c;
  c.integrator.scheme = scheme;
  c.integrator.safety = safety;
  c.gravity = {0.0, -9.81};
  c.effects.friction = friction;
  c.effects.rotation = friction != FrictionModel::none;
  c.contact.mu = 0.5;
  Simulation s(c);
  s.add_wall_sphere({0.0, 0.0}, 1.0);
  s.add_sphere_grain({0.0, 2.0 + gap}, {vt, 0.0}, 1.0, 1.0);
  EXPECT_FALSE(s.prepare().has_value());
  while (s.time() < t) EXPECT_TRUE(s.advance(1).ok);
  return {c.effects.rotation ? s.omega()[0] : 0.0, std::hypot(s.vx()[0], s.vy()[0]), 2.0 - std::hypot(s.x()[0], s.y()[0]), s.time()};
}

TEST(ImplicitDamping, DiskLandingWhileSlidingTakesItsFriction) {
  // A pair apart at x is a speculative slot of the first half kick: its dashpot stops the
  // approach n . v* + gap / dt. Over the straight drift a disk sliding over a curved partner at
  // v_t also opens the gap by v_t^2 dt^2 / (2 d), which the slot did not see: at v_t = 3 it was
  // left apart at x' (a gap of 9e-5 at safety 0.25, 3.6e-4 at 0.5) every step, its weight
  // carried by the speculative dashpot, which has no friction, so it slid on without spin (0
  // against Verlet's -0.5605 at t = 0.1, speed 3.074 against 2.791): a sphere that lands while
  // sliding stayed frictionless (docs/implicit.md, "Landing while sliding"). With Haff-Werner
  // friction the slot now damps the drift's gap change, as a touching contact's does: spin
  // -0.5412, -0.5205 at safety 0.25, 0.5 (gap 1e-9), -0.5387,
  // -0.5188 (gap 1e-3). Tolerance 15 % of Verlet's spin: what is left is 3.5-7 %, first order in
  // dt (the slot's first half kick carries no friction); the error was 100 %. The speed within 2 %
  // (0.4-0.7 % left; it was 10 % off).
  for (const double gap : {1e-9, 1e-3})
    for (const double safety : {0.25, 0.5}) {
      const Landing imp = landing_on_a_disk(kImp, safety, 3.0, gap, 0.1);
      // Verlet to the implicit run's end (its step overshoots 0.1 by up to a step, 0.3 % here).
      const Landing ref = landing_on_a_disk(Scheme::velocity_verlet, 0.25, 3.0, gap, imp.t);
      EXPECT_NEAR(imp.spin, ref.spin, 0.15 * std::abs(ref.spin))
          << "gap " << gap << ", safety " << safety << ": implicit " << imp.spin << " verlet " << ref.spin;
      EXPECT_NEAR(imp.speed, ref.speed, 0.02 * ref.speed)
          << "gap " << gap << ", safety " << safety << ": implicit " << imp.speed << " verlet " << ref.speed;
      EXPECT_GT(imp.overlap, 0.0) << "gap " << gap << ", safety " << safety << ": the disk hovers";
    }
}

TEST(ImplicitDamping, FrictionlessDiskLandingWhileSlidingKeepsTheLinearSlot) {
  // The same landing without friction: the slot keeps n . v* + gap / dt (the drift's gap rate
  // is added to slots with Haff-Werner friction only, implicit_step.cpp), so the disk stays
  // apart at x' (-8.8e-5 and -3.6e-4 at safety 0.25 and 0.5), its weight carried by the slot's
  // dashpot, and with no friction to lose its speed is Verlet's: 3.07403 and 3.07372 against
  // 3.07419, within 1.5e-4. Tolerance 1e-3: 6x that, and a hundredth of the frictional disk's
  // 10 % error before the mend. The gap's sign pins the choice (the term on every slot, as on branch
  // landing-fix, brings the disk into contact).
  for (const double safety : {0.25, 0.5}) {
    const Landing imp = landing_on_a_disk(kImp, safety, 3.0, 1e-9, 0.1, FrictionModel::none);
    const Landing ref = landing_on_a_disk(Scheme::velocity_verlet, 0.25, 3.0, 1e-9, imp.t, FrictionModel::none);
    EXPECT_NEAR(imp.speed, ref.speed, 1e-3 * ref.speed) << "safety " << safety << ": implicit " << imp.speed << " verlet " << ref.speed;
    EXPECT_LT(imp.overlap, 0.0) << "safety " << safety << ": the frictionless slot took the drift's gap rate";
  }
}

// A Haff-Werner disk (R = 1, rho = 1, mu = 0.5, rotation, the paper's material) thrown along a
// row of fixed unit wall disks 2 apart (a heap's bumpy flank) tilted by alpha, from 0.3 above the
// first valley at v0 = 8 down the row: the x of the valley it ends in at t = 6 (or beyond the
// row's end at x = 40).
double runout_on_a_bumpy_row(Scheme scheme, double safety, double alpha_deg) {
  SimulationConfig c;
  c.integrator.scheme = scheme;
  c.integrator.safety = safety;
  const double a = alpha_deg * std::numbers::pi / 180.0;
  c.gravity = {9.81 * std::sin(a), -9.81 * std::cos(a)};
  c.effects.friction = FrictionModel::haff_werner;
  c.effects.rotation = true;
  c.contact.mu = 0.5;
  Simulation s(c);
  for (int i = -2; i <= 20; ++i) s.add_wall_sphere({2.0 * i, 0.0}, 1.0);
  s.add_sphere_grain({1.0, std::sqrt(3.0) + 0.3}, {8.0, 0.0}, 1.0, 1.0);
  EXPECT_FALSE(s.prepare().has_value());
  while (s.time() < 6.0 && s.x()[0] < 40.0) EXPECT_TRUE(s.advance(1).ok);
  return s.x()[0];
}

TEST(ImplicitDamping, DiskThrownDownABumpyRowStopsWithinABumpOfVerlet) {
  // Without the drift's gap rate in the frictional slot a disk that lands while sliding hovers
  // frictionless over the bumps: at safety 0.25 it ended 2 and 3 bumps further than Verlet at 5
  // and 15 deg and left this row at 25 deg. With it, 1 bump short at each alpha. (A throwaway
  // driver on a row 200 bumps long, to t = 40: without it at 0.25 the disk at 25 deg flew at
  // 245 L/T, at 0.5 it ended 6 and 42 bumps further and flew; with it 1, 1 and 2 short at 0.5;
  // at 0.02-0.1 of the limit both builds end within a bump of Verlet: docs/implicit.md.)
  // The runout comes in bumps of 2 R, so the tolerance is one bump (2.5: valleys lie 2 apart).
  for (const double alpha : {5.0, 15.0, 25.0}) {
    const double ref = runout_on_a_bumpy_row(Scheme::velocity_verlet, 0.25, alpha);
    const double imp = runout_on_a_bumpy_row(kImp, 0.25, alpha);
    EXPECT_NEAR(imp, ref, 2.5) << "alpha " << alpha << ": implicit " << imp << ", verlet " << ref;
  }
}

// A Haff-Werner disk (R = 1, rho = 1, mu = 0.5, rotation) thrown at (5, -1) onto a flat floor
// (a wall disk of radius 1e5) from a gap of 0.1237 that no step divides: its slip v_x + w R at
// t = 0.2, after the impact (at t = 0.11) and before it rolls (t = 0.3).
double slip_after_impact(Scheme scheme, double safety) {
  SimulationConfig c;
  c.integrator.scheme = scheme;
  c.integrator.safety = safety;
  c.gravity = {0.0, -9.81};
  c.effects.friction = FrictionModel::haff_werner;
  c.effects.rotation = true;
  c.contact.mu = 0.5;
  Simulation s(c);
  s.add_wall_sphere({0.0, -1e5}, 1e5);
  s.add_sphere_grain({0.0, 1.1237}, {5.0, -1.0}, 1.0, 1.0);
  EXPECT_FALSE(s.prepare().has_value());
  while (s.time() < 0.2) EXPECT_TRUE(s.advance(1).ok);
  return s.vx()[0] + s.omega()[0];
}

TEST(ImplicitDamping, ImpactLeavesTheSlipCoulombsImpulseLeaves) {
  // An impact's friction impulse is at most mu times its normal impulse. The second half kick's
  // cap used to read the start velocity at x', where the pair still approaches at about gap / dt
  // (the first half kick's speculative dashpot stops it): mu c_n gap / dt, many times the
  // impulse, and every impact stopped the slip at once (slip 0 at every safety from 0.025 to
  // 0.5). The cap is now mu times the normal force the first half kick applied. Measured slip at
  // t = 0.2: Verlet 0.5580 (0.25 and 0.1 of its limit alike); implicit_damping 0.7119, 0.6190,
  // 0.5722, 0.5558 at safety 0.5, 0.25, 0.1, 0.025 (first order in dt). Tolerance 15 % of
  // Verlet's at 0.25 and 0.1: 11 % and 2.5 % are left, the error was 100 %.
  const double ref = slip_after_impact(Scheme::velocity_verlet, 0.25);
  for (const double safety : {0.25, 0.1}) {
    const double imp = slip_after_impact(kImp, safety);
    EXPECT_NEAR(imp, ref, 0.15 * ref) << "safety " << safety << ": implicit " << imp << " verlet " << ref;
  }
}

TEST(ImplicitDamping, ContactOnsetUnderHertzTakesTheDashpotOfTheOverlapItWouldReach) {
  // Hertz's damping sqrt(xi) gamma_n m_eff is zero at xi = 0, so a speculative dashpot taken at
  // the contact (xi = 0) was none: the drift took the pair v_n dt deep as before the speculative
  // dashpot, and the overdamped contact (gamma_n = 1.5e5: sqrt(xi) gamma_n = 8e3 at xi = 3e-3)
  // held it. The speculative dashpot is now the law's at the overlap the drift at the present
  // velocity would reach. The drop of ContactOnset..., Hertz's defaults, overlap 1 T later:
  // Verlet 0.00224; implicit before 0.0074 at safety 0.25 (0.0027, 0.0024 at 0.08, 0.025), now
  // 0.00201, 0.00213, 0.00237. Tolerance 15 %: the pair now meets at rest at the contact, where
  // Verlet's, with no damping at first touch, goes in by about (1.5 v0 / gamma_n)^(2/3) = 1e-3
  // before it creeps (-10 % at 0.25, +6 % at 0.025).
  const double ref = overlap_after_drop(Scheme::velocity_verlet, 0.25, true);
  for (double safety : {0.25, 0.025}) {
    const double imp = overlap_after_drop(kImp, safety, true);
    EXPECT_NEAR(imp, ref, 0.15 * ref) << "safety " << safety << ": implicit " << imp << " verlet " << ref;
  }
}

// The frictionless, non-rotating path (fig. 2's): the grain blocks kept across the step's solves,
// the speculative set's loop, the composite grain's unrolled 10 x 10 block; with 384-700 grains,
// where the team's shares are a block and a partial one (implicit_solve.hpp, share_start).
TEST(ImplicitDamping, FrictionlessCompositeGrainsSameOnOneAndTwoThreads) {
  Simulation a = busy(1, 24, false), b = busy(2, 24, false);
  ASSERT_GE(a.grains().size(), 384u);
  ASSERT_LE(a.grains().size(), 700u);
  ASSERT_GT(a.sphere_count(), 1000u);
  for (Simulation* s : {&a, &b}) ASSERT_TRUE(s->advance(120).ok);
  EXPECT_GT(a.contact_count(), 300u);
  EXPECT_TRUE(same_state(a, b));
  EXPECT_EQ(a.energy().dissipated, b.energy().dissipated);
  EXPECT_EQ(a.solver_stats().cg_iterations, b.solver_stats().cg_iterations);
}

// The speculative set is settled in blocks of grains like the rest of the step: the same bits on
// 1 and 2 threads where the blocks run in parallel (above 2000 spheres here), with contacts beginning.
TEST(ImplicitDamping, SpeculativeDashpotSameOnOneAndTwoThreads) {
  Simulation a = cloud(1, 1.5e4, FrictionModel::haff_werner, 48), b = cloud(2, 1.5e4, FrictionModel::haff_werner, 48);
  ASSERT_GT(a.sphere_count(), 2000u);
  for (Simulation* s : {&a, &b}) ASSERT_TRUE(s->advance(60).ok);
  EXPECT_GT(a.contact_count(), 100u);  // contacts began during the run: speculative pairs were settled
  EXPECT_TRUE(same_state(a, b));
  EXPECT_EQ(a.energy().dissipated, b.energy().dissipated);
}

// Twelve frictional disks (R uniform on [0.6, 1.5], seed 5, the paper's material) let fall into
// a ring of wall disks (R = 8, r_w = 0.4) turning at Omega = 0.5: the ring carries them up and
// wedges them. Largest overlap over 5 T (fraction of the smaller radius).
double wedged_in_turning_ring(Scheme scheme, double safety, unsigned seed = 5) {
  Simulation s(turning_wall_config(scheme, safety));
  const int motion = s.add_wall_motion({{0.0, 0.0}, 0.5});
  add_ring(s, {0.0, 0.0}, 8.0, 0.4, motion);
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> U(0.0, 1.0);
  for (int k = 0; k < 12; ++k)
    s.add_sphere_grain({-5.0 + 3.2 * (k % 4), -4.0 + 3.2 * (k / 4)}, {0.0, 0.0}, 0.6 + 0.9 * U(rng), 1.0);
  EXPECT_FALSE(s.prepare().has_value());
  double worst = 0.0;
  const auto chunk = static_cast<std::uint64_t>(0.1 / s.dt());
  while (s.time() < 5.0) {
    EXPECT_TRUE(s.advance(chunk).ok);
    worst = std::max(worst, s.max_overlap_fraction());
  }
  return worst;
}

TEST(ImplicitDamping, KickKeepsTheFrictionTheSolveHadOnWedgedDisks) {
  // Where the bound of 4 outer solves ends Haff-Werner's fixed point unsettled, the law's friction
  // at v* differs from the secant force the last solve had; applying the law made the drift's
  // v_1/2 differ from the v* the normal dashpots were solved with, and the overdamped dashpot
  // (gamma h = 27 at safety 0.25) turned that into normal forces that pressed wedged disks into
  // the wall (docs/implicit.md, "The turning wall"). Measured on seed 5: velocity Verlet 0.0139;
  // the law applied 0.144; the solve's force 0.0174. The maximum over a chaotic run of frictional
  // disks is a noisy measure (seeds 1-6: Verlet 0.0139-0.0267, implicit_damping at 0.25 of 83ed099 within
  // -13 % to +53 % of it seed by seed), so the test takes the mean over seeds 1-4 (Verlet 0.0205,
  // implicit_damping 0.0237 with the caps of "The straight drift and the caps") and bounds it at 1.4x
  // Verlet's: the error it guards against was 10x.
  double ref = 0.0, imp = 0.0;
  for (unsigned seed : {1u, 2u, 3u, 4u}) {
    ref += wedged_in_turning_ring(Scheme::velocity_verlet, 0.25, seed) / 4.0;
    imp += wedged_in_turning_ring(kImp, 0.25, seed) / 4.0;
  }
  EXPECT_LT(imp, 1.4 * ref) << "implicit " << imp << " verlet " << ref;
}

}  // namespace

// Two disks approaching head on (no gravity, the paper's material, frictionless), each 3 dt
// of the gap a step: the list (skin 0.2) is rebuilt every few steps, and a list built a step or
// two ago can lack the pair that this step's drift closes, which a list built now holds. The
// first half kick's speculative dashpot looks for such pairs in the list, so a run resumed from
// a checkpoint (its list built at its load) at any step of the approach must still give the
// same bits. Before the list was rebuilt for the drift's reach, 6 of these resume points parted.
TEST(ImplicitDamping, FastApproachResumedAtAnyStepIsTheSameBits) {
  auto make = [] {
    SimulationConfig c;
    c.effects.gravity = false;
    c.integrator.scheme = kImp;
    c.integrator.safety = 0.5;
    Simulation s(c);
    s.add_sphere_grain({0.0, 0.0}, {3.0, 0.0}, 1.0, 1.0);
    s.add_sphere_grain({2.66, 0.0}, {-3.0, 0.0}, 1.0, 1.0);
    EXPECT_FALSE(s.prepare().has_value());
    return s;
  };
  Simulation a = make();
  const std::uint64_t N = 120;
  const StepStatus st = a.advance(N);
  ASSERT_TRUE(st.ok) << st.reason;
  EXPECT_GT(a.vx()[1], 0.0);  // they met and bounced within the run
  for (std::uint64_t k = 1; k < 60; ++k) {
    Simulation b = make();
    ASSERT_TRUE(b.advance(k).ok);
    Simulation c = Simulation::load(b.save());
    ASSERT_TRUE(c.advance(N - k).ok);
    EXPECT_TRUE(same_state(a, c)) << "resumed at step " << k;
  }
}

TEST(SetIntegrator, ARefusedSwitchLeavesTheRunAsItWas) {
  // velocity Verlet at implicit_damping's dt is far above Verlet's limit on the paper's damping:
  // prepare() refuses it after the arrays were resized; the run must go on as before, bit for bit.
  Simulation a = busy(1, 24, false);
  ASSERT_TRUE(a.advance(40).ok);
  Simulation b = Simulation::load(a.save());
  IntegratorConfig verlet;
  verlet.scheme = Scheme::velocity_verlet;
  verlet.dt = a.dt();
  EXPECT_THROW(b.set_integrator(verlet), std::invalid_argument);
  EXPECT_EQ(b.config().integrator.scheme, kImp);
  EXPECT_EQ(b.dt(), a.dt());
  for (Simulation* s : {&a, &b}) ASSERT_TRUE(s->advance(60).ok);
  EXPECT_TRUE(same_state(a, b));
  const std::vector<std::uint8_t> blob = b.save();  // and what it saves loads and runs
  Simulation c = Simulation::load(blob);
  EXPECT_EQ(c.config().integrator.scheme, kImp);
  EXPECT_TRUE(c.advance(10).ok);
}

TEST(SetIntegrator, ImplicitDampingUnderItsOwnConfigurationContinuesBitForBit) {
  // The forks of `bench accuracy --implicit --forks` include the base's own scheme and fraction:
  // that branch must be the base run itself, so its differences from the others are theirs. With
  // dt unchanged nothing is restarted (no stored derivatives; the kept v_1/2 stays).
  Simulation a = busy(1, 24, false);
  ASSERT_TRUE(a.advance(40).ok);
  Simulation b = Simulation::load(a.save());
  b.set_integrator(a.config().integrator);
  ASSERT_EQ(b.dt(), a.dt());
  for (Simulation* s : {&a, &b}) ASSERT_TRUE(s->advance(60).ok);
  EXPECT_TRUE(same_state(a, b));
  EXPECT_EQ(a.energy().dissipated, b.energy().dissipated);
}
