// One sphere pair through the engine's pair kernel (the code the step runs), outside a run:
// the force, torques, friction spring and dissipation of the run's contact laws, for tests.
#pragma once

#include "granular/engine/simulation.hpp"

namespace granular::engine {

/// A sphere of the pair: centre, velocity, radius, mass, spin (CCW > 0; used with rotation).
struct PairBody {
  Vec2 x;             ///< unit: L
  Vec2 v;             ///< unit: L/T
  double r = 0.0;     ///< unit: L
  double m = 0.0;     ///< unit: M
  double omega = 0.0; ///< unit: 1/T
};

/// What the kernel computes for the pair (law.hpp's conventions: n from j to i).
struct PairContact {
  bool touching = false;
  double xi = 0.0;         ///< overlap r_i + r_j - |x_i - x_j| (unit: L)
  double f_n = 0.0;        ///< normal force on i along n (unit: M L/T^2; 0 when apart)
  double f_t = 0.0;        ///< tangential force on i along t (unit: M L/T^2)
  Vec2 force_on_i;         ///< F_n n + F_t t (j gets the opposite)
  double torque_i = 0.0;   ///< -r_i F_t (unit: M L^2/T^2)
  double torque_j = 0.0;   ///< -r_j F_t
  double spring = 0.0;     ///< updated friction spring s (unit: L; Cundall-Strack only)
  double dissipated = 0.0; ///< energy dissipated in this step of length dt (unit: M L^2/T^2)
};

/// The pair (i, j) as grains of a run with config c (its normal and tangential law; spins
/// count only with c.effects.rotation), with friction spring s_old (unit: L), for one step dt.
/// Throws std::invalid_argument for an unknown normal law or parameter (as Simulation does).
PairContact evaluate_pair(const SimulationConfig& c, const PairBody& i, const PairBody& j, double s_old, double dt);

}  // namespace granular::engine
