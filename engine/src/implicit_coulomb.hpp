// implicit_damping's Haff-Werner friction with its Coulomb cap held by construction
// (docs/implicit.md, "The Coulomb cap"). Each half kick fixes every frictional contact's cap
// from the normal force at the half kick's start velocity, cap = mu |F_n(x, v)|, so that the
// cap does not depend on the unknown v*. With the cap fixed the half kick's v* is the unique
// minimiser of the convex
//   Phi(v) = 1/2 (v - v0)^T M (v - v0) - h v^T (F_el + M g) + h sum 1/2 c_n (v_n - w_n)^2
//            + h sum_spec 1/2 c_s min(0, v_n - w_n + gap/dt)^2 + h sum_springs 1/2 c_sp v_n^2
//            + h sum_fric huber(v_t - w_t)
// (huber: gamma_s m_eff s^2/2 below |s| = cap/(gamma_s m_eff), linear beyond), whose stationarity
// is the half kick with Haff-Werner's law at that cap. Each step solves a linear system (CG, the
// grain blocks) in which a sliding contact has the secant coefficient cap/|s| of the iterate (the
// quadratic that touches the Huber function there from above: a majorising step, so Phi falls),
// the speculative dashpots switch on and off with the iterate, and an exact line search on Phi
// along the step keeps it a descent. The cap is a constant of the half kick: no iteration
// through the neighbours' caps, whose loop gain mu gamma h (~13) kept the earlier fixed point on
// mu |F_n(v*)| from settling. The kick applies the law at v* with the fixed cap, |F_t| <= cap.
// Unsettled at the bound, the half kick's last system is fix_sliding's.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <vector>

#include "implicit_solve.hpp"

