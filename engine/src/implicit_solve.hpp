// implicit_damping's solve (implicit_step.cpp): A = M + dt J^T C J by grain blocks and couplings, its
// right-hand side, the grain-block preconditioner and the conjugate gradients, over fixed
// blocks of grains with ordered sums (results independent of the thread count).
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <vector>

#include "grain_forces.hpp"
#include "simulation_impl.hpp"
#include "team.hpp"

namespace granular::engine::implicit {

constexpr std::size_t kBlock = 256;  // grains per block: the unit of the ordered sums and of the thread split
constexpr int kMaxCg = 100;          // CG iterations per solve (bound; counted in SolverStats)
constexpr int kMaxOuter = 4;         // solves per half kick on Haff-Werner's set or the speculative set (+1 if unsettled)
// Relative preconditioned residual that ends a solve, against the step's first residual (unless
// the absolute floor of IntegratorConfig::solver_tolerance ends it first): the
// kick applies the pair forces at v*, so an inexact v* costs neither momentum nor the books'
// closure, only an error of this size in the damping forces.
constexpr double kCgTol = 1e-6;
// A step of Haff-Werner's friction is taken as the last once, at its end, no contact's
// friction in the solved system is off the law's (at the fixed cap) by more than this of its cap.
constexpr double kCapTol = 1e-2;

// What assemble() measures for solve()'s stops: b's size and the weights' (both in the Jacobi norm).
struct Norms {
  double rhs = 0.0, weight = 0.0;
};

using Coupling = SimulationImpl::ImplicitCoupling;

struct Ctx {
  SimulationImpl& s;
  std::size_t G, NB;
  int T;
  double dt;
  const GrainInfo* GR;
  const std::uint32_t *rs, *rw, *pj, *cs, *ce;
  std::uint32_t N;
  int t = 0, nt = 1;  // this thread of the half kick's team and the team's size (team())
  // This thread's count of reductions so far (which of the two sum buffers is next), set by
  // team(): held by pointer, so that a copy of the Ctx counts on with it.
  unsigned* sums = nullptr;
  // Sphere range of block b.
  std::uint32_t first(std::size_t b) const { return GR[b * kBlock].first_sphere; }
  std::uint32_t last(std::size_t b) const {
    const std::size_t g1 = std::min(G, (b + 1) * kBlock);
    return g1 < G ? GR[g1].first_sphere : N;
  }
};

// A half kick runs as one team (SPMD): every thread runs all of its code, each block loop
// gives each thread its static share of the blocks and ends in a barrier, and every thread
// computes each sum itself in block order, so all follow the same control flow. One region a
// half kick (team.hpp's on_team): a region per block loop (about 80 a step on fig. 2's drum)
// made two threads 1.16x one. f(c) gets the thread's own copy of c.
template <class F>
void team(const Ctx& c0, F&& f) {
  on_team(c0.T, [&](int t, int nt) {
    unsigned sums = 0;
    Ctx c = c0;
    c.t = t;
    c.nt = nt;
    c.sums = &sums;
    f(c);
  });
}

// The first block of thread t's share: contiguous shares of about G / nt grains each, not of
// NB / nt blocks (the last block is partial: 600 grains in blocks of 256 went 512 | 88 and the
// second thread waited). Which thread does a block does not change a bit of the results.
inline std::size_t share_start(const Ctx& c, int t) {
  const std::size_t nt = static_cast<std::size_t>(c.nt), tt = static_cast<std::size_t>(t);
  return std::min(c.NB, (c.G * tt / nt + kBlock / 2) / kBlock);
}

// Calls f(b) for this thread's blocks, then waits for the team: what any thread wrote in the
// loop is visible to all after it.
template <class F>
void blocks(const Ctx& c, F&& f) {
  const std::size_t b0 = c.t == 0 ? 0 : share_start(c, c.t), b1 = c.t + 1 == c.nt ? c.NB : share_start(c, c.t + 1);
  for (std::size_t b = b0; b < b1; ++b) f(b);
  if (c.nt > 1) {
#pragma omp barrier
  }
}

// Sums over the blocks of the two values f(b, a, w) sets (both start at 0), in block order: the
// same bits on every thread and for any team size. Two buffers taken in turn: a thread that
// writes one again has passed the barrier of the sum between, which every thread reaches only
// after reading this one.
struct Sums2 {
  double a = 0.0, w = 0.0;
};
template <class F>
Sums2 sum_blocks2(const Ctx& c, F&& f) {
  auto& buf = c.s.imp.part[(*c.sums)++ & 1u];
  blocks(c, [&](std::size_t b) {
    double a = 0.0, w = 0.0;
    f(b, a, w);
    buf[2 * b] = a;
    buf[2 * b + 1] = w;
  });
  Sums2 t;
  for (std::size_t b = 0; b < c.NB; ++b) t.a += buf[2 * b], t.w += buf[2 * b + 1];
  return t;
}

// The sum over the blocks of f(b), in block order (sum_blocks2).
template <class F>
double sum_blocks(const Ctx& c, F&& f) {
  return sum_blocks2(c, [&](std::size_t b, double& a, double&) { a = f(b); }).a;
}

// Calls f(q, sp, e, ia, ib) for the springs of the composite grains of block b: grain q, spring
// sp, its index e = 8 q + sp and its two spheres.
template <class F>
void block_springs(const Ctx& c, std::size_t b, F&& f) {
  const std::size_t g1 = std::min(c.G, (b + 1) * kBlock);
  for (std::size_t q = b * kBlock; q < g1; ++q) {
    if (!c.GR[q].composite) continue;
    const std::uint32_t f0 = c.GR[q].first_sphere;
    for (int sp = 0; sp < 8; ++sp)
      f(q, sp, 8 * q + static_cast<std::size_t>(sp), f0 + static_cast<std::uint32_t>(kSpringPairs[sp][0]),
        f0 + static_cast<std::uint32_t>(kSpringPairs[sp][1]));
  }
}

inline GatherPtrs slot_gather(const Ctx& c, const double* fx, const double* fy, const double* ft) {
  const SimulationImpl& s = c.s;
  return {c.cs, c.ce, c.rs, fx, fy, ft, s.ps.grain_L.data(), c.GR, law::DampedSpring{s.cfg.spring.alpha, s.cfg.spring.gamma_sp}};
}

// Sets every pair slot's force on its owner from f(i, k, fn, ft) (normal and tangential
// components) into m.fd{x,y,t}, and returns the gather of those slots per grain.
template <bool kFric, class F>
GatherPtrs slot_forces(const Ctx& c, F&& f) {
  auto& m = c.s.imp;
  blocks(c, [&](std::size_t b) {
    for (std::uint32_t i = c.first(b); i < c.last(b); ++i)
      for (std::uint32_t k = c.rs[i]; k < c.rs[i + 1]; ++k) {
        double fn, ft;
        f(i, k, fn, ft);
        m.fdx[k] = fn * m.nx[k] - ft * m.ny[k];
        m.fdy[k] = fn * m.ny[k] + ft * m.nx[k];
        if constexpr (kFric) m.fdt[k] = ft;
      }
  });
  return slot_gather(c, m.fdx.data(), m.fdy.data(), kFric ? m.fdt.data() : nullptr);
}

// Relative normal and tangential velocity of slot k (owner i) for the velocity field (X, Y, U)
// (U = r w, zero without rotation); walls take the constant parts wn, wt out (they are in b).
template <bool kRot>
inline void rel(const Ctx& c, const SimulationImpl::ImplicitScratch& m, std::uint32_t i, std::uint32_t k, const double* X,
                const double* Y, const double* U, double& rn, double& rt) {
  const double nx = m.nx[k], ny = m.ny[k];
  double dx = X[i], dy = Y[i], u = kRot ? U[i] : 0.0;
  if (k < c.rw[i]) {
    const std::uint32_t j = c.pj[k];
    dx -= X[j];
    dy -= Y[j];
    if constexpr (kRot) u += U[j];
  }
  rn = dx * nx + dy * ny;
  rt = -dx * ny + dy * nx - u;
}

// The grain-block preconditioner: A restricted to one grain's degrees of freedom (x, y and, with
// rotation, u = r w of each sphere), i.e. the masses, every contact's own-sphere terms, the
// contacts and springs inside the grain with their couplings, inverted per grain. It takes the
// stiff intra-grain dashpots (gamma_sp) and the translation-rotation coupling of friction out of
// the CG's spectrum; what is left is the coupling between grains.
//
// In place: the row-major n x n block A (symmetric positive definite: M + dt J^T C J, C >= 0)
// becomes its inverse, by a Cholesky factor L, W = L^-1 and A^-1 = W^T W: about n^3/2
// multiply-adds. Eigen's LLT and solve(Identity) on a dynamic-size block took n^3/6 + n^3 with
// its overhead, a third of the CPU of a pour of the paper drum (perf, 1500 spheres). The
// inverse, not the factor, is what precondition() applies: a dense product, where the factor's
// two triangular sweeps are a chain of dependent rows (measured 1.32x slower a step).
// The largest grain block: a composite grain's 5 spheres x (x, y, r omega). The scratch arrays
// of the inversion and of precondition() are sized by it; no grain has more spheres (the
// builders make 1 or 5, a checkpoint with any other count is refused at load).
inline constexpr int kMaxGrainBlock = static_cast<int>(GrainInfo::kMaxSpheres) * 3;

// kN > 0: the size as a constant (a composite grain's 10 or 15), so that the loops unroll; the
// same operations in the same order as for a size given at run time (kN = 0), so the same bits.
template <int kN>
void invert_spd_in_place(double* a, int n_run) {
  const int n = kN > 0 ? kN : n_run;
  double w[kMaxGrainBlock * kMaxGrainBlock];
  for (int j = 0; j < n; ++j) {  // L, its diagonal stored inverted, in a's lower triangle
    double d = a[j * n + j];
    for (int k = 0; k < j; ++k) d -= a[j * n + k] * a[j * n + k];
    const double inv = 1.0 / std::sqrt(d);
    a[j * n + j] = inv;
    for (int i = j + 1; i < n; ++i) {
      double v = a[i * n + j];
      for (int k = 0; k < j; ++k) v -= a[i * n + k] * a[j * n + k];
      a[i * n + j] = v * inv;
    }
  }
  for (int j = 0; j < n; ++j) {  // W = L^-1, lower triangular
    w[j * n + j] = a[j * n + j];
    for (int i = j + 1; i < n; ++i) {
      double v = 0.0;
      for (int k = j; k < i; ++k) v += a[i * n + k] * w[k * n + j];
      w[i * n + j] = -v * a[i * n + i];
    }
  }
  for (int i = 0; i < n; ++i)  // A^-1 = W^T W
    for (int j = i; j < n; ++j) {
      double v = 0.0;
      for (int k = j; k < n; ++k) v += w[k * n + i] * w[k * n + j];
      a[i * n + j] = a[j * n + i] = v;
    }
}

inline void invert_spd_in_place(double* a, int n) {
  if (n == 10) return invert_spd_in_place<10>(a, n);
  if (n == 15) return invert_spd_in_place<15>(a, n);
  invert_spd_in_place<0>(a, n);
}

// z = B r for one grain's n x n block B, r . z added to acc. B is symmetric bit for bit
// (grain_block and invert_spd_in_place make it so), so column j is row j and z is taken as a
// sum of rows r_j B[j, :]: every z_i sums its products in j order, as a row's dot product
// would, with the same bits, but in vector lanes (a row's dot product is a chain of dependent
// adds the compiler may not reorder).
template <int kN, bool kDot>
[[gnu::always_inline]] inline void block_product(const double* __restrict B, const double* __restrict r,
                                                 double* __restrict z, int n_run, double& acc) {
  const int n = kN > 0 ? kN : n_run;
  double v[kMaxGrainBlock];  // local, so that the lanes stay in registers (z and acc may alias nothing)
  for (int i = 0; i < n; ++i) v[i] = 0.0;
  for (int j = 0; j < n; ++j) {
    const double rj = r[j];
    const double* __restrict row = B + j * n;
    for (int i = 0; i < n; ++i) v[i] += row[i] * rj;
  }
  double a = acc;
  for (int i = 0; i < n; ++i) {
    z[i] = v[i];
    if constexpr (kDot) a += r[i] * v[i];
  }
  acc = a;
}

// Z = B X per grain of block b for the grains' blocks `blocks` (A's, or their inverses),
// adding X . Z to acc when kDot.
template <bool kRot, bool kDot>
void grain_products(const Ctx& c, std::size_t b, const std::vector<double>& blocks, const double* X, const double* Y,
                    const double* U, double* ZX, double* ZY, double* ZU, double& acc) {
  constexpr int nd = kRot ? 3 : 2;
  const std::size_t g1 = std::min(c.G, (b + 1) * kBlock);
  for (std::size_t q = b * kBlock; q < g1; ++q) {
    const GrainInfo& gi = c.GR[q];
    const std::uint32_t f = gi.first_sphere;
    const int n = static_cast<int>(gi.sphere_count) * nd;
    double r[kMaxGrainBlock], z[kMaxGrainBlock];
    for (std::uint32_t a = 0; a < gi.sphere_count; ++a) {
      r[a * nd] = X[f + a];
      r[a * nd + 1] = Y[f + a];
      if constexpr (kRot) r[a * nd + 2] = U[f + a];
    }
    const double* B = blocks.data() + c.s.imp.boff[q];
    if (n == 5 * nd) block_product<5 * nd, kDot>(B, r, z, n, acc);
    else block_product<0, kDot>(B, r, z, n, acc);
    for (std::uint32_t a = 0; a < gi.sphere_count; ++a) {
      ZX[f + a] = z[a * nd];
      ZY[f + a] = z[a * nd + 1];
      if constexpr (kRot) ZU[f + a] = z[a * nd + 2];
    }
  }
}

// Whether pair slot k's dashpot or friction acts (a slot apart has neither).
template <bool kFric>
inline bool damps(const SimulationImpl::ImplicitScratch& m, std::uint32_t k) {
  return m.cn[k] > 0.0 || (kFric && m.ct[k] > 0.0);
}

// ---- A p = M p - dt F_damp(p) and p.A p (per-block partials) ----
// A's grain blocks (m.bmat, what the preconditioner inverts: the masses, every slot's
// own-sphere terms, the contacts and springs inside the grain) times p, plus the couplings
// between grains (m.cpl, assemble's list of the contacts that damp). A pass over every pair
// slot of the list and a gather over its rows took 42 % of fig. 2's turning bed; the list's
// slots are mostly apart (cn = 0) or inside a grain, where the dense block is one pass.
// apply() makes the blocks' product; apply_known_blocks() takes it from solve()'s recursion.
//
// Q = (the blocks' product, set by `blocks_into_q`) + the couplings' P, per block b; returns P.Q.
template <bool kFric, bool kRot, class BlocksIntoQ>
double coupled_product(const Ctx& c, std::size_t b, const double* PX, const double* PY, const double* PU, double* QX,
                       double* QY, double* QU, BlocksIntoQ&& blocks_into_q) {
  const auto& m = c.s.imp;
  const double dt = c.dt;
  blocks_into_q();
  // Sphere i's row, column j: dt (c_n Jn_i^T Jn_j + c_t Jt_i^T Jt_j), with Jn = sg (n, 0) and
  // Jt = (-sg n_y, sg n_x, -1), sg = +1 for the slot's owner and -1 for its partner.
  for (const Coupling& e : m.cpl[b]) {
    const std::uint32_t i = e.i, j = e.j, k = e.k;
    const double nx = m.nx[k], ny = m.ny[k], sg = e.owner ? 1.0 : -1.0;
    const double pn = -sg * (nx * PX[j] + ny * PY[j]);  // Jn_j . p_j
    const double fn = dt * m.cn[k] * pn * sg;
    QX[i] += fn * nx;
    QY[i] += fn * ny;
    if constexpr (kFric) {
      const double pt = -sg * (-ny * PX[j] + nx * PY[j]) - (kRot ? PU[j] : 0.0);  // Jt_j . p_j
      const double ft = dt * m.ct[k] * pt;
      QX[i] -= ft * sg * ny;
      QY[i] += ft * sg * nx;
      if constexpr (kRot) QU[i] -= ft;
    }
  }
  double pq = 0.0;
  for (std::uint32_t i = c.first(b); i < c.last(b); ++i) {
    pq += PX[i] * QX[i] + PY[i] * QY[i];
    if constexpr (kRot) pq += PU[i] * QU[i];
  }
  return pq;
}

template <bool kFric, bool kRot>
double apply(const Ctx& c, const double* PX, const double* PY, const double* PU, double* QX, double* QY, double* QU) {
  const auto& m = c.s.imp;
  return sum_blocks(c, [&](std::size_t b) {
    return coupled_product<kFric, kRot>(c, b, PX, PY, PU, QX, QY, QU, [&] {
      double unused = 0.0;
      grain_products<kRot, false>(c, b, m.bmat, PX, PY, PU, QX, QY, QU, unused);
    });
  });
}

// A p where the blocks' part B p is already known (m.bp{x,y,u}, the CG's recursion where the
// preconditioner is B's very inverse: see solve()).
template <bool kFric, bool kRot>
double apply_known_blocks(const Ctx& c) {
  auto& m = c.s.imp;
  return sum_blocks(c, [&](std::size_t b) {
    const auto known_into_q = [&] {
      for (std::uint32_t i = c.first(b); i < c.last(b); ++i) {
        m.qx[i] = m.bpx[i];
        m.qy[i] = m.bpy[i];
        if constexpr (kRot) m.qu[i] = m.bpu[i];
      }
    };
    return coupled_product<kFric, kRot>(c, b, m.px.data(), m.py.data(), m.pu.data(), m.qx.data(), m.qy.data(),
                                        m.qu.data(), known_into_q);
  });
}

// Conjugate gradients with the grain-block preconditioner from the current m.s{x,y,u}; returns
// the iterations.
// nb: assemble's norms (the right-hand side's, the round-off floor; the weight's, the absolute one).
// rz_ref: the step's first residual (set by the first solve, 0 on entry), which the later
// solves of the outer fixed point are measured against.
// fresh_inverse: m.binv was inverted from this very m.bmat (assemble called with `factor`, as
// every Haff-Werner solve and each step's first frictionless one are). Then B z = r, so the
// blocks' part of A p follows p's own recursion, B p = r + beta B p, and an iteration makes one
// dense product per grain, the preconditioner's, not two (on fig. 2's frictionless turning bed,
// where only a step's first solve has it: 3.7 % fewer instructions, 1 % of the wall time). The
// CG then solves with binv^-1 in place of B: apart by the inverse's round-off, about cond(B)
// eps, far below the CG's tolerance.
template <bool kFric, bool kRot>
int solve(const Ctx& c, const Norms& nb, double& rel_res, double& rz_ref, bool fresh_inverse) {
  auto& m = c.s.imp;
  apply<kFric, kRot>(c, m.sx.data(), m.sy.data(), m.su.data(), m.qx.data(), m.qy.data(), m.qu.data());
  double rz = precondition<kRot>(c, [&](std::size_t b) {
    for (std::uint32_t i = c.first(b); i < c.last(b); ++i) {
      m.rx[i] = m.bx[i] - m.qx[i];
      m.ry[i] = m.by[i] - m.qy[i];
      if constexpr (kRot) m.ru[i] = m.bu[i] - m.qu[i];
    }
  });
  blocks(c, [&](std::size_t b) {
    for (std::uint32_t i = c.first(b); i < c.last(b); ++i) {
      m.px[i] = m.zx[i];
      m.py[i] = m.zy[i];
      if constexpr (kRot) m.pu[i] = m.zu[i];
      if (fresh_inverse) {
        m.bpx[i] = m.rx[i];
        m.bpy[i] = m.ry[i];
        if constexpr (kRot) m.bpu[i] = m.ru[i];
      }
    }
  });
  if (!(rz_ref > 0.0)) rz_ref = rz;
  // Absolute floor: the residual as a force per sphere against the sphere's weight, in the same
  // Jacobi norm (b carries dt (F + m g), so the weight's share of it is dt m g).
  const double tol_g = c.s.cfg.integrator.solver_tolerance;
  const double rz0 = rz_ref, stop = std::max({kCgTol * kCgTol * rz0, 1e-30 * nb.rhs, tol_g * tol_g * nb.weight});
  int it = 0;
  while (rz > stop && it < kMaxCg) {
    const double pq =
        fresh_inverse ? apply_known_blocks<kFric, kRot>(c)
                      : apply<kFric, kRot>(c, m.px.data(), m.py.data(), m.pu.data(), m.qx.data(), m.qy.data(), m.qu.data());
    if (!(pq > 0.0)) break;
    const double alpha = rz / pq;
    const double rz_new = precondition<kRot>(c, [&](std::size_t b) {
      for (std::uint32_t i = c.first(b); i < c.last(b); ++i) {
        m.sx[i] += alpha * m.px[i];
        m.sy[i] += alpha * m.py[i];
        m.rx[i] -= alpha * m.qx[i];
        m.ry[i] -= alpha * m.qy[i];
        if constexpr (kRot) {
          m.su[i] += alpha * m.pu[i];
          m.ru[i] -= alpha * m.qu[i];
        }
      }
    });
    const double beta = rz_new / rz;
    rz = rz_new;
    ++it;
    if (rz <= stop) break;
    blocks(c, [&](std::size_t b) {
      for (std::uint32_t i = c.first(b); i < c.last(b); ++i) {
        m.px[i] = m.zx[i] + beta * m.px[i];
        m.py[i] = m.zy[i] + beta * m.py[i];
        if constexpr (kRot) m.pu[i] = m.zu[i] + beta * m.pu[i];
        if (fresh_inverse) {
          m.bpx[i] = m.rx[i] + beta * m.bpx[i];
          m.bpy[i] = m.ry[i] + beta * m.bpy[i];
          if constexpr (kRot) m.bpu[i] = m.ru[i] + beta * m.bpu[i];
        }
      }
    });
  }
  rel_res = rz0 > 0.0 ? std::sqrt(rz / rz0) : 0.0;
  return it;
}

// The grain's block of A into A (n x n, row-major); returns n.
template <bool kFric, bool kRot>
int grain_block(const Ctx& c, std::size_t q, double* A) {
  constexpr int nd = kRot ? 3 : 2;
  const auto& m = c.s.imp;
  const Particles& ps = c.s.ps;
  const GrainInfo& gi = c.GR[q];
  const std::uint32_t f = gi.first_sphere, cnt = gi.sphere_count;
  const int n = static_cast<int>(cnt) * nd;
  const double dt = c.dt;
  std::fill(A, A + n * n, 0.0);
  auto at = [&](int r, int cc) -> double& { return A[r * n + cc]; };
  for (std::uint32_t a = 0; a < cnt; ++a) {
    const double mi = ps.m[f + a];
    at(a * nd, a * nd) = mi;
    at(a * nd + 1, a * nd + 1) = mi;
    if constexpr (kRot) at(a * nd + 2, a * nd + 2) = 0.5 * mi;
  }
  // Rows of J of slot k on a sphere: sign +1 for the owner, -1 for the partner.
  auto jac = [&](std::uint32_t k, double sg, double (&Jn)[3], double (&Jt)[3]) {
    Jn[0] = sg * m.nx[k], Jn[1] = sg * m.ny[k], Jn[2] = 0.0;
    Jt[0] = -sg * m.ny[k], Jt[1] = sg * m.nx[k], Jt[2] = -1.0;
  };
  // The upper triangle only (sphere ra <= rb; on the diagonal block r <= cc), mirrored below at
  // the end: symmetric bit for bit, as block_product needs, and half the work.
  auto add = [&](int ra, int rb, std::uint32_t k, double sa, double sb) {
    if (!damps<kFric>(m, k)) return;  // apart: nothing (most of the list's slots)
    double Na[3], Ta[3], Nb[3], Tb[3];
    jac(k, sa, Na, Ta);
    jac(k, sb, Nb, Tb);
    for (int r = 0; r < nd; ++r)
      for (int cc = ra == rb ? r : 0; cc < nd; ++cc)
        at(ra * nd + r, rb * nd + cc) += dt * (m.cn[k] * Na[r] * Nb[cc] + (kFric ? m.ct[k] * Ta[r] * Tb[cc] : 0.0));
  };
  for (std::uint32_t a = 0; a < cnt; ++a) {
    const std::uint32_t i = f + a;
    const int ia = static_cast<int>(a);
    for (std::uint32_t e = c.cs[i]; e < c.cs[i + 1]; ++e) add(ia, ia, c.ce[e], -1.0, -1.0);
    for (std::uint32_t k = c.rs[i]; k < c.rs[i + 1]; ++k) {
      add(ia, ia, k, 1.0, 1.0);
      const std::uint32_t j = c.pj[k];
      if (k < c.rw[i] && j >= f && j < f + cnt) {  // a contact inside the grain: its coupling
        const int jb = static_cast<int>(j - f);
        if (ia < jb) add(ia, jb, k, 1.0, -1.0);
        else add(jb, ia, k, -1.0, 1.0);
      }
    }
  }
  if (gi.composite && c.s.cfg.effects.springs)
    for (int sp = 0; sp < 8; ++sp) {
      const std::size_t e = 8 * q + static_cast<std::size_t>(sp);
      const int a = kSpringPairs[sp][0], b = kSpringPairs[sp][1];
      const double nn[2] = {m.snx[e], m.sny[e]};
      const int lo = std::min(a, b), hi = std::max(a, b);
      for (int r = 0; r < 2; ++r)
        for (int cc = 0; cc < 2; ++cc) {
          const double v = dt * m.sc[e] * nn[r] * nn[cc];
          if (r <= cc) {
            at(a * nd + r, a * nd + cc) += v;
            at(b * nd + r, b * nd + cc) += v;
          }
          at(lo * nd + r, hi * nd + cc) -= v;
        }
    }
  for (int r = 0; r < n; ++r)
    for (int cc = r + 1; cc < n; ++cc) at(cc, r) = at(r, cc);
  return n;
}

// z = B^-1 r per grain; returns r.z (ordered block sums). before(b) runs on each block first
// (the CG's update of s and r: one pass and one barrier fewer an iteration).
template <bool kRot, class Before>
double precondition(const Ctx& c, Before&& before) {
  auto& m = c.s.imp;
  return sum_blocks(c, [&](std::size_t b) {
    before(b);
    double acc = 0.0;
    grain_products<kRot, true>(c, b, m.binv, m.rx.data(), m.ry.data(), m.ru.data(), m.zx.data(), m.zy.data(), m.zu.data(),
                               acc);
    return acc;
  });
}

// Right-hand side b = M v + dt (F_el + M g + the walls' constant damping parts), A's grain
// blocks and couplings (apply's), for the current coefficients; returns b's size in the Jacobi
// norm, sum b_i^2 / A_ii (solve()'s round-off floor), and the weights' dt m g in the same norm
// (its absolute floor), both as ordered block sums. The blocks are inverted for the
// preconditioner only when `factor` (see the half kick: a preconditioner need not be of this
// very matrix).
template <bool kFric, bool kRot>
Norms assemble(const Ctx& c, bool factor) {
  auto& m = c.s.imp;
  const double dt = c.dt;
  const Particles& ps = c.s.ps;
  const Vec2 gg = c.s.g();
  // The weights' norm serves only the absolute stop: not summed without one (tolerance 0).
  const bool weigh = c.s.cfg.integrator.solver_tolerance > 0.0;
  const double g2 = gg.x * gg.x + gg.y * gg.y;
  const GatherPtrs gp = slot_forces<kFric>(c, [&](std::uint32_t, std::uint32_t k, double& fn, double& ft) {
    // The explicit force on the owner: elastic, plus c (v_wall . n) n + c_t (v_wall . t) t at a wall,
    // plus the fixed cap of a contact the unsettled half kick's last system takes as sliding
    // (implicit_coulomb.hpp, fix_sliding).
    fn = m.fel[k] + m.cn[k] * m.wn[k];
    ft = kFric ? m.ct[k] * m.wt[k] + m.fts[k] : 0.0;
  });
  const Sums2 t = sum_blocks2(c, [&](std::size_t b, double& floor, double& weight) {
    const std::size_t g1 = std::min(c.G, (b + 1) * kBlock);
    for (std::size_t q = b * kBlock; q < g1; ++q) {
      double Fx[5], Fy[5], Tq[5];
      grain_forces<kFric, false, false>(gp, q, nullptr, nullptr, nullptr, nullptr, nullptr, dt, Fx, Fy, Tq);
      const GrainInfo& gi = c.GR[q];
      const std::uint32_t f = gi.first_sphere;
      if (gi.composite && c.s.cfg.effects.springs)
        for (int sp = 0; sp < 8; ++sp) {
          const std::size_t e = 8 * q + static_cast<std::size_t>(sp);
          const std::uint32_t a = static_cast<std::uint32_t>(kSpringPairs[sp][0]), bb = static_cast<std::uint32_t>(kSpringPairs[sp][1]);
          const double nx = m.snx[e], ny = m.sny[e];
          Fx[a] += m.sfel[e] * nx;
          Fy[a] += m.sfel[e] * ny;
          Fx[bb] -= m.sfel[e] * nx;
          Fy[bb] -= m.sfel[e] * ny;
        }
      // A's block; its diagonal is the Jacobi norm's.
      double* B = m.bmat.data() + m.boff[q];
      const int n = grain_block<kFric, kRot>(c, q, B);
      constexpr int nd = kRot ? 3 : 2;
      for (std::uint32_t a = 0; a < gi.sphere_count; ++a) {
        const std::uint32_t i = f + a;
        const double mi = ps.m[i];
        const double* diag = B + (a * nd) * (n + 1);  // row and column a nd
        m.bx[i] = mi * m.ox[i] + dt * (Fx[a] + mi * gg.x);
        m.by[i] = mi * m.oy[i] + dt * (Fy[a] + mi * gg.y);
        const double jx = 1.0 / diag[0], jy = 1.0 / diag[n + 1];
        double v = m.bx[i] * m.bx[i] * jx + m.by[i] * m.by[i] * jy;
        if (weigh) weight += (dt * mi) * (dt * mi) * g2 * 0.5 * (jx + jy);
        if constexpr (kRot) {
          m.bu[i] = 0.5 * mi * m.ou[i] - dt * (kFric ? Tq[a] : 0.0);
          v += m.bu[i] * m.bu[i] * (1.0 / diag[2 * (n + 1)]);
        }
        floor += v;
      }
      if (factor) {
        double* Binv = m.binv.data() + m.boff[q];
        std::copy(B, B + n * n, Binv);
        invert_spd_in_place(Binv, n);
      }
    }
    // The contacts between grains that damp (apply's couplings), per sphere of the block: the
    // slots where it is the partner, then its own row (walls are constant parts, in b).
    auto& cpl = m.cpl[b];
    cpl.clear();
    for (std::uint32_t i = c.first(b); i < c.last(b); ++i) {
      const std::uint32_t gi = ps.grain_index[i];
      for (std::uint32_t e = c.cs[i]; e < c.cs[i + 1]; ++e) {
        const std::uint32_t k = c.ce[e], o = m.owner[k];
        if (ps.grain_index[o] != gi && damps<kFric>(m, k)) cpl.push_back({i, o, k, false});
      }
      for (std::uint32_t k = c.rs[i]; k < c.rw[i]; ++k) {
        const std::uint32_t j = c.pj[k];
        if (ps.grain_index[j] != gi && damps<kFric>(m, k)) cpl.push_back({i, j, k, true});
      }
    }
  });
  return {t.a, weigh ? t.w : 0.0};
}

}  // namespace granular::engine::implicit
