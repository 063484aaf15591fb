// Tangential law "cundall_strack": a tangential spring with history plus damping, capped at
// mu |F_n| (static = dynamic mu); the spring is truncated when it alone exceeds the cap.
#pragma once

#include <cmath>
#include <span>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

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

#if defined(__SSE2__)
  /// Two pairs in SSE2 lanes, bit for bit update() and energy(): the same operations in the
  /// same order, the two caps by masks (copysign by sign bits). The spring's truncation
  /// divides only when a lane slides (rare next to sticking contacts).
  static constexpr bool kLanes = true;
  void update2(__m128d s_old, __m128d v_t, __m128d m_eff, __m128d f_n, double dt, __m128d& f_t, __m128d& s_new,
               __m128d& diss) const {
    const __m128d sign = _mm_set1_pd(-0.0), kt = _mm_set1_pd(k_t), vdt = _mm_set1_pd(dt);
    const __m128d cap = _mm_mul_pd(_mm_set1_pd(mu), _mm_andnot_pd(sign, f_n));
    __m128d s = _mm_add_pd(s_old, _mm_mul_pd(v_t, vdt));
    const __m128d slide = _mm_cmpgt_pd(_mm_andnot_pd(sign, _mm_mul_pd(kt, s)), cap);
    if (_mm_movemask_pd(slide)) {  // s = copysign(cap / k_t, s) in the sliding lanes
      const __m128d trunc = _mm_or_pd(_mm_andnot_pd(sign, _mm_div_pd(cap, kt)), _mm_and_pd(sign, s));
      s = _mm_or_pd(_mm_and_pd(slide, trunc), _mm_andnot_pd(slide, s));
    }
    __m128d f = _mm_xor_pd(sign, _mm_add_pd(_mm_mul_pd(kt, s), _mm_mul_pd(_mm_mul_pd(_mm_set1_pd(gamma_s), m_eff), v_t)));
    const __m128d over = _mm_cmpgt_pd(_mm_andnot_pd(sign, f), cap);
    f = _mm_or_pd(_mm_andnot_pd(over, f), _mm_and_pd(over, _mm_or_pd(cap, _mm_and_pd(sign, f))));
    const __m128d work = _mm_mul_pd(_mm_mul_pd(_mm_xor_pd(f, sign), v_t), vdt);
    const __m128d spring = _mm_mul_pd(_mm_mul_pd(_mm_set1_pd(0.5), kt),
                                      _mm_sub_pd(_mm_mul_pd(s, s), _mm_mul_pd(s_old, s_old)));
    f_t = f;
    s_new = s;
    diss = _mm_sub_pd(work, spring);
  }
  __m128d energy2(__m128d s) const {
    return _mm_mul_pd(_mm_mul_pd(_mm_mul_pd(_mm_set1_pd(0.5), _mm_set1_pd(k_t)), s), s);
  }
#else
  static constexpr bool kLanes = false;
#endif
  /// Spring k_t and damping gamma_s.
  LawRates rates() const { return {k_t, gamma_s}; }
};

}  // namespace granular::engine::law
