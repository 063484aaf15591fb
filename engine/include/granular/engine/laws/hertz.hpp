// Normal law "hertz": Hertz's elastic contact F = k_n xi^{3/2} with the viscoelastic damping of
// LAMMPS gran/hertz/history, F_n = sqrt(xi) (k_n xi - gamma_n m_eff v_n).
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <span>

#include "granular/engine/laws/law.hpp"
#include "granular/engine/simulation.hpp"

namespace granular::engine::law {

/// The stiffness k_n is a force per length^{3/2} (unit: M L^-1/2 T^-2) and takes the pair's
/// radii and elastic moduli into one constant for every pair (LAMMPS's k_n sqrt(R_eff) with
/// R_eff = r_i r_j/(r_i + r_j)); gamma_n likewise is LAMMPS's gamma_n sqrt(R_eff) (unit:
/// L^-1/2 T^-1). Both the elastic and the damping force carry sqrt(xi), as in LAMMPS: the
/// force rises from zero at first touch (no jump at contact start, unlike the linear
/// dashpot), and the restitution falls with the impact speed as for viscoelastic spheres
/// (1 - e grows as v^{1/5}). docs/engine.md says why this form and not a restitution given
/// at a reference speed. clip_attractive (shared) clips a net attraction at the end of a
/// contact.
///
/// The time step is bounded at a stated overlap: that of a head-on undamped impact at
/// v_impact, xi* = (5 m_eff v_impact^2 / (4 k_n))^{2/5} (physics.md), where the stiffness is
/// dF/dxi = 3/2 k_n sqrt(xi*) and the damping rate gamma_n sqrt(xi*). Overlaps above xi*
/// (faster impacts) are stiffer only as xi^{1/4} ~ v^{1/5}.
struct Hertz {
  double k_n = 0.0;       ///< stiffness (unit: M L^-1/2 T^-2)
  double gamma_n = 0.0;   ///< damping coefficient (unit: L^-1/2 T^-1)
  double v_impact = 0.0;  ///< largest impact speed the time step resolves (unit: L/T)
  bool clip_attractive = false;

  static constexpr std::array<LawParameter, 3> kParameters{{
      {"k_n", "M L^-1/2 T^-2", 1e5, 1e-6, 1e15,
       "Hertz stiffness k_n in F = k_n xi^(3/2) (default: the linear default's force Y xi at xi = 0.01 L)"},
      {"gamma_n", "L^-1/2 T^-1", 1.5e5, 0.0, 1e12,
       "damping coefficient gamma_n in sqrt(xi) gamma_n m_eff v_n, as LAMMPS gran/hertz/history "
       "(default: the linear default's rate gamma at xi = 0.01 L)"},
      {"v_impact", "L/T", 10.0, 1e-6, 1e6,
       "largest impact speed expected: the time step is bounded at the overlap of a head-on impact at this speed"},
  }};
  static LawInfo info() {
    return {"hertz", "hertz", "normal contact sqrt(xi) (k_n xi - gamma_n m_eff v_n): Hertz with LAMMPS's damping",
            kParameters};
  }
  static Hertz make(const ContactLaw& c, std::span<const double> own) {
    return {own[0], own[1], own[2], c.clip_attractive};
  }

  double force(double xi, double v_n, double m_eff) const {
    const double f = std::sqrt(std::max(xi, 0.0)) * (k_n * xi - gamma_n * m_eff * v_n);
    return clip_attractive ? std::max(f, 0.0) : f;
  }
  /// Coefficient c of the damping force -c v_n (unit: M/T), for implicit_damping's solve.
  double damping(double xi, double m_eff) const { return std::sqrt(std::max(xi, 0.0)) * gamma_n * m_eff; }
  /// Elastic energy 2/5 k_n xi^{5/2}.
  double energy(double xi) const { return 0.4 * k_n * xi * xi * std::sqrt(std::max(xi, 0.0)); }
  /// (F_elastic - F) * d(xi)/dt with d(xi)/dt = -v_n; >= 0, also when clipped.
  double dissipation_rate(double xi, double v_n, double f_n) const {
    return (k_n * xi * std::sqrt(std::max(xi, 0.0)) - f_n) * v_n;
  }
  /// Overlap of a head-on undamped impact at v_impact (unit: L).
  double impact_overlap(double m_eff) const { return std::pow(5.0 * m_eff * v_impact * v_impact / (4.0 * k_n), 0.4); }
  LawRates rates(double m_eff) const {
    const double sq = std::sqrt(impact_overlap(m_eff));
    return {1.5 * k_n * sq, gamma_n * sq};
  }
  static constexpr bool kLanes = false;
};

}  // namespace granular::engine::law
