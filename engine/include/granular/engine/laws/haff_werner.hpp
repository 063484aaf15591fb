// Tangential law "haff_werner": Haff & Werner's regularised Coulomb law,
// F_t = -sign(v_t) min(gamma_s m_eff |v_t|, mu |F_n|); it vanishes at v_t = 0 (no static friction).
#pragma once

#include <algorithm>
#include <cmath>
#include <span>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

#include "granular/engine/laws/law.hpp"
#include "granular/engine/simulation.hpp"

namespace granular::engine::law {

/// Parameters: the shared ContactLaw::gamma_s and mu.
struct HaffWerner {
  static constexpr bool kActive = true;
  static constexpr bool kHistory = false;
  double gamma_s = 0.0;  ///< tangential damping rate (unit: 1/T)
  double mu = 0.0;       ///< Coulomb coefficient (dimensionless)

  static LawInfo info() {
    return {"haff_werner", "haff_werner", "tangential -sign(v_t) min(gamma_s m_eff |v_t|, mu |F_n|) with torque", {}};
  }
  static HaffWerner make(const ContactLaw& c, std::span<const double> /*own*/) { return {c.gamma_s, c.mu}; }

  double force(double v_t, double m_eff, double f_n) const {
    const double mag = std::min(gamma_s * m_eff * std::abs(v_t), mu * std::abs(f_n));
    return std::copysign(mag, -v_t);
  }
  /// -F_t v_t >= 0.
  static double dissipation_rate(double f_t, double v_t) { return -f_t * v_t; }
  /// A damper: no stiffness; damping rate gamma_s.
  LawRates rates() const { return {0.0, gamma_s}; }

#if defined(__SSE2__)
  /// Two pairs in SSE2 lanes, bit for bit force() and dissipation_rate() (min keeps
  /// std::min's operand order; copysign by masks).
  static constexpr bool kLanes = true;
  void force2(__m128d v_t, __m128d m_eff, __m128d f_n, __m128d& f_t, __m128d& diss_rate) const {
    const __m128d sign = _mm_set1_pd(-0.0);
    const __m128d slip = _mm_mul_pd(_mm_mul_pd(_mm_set1_pd(gamma_s), m_eff), _mm_andnot_pd(sign, v_t));
    const __m128d cap = _mm_mul_pd(_mm_set1_pd(mu), _mm_andnot_pd(sign, f_n));
    const __m128d mag = _mm_min_pd(cap, slip);  // std::min(slip, cap)
    f_t = _mm_or_pd(_mm_andnot_pd(sign, mag), _mm_and_pd(sign, _mm_xor_pd(v_t, sign)));  // copysign(mag, -v_t)
    diss_rate = _mm_mul_pd(_mm_xor_pd(f_t, sign), v_t);
  }
#else
  static constexpr bool kLanes = false;
#endif
};

}  // namespace granular::engine::law
