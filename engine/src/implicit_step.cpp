// The implicit_damping step (docs/implicit.md): velocity Verlet (kick-drift-kick) whose two
// half kicks solve every velocity-linear dissipative force implicitly.
//
//   (M + h C(x)) v* = M v + h F_el(x) + h M g          (h = dt/2; C: dashpots, Haff-Werner's
//   v_1/2 = v + h M^-1 (F_el(x) + F_damp(x, v*)) + h g   viscous branch; CG, grain blocks)
//   x' = x + dt v_1/2                                   (walls to t + dt)
//   the same half kick at x' from v_1/2 gives v'
//
// Undamped it is velocity Verlet exactly; overdamped its end velocity is the creep velocity
// F_el/C (an explicit last half kick would leave h F_el/m in it). The kick applies the solved
// forces pairwise, so momentum is conserved to round-off however far the solve converged;
// v_1/2 = v* when it converged. Haff-Werner's cap is fixed for the half kick before its solve
// (the first from the law at its start velocity, the second from the first's normal force), so
// v* minimises a convex function (implicit_coulomb.hpp: secant
// steps with a line search, at most kMaxOuter a half kick; where they end unsettled, one more
// system with the sliding contacts' caps fixed, fix_sliding) and the kick applies the law at v*
// with that cap: |F_t| <= cap by construction. Dissipation is
// booked as the work of the damping forces on each half kick's mean velocity. Every loop runs
// over fixed blocks of grains and every sum is ordered by
// block, so results do not depend on the thread count. Across steps only the last v_1/2 is kept
// (frictionless runs: the next first solve's start; checkpointed); the geometry at x is
// recomputed by the next step's first half kick.
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <type_traits>
#include <vector>

#include "implicit_coulomb.hpp"
#include "implicit_solve.hpp"
#include "law_dispatch.hpp"
#include "simulation_impl.hpp"

