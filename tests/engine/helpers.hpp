// Small scene builders and comparators shared by the engine tests.
#pragma once

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <numbers>
#include <random>
#include <vector>

#include "granular/engine/simulation.hpp"

namespace granular::engine::testing {

/// Ring of touching wall spheres of radius rw on a circle of radius R around c.
inline void add_ring(Simulation& s, Vec2 c, double R, double rw, int motion = -1) {
  const int count = static_cast<int>(std::ceil(std::numbers::pi * R / rw));
  for (int k = 0; k < count; ++k) {
    const double a = 2.0 * std::numbers::pi * k / count;
    s.add_wall_sphere({c.x + (R + rw) * std::cos(a), c.y + (R + rw) * std::sin(a)}, rw, motion);
  }
}

/// Open box of wall spheres: floor from x0 to x1 at y0, side walls up to y1.
inline void add_box(Simulation& s, double x0, double x1, double y0, double y1, double rw) {
  for (double x = x0; x <= x1 + 1e-9; x += 2 * rw) s.add_wall_sphere({x, y0 - rw}, rw);
  for (double y = y0 + rw; y <= y1 + 1e-9; y += 2 * rw) {
    s.add_wall_sphere({x0 - rw, y}, rw);
    s.add_wall_sphere({x1 + rw, y}, rw);
  }
}

/// Rotating disks with friction law `f` and the engine tests' usual damping: gamma = gamma_s =
/// 50 (well under critical for unit grains at the default Y).
inline SimulationConfig frictional(FrictionModel f) {
  SimulationConfig c;
  c.contact.gamma = c.contact.gamma_s = 50.0;
  c.effects.friction = f;
  c.effects.rotation = true;
  return c;
}

/// The law tests' tangential part (test_laws, test_hertz): friction law `f` with rotation,
/// gamma_s = 200, mu = 0.5, k_t = 1e3; the caller sets the normal law.
inline SimulationConfig tangential_config(FrictionModel f) {
  SimulationConfig c;
  c.contact.gamma_s = 200.0;
  c.contact.mu = 0.5;
  c.contact.k_t = 1e3;
  c.effects.friction = f;
  c.effects.rotation = true;
  return c;
}

/// The checkpoint tests' drum: `c` (scheme, friction law, ...) with springs, rotation, moving
/// walls and damping 50 throughout; a ring of radius 12 turning at -0.5 rad/T around nine
/// composite grains (L = 2.4, r = 0.6) in a 3 x 3 block. The caller adds its round grains.
inline Simulation turning_ring_scene(SimulationConfig c) {
  c.effects.springs = true;
  c.effects.rotation = true;
  c.effects.moving_walls = true;
  c.contact.gamma = 50.0;
  c.contact.gamma_s = 50.0;
  c.spring.gamma_sp = 50.0;
  Simulation s(c);
  const int motion = s.add_wall_motion({{0.0, 0.0}, -0.5});
  add_ring(s, {0.0, 0.0}, 12.0, 0.5, motion);
  for (int k = 0; k < 9; ++k) s.add_composite_grain({-4.7 + 4.7 * (k % 3), -7.0 + 4.7 * (k / 3)}, {0, 0}, 2.4, 0.6, 0.2 * k, 1.0);
  return s;
}

/// Steps `from` to `to` one at a time, removing grain 3 at step 100 and inserting a round
/// grain (r = 0.5, falling at 1 L/T) at `insert` at step 150; every step asserted ok.
inline void run_with_events(Simulation& s, std::uint64_t from, std::uint64_t to, Vec2 insert) {
  for (std::uint64_t k = from; k < to; ++k) {
    if (k == 100) s.remove_grain(3);
    if (k == 150) s.add_sphere_grain(insert, {0.0, -1.0}, 0.5, 1.0);
    const StepStatus st = s.advance(1);
    ASSERT_TRUE(st.ok) << st.reason;
  }
}

/// 4500 disks (r in [0.4, 0.5], seed 3) on a 100 x 100 box, above the sizes where the step
/// runs on a team of `threads`; frictional (`f`), renumbered every `reorder_interval` steps.
inline Simulation big_packing(int threads, std::uint64_t reorder_interval = 0,
                              FrictionModel f = FrictionModel::haff_werner) {
  SimulationConfig c = frictional(f);
  c.threads = threads;
  c.reorder_interval = reorder_interval;
  Simulation s(c);
  add_box(s, -50.0, 50.0, 0.0, 100.0, 0.5);
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> U(0.4, 0.5);
  for (int k = 0; k < 4500; ++k) s.add_sphere_grain({-49.5 + 1.0 * (k % 100), 0.5 + 0.88 * (k / 100)}, {0, 0}, U(rng), 1.0);
  EXPECT_FALSE(s.prepare().has_value());
  return s;
}

/// The default dt of config `c` for grains of radius 0.8 (unit mass), as prepare() picks it:
/// read from a probe holding one such grain.
inline double default_dt(const SimulationConfig& c) {
  Simulation probe(c);
  probe.add_sphere_grain({0, 0}, {0, 0}, 0.8, 1.0);
  return probe.stability().dt_default;
}

inline double mechanical(const EnergyLedger& e) {
  return e.kinetic + e.rotational + e.elastic_contact + e.elastic_spring + e.gravitational;
}

inline bool all_finite(const Simulation& s) {
  for (std::size_t i = 0; i < s.sphere_count(); ++i)
    if (!std::isfinite(s.x()[i]) || !std::isfinite(s.y()[i]) || !std::isfinite(s.vx()[i]) ||
        !std::isfinite(s.vy()[i]))
      return false;
  return true;
}

template <class T>
inline bool same_bits(std::span<const T> a, std::span<const T> b) {
  return a.size() == b.size() && (a.empty() || std::memcmp(a.data(), b.data(), a.size() * sizeof(T)) == 0);
}

/// Bitwise state equality (positions, velocities, spins, walls, time).
inline bool same_state(const Simulation& a, const Simulation& b) {
  return same_bits(a.x(), b.x()) && same_bits(a.y(), b.y()) && same_bits(a.vx(), b.vx()) &&
         same_bits(a.vy(), b.vy()) && same_bits(a.omega(), b.omega()) && same_bits(a.angle(), b.angle()) &&
         same_bits(a.wall_x(), b.wall_x()) && same_bits(a.wall_y(), b.wall_y()) &&
         a.step_count() == b.step_count() && a.time() == b.time();
}

}  // namespace granular::engine::testing
