// The force gather: the total force and tangential-force sum on each sphere of a grain from
// the pair slots, in the canonical order, plus its springs (one loop for the step and the setup).
#pragma once

#include <cstddef>
#include <cstdint>

#include "granular/engine/simulation.hpp"
#include "springs.hpp"

namespace granular::engine {

/// What the gather reads besides the state: the list's row and column index (neighbor.hpp),
/// the pair slots of the last force pass, and the grains.
struct GatherPtrs {
  const std::uint32_t *cs, *ce, *rs;  // col_start, col_entry, row_start
  const double *PX, *PY, *PT;         // pair slots: force on the owner, tangential force
  const double* GL;                   // side L per grain
  const GrainInfo* GR;
  law::DampedSpring spring;
};

/// Force (Fx, Fy) and tangential-force sum Tq (the torque is -r Tq) on each sphere of grain
/// gq, indexed from its first sphere. Each sphere gathers the slots where it is the partner
/// (subtracted: the slot holds the force on the owner), then its own row, in list order:
/// partner-index order, which makes the sums independent of the thread count and of when
/// the list was rebuilt. The springs read the state X, Y, VX, VY, IM (passed by the caller,
/// whose restrict pointers they may be). Returns the springs' dissipation over dt (0
/// without kSprings).
template <bool kFric, bool kSprings, bool kRound>
[[gnu::always_inline]] inline double grain_forces(const GatherPtrs& p, std::size_t gq, const double* X, const double* Y,
                                                  const double* VX, const double* VY, const double* IM, double dt,
                                                  double (&Fx)[5], double (&Fy)[5], double (&Tq)[5]) {
  const double* PX = p.PX;
  const double* PY = p.PY;
  const double* PT = p.PT;
  const GrainInfo& gi = p.GR[gq];
  const std::uint32_t f = gi.first_sphere, cnt = kRound ? 1 : gi.sphere_count;
  for (std::uint32_t a = 0; a < cnt; ++a) {
    const std::uint32_t s = f + a;
    double sx = 0.0, sy = 0.0, st = 0.0;
    for (std::uint32_t c = p.cs[s]; c < p.cs[s + 1]; ++c) {
      const std::uint32_t k = p.ce[c];
      sx -= PX[k];
      sy -= PY[k];
      if constexpr (kFric) st += PT[k];
    }
    for (std::uint32_t k = p.rs[s]; k < p.rs[s + 1]; ++k) {
      sx += PX[k];
      sy += PY[k];
      if constexpr (kFric) st += PT[k];
    }
    Fx[a] = sx;
    Fy[a] = sy;
    Tq[a] = st;
  }
  if constexpr (kSprings)
    if (gi.composite) return add_spring_forces(p.spring, p.GL[gq], f, X, Y, VX, VY, IM, dt, Fx, Fy);
  return 0.0;
}

}  // namespace granular::engine
