// Cundall-Strack history across list rebuilds caused by inserting and removing grains.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "granular/engine/simulation.hpp"

using namespace granular::engine;

namespace {

// A round grain (no rotation, so it sticks like a block) rests on a flat floor under
// gravity tilted by 10 degrees; mu = 0.5 > tan(10 deg), so the tangential spring holds it
// at s = m g sin(theta) / k_t. Optionally a grain far away is inserted or removed.
enum class Event { none, insert_far_grain, remove_far_grain };

Simulation sticking_grain(Event ev) {
  SimulationConfig c;
  const double theta = 10.0 * std::numbers::pi / 180.0;
  c.gravity = {9.81 * std::sin(theta), -9.81 * std::cos(theta)};
  c.effects.friction = FrictionModel::cundall_strack;
  c.contact.Y = 1e5;
  c.contact.gamma = 100.0;
  c.contact.gamma_s = 100.0;
  c.contact.k_t = 2.0 / 7.0 * 1e5;
  c.contact.mu = 0.5;
  Simulation s(c);
  const double R_floor = 1e6;
  s.add_wall_sphere({0.0, -R_floor}, R_floor);                  // wall 0: the floor
  s.add_wall_sphere({-50.0, 30.0}, 1.0);                        // wall 1: far away
  if (ev == Event::remove_far_grain) s.add_sphere_grain({40.0, 40.0}, {0, 0}, 1.0, 1.0);
  s.add_sphere_grain({0.0, 1.0 - std::numbers::pi * 9.81 / c.contact.Y}, {0, 0}, 1.0, 1.0);
  EXPECT_FALSE(s.prepare().has_value());
  return s;
}

TEST(CundallStrackHistory, SurvivesInsertionAndRemovalOfOtherGrains) {
  for (Event ev : {Event::insert_far_grain, Event::remove_far_grain}) {
    Simulation ref = sticking_grain(Event::none);
    Simulation s = sticking_grain(ev);
    const std::uint64_t settle = static_cast<std::uint64_t>(0.3 / ref.dt());
    ASSERT_TRUE(ref.advance(settle).ok);
    ASSERT_TRUE(s.advance(settle).ok);
    const std::size_t i = s.sphere_count() - 1;  // the sticking grain
    // It sticks: after settling it moves by far less than the spring length ~1.9e-4.
    const double x_settled = ref.x()[0];
    if (ev == Event::insert_far_grain) s.add_sphere_grain({40.0, 40.0}, {0, 0}, 1.0, 1.0);
    else s.remove_grain(s.grains()[0].id);
    ASSERT_TRUE(ref.advance(settle).ok);
    ASSERT_TRUE(s.advance(settle).ok);
    EXPECT_LT(std::abs(ref.x()[0] - x_settled), 1e-5);
    // The far grain never touches the sticking one and sphere order is kept, so the
    // sticking grain's trajectory must be the same bit for bit; a lost or misfiled
    // spring lets it slip by about m g sin(theta)/k_t first.
    const std::size_t j = ev == Event::insert_far_grain ? i : 0;
    EXPECT_EQ(s.x()[j], ref.x()[0]) << "event " << static_cast<int>(ev);
    EXPECT_EQ(s.y()[j], ref.y()[0]) << "event " << static_cast<int>(ev);
    EXPECT_EQ(s.vx()[j], ref.vx()[0]) << "event " << static_cast<int>(ev);
  }
}

}  // namespace
