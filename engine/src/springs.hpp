// Intra-grain springs of composite grains: the eight springs of a grain (four edges, four
// centre-corner) with their rest lengths, as one loop for the forces and one for the energy.
#pragma once

#include <cmath>
#include <cstdint>
#include <numbers>

#include "granular/engine/laws/damped_spring.hpp"

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

namespace granular::engine {

/// Sphere pairs (a, b) of a composite grain's springs, spheres numbered from its first:
/// corners 0..3 counter-clockwise, centre 4. Edges first, then centre-corner.
inline constexpr int kSpringPairs[8][2] = {{0, 1}, {1, 2}, {2, 3}, {3, 0}, {4, 0}, {4, 1}, {4, 2}, {4, 3}};
/// Rest length C of spring q of a grain of side L: L on the edges, L/sqrt(2) to the centre.
inline double spring_rest_length(int q, double L) { return q < 4 ? L : L / std::numbers::sqrt2; }

/// Adds the forces of the eight springs of the grain whose spheres start at f (side L) to
/// Fx, Fy (indexed from the grain's first sphere); returns their dissipation over dt
/// (unit: M L^2/T^2). The damping uses the pair's m_eff (laws/damped_spring.hpp).
[[gnu::always_inline]] inline double add_spring_forces(const law::DampedSpring& spring, double L, std::uint32_t f,
                                                       const double* X, const double* Y, const double* VX,
                                                       const double* VY, const double* IM, double dt, double (&Fx)[5],
                                                       double (&Fy)[5]) {
  // Each spring's force fs n and dissipation, then the sums in spring order. With SSE2 two
  // springs share one square root and two divisions (the same operations in the same order,
  // IEEE-exact in either form, so the bits of the scalar loop): the grain's 24 square roots
  // and divisions bounded the composite correction.
  double fx[8], fy[8], dr[8];
#if defined(__SSE2__)
  const __m128d alpha = _mm_set1_pd(spring.alpha), gsp = _mm_set1_pd(spring.gamma_sp), vdt = _mm_set1_pd(dt);
  const __m128d zero = _mm_setzero_pd(), one = _mm_set1_pd(1.0);
  const __m128d c_edge = _mm_set1_pd(spring_rest_length(0, L)), c_diag = _mm_set1_pd(spring_rest_length(4, L));
  for (int q = 0; q < 8; q += 2) {
    const std::uint32_t i0 = f + static_cast<std::uint32_t>(kSpringPairs[q][0]);
    const std::uint32_t j0 = f + static_cast<std::uint32_t>(kSpringPairs[q][1]);
    const std::uint32_t i1 = f + static_cast<std::uint32_t>(kSpringPairs[q + 1][0]);
    const std::uint32_t j1 = f + static_cast<std::uint32_t>(kSpringPairs[q + 1][1]);
    auto lanes = [](const double* v, std::uint32_t a, std::uint32_t b) { return _mm_set_pd(v[b], v[a]); };
    const __m128d ex = _mm_sub_pd(lanes(X, i0, i1), lanes(X, j0, j1));
    const __m128d ey = _mm_sub_pd(lanes(Y, i0, i1), lanes(Y, j0, j1));
    const __m128d d = _mm_sqrt_pd(_mm_add_pd(_mm_mul_pd(ex, ex), _mm_mul_pd(ey, ey)));
    const __m128d inv_d = _mm_and_pd(_mm_cmpgt_pd(d, zero), _mm_div_pd(one, d));  // d > 0 ? 1/d : 0
    const __m128d nx = _mm_mul_pd(ex, inv_d), ny = _mm_mul_pd(ey, inv_d);
    const __m128d vn = _mm_add_pd(_mm_mul_pd(_mm_sub_pd(lanes(VX, i0, i1), lanes(VX, j0, j1)), nx),
                                  _mm_mul_pd(_mm_sub_pd(lanes(VY, i0, i1), lanes(VY, j0, j1)), ny));
    const __m128d meff = _mm_div_pd(one, _mm_add_pd(lanes(IM, i0, i1), lanes(IM, j0, j1)));
    const __m128d gm_vn = _mm_mul_pd(_mm_mul_pd(gsp, meff), vn);
    // law::DampedSpring's force and dissipation_rate, operand for operand.
    const __m128d fs = _mm_sub_pd(_mm_mul_pd(alpha, _mm_sub_pd(q < 4 ? c_edge : c_diag, d)), gm_vn);
    _mm_storeu_pd(fx + q, _mm_mul_pd(fs, nx));
    _mm_storeu_pd(fy + q, _mm_mul_pd(fs, ny));
    _mm_storeu_pd(dr + q, _mm_mul_pd(_mm_mul_pd(gm_vn, vn), vdt));
  }
#else
  for (int q = 0; q < 8; ++q) {
    const std::uint32_t i = f + static_cast<std::uint32_t>(kSpringPairs[q][0]);
    const std::uint32_t j = f + static_cast<std::uint32_t>(kSpringPairs[q][1]);
    const double ex = X[i] - X[j], ey = Y[i] - Y[j];
    const double d = std::sqrt(ex * ex + ey * ey);
    const double inv_d = d > 0.0 ? 1.0 / d : 0.0;
    const double nx = ex * inv_d, ny = ey * inv_d;
    const double vn = (VX[i] - VX[j]) * nx + (VY[i] - VY[j]) * ny;
    const double meff = 1.0 / (IM[i] + IM[j]);
    const double fs = spring.force(spring_rest_length(q, L), d, vn, meff);
    fx[q] = fs * nx;
    fy[q] = fs * ny;
    dr[q] = spring.dissipation_rate(vn, meff) * dt;
  }
#endif
  double diss = 0.0;
  for (int q = 0; q < 8; ++q) {
    const int a = kSpringPairs[q][0], b = kSpringPairs[q][1];
    diss += dr[q];
    Fx[a] += fx[q];
    Fy[a] += fy[q];
    Fx[b] -= fx[q];
    Fy[b] -= fy[q];
  }
  return diss;
}

/// Elastic energy of the eight springs of the grain whose spheres start at f (unit: M L^2/T^2).
inline double spring_energy(const law::DampedSpring& spring, double L, std::uint32_t f, const double* X, const double* Y) {
  double e = 0.0;
  for (int q = 0; q < 8; ++q) {
    const std::uint32_t i = f + static_cast<std::uint32_t>(kSpringPairs[q][0]), j = f + static_cast<std::uint32_t>(kSpringPairs[q][1]);
    e += spring.energy(spring_rest_length(q, L), std::hypot(X[i] - X[j], Y[i] - Y[j]));
  }
  return e;
}

}  // namespace granular::engine
