// The step: predictor over all spheres, then the fused pass of pair forces and per-grain
// gather + correction over blocks of grains, its ordered diagnostic sums; and the setup force pass.
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <type_traits>

#include "grain_forces.hpp"
#include "granular/engine/integrator.hpp"
#include "law_dispatch.hpp"
#include "pair_kernel.hpp"
#include "simulation_impl.hpp"
#include "team.hpp"

namespace granular::engine {

namespace {

// Pointers of the pair kernel, taken once per step (vector indexing inside the loops would
// reload the data pointers after every store).
template <class Fr, bool kRot, bool kMoving>
PairPtrs pair_ptrs(SimulationImpl& s) {
  Particles& p = s.ps;
  Walls& w = s.walls;
  return {s.nl.row_start.data(), s.nl.row_wall.data(), s.nl.partner.data(),
          s.pfx.data(), s.pfy.data(), Fr::kActive ? s.pft.data() : nullptr, Fr::kHistory ? s.hist.slot.data() : nullptr,
          s.pair_meff.data(), w.wx.data(), w.wy.data(), w.wr.data(),
          kMoving ? w.wvx.data() : nullptr, kMoving ? w.wvy.data() : nullptr, kMoving ? w.wspin.data() : nullptr,
          p.x.data(), p.y.data(), p.vx.data(), p.vy.data(), p.r.data(), p.inv_r.data(),
          kRot ? p.om.data() : nullptr, p.grain_index.data(), static_cast<std::uint32_t>(s.n())};
}

// Calls f with the run's rotation and moving-wall flags as compile-time constants.
template <class F>
void with_flags(bool rot, bool mov, F&& f) {
  if (rot && mov) f(std::true_type{}, std::true_type{});
  else if (rot) f(std::true_type{}, std::false_type{});
  else if (mov) f(std::false_type{}, std::true_type{});
  else f(std::false_type{}, std::false_type{});
}

GatherPtrs gather_ptrs(const SimulationImpl& s) {
  return {s.nl.col_start.data(), s.nl.col_entry.data(), s.nl.row_start.data(), s.pfx.data(), s.pfy.data(),
          s.friction() ? s.pft.data() : nullptr, s.ps.grain_L.data(), s.ps.grains.data(),
          law::DampedSpring{s.cfg.spring.alpha, s.cfg.spring.gamma_sp}};
}

// ---- gather + springs + correction, per grain ----
struct CorrPtrs {
  GatherPtrs g;
  StepConstants k;
  Vec2 gg;
  double* DX[4];
  double* DY[4];
  double* DT[4];
  double *X, *Y, *VX, *VY, *TH, *OM;
  const double *IM, *R;
  double* GD;  // per-grain spring dissipation
};
template <bool kRot>
CorrPtrs corr_ptrs(SimulationImpl& s) {
  Particles& p = s.ps;
  // The correction takes the accelerations at the step's end, t + dt (gravity_ramp).
  CorrPtrs c{gather_ptrs(s), step_constants(s.cfg.integrator.scheme, s.cfg.integrator.corrector, s.dt_),
             s.g_at(s.time_ + s.dt_),
             {nullptr, nullptr, nullptr, nullptr}, {nullptr, nullptr, nullptr, nullptr}, {nullptr, nullptr, nullptr, nullptr},
             p.x.data(), p.y.data(), p.vx.data(), p.vy.data(), kRot ? p.th.data() : nullptr, kRot ? p.om.data() : nullptr,
             p.inv_m.data(), p.r.data(), s.grain_diss.data()};
  for (int k = 0; k < p.nd; ++k) {
    c.DX[k] = p.dx[k].data();
    c.DY[k] = p.dy[k].data();
    if (kRot) c.DT[k] = p.dth[k].data();
  }
  return c;
}

// Gathers the forces on grain gq (grain_forces.hpp), adds gravity, corrects.
template <class I, bool kRot, bool kSprings, bool kFric, bool kRound>
[[gnu::always_inline]] inline void correct_grain(const CorrPtrs& p, std::size_t gq) {
  double* __restrict X = p.X;
  double* __restrict Yp = p.Y;
  double* __restrict VX = p.VX;
  double* __restrict VY = p.VY;
  double* __restrict TH = p.TH;
  double* __restrict OM = p.OM;
  const double* IM = p.IM;
  const GrainInfo& gi = p.g.GR[gq];
  const std::uint32_t f = gi.first_sphere, cnt = kRound ? 1 : gi.sphere_count;
  // Local copies: stores through the state pointers could alias doubles of `p`.
  const StepConstants& k = p.k;
  const double gx = p.gg.x, gy = p.gg.y;
  double Fx[5], Fy[5], Tq[5];
  const double diss = grain_forces<kFric, kSprings, kRound>(p.g, gq, X, Yp, VX, VY, IM, k.dt, Fx, Fy, Tq);
  if constexpr (kSprings) p.GD[gq] = diss;
  for (std::uint32_t a = 0; a < cnt; ++a) {
    const std::uint32_t s = f + a;
    const double ax = Fx[a] * IM[s] + gx, ay = Fy[a] * IM[s] + gy;
    I::correct(X[s], VX[s], p.DX, s, ax, k);
    I::correct(Yp[s], VY[s], p.DY, s, ay, k);
    if constexpr (kRot) {
      // Torque -r F_t from every contact; disk: I = m r^2/2, so alpha = -2 sum(F_t)/(m r).
      const double alpha = kFric ? -2.0 * Tq[a] * IM[s] / p.R[s] : 0.0;
      I::correct(TH[s], OM[s], p.DT, s, alpha, k);
    }
  }
}

// Grains list[0..count) or, without a list, g0..g0+count-1. The local copy of the
// pointers cannot be reached through the state pointers, so it stays in registers.
template <class I, bool kRot, bool kSprings, bool kFric, bool kRound>
void correct_grains(const CorrPtrs& p_in, const std::uint32_t* list, std::size_t g0, std::size_t count) {
  const CorrPtrs p = p_in;
  if (list)
    for (std::size_t q = 0; q < count; ++q) correct_grain<I, kRot, kSprings, kFric, kRound>(p, list[q]);
  else
    for (std::size_t q = 0; q < count; ++q) correct_grain<I, kRot, kSprings, kFric, kRound>(p, g0 + q);
}

// ---- the fused force + correction pass ----
// Owner i's row holds only partners j > i, so once rows 0..i are done sphere i's force is
// complete and no later row reads its predicted state: a grain is gathered and corrected
// right after its own rows, while its slots and state are still in cache (one pass over
// memory instead of two). Threads take contiguous blocks of grains; a grain that is the
// partner of a row in an earlier thread's range waits until every thread has finished its
// rows. Each grain's arithmetic is the same whenever it runs, so results do not depend on
// the thread count.
constexpr std::size_t kBlockGrains = 256;  // unit of the diagnostic sums and of the thread split
// Blocks per tile: the rows of a tile, then its corrections. Short tiles were slower than
// separate loops (256 grains +8%, 2048 +3.5%; 1e5 disks, one thread): each switch restarts
// the hardware prefetch streams. 16384 grains (~4 MB of state) still fit the LL.
constexpr std::size_t kTileBlocks = 64;

// Grains ga..ge-1 of a thread after the first: into `now` (returns their count) those no row
// of an earlier thread lists, into `later` the others. Run only below wait_end: over every
// grain of the second thread's range it took 41 instructions a sphere there alone (inside
// on_team's lambda; 32 as this function), an imbalance of ~7 % that the first thread waited
// out (callgrind, 2 threads, frictional 1e5).
std::size_t split_waiting(const GrainInfo* GR, const std::uint32_t* cs, const std::uint32_t* ce, std::uint32_t slot_lo,
                          std::size_t ga, std::size_t ge, std::uint32_t* __restrict now,
                          std::vector<std::uint32_t>& later) {
  std::size_t cnt = 0;
  for (std::size_t gq = ga; gq < ge; ++gq) {
    const std::uint32_t f = GR[gq].first_sphere, e = f + GR[gq].sphere_count;
    bool wait = false;
    for (std::uint32_t sp = f; sp < e; ++sp) wait = wait || (cs[sp] < cs[sp + 1] && ce[cs[sp]] < slot_lo);
    if (wait) later.push_back(static_cast<std::uint32_t>(gq));
    else now[cnt++] = static_cast<std::uint32_t>(gq);
  }
  return cnt;
}

template <class Fr, class Nrm, bool kRot, bool kMoving, class I, bool kSprings, bool kRound>
void fused_step(SimulationImpl& s, const Fr& fr, const Nrm& nrm) {
  const PairPtrs pp = pair_ptrs<Fr, kRot, kMoving>(s);
  const CorrPtrs cp = corr_ptrs<kRot>(s);
  const double dt = s.dt_;
  const std::size_t G = s.ps.grains.size();
  const std::size_t NB = (G + kBlockGrains - 1) / kBlockGrains;
  s.blocks.assign(NB, RowSums{});
  if constexpr (law::kInjects<Nrm>) s.split_blocks.assign(2 * NB, 0.0);
  const int T = s.n() > 2000 ? std::max(1, std::min(s.threads(), static_cast<int>(NB))) : 1;
  s.deferred.resize(static_cast<std::size_t>(T));
  s.tile_list.resize(static_cast<std::size_t>(T));
  RowSums* BS = s.blocks.data();
  const GrainInfo* GR = s.ps.grains.data();
  const std::uint32_t* cs = s.nl.col_start.data();
  const std::uint32_t* ce = s.nl.col_entry.data();
  const std::uint32_t* rs = s.nl.row_start.data();
  const auto N = static_cast<std::uint32_t>(s.n());
  auto& deferred = s.deferred;
  auto& tile_list = s.tile_list;
  // Rows list partners in increasing order, grain partners before walls: the last grain
  // partner of each row bounds the spheres an earlier thread's rows read. Once per list
  // build and team size (the key packs both; rebuild counts stay far below 2^56).
  const std::uint64_t key = (s.rebuilds << 8) | static_cast<std::uint64_t>(T);
  if (s.wait_end_of != key || s.wait_end.size() != static_cast<std::size_t>(T)) {
    s.wait_end.assign(static_cast<std::size_t>(T), 0);
    const std::uint32_t* rw = s.nl.row_wall.data();
    const std::uint32_t* pa = s.nl.partner.data();
    std::uint32_t end = 0, i = 0;
    for (std::size_t t = 1; t < static_cast<std::size_t>(T); ++t) {
      const std::size_t b0 = NB * t / static_cast<std::size_t>(T);
      const std::uint32_t i_lo = b0 * kBlockGrains < G ? GR[b0 * kBlockGrains].first_sphere : N;
      for (; i < i_lo; ++i)
        if (rw[i] > rs[i]) end = std::max(end, pa[rw[i] - 1] + 1);
      s.wait_end[t] = end;
    }
    s.wait_end_of = key;
  }
  const std::uint32_t* WE = s.wait_end.data();
  TeamFlags rows_done;  // a thread's rows are all computed
  on_team(T, [&](int team_t, int team_nt) {
    const auto t = static_cast<std::size_t>(team_t);
    const auto nt = static_cast<std::size_t>(team_nt);
    std::vector<std::uint32_t>& later = deferred[t];
    later.clear();
    std::vector<std::uint32_t>& now = tile_list[t];
    now.resize(kBlockGrains * kTileBlocks);
    const std::size_t b0 = NB * t / nt, b1 = NB * (t + 1) / nt;
    if (b0 < b1) {
      // Slots below this belong to rows of earlier threads.
      const std::uint32_t slot_lo = rs[GR[b0 * kBlockGrains].first_sphere];
      for (std::size_t bt = b0; bt < b1; bt += kTileBlocks) {
        const std::size_t bt1 = std::min(b1, bt + kTileBlocks);
        for (std::size_t b = bt; b < bt1; ++b) {
          const std::size_t g0 = b * kBlockGrains, g1 = std::min(G, g0 + kBlockGrains);
          const std::uint32_t i0 = GR[g0].first_sphere;
          const std::uint32_t i1 = g1 < G ? GR[g1].first_sphere : N;
          if constexpr (law::kInjects<Nrm>)
            pair_rows<Fr, Nrm, kRot, kMoving, kRound>(pp, fr, nrm, dt, i0, i1, BS[b], s.split_blocks.data() + 2 * b);
          else
            pair_rows<Fr, Nrm, kRot, kMoving, kRound>(pp, fr, nrm, dt, i0, i1, BS[b]);
        }
        if (bt1 == b1) rows_done.set(team_t);  // before the last tile's corrections
        const std::size_t ga = bt * kBlockGrains, ge = std::min(G, bt1 * kBlockGrains);
        if (t == 0) {  // no earlier rows: nothing waits
          correct_grains<I, kRot, kSprings, Fr::kActive, kRound>(cp, nullptr, ga, ge - ga);
          continue;
        }
        // Only grains below WE[t] can wait; the rest of the tile is corrected as one range.
        std::size_t gc = ga;
        while (gc < ge && GR[gc].first_sphere < WE[t]) ++gc;
        if (gc > ga) {
          const std::size_t cnt = split_waiting(GR, cs, ce, slot_lo, ga, gc, now.data(), later);
          correct_grains<I, kRot, kSprings, Fr::kActive, kRound>(cp, now.data(), 0, cnt);
        }
        correct_grains<I, kRot, kSprings, Fr::kActive, kRound>(cp, nullptr, gc, ge - gc);
      }
    } else {
      rows_done.set(team_t);
    }
    // The grains that waited are read only by earlier threads' rows: once those are done (not
    // their corrections, as the team barrier here waited for) they are corrected. The first
    // thread's rows end long before its corrections, so the second thread no longer adds its
    // waiting grains (~200 a step, 2.25 instructions a sphere-step) after the first thread's
    // whole pass (callgrind, 2 threads, composite 1e5: the critical path 205.3 -> 203.0).
    rows_done.wait_below(team_t);
    correct_grains<I, kRot, kSprings, Fr::kActive, kRound>(cp, later.data(), 0, later.size());
  });
}

template <class I, bool kRot>
void predict_all(SimulationImpl& s) {
  Particles& ps = s.ps;
  const auto N = static_cast<std::int64_t>(s.n());
  const StepConstants k = step_constants(s.cfg.integrator.scheme, s.cfg.integrator.corrector, s.dt_);
  double* DX[4] = {nullptr, nullptr, nullptr, nullptr};
  double* DY[4] = {nullptr, nullptr, nullptr, nullptr};
  double* DT[4] = {nullptr, nullptr, nullptr, nullptr};
  for (int q = 0; q < ps.nd; ++q) {
    DX[q] = ps.dx[q].data();
    DY[q] = ps.dy[q].data();
    if (kRot) DT[q] = ps.dth[q].data();
  }
  double* __restrict X = ps.x.data();
  double* __restrict Yp = ps.y.data();
  double* __restrict VX = ps.vx.data();
  double* __restrict VY = ps.vy.data();
  double* __restrict TH = kRot ? ps.th.data() : nullptr;
  double* __restrict OM = kRot ? ps.om.data() : nullptr;
  const bool track = s.nl_valid && s.bx.size() == s.n();
  const double* BX = s.bx.data();
  const double* BY = s.by.data();
  // Per thread: a contiguous range, its largest displacement; max is order-independent.
  std::array<double, kMaxTeam> part{};
  const int T = N > 4096 ? std::min(s.threads(), kMaxTeam) : 1;
  on_team(T, [&, k](int t, int nt) {
    // k by value: each thread's own copy of the constants; the shared one is reached through
    // a pointer that the stores through X, VX, ... could alias, so it was reloaded per sphere.
    const std::int64_t lo = N * t / nt, hi = N * (t + 1) / nt;
    double d2max = 0.0;
    for (std::int64_t i = lo; i < hi; ++i) {
      const auto q = static_cast<std::size_t>(i);
      I::predict(X[q], VX[q], DX, q, k);
      I::predict(Yp[q], VY[q], DY, q, k);
      if constexpr (kRot) I::predict(TH[q], OM[q], DT, q, k);
      if (track) {  // displacement of the predicted position since the last list build
        const double ex = X[q] - BX[q], ey = Yp[q] - BY[q];
        d2max = std::max(d2max, ex * ex + ey * ey);
      }
    }
    part[static_cast<std::size_t>(t)] = d2max;
  });
  double d2max = 0.0;
  for (double v : part) d2max = std::max(d2max, v);
  s.pred_disp2 = track ? d2max : std::numeric_limits<double>::infinity();
}

template <class I>
void step_with(SimulationImpl& s) {
  if (s.rotation()) predict_all<I, true>(s);
  else predict_all<I, false>(s);
  if (s.moving()) s.walls.advance(s.dt_);
  if (s.list_stale()) s.rebuild_list();
  const bool spr = s.cfg.effects.springs;
  if (spr) s.grain_diss.resize(s.ps.grains.size());
  // Scenes of round grains alone take a loop with no test for pairs inside a grain (fewer
  // instantiations: springs imply the general loop).
  const int shape = spr ? 0 : s.n() == s.ps.grains.size() ? 1 : 2;
  with_laws(s.cfg, s.normal, [&](const auto& fr, const auto& nrm) {
    using Fr = std::decay_t<decltype(fr)>;
    using Nrm = std::decay_t<decltype(nrm)>;
    with_flags(s.rotation(), s.moving(), [&](auto rot, auto mov) {
      constexpr bool kR = decltype(rot)::value, kM = decltype(mov)::value;
      if (shape == 0) fused_step<Fr, Nrm, kR, kM, I, true, false>(s, fr, nrm);
      else if (shape == 1) fused_step<Fr, Nrm, kR, kM, I, false, true>(s, fr, nrm);
      else fused_step<Fr, Nrm, kR, kM, I, false, false>(s, fr, nrm);
    });
  });
  s.book_step(spr);
}

}  // namespace

// Ordered (serial) sums over fixed blocks of grains: identical for every thread count. The
// diagnostics and books of the step just taken (both schemes' steps end here).
void SimulationImpl::book_step(bool spring_diss) {
  double diss = 0.0, work = 0.0, ovl = 0.0, max_ovl = 0.0, max_intra = 0.0;
  std::uint64_t nc = 0;
  for (const RowSums& b : blocks) {
    diss += b.diss;
    work += b.work;
    ovl += b.ovl;
    max_ovl = std::max(max_ovl, b.ovl_max);
    max_intra = std::max(max_intra, b.intra_max);
    nc += b.nc;
  }
  if (spring_diss)
    for (double v : grain_diss) diss += v;
  if (injects)
    for (std::size_t b = 0; b + 1 < split_blocks.size(); b += 2) {
      books.literal_dissipated += split_blocks[b];
      books.literal_injected += split_blocks[b + 1];
    }
  last_max_ovl = max_ovl;
  last_max_intra_ovl = max_intra;
  books.dissipated += diss;
  books.wall_work += work;
  if (ramping()) {
    // While g grows, the potential -m g(t).x gains -m x.dg a step: booked with the trapezoid
    // of sum m x over the step (ramp_moment: its start, held by step()), so the energy check
    // sees a source (two O(N) sums a step, paid only during the ramp). time_ is still the start.
    const Vec2 g0 = g(), g1 = g_at(time_ + dt_), S = mass_moment();
    books.gravity_work -= 0.5 * ((g1.x - g0.x) * (ramp_moment.x + S.x) + (g1.y - g0.y) * (ramp_moment.y + S.y));
    ramp_moment = S;
    ramp_moment_step = step_ + 1;
  }
  last_contacts = nc;
  last_mean_ovl = nc ? ovl / static_cast<double>(nc) : 0.0;
  time_ += dt_;
  ++step_;
}

Vec2 SimulationImpl::mass_moment() const {
  double mx = 0.0, my = 0.0;
  for (std::size_t i = 0; i < n(); ++i) {
    mx += ps.m[i] * ps.x[i];
    my += ps.m[i] * ps.y[i];
  }
  return {mx, my};
}

void SimulationImpl::step() {
  // The ramp's work (book_step) needs sum m x of the step's start; it is that of the last
  // step's end unless bodies changed or a run was loaded since.
  if (ramping() && ramp_moment_step != step_) {
    ramp_moment = mass_moment();
    ramp_moment_step = step_;
  }
  if (cfg.integrator.scheme == Scheme::implicit_damping) return implicit_step();
  with_scheme(cfg.integrator.scheme, [&](auto integrator) { step_with<decltype(integrator)>(*this); });
}

// The pair forces alone (the setup force pass of prepare()): slots and max overlap.
void SimulationImpl::forces() {
  with_laws(cfg, normal, [&](const auto& fr, const auto& nrm) {
    using Fr = std::decay_t<decltype(fr)>;
    using Nrm = std::decay_t<decltype(nrm)>;
    with_flags(rotation(), moving(), [&](auto rot, auto mov) {
      constexpr bool kR = decltype(rot)::value, kM = decltype(mov)::value;
      const PairPtrs p = pair_ptrs<Fr, kR, kM>(*this);
      RowSums sums;
      pair_rows<Fr, Nrm, kR, kM>(p, fr, nrm, dt_, 0, static_cast<std::uint32_t>(n()), sums);
      last_max_ovl = sums.ovl_max;
      last_max_intra_ovl = sums.intra_max;
    });
  });
}

// Accelerations (unit: L/T^2, rad/T^2) from the pair slots of the last force pass, springs
// and gravity, gathered as the step gathers them.
void SimulationImpl::gather_accelerations(std::vector<double>& ax, std::vector<double>& ay,
                                          std::vector<double>& al) const {
  const Vec2 gg = g();
  const GatherPtrs p = gather_ptrs(*this);
  const bool fric = friction(), springs = cfg.effects.springs;
  for (std::size_t q = 0; q < ps.grains.size(); ++q) {
    double Fx[5] = {0, 0, 0, 0, 0}, Fy[5] = {0, 0, 0, 0, 0}, Tq[5] = {0, 0, 0, 0, 0};
    auto gather = [&](auto kFric, auto kSprings) {
      grain_forces<decltype(kFric)::value, decltype(kSprings)::value, false>(p, q, ps.x.data(), ps.y.data(), ps.vx.data(), ps.vy.data(),
                                               ps.inv_m.data(), dt_, Fx, Fy, Tq);
    };
    if (fric && springs) gather(std::true_type{}, std::true_type{});
    else if (fric) gather(std::true_type{}, std::false_type{});
    else if (springs) gather(std::false_type{}, std::true_type{});
    else gather(std::false_type{}, std::false_type{});
    const GrainInfo& gi = ps.grains[q];
    for (std::uint32_t a = 0; a < gi.sphere_count; ++a) {
      const std::uint32_t sI = gi.first_sphere + a;
      ax[sI] = Fx[a] * ps.inv_m[sI] + gg.x;
      ay[sI] = Fy[a] * ps.inv_m[sI] + gg.y;
      if (rotation()) al[sI] = -2.0 * Tq[a] * ps.inv_m[sI] / ps.r[sI];
    }
  }
}

}  // namespace granular::engine