namespace granular::engine {

namespace {

using namespace implicit;

// n . v minus the rate of change of the distance d = |e| over a straight drift of dt at the
// relative velocity v, d' = |e + dt v|: (n . v (d' - d) - dt v^2) / (d + d'), about
// -dt v_t^2 / (2 d), with d' - d (about dt v_n + dt^2 v_t^2 / (2 d)) written without its
// cancellation; zero to round-off for a head-on approach.
inline double drift_gap_rate(double ex, double ey, double d, double vx, double vy, double dt) {
  const double ev = ex * vx + ey * vy, v2 = vx * vx + vy * vy;
  const double fx = ex + dt * vx, fy = ey + dt * vy, d1 = std::sqrt(fx * fx + fy * fy);
  const double sum = d + d1;
  if (!(sum > 0.0)) return 0.0;  // coincident centres at rest relative to each other: no drift
  const double grow = dt * (2.0 * ev + dt * v2) / sum;  // d' - d
  const double vn = d > 0.0 ? ev / d : 0.0;             // coincident centres: no NaN here
  return (vn * grow - dt * v2) / sum;
}

// The solver work of a step's two half kicks.
struct SolveTally {
  int cg = 0, outer = 0;  // CG iterations of both; the larger count of solves of one
  double res = 0.0;       // largest final relative residual
  bool unconverged = false;
};

// One implicit half kick over h = dt/2 at the present positions (walls at the present time):
// v -> v + h M^-1 (F_el(x) + F_damp(x, v*) + M g) with (M + h C(x)) v* = M v + h (F_el(x) + M g).
// Its books (dissipation, walls' work) are added to s.blocks; the last one of the step also
// writes the step's overlap diagnostics there.
template <class Nrm, bool kFric, bool kRot>
void half_kick(SimulationImpl& s, const Nrm& nrm, const law::HaffWerner& hw, bool last, bool warm, SolveTally& tally) {
  Particles& ps = s.ps;
  auto& m = s.imp;
  const double h = 0.5 * s.dt_;
  const auto N = static_cast<std::uint32_t>(s.n());
  const std::size_t G = ps.grains.size();
  const std::size_t P = s.nl.size();
  for (auto* v : {&m.nx, &m.ny, &m.cn, &m.ct, &m.ct0, &m.fel, &m.wn, &m.wb, &m.wt, &m.fdx, &m.fdy}) v->resize(P);
  m.wc.resize(kFric ? P : 0);
  m.spec.resize(P);
  m.gap.resize(last ? 0 : P);
  m.cspec.resize(last ? 0 : P);
  m.fdt.resize(kFric ? P : 0);
  const bool springs = s.cfg.effects.springs;
  for (auto* v : {&m.snx, &m.sny, &m.sc, &m.sfel}) v->resize(springs ? 8 * G : 0);
  const std::size_t NB = (G + kBlock - 1) / kBlock;
  // A team only where the blocks split into shares well below the whole (from 1.5 blocks of
  // grains: 256 | 128 and up) and a share is worth a barrier a loop: a drum of 300 composite
  // grains (256 | 44) ran 6 % slower on two threads than on one.
  const int T = G >= 3 * kBlock / 2 && s.n() > 1000 ? std::max(1, s.threads()) : 1;
  for (auto& v : m.part) v.resize(2 * NB);
  m.cpl.resize(NB);
  if (m.owner_of != s.rebuilds || m.owner.size() != P) {
    m.owner.resize(P);
    for (std::uint32_t i = 0; i < N; ++i)
      std::fill(m.owner.begin() + s.nl.row_start[i], m.owner.begin() + s.nl.row_start[i + 1], i);
    m.owner_of = s.rebuilds;
  }
  if constexpr (kFric) {
    for (auto* v : {&m.cap, &m.fts, &m.ctn}) v->resize(P);
    for (auto* v : {&m.vpx, &m.vpy}) v->resize(N);
    m.vpu.resize(kRot ? N : 0);
    if (!last) m.fn1.resize(P);
  }
  const Ctx c0{s, G, NB, T, h, ps.grains.data(), s.nl.row_start.data(), s.nl.row_wall.data(), s.nl.partner.data(),
               s.nl.col_start.data(), s.nl.col_entry.data(), N};

  // ---- geometry and coefficients at x (and, in the last half kick, the step's diagnostics) ----
  const Walls& w = s.walls;
  const bool mov = s.moving();
  // The first half kick's velocity is the drift's: at a moving wall its dashpot acts on the gap's
  // change over the step, with the wall at its true end position (walls.advance's angle, so the
  // same bits) and the grain's drift linearised about its present velocity (docs/implicit.md,
  // "The turning wall"). v . n against the wall's velocity at t alone misses the wall's arc
  // against the grain's straight drift, (Omega dt)^2 r / 2 a step for a grain the wall carries,
  // which the overdamped dashpot turns into a normal force error gamma m_eff Omega^2 r dt / 2.
  const bool ahead = mov && !last;
  std::vector<std::array<double, 2>>& turn = m.turn;  // cos, sin of each motion's angle at t + dt
  turn.resize(ahead ? w.motions.size() : 0);
  for (std::size_t q = 0; q < turn.size(); ++q) {
    const double phi = w.motion_phi[q] + w.motions[q].omega * s.dt_;
    turn[q] = {std::cos(phi), std::sin(phi)};
  }
  SolveTally team_tally;                                     // thread 0's, for the step's
  team(c0, [&](const Ctx& c) {
    // The old velocities, kept for the kick and the books. Each solve starts from them plus the
    // change of the half kick before (m.o* hold its start velocity): the second from v_1/2 plus
    // the first half kick's change (the acceleration at x' is the one at x to first order, so
    // that is v' to O(dt^2)); the first, where `warm`, from v plus the last step's second half
    // kick's change (18.2 -> 15.1 CG iterations a step on fig. 2's turning bed), else from v.
    const bool extrapolate = last || warm;
    blocks(c, [&](std::size_t b) {
      for (std::uint32_t i = c.first(b); i < c.last(b); ++i) {
        const double u = kRot ? ps.r[i] * ps.om[i] : 0.0;
        m.sx[i] = extrapolate ? 2.0 * ps.vx[i] - m.ox[i] : ps.vx[i];
        m.sy[i] = extrapolate ? 2.0 * ps.vy[i] - m.oy[i] : ps.vy[i];
        m.ox[i] = ps.vx[i];
        m.oy[i] = ps.vy[i];
        if constexpr (kRot) m.su[i] = extrapolate ? 2.0 * u - m.ou[i] : u, m.ou[i] = u;
      }
    });
    blocks(c, [&](std::size_t b) {
      RowSums acc;
      for (std::uint32_t i = c.first(b); i < c.last(b); ++i)
        for (std::uint32_t k = c.rs[i]; k < c.rs[i + 1]; ++k) {
          const bool wall = k >= c.rw[i];
          const std::uint32_t j = c.pj[k], wi = j - N;
          const double xj = wall ? w.wx[wi] : ps.x[j], yj = wall ? w.wy[wi] : ps.y[j];
          const double rsum = ps.r[i] + (wall ? w.wr[wi] : ps.r[j]);
          const double ex = ps.x[i] - xj, ey = ps.y[i] - yj, d2 = ex * ex + ey * ey;
          const bool touch = d2 < rsum * rsum;
          const double d = std::sqrt(d2), inv_d = d * (1.0 / std::max(d2, 1e-300));
          const double nx = ex * inv_d, ny = ey * inv_d, xi = rsum - d, meff = s.pair_meff[k];
          const bool other = wall || ps.grain_index[j] != ps.grain_index[i];
          m.nx[k] = nx;
          m.ny[k] = ny;
          m.fel[k] = touch ? nrm.force(xi, 0.0, meff) : 0.0;
          m.cn[k] = touch ? nrm.damping(xi, meff) : 0.0;
          m.ct[k] = m.ct0[k] = touch && other && kFric ? hw.gamma_s * meff : 0.0;
          m.wn[k] = m.wt[k] = 0.0;
          if (wall && mov) {
            m.wn[k] = w.wvx[wi] * nx + w.wvy[wi] * ny;
            if (ahead && w.wmotion[wi] >= 0) {
              // (xi(t + dt) - xi(t)) / dt = -(n . v* - wn) to first order in v* - v, with
              // wn = n . v + (d - |x + dt v - x_w(t + dt)|) / dt.
              const auto q = static_cast<std::size_t>(w.wmotion[wi]);
              const WallMotion& mo = w.motions[q];
              const double ox = w.wx0[wi] - mo.centre.x, oy = w.wy0[wi] - mo.centre.y;
              const double x1 = mo.centre.x + turn[q][0] * ox - turn[q][1] * oy;
              const double y1 = mo.centre.y + turn[q][1] * ox + turn[q][0] * oy;
              const double px = ps.x[i] + s.dt_ * ps.vx[i] - x1, py = ps.y[i] + s.dt_ * ps.vy[i] - y1;
              m.wn[k] = ps.vx[i] * nx + ps.vy[i] * ny + (d - std::sqrt(px * px + py * py)) / s.dt_;
            }
            m.wt[k] = touch ? -w.wvx[wi] * ny + w.wvy[wi] * nx + w.wspin[wi] * w.wr[wi] : 0.0;
          }
          // The books' wall velocity: the pairs' drift rate left out, the turning wall's end-position
          // form kept (its arc is the wall's motion; with v_wall . n alone a disk pair in a turning
          // ring closed its books to 4.1e-4 of the energy moved over 20 T, with it to 2.8e-4).
          m.wb[k] = m.wn[k];
          // Every other contact's first half kick damps the gap's change over the straight drift
          // too, not v . n at x: two spheres sliding or rolling past each other (or one along a
          // fixed wall) drift apart by v_t^2 dt^2 / (2 d) a step, which the overdamped dashpot
          // turned into a pull gamma m_eff v_t^2 dt / (2 d) (docs/implicit.md, "The straight drift").
          // With Haff-Werner friction a speculative slot too: on n . v* + gap / dt it left a sphere
          // landing while sliding over a curved partner apart at x' every step, carried by its
          // frictionless dashpot (docs/implicit.md, "Landing while sliding"). Not without friction
          // (FrictionModel::none), where the slot loses no friction: on every slot it moved the
          // frictionless 12-grain drum's Theta with dt (+0.31 +- 0.14 deg from 0.25 to 0.75 of the
          // limit over 79 seeds; with the linear slot +0.02 +- 0.15 over 61), for reasons not found.
          if ((touch || kFric) && !last && !(wall && mov && w.wmotion[wi] >= 0)) {
            const double vx = ps.vx[i] - (wall ? (mov ? w.wvx[wi] : 0.0) : ps.vx[j]);
            const double vy = ps.vy[i] - (wall ? (mov ? w.wvy[wi] : 0.0) : ps.vy[j]);
            m.wn[k] += drift_gap_rate(ex, ey, d, vx, vy, s.dt_);
          }
          if constexpr (kFric) m.wc[k] = wall && mov ? w.wvx[wi] * nx + w.wvy[wi] * ny : 0.0;  // the cap's law (fix_caps)
          // A pair apart at x in the first half kick: a speculative slot with its gap and its
          // dashpot, see speculate(). The dashpot is the law's at the overlap the drift at the
          // present velocity would reach: a damping that grows with the overlap (Hertz: sqrt(xi))
          // has none at xi = 0.
          m.spec[k] = !touch && !last;
          if (!last) {
            m.gap[k] = touch ? 0.0 : d - rsum;
            double rn0 = 0.0, rt0;
            if (!touch) rel<kRot>(c, m, i, k, m.ox.data(), m.oy.data(), m.ou.data(), rn0, rt0);
            m.cspec[k] = touch ? 0.0 : nrm.damping(std::max(-(m.gap[k] + s.dt_ * (rn0 - m.wn[k])), 0.0), meff);
          }
          if (!touch || !last) continue;
          acc.touching(other, xi * std::max(ps.inv_r[i], wall ? 1.0 / w.wr[wi] : ps.inv_r[j]));
        }
      if (springs)
        block_springs(c, b, [&](std::size_t q, int sp, std::size_t e, std::uint32_t ia, std::uint32_t ib) {
          const double ex = ps.x[ia] - ps.x[ib], ey = ps.y[ia] - ps.y[ib], d = std::sqrt(ex * ex + ey * ey);
          const double inv_d = d > 0.0 ? 1.0 / d : 0.0;
          m.snx[e] = ex * inv_d;
          m.sny[e] = ey * inv_d;
          m.sfel[e] = s.cfg.spring.alpha * (spring_rest_length(sp, ps.grain_L[q]) - d);
          m.sc[e] = s.cfg.spring.gamma_sp / (ps.inv_m[ia] + ps.inv_m[ib]);
        });
      if (last) {
        acc.diss = s.blocks[b].diss;
        acc.work = s.blocks[b].work;
        s.blocks[b] = acc;
      }
    });

    // ---- the solve: v*, outer fixed point on the capped Haff-Werner contacts and the speculative set ----
    // A contact that begins inside the drift would get its dashpot only at the next half kick,
    // after the drift took it v_n dt deep; the paper's overdamped dashpot then holds that overlap
    // for gamma m_eff / Y (several T), and friction on the excess normal force locks it in
    // (docs/implicit.md "Contact onset"). So the first half kick puts the dashpot
    // -c_n (v_n - w_n + gap / dt) on every pair its v* would close within the drift (w_n: a
    // moving wall's normal velocity, and with Haff-Werner friction the straight drift's gap
    // rate): the pair meets at rest relative to the dashpot, as an explicit step at small dt
    // would have it.
    const double dt_full = s.dt_;
    auto speculate = [&] {
      if (last) return 0.0;
      return sum_blocks(c, [&](std::size_t b) {
        double changed = 0.0;
        for (std::uint32_t i = c.first(b); i < c.last(b); ++i)
          for (std::uint32_t k = c.rs[i]; k < c.rs[i + 1]; ++k) {
            if (!m.spec[k]) continue;
            double rn, rt;
            rel<kRot>(c, m, i, k, m.sx.data(), m.sy.data(), m.su.data(), rn, rt);
            const bool on = rn - m.wn[k] + m.gap[k] / dt_full < 0.0 && m.cspec[k] > 0.0;
            if (on != (m.cn[k] > 0.0)) changed = 1.0;
            m.cn[k] = on ? m.cspec[k] : 0.0;
            m.fel[k] = -m.cn[k] * m.gap[k] / dt_full;
          }
        return changed;
      });
    };
    int cg = 0, outer = 0;
    double res = 0.0, rz_ref = 0.0;  // rz_ref: the half kick's first residual
    bool unconverged = false;
    speculate();
    bool fixed = false;  // the last system fixed the sliding contacts' caps (the iteration ended unsettled)
    if constexpr (kFric) {
      // Haff-Werner: the caps fixed from the start velocity, then the convex Phi minimised by
      // secant (majorising) steps with an exact line search (implicit_coulomb.hpp); the grain
      // blocks inverted for every system (the secant coefficients change the matrix).
      fix_caps<kRot>(c, hw.mu, last);
      set_friction<kRot>(c);
      for (;;) {
        const Norms nb = assemble<kFric, kRot>(c, true);
        blocks(c, [&](std::size_t b) {
          for (std::uint32_t i = c.first(b); i < c.last(b); ++i) {
            m.vpx[i] = m.sx[i];
            m.vpy[i] = m.sy[i];
            if constexpr (kRot) m.vpu[i] = m.su[i];
          }
        });
        const int it = solve<kFric, kRot>(c, nb, res, rz_ref, true);
        cg += it;
        ++outer;
        unconverged = unconverged || it >= kMaxCg;
        if (fixed) break;
        const double a = line_search<kRot>(c, dt_full);
        const double spec_changed = speculate();
        const double fric_changed = set_friction<kRot>(c);
        if (a == 0.0 || (a >= 1.0 && spec_changed == 0.0 && fric_changed == 0.0)) break;
        // Unsettled at the bound: one more system, the sliding contacts' caps fixed and the
        // sticking ones viscous (fix_sliding), taken whole; the kick applies the friction it was
        // solved with, so v* is the velocity the kick's forces give (but where a sticking
        // contact's solved force exceeds its cap, which the kick clamps) and the drift moves the
        // grains as the normal dashpots were solved with (docs/implicit.md, "The turning wall").
        if (outer >= kMaxOuter) {
          fixed = true;
          fix_sliding<kRot>(c);
        }
      }
    } else {
      for (;;) {
        // The grain blocks of the preconditioner are inverted once a step, in the first solve, and
        // kept for the step's later solves: the positions move by v dt between the two half kicks
        // and a preconditioner need not be of the very matrix it preconditions (CG stays exact
        // with any fixed SPD one). The inversion was 18 % of a step's CPU on the paper drum. Kept
        // whether or not the drift rebuilt the list (the blocks are the grains', and the drift
        // changes no grain): inverted again after a rebuild, a resumed run, whose list is built at
        // its load and so rebuilt at other steps, parted from the run it resumed.
        const bool factor = !last && outer == 0;
        const Norms nb = assemble<kFric, kRot>(c, factor);
        const int it = solve<kFric, kRot>(c, nb, res, rz_ref, factor);
        cg += it;
        ++outer;
        unconverged = unconverged || it >= kMaxCg;
        if (outer >= kMaxOuter || speculate() == 0.0) break;
      }
    }
    if (c.t == 0) team_tally = {cg, outer, res, unconverged};
    // ---- the contact laws at v* into the pair slots; the kick ----
    blocks(c, [&](std::size_t b) {
      for (std::uint32_t i = c.first(b); i < c.last(b); ++i)
        for (std::uint32_t k = c.rs[i]; k < c.rs[i + 1]; ++k) {
          double rn, rt;
          rel<kRot>(c, m, i, k, m.sx.data(), m.sy.data(), m.su.data(), rn, rt);
          const bool spec = m.spec[k] != 0;
          double fn = m.fel[k] - m.cn[k] * (rn - m.wn[k]);
          if (spec) fn = std::max(fn, 0.0);  // never attracts (a bounded active set may end unsettled)
          if (kFric && !last) m.fn1[k] = fn;
          // Haff-Werner's law at v* with the half kick's fixed cap, or the fixed cap of a contact
          // the last system took as sliding: |F_t| <= cap whether or not the secant iteration
          // ended at its bound.
          const double ft = !kFric || !(m.ct0[k] > 0.0) ? 0.0
                            : fixed && m.ct[k] == 0.0 ? m.fts[k]
                                                      : capped_friction(m.ct0[k], m.cap[k], rt - m.wt[k]);
          s.pfx[k] = fn * m.nx[k] - ft * m.ny[k];
          s.pfy[k] = fn * m.ny[k] + ft * m.nx[k];
          if constexpr (kFric) s.pft[k] = ft;
          if (spec) m.fel[k] = 0.0, m.cn[k] = fn > 0.0 ? m.cn[k] : 0.0;  // all of it is dashpot, for the books
          m.fdx[k] = fn - m.fel[k];  // the normal damping force, for the books
          if constexpr (kFric) m.fdt[k] = ft;
        }
    });
    const GatherPtrs gp = slot_gather(c, s.pfx.data(), s.pfy.data(), kFric ? s.pft.data() : nullptr);
    const Vec2 gg = s.g();
    blocks(c, [&](std::size_t b) {
      const std::size_t g1 = std::min(G, (b + 1) * kBlock);
      for (std::size_t q = b * kBlock; q < g1; ++q) {
        double Fx[5], Fy[5], Tq[5];
        // The springs at (x_m, v*): alpha (C - d) - gamma_sp m_eff v_n.
        grain_forces<kFric, true, false>(gp, q, ps.x.data(), ps.y.data(), m.sx.data(), m.sy.data(), ps.inv_m.data(), h, Fx,
                                        Fy, Tq);
        const GrainInfo& gi = ps.grains[q];
        for (std::uint32_t a = 0; a < gi.sphere_count; ++a) {
          const std::uint32_t i = gi.first_sphere + a;
          ps.vx[i] += (Fx[a] * ps.inv_m[i] + gg.x) * h;
          ps.vy[i] += (Fy[a] * ps.inv_m[i] + gg.y) * h;
          if constexpr (kRot) ps.om[i] += (kFric ? -2.0 * Tq[a] * ps.inv_m[i] / ps.r[i] : 0.0) * h;
        }
      }
    });
    // ---- books: the damping forces' work on the half kick's mean velocity; the walls' work ----
    const double* VX = ps.vx.data();
    const double* VY = ps.vy.data();
    std::vector<double>& mu_new = m.qu;  // r w' per sphere (the CG's scratch is free now)
    if constexpr (kRot)
      blocks(c, [&](std::size_t b) {
        for (std::uint32_t i = c.first(b); i < c.last(b); ++i) mu_new[i] = ps.r[i] * ps.om[i];
      });
    blocks(c, [&](std::size_t b) {
      double diss = 0.0, work = 0.0;
      for (std::uint32_t i = c.first(b); i < c.last(b); ++i)
        for (std::uint32_t k = c.rs[i]; k < c.rs[i + 1]; ++k) {
          if (!(m.cn[k] > 0.0) && !(m.fel[k] != 0.0)) continue;
          double rn0, rt0, rn1, rt1;
          rel<kRot>(c, m, i, k, m.ox.data(), m.oy.data(), m.ou.data(), rn0, rt0);
          rel<kRot>(c, m, i, k, VX, VY, mu_new.data(), rn1, rt1);
          const double ft = kFric ? m.fdt[k] : 0.0;
          // Against the wall's own normal velocity (m.wb), not the solve's target m.wn: the drift's
          // gap rate is no body's velocity, and booked it made a fixed wall do work and a pair
          // orbiting in contact dissipate.
          diss -= h * (m.fdx[k] * (0.5 * (rn0 + rn1) - m.wb[k]) + ft * (0.5 * (rt0 + rt1) - m.wt[k]));
          if (k >= c.rw[i]) work += h * ((m.fdx[k] + m.fel[k]) * m.wb[k] + ft * m.wt[k]);
        }
      if (springs)
        block_springs(c, b, [&](std::size_t, int, std::size_t e, std::uint32_t ia, std::uint32_t ib) {
          auto rn = [&](const double* X, const double* Y) { return (X[ia] - X[ib]) * m.snx[e] + (Y[ia] - Y[ib]) * m.sny[e]; };
          diss += h * m.sc[e] * rn(m.sx.data(), m.sy.data()) * 0.5 * (rn(m.ox.data(), m.oy.data()) + rn(VX, VY));
        });
      s.blocks[b].diss += diss;
      s.blocks[b].work += work;
    });
  });
  tally.cg += team_tally.cg;
  tally.outer = std::max(tally.outer, team_tally.outer);
  tally.res = std::max(tally.res, team_tally.res);
  tally.unconverged = tally.unconverged || team_tally.unconverged;
}

// The first half kick's normal forces (the second's caps) moved to the list the drift rebuilt:
// a rebuild for motion keeps the spheres and their order, and every row is sorted by partner,
// so one merge per row; a pair new to the list was beyond the skin at x and had no force. The
// caps then do not depend on when the list is rebuilt (a resumed run rebuilds at its load).
void carry_first_normal_forces(SimulationImpl& s) {
  auto& m = s.imp;
  std::vector<double> old;
  old.swap(m.fn1);
  m.fn1.assign(s.nl.size(), 0.0);
  for (std::size_t i = 0; i + 1 < m.rs1.size() && i + 1 < s.nl.row_start.size(); ++i) {
    std::uint32_t a = m.rs1[i];
    const std::uint32_t ae = m.rs1[i + 1];
    for (std::uint32_t k = s.nl.row_start[i]; k < s.nl.row_start[i + 1]; ++k) {
      const std::uint32_t j = s.nl.partner[k];
      while (a < ae && m.pj1[a] < j) ++a;
      if (a < ae && m.pj1[a] == j) m.fn1[k] = old[a];
    }
  }
}

// Whether the list may lack a pair the drift at the present velocities closes: the first half
// kick's speculative set looks for those pairs in the list, so a list built some steps ago that
// lacked one gave another step than a list built now (a run resumed from a checkpoint builds
// its list at its load: ImplicitDamping.FastApproachResumedAtAnyStepIsTheSameBits). So each
// body's drift at its present speed is added to its displacement since the build.
bool stale_for_the_drift(const SimulationImpl& s) {
  const Particles& ps = s.ps;
  double v2 = 0.0;
  for (std::size_t i = 0; i < ps.n(); ++i) v2 = std::max(v2, ps.vx[i] * ps.vx[i] + ps.vy[i] * ps.vy[i]);
  const Walls& w = s.walls;
  double wv2 = 0.0;
  if (s.moving())
    for (std::size_t k = 0; k < w.size(); ++k) wv2 = std::max(wv2, w.wvx[k] * w.wvx[k] + w.wvy[k] * w.wvy[k]);
  return s.list_stale(s.dt_ * std::sqrt(v2), s.dt_ * std::sqrt(wv2));
}

// The step: half kick at (x, t), drift x' = x + dt v_1/2 (walls to t + dt), half kick at (x', t + dt).
template <class Nrm, bool kFric, bool kRot>
void implicit_step_with(SimulationImpl& s, const Nrm& nrm, const law::HaffWerner& hw) {
  Particles& ps = s.ps;
  auto& m = s.imp;
  const double dt = s.dt_;
  const auto N = static_cast<std::uint32_t>(s.n());
  // The last step's v_1/2 is of these very spheres (none added, removed or renumbered since).
  // The start is more than a count of iterations where an outer loop ends at its bound: the
  // speculative set (and with friction, the secant iteration's sliding set) is first taken at
  // the start iterate. Not with Haff-Werner friction: from the extrapolated start the disk the
  // turning wall carries (ImplicitDamping.TurningWallCarriesADiskAtVelocityVerletsOverlap) ended
  // at 0.76 of Verlet's overlap, outside the test's 10 %.
  const bool warm = !kFric && m.vhalf_uid == ps.uid && m.ox.size() == N && m.oy.size() == N &&
                    m.ou.size() == (kRot ? N : 0);
  m.ox.resize(N), m.oy.resize(N), m.ou.resize(kRot ? N : 0);
  for (auto* v : {&m.sx, &m.sy, &m.bx, &m.by, &m.rx, &m.ry, &m.zx, &m.zy, &m.px, &m.py, &m.qx, &m.qy, &m.bpx, &m.bpy})
    v->resize(N);
  for (auto* v : {&m.su, &m.bu, &m.ru, &m.zu, &m.pu, &m.qu, &m.bpu}) v->resize(kRot ? N : 0);
  const std::size_t G = ps.grains.size();
  s.blocks.assign((G + kBlock - 1) / kBlock, RowSums{});
  // The list is valid at x unless this is the first step or the scene changed: the last step's
  // drift checked these very positions (and a rebuild there made them the build positions). It
  // must also reach as far as this step's drift (stale_for_the_drift).
  if (stale_for_the_drift(s)) s.rebuild_list(), s.pred_disp2 = 0.0;
  // The offsets of the grain blocks in binv and bmat: every change of the grains (added, removed,
  // reordered) invalidates the list, so they are rebuilt with it (the drift's rebuild below
  // keeps the grains).
  if (m.boff_list != s.rebuilds || m.boff.size() != G + 1) {
    m.boff.resize(G + 1);
    m.boff[0] = 0;
    for (std::size_t q = 0; q < G; ++q) {
      const std::size_t nq = ps.grains[q].sphere_count * (kRot ? 3u : 2u);
      m.boff[q + 1] = m.boff[q] + nq * nq;
    }
    m.binv.resize(m.boff[G]);
    m.bmat.resize(m.boff[G]);
    m.boff_list = s.rebuilds;
  }
  SolveTally tally;
  half_kick<Nrm, kFric, kRot>(s, nrm, hw, false, warm, tally);

  const bool track = s.nl_valid && s.bx.size() == s.n();
  double d2max = 0.0;
  for (std::uint32_t i = 0; i < N; ++i) {
    ps.x[i] += dt * ps.vx[i];
    ps.y[i] += dt * ps.vy[i];
    if constexpr (kRot) ps.th[i] += dt * ps.om[i];
    if (track) {
      const double ex = ps.x[i] - s.bx[i], ey = ps.y[i] - s.by[i];
      d2max = std::max(d2max, ex * ex + ey * ey);
    }
  }
  s.pred_disp2 = track ? d2max : std::numeric_limits<double>::infinity();
  if (s.moving()) s.walls.advance(dt);
  if (s.list_stale()) {
    if constexpr (kFric) m.rs1 = s.nl.row_start, m.pj1 = s.nl.partner;
    s.rebuild_list(), s.pred_disp2 = 0.0;
    if constexpr (kFric) carry_first_normal_forces(s);
  }
  half_kick<Nrm, kFric, kRot>(s, nrm, hw, true, false, tally);
  if constexpr (!kFric) m.vhalf_uid = ps.uid;  // m.o* now hold this step's v_1/2 (read where warm)

  SolverStats& st = s.solver;
  ++st.steps;
  st.cg_iterations += static_cast<std::uint64_t>(tally.cg);
  st.cg_max_per_step = std::max(st.cg_max_per_step, static_cast<std::uint64_t>(tally.cg));
  st.outer_max_per_step = std::max(st.outer_max_per_step, static_cast<std::uint64_t>(tally.outer));
  st.unconverged_solves += tally.unconverged ? 1 : 0;
  st.residual_max = std::max(st.residual_max, tally.res);
}

}  // namespace

void SimulationImpl::implicit_step() {
  const law::HaffWerner hw{cfg.contact.gamma_s, cfg.contact.mu};
  const bool fric = cfg.effects.friction == FrictionModel::haff_werner;
  with_normal_law(cfg.contact, normal, [&](const auto& nrm) {
    using Nrm = std::decay_t<decltype(nrm)>;
    if (fric && rotation()) implicit_step_with<Nrm, true, true>(*this, nrm, hw);
    else if (fric) implicit_step_with<Nrm, true, false>(*this, nrm, hw);
    else if (rotation()) implicit_step_with<Nrm, false, true>(*this, nrm, hw);
    else implicit_step_with<Nrm, false, false>(*this, nrm, hw);
  });
  book_step(false);
}

}  // namespace granular::engine