namespace granular::engine::implicit {

// The cap of each frictional slot. The first half kick reads the law at its start velocity
// (the last step's final one) at x: F_el - c_n (v . n - the wall's v . n). The second takes the
// normal force the first applied to the pair (m.fn1): the half kick's start velocity v_1/2 at x'
// is the chord's, whose component along the turned normal reads a separation v_t^2 dt / d, and
// at an impact an approach that the first half kick's dashpot already stopped; the overdamped
// dashpot (c_n dt / m ~ 2 gamma h) made either a cap of many weights (a disk sliding over another
// braked to a third of its speed; an impact that stopped all slip at once; docs/implicit.md,
// "The caps"). Either lags the normal force by half a step: first order in dt, as backward
// Euler's damping is. The speculative slots of the first half kick carry no friction (ct0 = 0).
template <bool kRot>
void fix_caps(const Ctx& c, double mu, bool last) {
  auto& m = c.s.imp;
  blocks(c, [&](std::size_t b) {
    for (std::uint32_t i = c.first(b); i < c.last(b); ++i)
      for (std::uint32_t k = c.rs[i]; k < c.rs[i + 1]; ++k) {
        m.cap[k] = 0.0;
        m.fts[k] = 0.0;
        if (!(m.ct0[k] > 0.0)) continue;
        if (last) {
          m.cap[k] = mu * std::abs(m.fn1[k]);
          continue;
        }
        double rn, rt;
        rel<kRot>(c, m, i, k, m.ox.data(), m.oy.data(), m.ou.data(), rn, rt);
        m.cap[k] = mu * std::abs(m.fel[k] - m.cn[k] * (rn - m.wc[k]));
      }
  });
}

// Haff-Werner's force at slip s (relative tangential velocity minus the wall's) with the fixed cap.
inline double capped_friction(double ct0, double cap, double s) { return std::clamp(-ct0 * s, -cap, cap); }

// The next system's friction at the iterate m.s*: a contact whose viscous force would exceed its
// cap slides, with the secant coefficient ct = cap/|s| (its force at the iterate is the cap); the
// others stick (ct = gamma_s m_eff). Returns nonzero if at the iterate the previous system's
// friction differs from the law's by more than kCapTol of a cap (another solve is needed). A
// semismooth Newton step (ct = 0 and the cap as a force for a sliding contact) was measured
// too: it overshoots where the slip turns, the line search then cuts every step short, and the
// 150 Haff-Werner spheres failed while pouring even with 16 steps (docs/implicit.md); taken
// once, unsearched, from the last iterate, it is the unsettled half kick's fallback (fix_sliding).
template <bool kRot>
double set_friction(const Ctx& c) {
  auto& m = c.s.imp;
  return sum_blocks(c, [&](std::size_t b) {
    double changed = 0.0;
    for (std::uint32_t i = c.first(b); i < c.last(b); ++i)
      for (std::uint32_t k = c.rs[i]; k < c.rs[i + 1]; ++k) {
        if (!(m.ct0[k] > 0.0)) continue;
        double rn, rt;
        rel<kRot>(c, m, i, k, m.sx.data(), m.sy.data(), m.su.data(), rn, rt);
        const double sl = rt - m.wt[k];
        const double law = capped_friction(m.ct0[k], m.cap[k], sl), model = -m.ct[k] * sl;
        if (std::abs(law - model) > kCapTol * m.cap[k]) changed = 1.0;
        const bool slide = m.ct0[k] * std::abs(sl) > m.cap[k];
        m.ct[k] = slide ? m.cap[k] / std::abs(sl) : m.ct0[k];
      }
    return changed;
  });
}

// The last system of a half kick whose secant iteration ended unsettled: a contact that slides
// at the iterate m.s* takes the law's force there, the cap against its slip, as a fixed force
// (ct = 0, fts = the cap); one that sticks there keeps its viscous branch in the matrix (ct =
// gamma_s m_eff, fts = 0). A sticking contact's force at an unconverged iterate is -gamma_s
// m_eff s of a slip the solve has not settled; fixed, it was an explicit viscous force, and with
// gamma_s dt about 73 it fed the spin of a sphere wedged between two wall spheres 1.7x a step
// (docs/implicit.md, "The fallback"). The secant coefficient cap/|s| in the matrix instead (a
// viscous force for every contact) under-applies the cap wherever the slip falls in the solve:
// an impact left 18 % more slip than Verlet (ImpactLeavesTheSlipCoulombsImpulseLeaves).
template <bool kRot>
void fix_sliding(const Ctx& c) {
  auto& m = c.s.imp;
  blocks(c, [&](std::size_t b) {
    for (std::uint32_t i = c.first(b); i < c.last(b); ++i)
      for (std::uint32_t k = c.rs[i]; k < c.rs[i + 1]; ++k) {
        if (!(m.ct0[k] > 0.0)) continue;
        double rn, rt;
        rel<kRot>(c, m, i, k, m.sx.data(), m.sy.data(), m.su.data(), rn, rt);
        const double sl = rt - m.wt[k];
        const bool slide = m.ct0[k] * std::abs(sl) >= m.cap[k];  // a zero cap slides: no force either way
        m.fts[k] = slide ? capped_friction(m.ct0[k], m.cap[k], sl) : 0.0;
        m.ct[k] = slide ? 0.0 : m.ct0[k];
      }
  });
}

// Exact line search on Phi from the previous iterate (m.vp*) towards the solve's (m.s*): the
// step d = s - vp, and Phi's slope along it, g(a) = d . grad Phi(vp + a d), which is
// nondecreasing (Phi convex) and piecewise linear (kinks where a contact changes branch). Sets
// m.s* = vp + a d with g(a) = 0, or a = 1 where g(1) <= 0; returns a.
template <bool kRot>
double line_search(const Ctx& c, double dt_full) {
  auto& m = c.s.imp;
  const Particles& ps = c.s.ps;
  const double h = c.dt;
  const Vec2 gg = c.s.g();
  const bool spec = !m.gap.empty(), springs = c.s.cfg.effects.springs;
  // d into the CG's direction (free after the solve); per slot the iterate's normal and
  // tangential velocities and their changes along d into the force scratch (free until the next
  // assemble); the spheres' quadratic part, g's a-independent and a-linear terms.
  std::vector<double>& rn0 = m.fdx;
  std::vector<double>& dn = m.fdy;
  std::vector<double>& rt0 = m.fdt;
  std::vector<double>& dtn = m.ctn;  // sized with the slots, before the half kick's team
  const Sums2 lq = sum_blocks2(c, [&](std::size_t b, double& lin, double& quad) {
    for (std::uint32_t i = c.first(b); i < c.last(b); ++i) {
      const double mi = ps.m[i];
      m.px[i] = m.sx[i] - m.vpx[i];
      m.py[i] = m.sy[i] - m.vpy[i];
      lin += mi * (m.px[i] * (m.vpx[i] - m.ox[i] - h * gg.x) + m.py[i] * (m.vpy[i] - m.oy[i] - h * gg.y));
      quad += mi * (m.px[i] * m.px[i] + m.py[i] * m.py[i]);
      if constexpr (kRot) {
        m.pu[i] = m.su[i] - m.vpu[i];
        lin += 0.5 * mi * m.pu[i] * (m.vpu[i] - m.ou[i]);
        quad += 0.5 * mi * m.pu[i] * m.pu[i];
      }
    }
  });
  const double lin = lq.a, quad = lq.w;
  blocks(c, [&](std::size_t b) {
    for (std::uint32_t i = c.first(b); i < c.last(b); ++i)
      for (std::uint32_t k = c.rs[i]; k < c.rs[i + 1]; ++k) {
        rel<kRot>(c, m, i, k, m.vpx.data(), m.vpy.data(), m.vpu.data(), rn0[k], rt0[k]);
        rel<kRot>(c, m, i, k, m.px.data(), m.py.data(), m.pu.data(), dn[k], dtn[k]);
      }
  });
  auto slope = [&](double a) {
    const double work = sum_blocks(c, [&](std::size_t b) {
      double w = 0.0;  // sum over the pair forces and springs of (J d) . f at vp + a d
      for (std::uint32_t i = c.first(b); i < c.last(b); ++i)
        for (std::uint32_t k = c.rs[i]; k < c.rs[i + 1]; ++k) {
          const double vn = rn0[k] + a * dn[k] - m.wn[k];
          double fn;
          if (spec && m.spec[k]) fn = m.cspec[k] * std::max(0.0, -(vn + m.gap[k] / dt_full));
          else fn = m.fel[k] - m.cn[k] * vn;
          w += dn[k] * fn;
          if (m.ct0[k] > 0.0) w += dtn[k] * capped_friction(m.ct0[k], m.cap[k], rt0[k] + a * dtn[k] - m.wt[k]);
        }
      if (springs)
        block_springs(c, b, [&](std::size_t, int, std::size_t e, std::uint32_t ia, std::uint32_t ib) {
          const double r0 = (m.vpx[ia] - m.vpx[ib]) * m.snx[e] + (m.vpy[ia] - m.vpy[ib]) * m.sny[e];
          const double ds = (m.px[ia] - m.px[ib]) * m.snx[e] + (m.py[ia] - m.py[ib]) * m.sny[e];
          w += ds * (m.sfel[e] - m.sc[e] * (r0 + a * ds));
        });
      return w;
    });
    return lin + a * quad - h * work;
  };
  double a = 1.0;
  const double g0 = slope(0.0);
  if (!(g0 < 0.0)) {
    a = 0.0;  // no descent along the step (the iterate is Phi's minimiser to the solve's accuracy)
  } else {
    double lo = 0.0, hi = 1.0, glo = g0, ghi = slope(1.0);
    if (ghi > 1e-3 * -g0) {  // else the full step: Phi's slope at its end is within 1e-3 of the start's
      // Bisection on the bracket, then the secant of the last bracket (exact on a linear piece).
      for (int it = 0; it < 16; ++it) {
        const double mid = 0.5 * (lo + hi), gm = slope(mid);
        if (gm > 0.0) hi = mid, ghi = gm;
        else lo = mid, glo = gm;
      }
      a = lo - glo * (hi - lo) / (ghi - glo);
    }
  }
  if (a != 1.0)
    blocks(c, [&](std::size_t b) {
      for (std::uint32_t i = c.first(b); i < c.last(b); ++i) {
        m.sx[i] = m.vpx[i] + a * m.px[i];
        m.sy[i] = m.vpy[i] + a * m.py[i];
        if constexpr (kRot) m.su[i] = m.vpu[i] + a * m.pu[i];
      }
    });
  return a;
}

}  // namespace granular::engine::implicit
