// The intra-grain damped spring of composite grains, F = alpha (C - d) - gamma_sp m_eff v_n
// along n: the bond law of the eight springs per grain (springs.hpp runs them).
#pragma once

namespace granular::engine::law {

/// The paper writes gamma_sp (m_i/2); for the unequal corner and centre masses that is not
/// symmetric in i and j, so we use the pair's m_eff (= m/2 for equal masses), which keeps
/// Newton's third law.
struct DampedSpring {
  double alpha = 0.0;     ///< spring constant (unit: M/T^2)
  double gamma_sp = 0.0;  ///< damping rate (unit: 1/T)

  double force(double C, double d, double v_n, double m_eff) const {
    return alpha * (C - d) - gamma_sp * m_eff * v_n;
  }
  double energy(double C, double d) const { return 0.5 * alpha * (C - d) * (C - d); }
  double dissipation_rate(double v_n, double m_eff) const { return gamma_sp * m_eff * v_n * v_n; }
};

}  // namespace granular::engine::law
