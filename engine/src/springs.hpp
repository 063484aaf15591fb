// Intra-grain springs of composite grains: the eight springs of a grain (four edges, four
// centre-corner) with their rest lengths, as one loop for the forces and one for the energy.
#pragma once

#include <cmath>
#include <cstdint>
#include <numbers>

#include "granular/engine/laws/damped_spring.hpp"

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
  double diss = 0.0;
  for (int q = 0; q < 8; ++q) {
    const std::uint32_t a = static_cast<std::uint32_t>(kSpringPairs[q][0]), b = static_cast<std::uint32_t>(kSpringPairs[q][1]);
    const std::uint32_t i = f + a, j = f + b;
    const double C = spring_rest_length(q, L);
    const double ex = X[i] - X[j], ey = Y[i] - Y[j];
    const double d = std::sqrt(ex * ex + ey * ey);
    const double inv_d = d > 0.0 ? 1.0 / d : 0.0;
    const double nx = ex * inv_d, ny = ey * inv_d;
    const double vn = (VX[i] - VX[j]) * nx + (VY[i] - VY[j]) * ny;
    const double meff = 1.0 / (IM[i] + IM[j]);
    const double fs = spring.force(C, d, vn, meff);
    diss += spring.dissipation_rate(vn, meff) * dt;
    Fx[a] += fs * nx;
    Fy[a] += fs * ny;
    Fx[b] -= fs * nx;
    Fy[b] -= fs * ny;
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
