// Normal law "linear_literal_damping": the paper's damping term read literally,
// F_n = Y xi + gamma m_eff |v_n| - a dashpot that always pushes apart. Never a default: it
// dissipates gamma m_eff v_n^2 while a contact loads and injects as much while it unloads
// (issue 15.6, docs/engine.md "Literal damping"), which its energy book says.
#pragma once

#include <cmath>
#include <span>

#include "granular/engine/laws/law.hpp"
#include "granular/engine/simulation.hpp"

namespace granular::engine::law {

/// Shares Y and gamma with "linear"; clip_attractive has nothing to clip (the force is never
/// below Y xi >= 0). |x_i' - x_j'| of the paper is read along n, as |v_n|: the pair kernel
/// gives a normal law only v_n.
struct LiteralDamping {
  double Y = 0.0;      ///< stiffness (unit: M/T^2)
  double gamma = 0.0;  ///< damping rate (unit: 1/T)

  static LawInfo info() {
    return {"linear_literal_damping", "literal_damping",
            "normal contact Y xi + gamma m_eff |v_n|: the paper's term read literally, always repulsive; it "
            "dissipates while a contact loads and injects energy while it unloads (never a default)",
            {}};
  }
  static LiteralDamping make(const ContactLaw& c, std::span<const double> /*own*/) { return {c.Y, c.gamma}; }

  double force(double xi, double v_n, double m_eff) const { return Y * xi + gamma * m_eff * std::fabs(v_n); }
  double energy(double xi) const { return 0.5 * Y * xi * xi; }
  /// The implicit solve needs F linear in v_n with a positive coefficient; this law has
  /// -gamma m_eff on unloading. Refused with implicit_damping (Simulation's constructor).
  double damping(double /*xi*/, double m_eff) const { return gamma * m_eff; }
  /// (F_elastic - F) d(xi)/dt with d(xi)/dt = -v_n: -gamma m_eff |v_n| v_n, positive while the
  /// contact loads (v_n < 0), negative - energy injected - while it unloads. The run's
  /// `dissipated` book is therefore the net of the two; kInjects books the two apart
  /// (EnergyLedger::literal_dissipated and literal_injected).
  double dissipation_rate(double xi, double v_n, double f_n) const { return (Y * xi - f_n) * v_n; }
  LawRates rates(double /*m_eff*/) const { return {Y, gamma}; }
  static constexpr bool kLanes = false;
  static constexpr bool kInjects = true;
};

}  // namespace granular::engine::law
