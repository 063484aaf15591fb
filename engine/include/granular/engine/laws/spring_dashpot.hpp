// Normal law "linear": the linear spring-dashpot of the paper, F_n = Y xi - gamma m_eff v_n
// (physics.md's dissipative form), optionally clipped so that it never attracts.
#pragma once

#include <algorithm>
#include <span>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

#include "granular/engine/laws/law.hpp"
#include "granular/engine/simulation.hpp"

namespace granular::engine::law {

/// Damping on the rate of change of the overlap. Parameters: the shared ContactLaw::Y,
/// gamma and clip_attractive; none of its own.
struct NormalSpringDashpot {
  double Y = 0.0;      ///< stiffness (unit: M/T^2)
  double gamma = 0.0;  ///< damping rate (unit: 1/T)
  bool clip_attractive = false;

  static LawInfo info() {
    return {"linear", "spring_dashpot", "normal contact Y xi - gamma m_eff v_n (all sphere pairs, walls included)", {}};
  }
  static NormalSpringDashpot make(const ContactLaw& c, std::span<const double> /*own*/) {
    return {c.Y, c.gamma, c.clip_attractive};
  }

  double force(double xi, double v_n, double m_eff) const {
    const double f = Y * xi - gamma * m_eff * v_n;
    return clip_attractive ? std::max(f, 0.0) : f;
  }
  double energy(double xi) const { return 0.5 * Y * xi * xi; }
  /// Coefficient c of the damping force -c v_n (unit: M/T), for implicit_damping's solve.
  double damping(double /*xi*/, double m_eff) const { return gamma * m_eff; }
  /// Rate of dissipation (F_elastic - F) * d(xi)/dt with d(xi)/dt = -v_n; >= 0, also when clipped.
  double dissipation_rate(double xi, double v_n, double f_n) const { return (Y * xi - f_n) * v_n; }
  /// The same stiffness and damping rate at every overlap and mass.
  LawRates rates(double /*m_eff*/) const { return {Y, gamma}; }

#if defined(__SSE2__)
  /// Two pairs in SSE2 lanes: the same operations in the same order as force() and
  /// dissipation_rate() (max keeps std::max's operand order), so the bits are theirs.
  static constexpr bool kLanes = true;
  void force2(__m128d xi, __m128d v_n, __m128d m_eff, __m128d& f_n, __m128d& diss_rate) const {
    const __m128d y_xi = _mm_mul_pd(_mm_set1_pd(Y), xi);
    f_n = _mm_sub_pd(y_xi, _mm_mul_pd(_mm_mul_pd(_mm_set1_pd(gamma), m_eff), v_n));
    if (clip_attractive) f_n = _mm_max_pd(_mm_setzero_pd(), f_n);  // std::max(f, 0.0)
    diss_rate = _mm_mul_pd(_mm_sub_pd(y_xi, f_n), v_n);
  }
#else
  static constexpr bool kLanes = false;
#endif
};

}  // namespace granular::engine::law
