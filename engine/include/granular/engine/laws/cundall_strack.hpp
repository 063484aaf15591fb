// Tangential law "cundall_strack": a tangential spring with history plus damping, capped at
// mu |F_n| (static = dynamic mu); the spring is truncated when it alone exceeds the cap.
#pragma once

#include <cmath>
#include <span>

#include "granular/engine/laws/law.hpp"
#include "granular/engine/simulation.hpp"

namespace granular::engine::law {

/// Cundall & Strack: tangential spring s (unit: L, scalar along t; in 2D the tangent "plane"
/// is a line, so storing s along the current t is the rigid rotation of the spring with the
/// contact) plus damping, capped at mu |F_n| (static = dynamic mu). Trial spring s + v_t dt;
/// when the spring force alone exceeds the cap the spring is truncated to |k_t s| = mu|F_n|
/// (it slides), then the total F_t = -(k_t s + gamma_s m_eff v_t) is capped at mu|F_n|. The
/// spring thus never stores more than the slip put into it. (The back-solve F_t = -(k_t s +
/// gamma_s m_eff v_t) of MercuryDPM's SlidingFrictionInteraction / LAMMPS gran/hooke/history
/// loads the spring beyond the integrated slip whenever the damping term alone exceeds the
/// cap, and in our two-sphere tests it then released more energy than the collision carried.)
/// Parameters: the shared ContactLaw::k_t, gamma_s and mu.
struct CundallStrack {
  static constexpr bool kActive = true;
  static constexpr bool kHistory = true;
  static constexpr bool kLanes = false;
  double k_t = 0.0;      ///< tangential stiffness (unit: M/T^2)
  double gamma_s = 0.0;  ///< tangential damping rate (unit: 1/T)
  double mu = 0.0;       ///< Coulomb coefficient mu (static = dynamic)

  static LawInfo info() {
    return {"cundall_strack", "cundall_strack",
            "tangential spring k_t s with history plus gamma_s m_eff v_t, capped at mu |F_n|", {}};
  }
  static CundallStrack make(const ContactLaw& c, std::span<const double> /*own*/) { return {c.k_t, c.gamma_s, c.mu}; }

  struct Result {
    double f_t;         ///< tangential force on i along t (unit: M L/T^2)
    double s;           ///< updated spring (unit: L)
    double dissipated;  ///< work of the contact less the change of spring energy in this step (unit: M L^2/T^2)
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
  /// Spring k_t and damping gamma_s.
  LawRates rates() const { return {k_t, gamma_s}; }
};

}  // namespace granular::engine::law
