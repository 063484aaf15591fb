// The pair kernel: the contact law of one listed pair (grain-grain and grain-wall alike), two
// pairs at a time in SSE2 lanes where the laws allow it, and the loop over a range of owner rows.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <type_traits>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

#include "granular/engine/laws/registry.hpp"
#include "simulation_impl.hpp"

namespace granular::engine {

// Pointers of the pair kernel, taken once per step (vector indexing inside the loops
// would reload the data pointers after every store).
struct PairPtrs {
  const std::uint32_t *rs, *rw, *pj;
  double *fx, *fy, *ftv, *hs;
  const double* meff;
  const double *WX, *WY, *WR, *WVX, *WVY, *WS;
  const double *X, *Y, *VX, *VY, *R, *IR, *OM;
  const std::uint32_t* GI;
  std::uint32_t nn;
};

// The contact law of one listed pair, the same for grain-grain and grain-wall pairs: the
// run's normal law Nrm, its tangential law Fr where `fric` (not inside a grain). A pair that does
// not touch gets zero force; a Cundall-Strack spring of a pair that opened is dropped
// and its energy booked as dissipated. `spin_i`, `spin_j`: r w of the two partners
// (zero without rotation). The kernel is bound by each pair's chain of dependent
// operations, not by the instruction count: 1/d comes from 1/d^2 beside the square
// root, and v_n, v_t from the unnormalised e, so that they do not wait for n. Grain
// pairs without history go two at a time through contact_law2 (below). Tried and no
// faster (docs/engine.md): `omp simd` over the slots or per row; on the bench lattice,
// where nearly every listed pair touches, also an early exit for pairs apart,
// branch-free diagnostics and a first pass that lists the touching pairs.
struct ContactOut {
  double fx, fy, ft, s, diss, xi_ov, nx, ny, fn;
  bool touch;
};
/// Under a law::kInjects law also the normal dashpot's part of diss (signed): a type of its
/// own, so that the other laws' kernel is the one without it.
struct ContactOutSplit : ContactOut {
  double ndiss;
};
template <class Fr, class Nrm, bool kWall>
[[gnu::always_inline]] inline auto contact_law(const Fr& fr, const Nrm& nrm, double dt,
                                                             double ex, double ey, double rsum, double rvx, double rvy,
                                                             double spin_i, double spin_j, double meff, bool fric,
                                                             double s_old) {
  const double d2 = ex * ex + ey * ey;
  const bool touch = d2 < rsum * rsum;
  const double d = std::sqrt(d2);
  // 1/d as d/d^2: the division runs beside the square root instead of after it (the
  // pair's chain of dependent operations is what bounds the kernel). Coincident
  // centres: n = 0, no NaN.
  const double inv_d = d * (1.0 / std::max(d2, 1e-300));
  const double nx = ex * inv_d, ny = ey * inv_d;
  const double xi_ov = rsum - d;
  const double vn = (rvx * ex + rvy * ey) * inv_d;
  const double fn = nrm.force(xi_ov, vn, meff);
  double diss = nrm.dissipation_rate(xi_ov, vn, fn) * dt;
  [[maybe_unused]] const double ndiss = diss;
  using Out = std::conditional_t<law::kInjects<Nrm>, ContactOutSplit, ContactOut>;
  const auto out = [&](const ContactOut& c) -> Out {
    if constexpr (law::kInjects<Nrm>) return {c, ndiss};
    else return c;
  };
  double ft = 0.0, s = 0.0;
  if constexpr (Fr::kActive) {
    // Walls: (v.t - r_i w_i) - r_w Omega, the association the separate wall loop had.
    const double vt0 = (-rvx * ey + rvy * ex) * inv_d;
    const double vt = kWall ? (vt0 - spin_i) - spin_j : vt0 - (spin_i + spin_j);
    double fdiss;
    if constexpr (Fr::kHistory) {
      const auto res = fr.update(s_old, vt, meff, fn, dt);
      ft = res.f_t;
      s = res.s;
      fdiss = res.dissipated;
    } else {
      ft = fr.force(vt, meff, fn);
      fdiss = Fr::dissipation_rate(ft, vt) * dt;
    }
    ft = fric ? ft : 0.0;
    s = fric ? s : 0.0;
    diss += fric ? fdiss : 0.0;
  }
  if (!touch) {
    double lost = 0.0;
    if constexpr (Fr::kHistory) lost = fr.energy(s_old);
    return out({0.0, 0.0, 0.0, 0.0, lost, xi_ov, nx, ny, 0.0, false});
  }
  return out({fn * nx - ft * ny, fn * ny + ft * nx, ft, s, diss, xi_ov, nx, ny, fn, true});
}

// A law::kInjects law's dashpot work of a touching pair, split into what it took (lit[0]) and
// gave (lit[1]).
[[gnu::always_inline]] inline void book_injection(double* lit, double ndiss) {
  lit[0] += std::max(ndiss, 0.0);
  lit[1] += std::max(-ndiss, 0.0);
}

#if defined(__SSE2__)
// Two grain-grain pairs of contact_law at once, in SSE2 lanes: the same operations in
// the same order (IEEE sqrt and division are exact in either form; the laws' force2 keep
// their scalar operand order), so the results are bit for bit the scalar law's. Only for
// laws that declare lanes (kLanes); a law with history (Cundall-Strack) gets the two springs
// s_old and returns the new ones in s, as contact_law does (zero where a lane does not touch
// or lies inside a grain, the spring's energy then booked as dissipated).
struct ContactOut2 {
  __m128d fx, fy, ft, s, diss, xi_ov;
  int touch;  // bit l: lane l touches
};
template <class Fr, class Nrm>
[[gnu::always_inline]] inline ContactOut2 contact_law2(const Fr& fr, const Nrm& nrm, double dt, __m128d ex,
                                                       __m128d ey, __m128d rsum, __m128d rvx, __m128d rvy,
                                                       __m128d spin_i, __m128d spin_j, __m128d meff, __m128d fric,
                                                       __m128d s_old) {
  static_assert(Fr::kLanes && Nrm::kLanes && !law::kInjects<Nrm>);  // no lane books an injection
  const __m128d sign = _mm_set1_pd(-0.0), zero = _mm_setzero_pd(), vdt = _mm_set1_pd(dt);
  const __m128d d2 = _mm_add_pd(_mm_mul_pd(ex, ex), _mm_mul_pd(ey, ey));
  const __m128d touch = _mm_cmplt_pd(d2, _mm_mul_pd(rsum, rsum));
  const __m128d d = _mm_sqrt_pd(d2);
  const __m128d inv_d = _mm_mul_pd(d, _mm_div_pd(_mm_set1_pd(1.0), _mm_max_pd(_mm_set1_pd(1e-300), d2)));
  const __m128d nx = _mm_mul_pd(ex, inv_d), ny = _mm_mul_pd(ey, inv_d);
  const __m128d xi_ov = _mm_sub_pd(rsum, d);
  const __m128d vn = _mm_mul_pd(_mm_add_pd(_mm_mul_pd(rvx, ex), _mm_mul_pd(rvy, ey)), inv_d);
  __m128d fn, ndiss;
  nrm.force2(xi_ov, vn, meff, fn, ndiss);
  __m128d diss = _mm_mul_pd(ndiss, vdt);
  __m128d ft = zero, s = zero;
  if constexpr (Fr::kActive) {
    const __m128d vt0 = _mm_mul_pd(_mm_add_pd(_mm_mul_pd(_mm_xor_pd(rvx, sign), ey), _mm_mul_pd(rvy, ex)), inv_d);
    const __m128d vt = _mm_sub_pd(vt0, _mm_add_pd(spin_i, spin_j));
    __m128d fdiss;
    if constexpr (Fr::kHistory) {
      fr.update2(s_old, vt, meff, fn, dt, ft, s, fdiss);
      s = _mm_and_pd(_mm_and_pd(touch, fric), s);
    } else {
      fr.force2(vt, meff, fn, ft, fdiss);
      fdiss = _mm_mul_pd(fdiss, vdt);
    }
    ft = _mm_and_pd(fric, ft);
    diss = _mm_add_pd(diss, _mm_and_pd(fric, fdiss));
  }
  diss = _mm_and_pd(touch, diss);
  if constexpr (Fr::kHistory) diss = _mm_or_pd(diss, _mm_andnot_pd(touch, fr.energy2(s_old)));  // spring lost
  return {_mm_and_pd(touch, _mm_sub_pd(_mm_mul_pd(fn, nx), _mm_mul_pd(ft, ny))),
          _mm_and_pd(touch, _mm_add_pd(_mm_mul_pd(fn, ny), _mm_mul_pd(ft, nx))), _mm_and_pd(touch, ft), s,
          diss, xi_ov, _mm_movemask_pd(touch)};
}
inline constexpr bool kPairLanes = true;
#else
inline constexpr bool kPairLanes = false;
#endif

// Owner rows i0..i1-1: a force per listed pair, written to the pair's slot. Grain
// partners first, then walls (one contact law for both). Grain pairs go two at a time
// through SSE2 lanes where both laws allow it (kPairLanes, kLanes); a grain pair left
// over at the end of a row waits for the next row's first one. Diagnostics are added to
// `sums` in slot order, the grain pairs' first, then the walls': so the sums do not
// depend on which pairs that do not touch are listed (a restored run rebuilds its list
// at another step).
// kRound: every grain is one sphere, so no pair lies inside a grain. `split`: law::kInjects
// laws, where the dashpot's work taken and given is added (two doubles; else unused).
template <class Fr, class Nrm, bool kRot, bool kMoving, bool kRound = false>
void pair_rows(const PairPtrs& p, const Fr& fr_in, const Nrm& nrm_in, double dt, std::uint32_t i0, std::uint32_t i1,
               RowSums& sums, [[maybe_unused]] double* split = nullptr) {
  // Local copies: stores through the slot pointers could alias the laws' doubles.
  const Fr fr = fr_in;
  const Nrm nrm = nrm_in;
  double* __restrict fx = p.fx;
  double* __restrict fy = p.fy;
  double* __restrict ftv = p.ftv;
  double* __restrict hs = p.hs;
  const double* X = p.X; const double* Yp = p.Y; const double* VX = p.VX; const double* VY = p.VY;
  const double* R = p.R; const double* IR = p.IR; const double* OM = p.OM;
  const std::uint32_t* GI = p.GI;
  const double* ME = p.meff;
  const double* WX = p.WX; const double* WY = p.WY; const double* WR = p.WR;
  const double* WVX = p.WVX; const double* WVY = p.WVY; const double* WS = p.WS;
  const std::uint32_t* rs = p.rs; const std::uint32_t* rw = p.rw; const std::uint32_t* pj = p.pj;
  const std::uint32_t nn = p.nn;
  // Writes the pair's slot.
  auto store = [fx, fy, ftv, hs](std::uint32_t k, const ContactOut& c) {
    fx[k] = c.fx;
    fy[k] = c.fy;
    if constexpr (Fr::kActive) ftv[k] = c.ft;
    if constexpr (Fr::kHistory) hs[k] = c.s;
  };
  RowSums acc = sums, wall_acc;
  [[maybe_unused]] double lit[2] = {0.0, 0.0}, wall_lit[2] = {0.0, 0.0};  // law::kInjects laws only
  // Diagnostics of one grain-grain pair.
  auto grain_diag = [&acc, IR](std::uint32_t i, std::uint32_t j, bool other, bool touch, double diss, double xi_ov) {
    acc.diss += diss;
    if (!touch) return;
    // overlap / smaller radius; inside a grain a shape strain, kept apart (RowSums::touching)
    acc.touching(other, xi_ov * std::max(IR[i], IR[j]));
  };
  auto grain_pair = [&](std::uint32_t k, std::uint32_t i) {
    const std::uint32_t j = pj[k];
    const bool other = kRound || GI[j] != GI[i];  // no friction inside a grain
    const auto c = contact_law<Fr, Nrm, false>(fr, nrm, dt, X[i] - X[j], Yp[i] - Yp[j], R[i] + R[j], VX[i] - VX[j],
                                                VY[i] - VY[j], kRot ? R[i] * OM[i] : 0.0, kRot ? R[j] * OM[j] : 0.0,
                                                ME[k], other, Fr::kHistory ? hs[k] : 0.0);
    store(k, c);
    grain_diag(i, j, other, c.touch, c.diss, c.xi_ov);
    if constexpr (law::kInjects<Nrm>)
      if (c.touch) book_injection(lit, c.ndiss);
  };
  [[maybe_unused]] std::uint32_t held_k = 0, held_i = 0;
  [[maybe_unused]] bool held = false;  // a grain pair waiting for a second lane
  for (std::uint32_t i = i0; i < i1; ++i) {
    const std::uint32_t kw = rw[i], kend = rs[i + 1];
    if constexpr (kPairLanes && Fr::kLanes && Nrm::kLanes) {
#if defined(__SSE2__)
      for (std::uint32_t k = rs[i]; k < kw; ++k) {
        if (!held) {
          held_k = k;
          held_i = i;
          held = true;
          continue;
        }
        held = false;
        const std::uint32_t ka = held_k, ia = held_i, ja = pj[ka], jb = pj[k];
        auto lanes = [](const double* v, std::uint32_t a, std::uint32_t b) { return _mm_set_pd(v[b], v[a]); };
        const bool oa = kRound || GI[ja] != GI[ia], ob = kRound || GI[jb] != GI[i];
        const __m128d fric = _mm_castsi128_pd(_mm_set_epi64x(ob ? -1 : 0, oa ? -1 : 0));
        const __m128d zero = _mm_setzero_pd();
        const ContactOut2 c = contact_law2<Fr, Nrm>(
            fr, nrm, dt, _mm_sub_pd(lanes(X, ia, i), lanes(X, ja, jb)), _mm_sub_pd(lanes(Yp, ia, i), lanes(Yp, ja, jb)),
            _mm_add_pd(lanes(R, ia, i), lanes(R, ja, jb)), _mm_sub_pd(lanes(VX, ia, i), lanes(VX, ja, jb)),
            _mm_sub_pd(lanes(VY, ia, i), lanes(VY, ja, jb)),
            kRot ? _mm_mul_pd(lanes(R, ia, i), lanes(OM, ia, i)) : zero,
            kRot ? _mm_mul_pd(lanes(R, ja, jb), lanes(OM, ja, jb)) : zero, lanes(ME, ka, k), fric,
            Fr::kHistory ? lanes(hs, ka, k) : zero);
        _mm_storel_pd(fx + ka, c.fx);
        _mm_storeh_pd(fx + k, c.fx);
        _mm_storel_pd(fy + ka, c.fy);
        _mm_storeh_pd(fy + k, c.fy);
        if constexpr (Fr::kActive) {
          _mm_storel_pd(ftv + ka, c.ft);
          _mm_storeh_pd(ftv + k, c.ft);
        }
        if constexpr (Fr::kHistory) {
          _mm_storel_pd(hs + ka, c.s);
          _mm_storeh_pd(hs + k, c.s);
        }
        grain_diag(ia, ja, oa, (c.touch & 1) != 0, _mm_cvtsd_f64(c.diss), _mm_cvtsd_f64(c.xi_ov));
        grain_diag(i, jb, ob, (c.touch & 2) != 0, _mm_cvtsd_f64(_mm_unpackhi_pd(c.diss, c.diss)),
                   _mm_cvtsd_f64(_mm_unpackhi_pd(c.xi_ov, c.xi_ov)));
      }
#endif
    } else {
      for (std::uint32_t k = rs[i]; k < kw; ++k) grain_pair(k, i);
    }
    const double xi = X[i], yi = Yp[i], vxi = VX[i], vyi = VY[i], ri = R[i], iri = IR[i];
    const double spin_i = kRot ? ri * OM[i] : 0.0;
    for (std::uint32_t k = kw; k < kend; ++k) {
      const std::uint32_t w = pj[k] - nn;
      double rvx = vxi, rvy = vyi, wspin_w = 0.0;
      if constexpr (kMoving) {
        rvx -= WVX[w];
        rvy -= WVY[w];
        wspin_w = WS[w];
      }
      const auto c = contact_law<Fr, Nrm, true>(fr, nrm, dt, xi - WX[w], yi - WY[w], ri + WR[w], rvx, rvy, spin_i,
                                                 kMoving ? WR[w] * wspin_w : 0.0,  // wall spin = Omega
                                                 ME[k], true, Fr::kHistory ? hs[k] : 0.0);
      store(k, c);
      wall_acc.diss += c.diss;
      if (!c.touch) continue;
      if constexpr (law::kInjects<Nrm>) book_injection(wall_lit, c.ndiss);
      if constexpr (kMoving) {
        // Power of the wall on the grain: F . (velocity of the wall's surface point,
        // v_w + Omega z x (r_w n) = v_w + Omega r_w t).
        const double cvx = WVX[w] - wspin_w * WR[w] * c.ny, cvy = WVY[w] + wspin_w * WR[w] * c.nx;
        wall_acc.work += (c.fx * cvx + c.fy * cvy) * dt;
      }
      const double frac = c.xi_ov * std::max(iri, 1.0 / WR[w]);
      wall_acc.ovl_max = std::max(wall_acc.ovl_max, frac);
      wall_acc.ovl += frac;
      ++wall_acc.nc;
    }
  }
  if (held) grain_pair(held_k, held_i);
  acc.diss += wall_acc.diss;
  acc.work += wall_acc.work;
  if constexpr (law::kInjects<Nrm>)
    if (split) {
      split[0] += lit[0] + wall_lit[0];
      split[1] += lit[1] + wall_lit[1];
    }
  acc.ovl += wall_acc.ovl;
  acc.ovl_max = std::max(acc.ovl_max, wall_acc.ovl_max);
  acc.nc += wall_acc.nc;
  sums = acc;
}

}  // namespace granular::engine
