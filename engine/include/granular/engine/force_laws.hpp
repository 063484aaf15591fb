// Force laws as small value types with pure functions (the pair kernel, pair_kernel.hpp,
// calls them; tests call them directly). Conventions for a pair (i, j):
//   n = (x_i - x_j)/|x_i - x_j| (points from j to i), t = (-n_y, n_x),
//   overlap xi = r_i + r_j - |x_i - x_j|, v = v_i - v_j, v_n = v . n,
//   contact-point tangential slip v_t = v . t - (r_i w_i + r_j w_j)  (w = spin, CCW > 0).
// A force F_n n + F_t t acts on i, the opposite on j; the torque on both is -r F_t.
#pragma once

#include <algorithm>
#include <cmath>

namespace granular::engine::law {

/// Normal contact: F_n = Y xi - gamma m_eff v_n (damping on the rate of change of the
/// overlap, physics.md's dissipative form). Optional clipping of a net attraction.
struct NormalSpringDashpot {
  double Y = 0.0;      ///< stiffness (unit: M/T^2)
  double gamma = 0.0;  ///< damping rate (unit: 1/T)
  bool clip_attractive = false;

  double force(double xi, double v_n, double m_eff) const {
    const double f = Y * xi - gamma * m_eff * v_n;
    return clip_attractive ? std::max(f, 0.0) : f;
  }
  double energy(double xi) const { return 0.5 * Y * xi * xi; }
  /// Rate of dissipation (F_elastic - F) * d(xi)/dt with d(xi)/dt = -v_n; >= 0, also when clipped.
  double dissipation_rate(double xi, double v_n, double f_n) const {
    return (Y * xi - f_n) * v_n;
  }
};

/// Intra-grain damped spring: F = alpha (C - d) - gamma_sp m_eff v_n along n.
/// The paper writes gamma_sp (m_i/2); for the unequal corner and centre masses that is
/// not symmetric in i and j, so we use the pair's m_eff (= m/2 for equal masses), which
/// keeps Newton's third law.
struct DampedSpring {
  double alpha = 0.0;     ///< spring constant (unit: M/T^2)
  double gamma_sp = 0.0;  ///< damping rate (unit: 1/T)

  double force(double C, double d, double v_n, double m_eff) const {
    return alpha * (C - d) - gamma_sp * m_eff * v_n;
  }
  double energy(double C, double d) const { return 0.5 * alpha * (C - d) * (C - d); }
  double dissipation_rate(double v_n, double m_eff) const { return gamma_sp * m_eff * v_n * v_n; }
};

/// No tangential force (a real no-op: the pair loop instantiated with it computes nothing).
struct NoFriction {
  static constexpr bool kActive = false;
  static constexpr bool kHistory = false;
};

/// Haff & Werner's regularised Coulomb law, F_t = -sign(v_t) min(gamma_s m_eff |v_t|, mu |F_n|).
/// Vanishes at v_t = 0: no true static friction.
struct HaffWerner {
  static constexpr bool kActive = true;
  static constexpr bool kHistory = false;
  double gamma_s = 0.0;  ///< tangential damping rate (unit: 1/T)
  double mu = 0.0;       ///< Coulomb coefficient (dimensionless)

  double force(double v_t, double m_eff, double f_n) const {
    const double mag = std::min(gamma_s * m_eff * std::abs(v_t), mu * std::abs(f_n));
    return std::copysign(mag, -v_t);
  }
  /// -F_t v_t >= 0.
  static double dissipation_rate(double f_t, double v_t) { return -f_t * v_t; }
};

/// Cundall & Strack: tangential spring s (unit: L, scalar along t; in 2D the tangent
/// "plane" is a line, so storing s along the current t is the rigid rotation of the
/// spring with the contact) plus damping, capped at mu |F_n| (static = dynamic mu).
/// Trial spring s + v_t dt; when the spring force alone exceeds the cap the spring is
/// truncated to |k_t s| = mu|F_n| (it slides), then the total F_t = -(k_t s + gamma_s
/// m_eff v_t) is capped at mu|F_n|. The spring thus never stores more than the slip put
/// into it. (The back-solve F_t = -(k_t s + gamma_s m_eff v_t) of MercuryDPM's
/// SlidingFrictionInteraction / LAMMPS gran/hooke/history loads the spring beyond the
/// integrated slip whenever the damping term alone exceeds the cap, and in our
/// two-sphere tests it then released more energy than the collision carried.)
struct CundallStrack {
  static constexpr bool kActive = true;
  static constexpr bool kHistory = true;
  double k_t = 0.0;      ///< tangential stiffness (unit: M/T^2)
  double gamma_s = 0.0;  ///< tangential damping rate (unit: 1/T)
  double mu = 0.0;       ///< Coulomb coefficient mu (static = dynamic)

  struct Result {
    double f_t;        ///< tangential force on i along t (unit: M L/T^2)
    double s;          ///< updated spring (unit: L)
    double dissipated; ///< work of the contact less the change of spring energy in this step (unit: M L^2/T^2)
  };
  Result update(double s_old, double v_t, double m_eff, double f_n, double dt) const {
    const double cap = mu * std::abs(f_n);
    double s = s_old + v_t * dt;
    if (std::abs(k_t * s) > cap) s = std::copysign(cap / k_t, s);
    double f_t = -(k_t * s + gamma_s * m_eff * v_t);
    if (std::abs(f_t) > cap) f_t = std::copysign(cap, f_t);
    // Work done by the contact on the pair, less the change of stored spring energy
    // (= gamma_s m_eff v_t^2 dt + k_t v_t^2 dt^2/2 while sticking).
    const double diss = -f_t * v_t * dt - 0.5 * k_t * (s * s - s_old * s_old);
    return {f_t, s, diss};
  }
  double energy(double s) const { return 0.5 * k_t * s * s; }
};

}  // namespace granular::engine::law
