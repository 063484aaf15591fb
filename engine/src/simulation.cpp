// The MD engine: state, step pipeline, diagnostics, checkpoint.
//
// Step pipeline (one force evaluation per step):
//   1. predict positions/velocities (Gear Taylor predictor, or the first Verlet half),
//      move the walls to t + dt, rebuild the Verlet list when some sphere moved more
//      than half the skin since the last build;
//   2. pair kernel: one force per listed pair, written to the pair's slot (no races);
//   3. per grain: gather the pair forces of each sphere in partner-index order (the
//      canonical order that makes results independent of thread count and of when the
//      list was rebuilt), add springs and gravity, correct.
//   2 and 3 run in one pass over blocks of grains (fused_step): a grain is corrected right
//   after its own rows while its data is in cache, or after a barrier when a row of an
//   earlier thread still needs its predicted state.
#include "granular/engine/simulation.hpp"

#include <algorithm>
#include <numeric>
#include <array>
#include <cmath>
#include <cstddef>
#include <cstring>
#include <initializer_list>
#include <limits>
#include <memory>
#include <type_traits>
#include <numbers>
#include <sstream>
#include <stdexcept>

#include <omp.h>
#if defined(__SSE2__)
#include <emmintrin.h>
#endif

#include "granular/engine/codec.hpp"
#include "granular/engine/error_model.hpp"
#include "granular/engine/force_laws.hpp"
#include "granular/engine/integrator.hpp"
#include "granular/engine/neighbor.hpp"

namespace granular::engine {

namespace {

constexpr std::uint32_t kMagic = 0x4C4E5247;  // "GRNL"
constexpr std::uint32_t kBlobVersion = 3;  // 2: integrator.tolerance; 3: reorder_interval
constexpr std::uint32_t kWallUidBase = 0x80000000u;
constexpr std::uint64_t kHealthInterval = 64;  // steps between energy/finite checks
constexpr double kCompositeFactor = 3.0;       // mode rate / pair rate in composite grains
constexpr double kPackingFactor = 2.0;         // damped mode rate / pair rate in dense packings

std::string fmt(double v) {
  std::ostringstream s;
  s.precision(6);
  s << v;
  return s.str();
}

// GrainInfo has padding bytes; a raw copy would put indeterminate bytes in the blob, so
// equal states could give unequal blobs. Same layout (ByteReader::vec reads it back), padding zeroed.
void put_grains(ByteWriter& w, const std::vector<GrainInfo>& v) {
  w.put<std::uint64_t>(v.size());
  for (const GrainInfo& g : v) {
    std::uint8_t image[sizeof(GrainInfo)] = {};
    std::memcpy(image + offsetof(GrainInfo, id), &g.id, sizeof g.id);
    std::memcpy(image + offsetof(GrainInfo, composite), &g.composite, sizeof g.composite);
    std::memcpy(image + offsetof(GrainInfo, first_sphere), &g.first_sphere, sizeof g.first_sphere);
    std::memcpy(image + offsetof(GrainInfo, sphere_count), &g.sphere_count, sizeof g.sphere_count);
    w.raw(image, sizeof image);
  }
}

struct HistEntry {  // one Cundall-Strack spring, keyed by the pair's stable ids
  std::uint64_t key;
  double s;
  bool operator<(const HistEntry& o) const { return key < o.key; }
};

std::uint64_t pair_key(std::uint32_t a, std::uint32_t b) {
  return (static_cast<std::uint64_t>(std::min(a, b)) << 32) | std::max(a, b);
}

}  // namespace

class SimulationImpl {
 public:
  explicit SimulationImpl(const SimulationConfig& c) : cfg(c) {
    if (cfg.threads < 1) cfg.threads = 1;
    if (cfg.effects.friction == FrictionModel::cundall_strack && !(cfg.contact.k_t > 0))
      throw std::invalid_argument("cundall_strack friction needs k_t > 0");
    rebuild_layout();
  }

  SimulationConfig cfg;
  int nd = 1;  // stored higher-derivative arrays: r_2..r_{V-1} (Gear) or a (Verlet)

  // ---- grains ----
  std::vector<GrainInfo> grains;
  std::vector<double> grain_L;  // side L of composite grains (unit: L), 0 for round ones
  std::int64_t next_grain_id = 0;

  // ---- spheres (hot state, SoA) ----
  std::vector<double> x, y, vx, vy, r, m, inv_m, inv_r;
  std::array<std::vector<double>, 4> dx, dy;  // higher derivatives
  std::vector<double> th, om;                 // angle (rad) and spin (1/T), rotation only
  std::array<std::vector<double>, 4> dth;
  // ---- spheres (bookkeeping) ----
  std::vector<std::int64_t> grain_id;
  std::vector<std::uint32_t> grain_index, uid;
  std::uint32_t next_uid = 0;

  // ---- walls ----
  std::vector<double> wx, wy, wr, wx0, wy0;
  std::vector<double> wvx, wvy, wspin;  // moving walls only
  std::vector<std::int32_t> wmotion;
  std::vector<WallMotion> motions;
  std::vector<double> motion_phi;  // accumulated rotation angle (rad)

  // ---- time ----
  double dt_ = 0.0, time_ = 0.0;
  std::uint64_t step_ = 0;
  bool prepared = false;
  bool derivs_ready = false;  // derivatives scaled for dt_

  // ---- neighbours ----
  NeighborList nl;
  NeighborScratch ns;
  bool nl_valid = false;
  double skin = 0.0;
  std::vector<double> bx, by, bwx, bwy;  // positions at the last build
  std::uint64_t rebuilds = 0;

  // ---- pair slots ----
  std::vector<double> pfx, pfy, pft, hist;  // pft only with friction, hist only with Cundall-Strack
  std::vector<double> pair_meff;  // m_eff of each listed pair (unit: M), set at the list build
  std::vector<HistEntry> hist_store;  // pair key -> spring, while the list is invalid

  // ---- per-row / per-grain diagnostics of the last step ----
  std::vector<double> grain_diss;
  double last_max_ovl = 0.0, last_mean_ovl = 0.0;
  double last_max_intra_ovl = 0.0;  // corner-centre overlaps inside composite grains
  std::size_t last_contacts = 0;

  // ---- energy books ----
  double dissipated = 0.0, wall_work = 0.0, inserted = 0.0, removed = 0.0;
  double E_start = 0.0, E_grav_start = 0.0, E_free_start = 0.0;

  // ------------------------------------------------------------------------------------
  std::size_t n() const { return x.size(); }
  int threads() const { return cfg.threads; }
  bool rotation() const { return cfg.effects.rotation; }
  bool friction() const { return cfg.effects.friction != FrictionModel::none; }
  bool history() const { return cfg.effects.friction == FrictionModel::cundall_strack; }
  bool moving() const { return cfg.effects.moving_walls; }
  Vec2 g() const { return cfg.effects.gravity ? cfg.gravity : Vec2{0.0, 0.0}; }

  void rebuild_layout() { nd = scheme_values(cfg.integrator.scheme) - 2; }

  // Derivatives of a sphere added now: free fall (r_2 = g dt^2/2, or a = g), higher zero.
  void init_derivs(std::size_t i) {
    const Vec2 gg = g();
    const bool verlet = cfg.integrator.scheme == Scheme::velocity_verlet;
    const double s = derivs_ready ? (verlet ? 1.0 : 0.5 * dt_ * dt_) : 0.0;
    dx[0][i] = gg.x * s;
    dy[0][i] = gg.y * s;
    for (int k = 1; k < nd; ++k) dx[k][i] = dy[k][i] = 0.0;
    if (rotation())
      for (int k = 0; k < nd; ++k) dth[k][i] = 0.0;
  }

  std::size_t push_sphere(Vec2 p, Vec2 v, double radius, double mass, std::int64_t gid,
                          std::uint32_t gidx) {
    if (!(radius > 0.0) || !(mass > 0.0) || !std::isfinite(p.x) || !std::isfinite(p.y) ||
        !std::isfinite(v.x) || !std::isfinite(v.y))
      throw std::invalid_argument("sphere needs finite position/velocity and radius, mass > 0");
    if (next_uid >= kWallUidBase) throw std::length_error("too many spheres in one run");
    x.push_back(p.x);
    y.push_back(p.y);
    vx.push_back(v.x);
    vy.push_back(v.y);
    r.push_back(radius);
    m.push_back(mass);
    inv_m.push_back(1.0 / mass);
    inv_r.push_back(1.0 / radius);
    for (int k = 0; k < nd; ++k) {
      dx[k].push_back(0.0);
      dy[k].push_back(0.0);
      if (rotation()) dth[k].push_back(0.0);
    }
    if (rotation()) {
      th.push_back(0.0);
      om.push_back(0.0);
    }
    grain_id.push_back(gid);
    grain_index.push_back(gidx);
    uid.push_back(next_uid++);
    const std::size_t i = x.size() - 1;
    init_derivs(i);
    return i;
  }

  double sphere_mech_energy(std::size_t i) const {
    const Vec2 gg = g();
    double e = 0.5 * m[i] * (vx[i] * vx[i] + vy[i] * vy[i]) - m[i] * (gg.x * x[i] + gg.y * y[i]);
    if (rotation()) e += 0.25 * m[i] * r[i] * r[i] * om[i] * om[i];
    return e;
  }

  // Elastic energy of the contacts that touch spheres f..f+cnt-1 (other grains, walls, and
  // the grain's own corner-centre contacts, each pair once) plus their friction springs:
  // the energy that appears or vanishes with those spheres. O(N cnt): insertion and removal
  // are rare next to steps.
  double contact_energy_of(std::size_t f, std::size_t cnt) const {
    const law::NormalSpringDashpot nrm{cfg.contact.Y, cfg.contact.gamma, cfg.contact.clip_attractive};
    double e = 0.0;
    for (std::size_t i = f; i < f + cnt; ++i) {
      for (std::size_t j = 0; j < n(); ++j) {
        if (j == i || (j >= f && j < f + cnt && j < i)) continue;
        const double ex = x[i] - x[j], ey = y[i] - y[j];
        const double ov = r[i] + r[j] - std::sqrt(ex * ex + ey * ey);
        if (ov > 0.0) e += nrm.energy(ov);
      }
      for (std::size_t w = 0; w < wx.size(); ++w) {
        const double ex = x[i] - wx[w], ey = y[i] - wy[w];
        const double ov = r[i] + wr[w] - std::sqrt(ex * ex + ey * ey);
        if (ov > 0.0) e += nrm.energy(ov);
      }
    }
    if (history()) {  // hist_store is current: callers harvest first
      const law::CundallStrack cs{cfg.contact.k_t, cfg.contact.gamma_s, cfg.contact.mu};
      for (const HistEntry& h : hist_store) {
        const auto a = static_cast<std::uint32_t>(h.key >> 32), b = static_cast<std::uint32_t>(h.key & 0xffffffffu);
        bool mine = false;
        for (std::size_t i = f; i < f + cnt && !mine; ++i) mine = uid[i] == a || uid[i] == b;
        if (mine) e += cs.energy(h.s);
      }
    }
    return e;
  }

  void grain_added(std::size_t first) {
    harvest_history();
    nl_valid = false;
    if (prepared) {
      for (std::size_t i = first; i < n(); ++i) inserted += sphere_mech_energy(i);
      inserted += contact_energy_of(first, n() - first);  // a grain dropped into contact
    }
    prepared_dirty = prepared;
  }
  bool prepared_dirty = false;  // bodies changed since prepare(): re-check dt

  std::int64_t add_sphere_grain(Vec2 c, Vec2 v, double R, double rho) {
    if (!(rho > 0.0)) throw std::invalid_argument("grain density rho must be > 0");
    const std::int64_t id = next_grain_id;
    GrainInfo gi{id, false, static_cast<std::uint32_t>(n()), 1};
    push_sphere(c, v, R, rho * std::numbers::pi * R * R, id, static_cast<std::uint32_t>(grains.size()));
    ++next_grain_id;
    grains.push_back(gi);
    grain_L.push_back(0.0);
    grain_added(gi.first_sphere);
    return id;
  }

  std::int64_t add_composite_grain(Vec2 c, Vec2 v, double L, double rc, double angle, double rho) {
    const double rm = L / std::numbers::sqrt2 - rc;
    if (!(L > 0.0) || !(rc > 0.0) || !(rm > 0.0) || !(rho > 0.0))
      throw std::invalid_argument("composite grain needs L > 0, r > 0, r_m = L/sqrt(2) - r > 0, rho > 0");
    const std::int64_t id = next_grain_id;
    GrainInfo gi{id, true, static_cast<std::uint32_t>(n()), 5};
    const auto gidx = static_cast<std::uint32_t>(grains.size());
    const double h = L / std::numbers::sqrt2;  // centre-corner distance
    const double mc = rho * std::numbers::pi * rc * rc;
    // Corners in counter-clockwise order, so edges are (0,1), (1,2), (2,3), (3,0).
    for (int k = 0; k < 4; ++k) {
      const double a = angle + std::numbers::pi / 4.0 + k * std::numbers::pi / 2.0;
      push_sphere({c.x + h * std::cos(a), c.y + h * std::sin(a)}, v, rc, mc, id, gidx);
    }
    push_sphere(c, v, rm, rho * std::numbers::pi * rm * rm, id, gidx);
    if (rotation())  // spheres of a composite grain start with the grain's orientation
      for (std::size_t i = gi.first_sphere; i < n(); ++i) th[i] = angle;
    ++next_grain_id;
    grains.push_back(gi);
    grain_L.push_back(L);
    grain_added(gi.first_sphere);
    return id;
  }

  void place_walls_of(int motion_index) {
    const WallMotion& mo = motions[static_cast<std::size_t>(motion_index)];
    const double phi = motion_phi[static_cast<std::size_t>(motion_index)];
    const double c = std::cos(phi), s = std::sin(phi);
    for (std::size_t w = 0; w < wx.size(); ++w) {
      if (wmotion[w] != motion_index) continue;
      const double ox = wx0[w] - mo.centre.x, oy = wy0[w] - mo.centre.y;
      wx[w] = mo.centre.x + c * ox - s * oy;
      wy[w] = mo.centre.y + s * ox + c * oy;
      if (moving()) {
        wvx[w] = -mo.omega * (wy[w] - mo.centre.y);
        wvy[w] = mo.omega * (wx[w] - mo.centre.x);
        wspin[w] = mo.omega;
      }
    }
  }

  std::size_t add_wall_sphere(Vec2 p, double radius, int motion) {
    if (!(radius > 0.0) || !std::isfinite(p.x) || !std::isfinite(p.y))
      throw std::invalid_argument("wall sphere needs a finite position and radius > 0");
    if (motion < -1 || motion >= static_cast<int>(motions.size()))
      throw std::invalid_argument("unknown wall motion index");
    // Store the reference position at motion angle 0, so the wall follows the rigid rotation.
    double rx = p.x, ry = p.y;
    if (motion >= 0) {
      const WallMotion& mo = motions[static_cast<std::size_t>(motion)];
      const double phi = -motion_phi[static_cast<std::size_t>(motion)];
      const double ox = p.x - mo.centre.x, oy = p.y - mo.centre.y;
      rx = mo.centre.x + std::cos(phi) * ox - std::sin(phi) * oy;
      ry = mo.centre.y + std::sin(phi) * ox + std::cos(phi) * oy;
    }
    wx.push_back(p.x);
    wy.push_back(p.y);
    wr.push_back(radius);
    wx0.push_back(rx);
    wy0.push_back(ry);
    wmotion.push_back(motion);
    if (moving()) {
      wvx.push_back(0.0);
      wvy.push_back(0.0);
      wspin.push_back(0.0);
      if (motion >= 0) place_walls_of(motion);
    }
    harvest_history();
    nl_valid = false;
    return wx.size() - 1;
  }

  void remove_grain(std::int64_t id) {
    auto it = std::find_if(grains.begin(), grains.end(), [&](const GrainInfo& gi) { return gi.id == id; });
    if (it == grains.end()) throw std::invalid_argument("remove_grain: unknown grain id " + std::to_string(id));
    harvest_history();  // keeps the springs of the remaining pairs, keyed by stable ids
    nl_valid = false;
    const std::size_t gpos = static_cast<std::size_t>(it - grains.begin());
    const std::size_t f = it->first_sphere, cnt = it->sphere_count;
    double e = 0.0;
    for (std::size_t i = f; i < f + cnt; ++i) e += sphere_mech_energy(i);
    if (it->composite && cfg.effects.springs) e += grain_spring_energy(gpos);
    if (prepared) e += contact_energy_of(f, cnt);  // its contacts vanish with it
    if (prepared) removed += e;
    auto erase = [&](auto& v) {
      if (!v.empty()) v.erase(v.begin() + static_cast<std::ptrdiff_t>(f), v.begin() + static_cast<std::ptrdiff_t>(f + cnt));
    };
    for_each_sphere_array(erase);
    erase(grain_index);
    grains.erase(it);
    grain_L.erase(grain_L.begin() + static_cast<std::ptrdiff_t>(gpos));
    for (std::size_t k = gpos; k < grains.size(); ++k) {
      grains[k].first_sphere -= static_cast<std::uint32_t>(cnt);
      for (std::size_t i = grains[k].first_sphere; i < grains[k].first_sphere + grains[k].sphere_count; ++i)
        grain_index[i] = static_cast<std::uint32_t>(k);
    }
    // Drop the removed spheres' springs: their uids never come back.
  }

  // Calls f on every per-sphere array of the state that this run keeps (grain_index
  // aside: it is derived from `grains`), for the edits that move spheres as a block.
  template <class F>
  void for_each_sphere_array(F&& f) {
    for (std::vector<double>* v : {&x, &y, &vx, &vy, &r, &m, &inv_m, &inv_r}) f(*v);
    for (int k = 0; k < nd; ++k) {
      f(dx[k]);
      f(dy[k]);
      if (rotation()) f(dth[k]);
    }
    if (rotation()) {
      f(th);
      f(om);
    }
    f(grain_id);
    f(uid);
  }

  // ---- memory order ----
  // Grains renumbered by the cell of their first sphere, cells taken row by row (one grain
  // per cell on average), ties in the old order: spheres close in space become close in
  // memory. Runs at fixed steps, so a run restored from a checkpoint renumbers at the same
  // steps as the run that wrote it. Friction springs are keyed by the stable sphere ids.
  void reorder() {
    const std::size_t G = grains.size();
    if (G < 2) return;
    double x0 = x[0], x1 = x[0], y0 = y[0], y1 = y[0];
    for (const GrainInfo& gi : grains) {
      const std::size_t f = gi.first_sphere;
      if (!std::isfinite(x[f]) || !std::isfinite(y[f])) return;  // the health check reports it
      x0 = std::min(x0, x[f]); x1 = std::max(x1, x[f]);
      y0 = std::min(y0, y[f]); y1 = std::max(y1, y[f]);
    }
    // One grain per cell on average; on a line of grains, one per cell along it.
    const double h = std::max({std::sqrt((x1 - x0) * (y1 - y0) / static_cast<double>(G)),
                               std::max(x1 - x0, y1 - y0) / static_cast<double>(G), 1e-300});
    if (!std::isfinite(h) || !std::isfinite((x1 - x0) / h) || !std::isfinite((y1 - y0) / h)) return;
    const auto ncx = static_cast<std::uint64_t>(std::min((x1 - x0) / h, 1e9)) + 1;
    const auto ncy = static_cast<std::uint64_t>(std::min((y1 - y0) / h, 1e9)) + 1;
    std::vector<std::uint64_t> key(G);
    for (std::size_t q = 0; q < G; ++q) {
      const std::size_t f = grains[q].first_sphere;
      const auto cx = std::min(ncx - 1, static_cast<std::uint64_t>((x[f] - x0) / h));
      const auto cy = std::min(ncy - 1, static_cast<std::uint64_t>((y[f] - y0) / h));
      key[q] = cy * ncx + cx;
    }
    std::vector<std::uint32_t> order(G);
    std::iota(order.begin(), order.end(), 0u);
    std::stable_sort(order.begin(), order.end(), [&](std::uint32_t a, std::uint32_t b) { return key[a] < key[b]; });
    bool same = true;
    for (std::size_t q = 0; q < G && same; ++q) same = order[q] == q;
    if (same) return;
    harvest_history();
    nl_valid = false;
    // Sphere permutation: new index -> old index, each grain's spheres kept together.
    std::vector<std::uint32_t> from;
    from.reserve(n());
    std::vector<GrainInfo> new_grains(G);
    std::vector<double> new_L(G);
    for (std::size_t q = 0; q < G; ++q) {
      GrainInfo gi = grains[order[q]];
      new_L[q] = grain_L[order[q]];
      const std::uint32_t f = gi.first_sphere;
      gi.first_sphere = static_cast<std::uint32_t>(from.size());
      for (std::uint32_t a = 0; a < gi.sphere_count; ++a) from.push_back(f + a);
      new_grains[q] = gi;
    }
    auto permute = [&](auto& v) {
      if (v.empty()) return;
      auto tmp = v;
      for (std::size_t k = 0; k < from.size(); ++k) tmp[k] = v[from[k]];
      v.swap(tmp);
    };
    for_each_sphere_array(permute);
    grains.swap(new_grains);
    grain_L.swap(new_L);
    for (std::size_t q = 0; q < G; ++q)
      for (std::uint32_t i = grains[q].first_sphere; i < grains[q].first_sphere + grains[q].sphere_count; ++i)
        grain_index[i] = static_cast<std::uint32_t>(q);
    ++reorders;
  }
  std::uint64_t reorders = 0;

  // ---- friction history store ----
  // While the list is valid the springs live in the list-aligned `hist`; across rebuilds
  // (and in checkpoints) they live in `hist_store`, keyed by the stable sphere ids.
  // Partner index j of the current list (walls are nl.n + w). nl.n, not n(): after a
  // grain was appended, harvest_history() runs with n() already grown.
  std::uint32_t partner_uid(std::uint32_t j) const {
    return j < nl.n ? uid[j] : kWallUidBase + (j - nl.n);
  }
  void harvest_history() {
    if (!history() || !nl_valid) return;
    hist_store.clear();
    for (std::uint32_t i = 0; i < nl.n; ++i)
      for (auto k = nl.row_start[i]; k < nl.row_start[i + 1]; ++k)
        if (hist[k] != 0.0) hist_store.push_back({pair_key(uid[i], partner_uid(nl.partner[k])), hist[k]});
    std::sort(hist_store.begin(), hist_store.end());
  }
  void distribute_history() {
    if (!history()) return;
    hist.assign(nl.size(), 0.0);
    if (hist_store.empty()) return;
    for (std::uint32_t i = 0; i < nl.n; ++i)
      for (auto k = nl.row_start[i]; k < nl.row_start[i + 1]; ++k) {
        const std::uint64_t key = pair_key(uid[i], partner_uid(nl.partner[k]));
        auto it = std::lower_bound(hist_store.begin(), hist_store.end(), HistEntry{key, 0.0});
        if (it != hist_store.end() && it->key == key) hist[k] = it->s;
      }
    hist_store.clear();
  }

  double mean_grain_radius() const {
    if (r.empty()) return 1.0;
    double s = 0.0;
    for (double v : r) s += v;
    return s / static_cast<double>(r.size());
  }

  void rebuild_list() {
    harvest_history();
    if (skin <= 0.0) skin = 0.2 * mean_grain_radius();
    NeighborInput in{x, y, r, wx, wy, wr, skin, threads()};
    build_neighbor_list(in, nl, ns);
    bx = x; by = y; bwx = wx; bwy = wy;
    const std::size_t P = nl.size();
    pfx.assign(P, 0.0);
    pfy.assign(P, 0.0);
    if (friction()) pft.assign(P, 0.0);
    pair_meff.resize(P);
    const auto N = static_cast<std::int64_t>(n());
#pragma omp parallel for num_threads(threads()) schedule(static) if (N > 4096)
    for (std::int64_t q = 0; q < N; ++q) {  // rows are independent: the same values for every thread count
      const auto i = static_cast<std::size_t>(q);
      for (std::uint32_t k = nl.row_start[i]; k < nl.row_wall[i]; ++k)
        pair_meff[k] = 1.0 / (inv_m[i] + inv_m[nl.partner[k]]);
      for (std::uint32_t k = nl.row_wall[i]; k < nl.row_start[i + 1]; ++k) pair_meff[k] = 1.0 / inv_m[i];  // walls: infinite mass
    }
    distribute_history();
    nl_valid = true;
    ++rebuilds;
  }
  void ensure_list() {
    if (!nl_valid) rebuild_list();
  }

  // Largest displacement since the last build (grains, walls): max is order-independent.
  bool list_stale() const {
    if (!nl_valid || bx.size() != n() || bwx.size() != wx.size()) return true;
    double w2 = 0.0;
    for (std::size_t w = 0; w < wx.size(); ++w) {
      const double ex = wx[w] - bwx[w], ey = wy[w] - bwy[w];
      w2 = std::max(w2, ex * ex + ey * ey);
    }
    // Two partners approach by at most the sum of their displacements.
    const double dg = std::sqrt(pred_disp2);
    return !(dg + std::max(dg, std::sqrt(w2)) < skin);
  }

  // ---- pair kernel ----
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
  template <class Fr, bool kRot, bool kMoving>
  PairPtrs pair_ptrs() {
    return {nl.row_start.data(), nl.row_wall.data(), nl.partner.data(),
            pfx.data(), pfy.data(), Fr::kActive ? pft.data() : nullptr, Fr::kHistory ? hist.data() : nullptr,
            pair_meff.data(), wx.data(), wy.data(), wr.data(),
            kMoving ? wvx.data() : nullptr, kMoving ? wvy.data() : nullptr, kMoving ? wspin.data() : nullptr,
            x.data(), y.data(), vx.data(), vy.data(), r.data(), inv_r.data(),
            kRot ? om.data() : nullptr, grain_index.data(), static_cast<std::uint32_t>(n())};
  }
  struct RowSums {  // diagnostics of a range of owner rows, in pair_rows' fixed order
    double diss = 0.0, work = 0.0, ovl = 0.0, ovl_max = 0.0, intra_max = 0.0;
    std::uint64_t nc = 0;
  };

  // The contact law of one listed pair, the same for grain-grain and grain-wall pairs:
  // normal spring-dashpot, friction where `fric` (not inside a grain). A pair that does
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
    double fx, fy, ft, s, diss, xi_ov, nx, ny;
    bool touch;
  };
  template <class Fr, bool kWall>
  [[gnu::always_inline]] static inline ContactOut contact_law(const Fr& fr, const law::NormalSpringDashpot& nrm, double dt,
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
      return {0.0, 0.0, 0.0, 0.0, lost, xi_ov, nx, ny, false};
    }
    return {fn * nx - ft * ny, fn * ny + ft * nx, ft, s, diss, xi_ov, nx, ny, true};
  }

#if defined(__SSE2__)
  // Two grain-grain pairs of contact_law at once, in SSE2 lanes: the same operations in
  // the same order (IEEE sqrt and division are exact in either form; max/min/copysign
  // keep std::max/std::min's operand order), so the results are bit for bit the scalar
  // law's. Laws without history only (Cundall-Strack keeps the scalar loop).
  struct ContactOut2 {
    __m128d fx, fy, ft, diss, xi_ov;
    int touch;  // bit l: lane l touches
  };
  template <class Fr>
  [[gnu::always_inline]] static inline ContactOut2 contact_law2(const Fr& fr, const law::NormalSpringDashpot& nrm, double dt,
                                                                 __m128d ex, __m128d ey, __m128d rsum, __m128d rvx,
                                                                 __m128d rvy, __m128d spin_i, __m128d spin_j,
                                                                 __m128d meff, __m128d fric) {
    static_assert(!Fr::kHistory);
    const __m128d sign = _mm_set1_pd(-0.0), zero = _mm_setzero_pd(), vY = _mm_set1_pd(nrm.Y), vdt = _mm_set1_pd(dt);
    const __m128d d2 = _mm_add_pd(_mm_mul_pd(ex, ex), _mm_mul_pd(ey, ey));
    const __m128d touch = _mm_cmplt_pd(d2, _mm_mul_pd(rsum, rsum));
    const __m128d d = _mm_sqrt_pd(d2);
    const __m128d inv_d = _mm_mul_pd(d, _mm_div_pd(_mm_set1_pd(1.0), _mm_max_pd(_mm_set1_pd(1e-300), d2)));
    const __m128d nx = _mm_mul_pd(ex, inv_d), ny = _mm_mul_pd(ey, inv_d);
    const __m128d xi_ov = _mm_sub_pd(rsum, d);
    const __m128d vn = _mm_mul_pd(_mm_add_pd(_mm_mul_pd(rvx, ex), _mm_mul_pd(rvy, ey)), inv_d);
    const __m128d y_xi = _mm_mul_pd(vY, xi_ov);
    __m128d fn = _mm_sub_pd(y_xi, _mm_mul_pd(_mm_mul_pd(_mm_set1_pd(nrm.gamma), meff), vn));
    if (nrm.clip_attractive) fn = _mm_max_pd(zero, fn);  // std::max(f, 0.0)
    __m128d diss = _mm_mul_pd(_mm_mul_pd(_mm_sub_pd(y_xi, fn), vn), vdt);
    __m128d ft = zero;
    if constexpr (Fr::kActive) {
      const __m128d vt0 = _mm_mul_pd(_mm_add_pd(_mm_mul_pd(_mm_xor_pd(rvx, sign), ey), _mm_mul_pd(rvy, ex)), inv_d);
      const __m128d vt = _mm_sub_pd(vt0, _mm_add_pd(spin_i, spin_j));
      const __m128d slip = _mm_mul_pd(_mm_mul_pd(_mm_set1_pd(fr.gamma_s), meff), _mm_andnot_pd(sign, vt));
      const __m128d cap = _mm_mul_pd(_mm_set1_pd(fr.mu), _mm_andnot_pd(sign, fn));
      const __m128d mag = _mm_min_pd(cap, slip);  // std::min(slip, cap)
      ft = _mm_or_pd(_mm_andnot_pd(sign, mag), _mm_and_pd(sign, _mm_xor_pd(vt, sign)));  // copysign(mag, -vt)
      const __m128d fdiss = _mm_mul_pd(_mm_mul_pd(_mm_xor_pd(ft, sign), vt), vdt);
      ft = _mm_and_pd(fric, ft);
      diss = _mm_add_pd(diss, _mm_and_pd(fric, fdiss));
    }
    return {_mm_and_pd(touch, _mm_sub_pd(_mm_mul_pd(fn, nx), _mm_mul_pd(ft, ny))),
            _mm_and_pd(touch, _mm_add_pd(_mm_mul_pd(fn, ny), _mm_mul_pd(ft, nx))), _mm_and_pd(touch, ft),
            _mm_and_pd(touch, diss), xi_ov, _mm_movemask_pd(touch)};
  }
  static constexpr bool kPairLanes = true;
#else
  static constexpr bool kPairLanes = false;
#endif

  // Owner rows i0..i1-1: a force per listed pair, written to the pair's slot. Grain
  // partners first, then walls (one contact law for both). Grain pairs go two at a time
  // through SSE2 lanes where the law allows it (kPairLanes, no history); a grain pair left
  // over at the end of a row waits for the next row's first one. Diagnostics are added to
  // `sums` in slot order, the grain pairs' first, then the walls': so the sums do not
  // depend on which pairs that do not touch are listed (a restored run rebuilds its list
  // at another step).
  // kRound: every grain is one sphere, so no pair lies inside a grain.
  template <class Fr, bool kRot, bool kMoving, bool kRound = false>
  static void pair_rows(const PairPtrs& p, const Fr& fr_in, const law::NormalSpringDashpot& nrm_in, double dt,
                        std::uint32_t i0, std::uint32_t i1, RowSums& sums) {
    // Local copies: stores through the slot pointers could alias the laws' doubles.
    const Fr fr = fr_in;
    const law::NormalSpringDashpot nrm = nrm_in;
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
    // Diagnostics of one grain-grain pair.
    auto grain_diag = [&acc, IR](std::uint32_t i, std::uint32_t j, bool other, bool touch, double diss, double xi_ov) {
      acc.diss += diss;
      if (!touch) return;
      const double frac = xi_ov * std::max(IR[i], IR[j]);  // overlap / smaller radius
      // Inside a grain the springs hold corner and centre together: their overlap is a
      // shape strain (a small fraction of L even when it is most of a thin corner's
      // radius), not a sign of bodies passing through each other. Kept apart.
      if (other) {
        acc.ovl_max = std::max(acc.ovl_max, frac);
        acc.ovl += frac;
        ++acc.nc;
      } else {
        acc.intra_max = std::max(acc.intra_max, frac);
      }
    };
    auto grain_pair = [&](std::uint32_t k, std::uint32_t i) {
      const std::uint32_t j = pj[k];
      const bool other = kRound || GI[j] != GI[i];  // no friction inside a grain
      const ContactOut c = contact_law<Fr, false>(fr, nrm, dt, X[i] - X[j], Yp[i] - Yp[j], R[i] + R[j], VX[i] - VX[j],
                                                  VY[i] - VY[j], kRot ? R[i] * OM[i] : 0.0, kRot ? R[j] * OM[j] : 0.0,
                                                  ME[k], other, Fr::kHistory ? hs[k] : 0.0);
      store(k, c);
      grain_diag(i, j, other, c.touch, c.diss, c.xi_ov);
    };
    [[maybe_unused]] std::uint32_t held_k = 0, held_i = 0;
    [[maybe_unused]] bool held = false;  // a grain pair waiting for a second lane
    for (std::uint32_t i = i0; i < i1; ++i) {
      const std::uint32_t kw = rw[i], kend = rs[i + 1];
      if constexpr (kPairLanes && !Fr::kHistory) {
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
          const ContactOut2 c = contact_law2<Fr>(
              fr, nrm, dt, _mm_sub_pd(lanes(X, ia, i), lanes(X, ja, jb)), _mm_sub_pd(lanes(Yp, ia, i), lanes(Yp, ja, jb)),
              _mm_add_pd(lanes(R, ia, i), lanes(R, ja, jb)), _mm_sub_pd(lanes(VX, ia, i), lanes(VX, ja, jb)),
              _mm_sub_pd(lanes(VY, ia, i), lanes(VY, ja, jb)),
              kRot ? _mm_mul_pd(lanes(R, ia, i), lanes(OM, ia, i)) : zero,
              kRot ? _mm_mul_pd(lanes(R, ja, jb), lanes(OM, ja, jb)) : zero, lanes(ME, ka, k), fric);
          _mm_storel_pd(fx + ka, c.fx);
          _mm_storeh_pd(fx + k, c.fx);
          _mm_storel_pd(fy + ka, c.fy);
          _mm_storeh_pd(fy + k, c.fy);
          if constexpr (Fr::kActive) {
            _mm_storel_pd(ftv + ka, c.ft);
            _mm_storeh_pd(ftv + k, c.ft);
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
        const ContactOut c = contact_law<Fr, true>(fr, nrm, dt, xi - WX[w], yi - WY[w], ri + WR[w], rvx, rvy, spin_i,
                                                   kMoving ? WR[w] * wspin_w : 0.0,  // wall spin = Omega
                                                   ME[k], true, Fr::kHistory ? hs[k] : 0.0);
        store(k, c);
        wall_acc.diss += c.diss;
        if (!c.touch) continue;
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
    acc.ovl += wall_acc.ovl;
    acc.ovl_max = std::max(acc.ovl_max, wall_acc.ovl_max);
    acc.nc += wall_acc.nc;
    sums = acc;
  }

  // The pair forces alone (the setup force pass of prepare()): slots and max overlap.
  template <class Fr, bool kRot, bool kMoving>
  void pair_kernel(const Fr& fr) {
    const law::NormalSpringDashpot nrm{cfg.contact.Y, cfg.contact.gamma, cfg.contact.clip_attractive};
    const PairPtrs p = pair_ptrs<Fr, kRot, kMoving>();
    RowSums sums;
    pair_rows<Fr, kRot, kMoving>(p, fr, nrm, dt_, 0, static_cast<std::uint32_t>(n()), sums);
    last_max_ovl = sums.ovl_max;
    last_max_intra_ovl = sums.intra_max;
  }

  // Calls f with the run's friction law as a value: one instantiation of the pair loop
  // per law, chosen once per step.
  template <class F>
  void with_friction_law(F&& f) const {
    switch (cfg.effects.friction) {
      case FrictionModel::none: f(law::NoFriction{}); break;
      case FrictionModel::haff_werner: f(law::HaffWerner{cfg.contact.gamma_s, cfg.contact.mu}); break;
      case FrictionModel::cundall_strack: f(law::CundallStrack{cfg.contact.k_t, cfg.contact.gamma_s, cfg.contact.mu}); break;
    }
  }

  void forces() {
    const bool rot = rotation(), mov = moving();
    auto run = [&](const auto& fr) {
      using Fr = std::decay_t<decltype(fr)>;
      if (rot && mov) pair_kernel<Fr, true, true>(fr);
      else if (rot) pair_kernel<Fr, true, false>(fr);
      else if (mov) pair_kernel<Fr, false, true>(fr);
      else pair_kernel<Fr, false, false>(fr);
    };
    with_friction_law(run);
  }

  // ---- gather + springs + correction, per grain ----
  struct CorrPtrs {
    GearCoefficients gc;
    double dt, inv_dt, half_dt2;
    Vec2 gg;
    law::DampedSpring spring;
    double* DX[4];
    double* DY[4];
    double* DT[4];
    const std::uint32_t *cs, *ce, *rs;
    double *X, *Y, *VX, *VY, *TH, *OM;
    const double *IM, *R, *PX, *PY, *PT, *GL;
    const GrainInfo* GR;
    double* GD;  // per-grain spring dissipation
  };
  template <bool kRot, bool kFric>
  CorrPtrs corr_ptrs() {
    CorrPtrs c{gear_coefficients(cfg.integrator.scheme, cfg.integrator.corrector), dt_, 1.0 / dt_, 0.5 * dt_ * dt_, g(),
               law::DampedSpring{cfg.spring.alpha, cfg.spring.gamma_sp},
               {nullptr, nullptr, nullptr, nullptr}, {nullptr, nullptr, nullptr, nullptr}, {nullptr, nullptr, nullptr, nullptr},
               nl.col_start.data(), nl.col_entry.data(), nl.row_start.data(),
               x.data(), y.data(), vx.data(), vy.data(), kRot ? th.data() : nullptr, kRot ? om.data() : nullptr,
               inv_m.data(), r.data(), pfx.data(), pfy.data(), kFric ? pft.data() : nullptr, grain_L.data(),
               grains.data(), grain_diss.data()};
    for (int k = 0; k < nd; ++k) {
      c.DX[k] = dx[k].data();
      c.DY[k] = dy[k].data();
      if (kRot) c.DT[k] = dth[k].data();
    }
    return c;
  }

  // Gathers the pair slots of each sphere of grain gq in partner-index order (the
  // canonical order), adds springs and gravity, corrects.
  template <int V, bool kRot, bool kSprings, bool kFric, bool kRound>
  [[gnu::always_inline]] static inline void correct_grain(const CorrPtrs& p, std::size_t gq) {
    double* __restrict X = p.X;
    double* __restrict Yp = p.Y;
    double* __restrict VX = p.VX;
    double* __restrict VY = p.VY;
    double* __restrict TH = p.TH;
    double* __restrict OM = p.OM;
    const double* IM = p.IM;
    const double* PX = p.PX;
    const double* PY = p.PY;
    const double* PT = p.PT;
    const GrainInfo& gi = p.GR[gq];
    const std::uint32_t f = gi.first_sphere, cnt = kRound ? 1 : gi.sphere_count;
    // Local copies: stores through the state pointers could alias doubles of `p`.
    const double dt = p.dt, half_dt2 = p.half_dt2, inv_dt = p.inv_dt, gx = p.gg.x, gy = p.gg.y;
    double Fx[5], Fy[5], Tq[5];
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
    if constexpr (kSprings) {
      double diss = 0.0;
      if (gi.composite) {
        const double L = p.GL[gq];
        static constexpr int kPairs[8][2] = {{0, 1}, {1, 2}, {2, 3}, {3, 0}, {4, 0}, {4, 1}, {4, 2}, {4, 3}};
        for (int q = 0; q < 8; ++q) {
          const std::uint32_t a = static_cast<std::uint32_t>(kPairs[q][0]), b = static_cast<std::uint32_t>(kPairs[q][1]);
          const std::uint32_t i = f + a, j = f + b;
          const double C = q < 4 ? L : L / std::numbers::sqrt2;
          const double ex = X[i] - X[j], ey = Yp[i] - Yp[j];
          const double d = std::sqrt(ex * ex + ey * ey);
          const double inv_d = d > 0.0 ? 1.0 / d : 0.0;
          const double nx = ex * inv_d, ny = ey * inv_d;
          const double vn = (VX[i] - VX[j]) * nx + (VY[i] - VY[j]) * ny;
          const double meff = 1.0 / (IM[i] + IM[j]);
          const double fs = p.spring.force(C, d, vn, meff);
          diss += p.spring.dissipation_rate(vn, meff) * dt;
          Fx[a] += fs * nx; Fy[a] += fs * ny;
          Fx[b] -= fs * nx; Fy[b] -= fs * ny;
        }
      }
      p.GD[gq] = diss;
    }
    for (std::uint32_t a = 0; a < cnt; ++a) {
      const std::uint32_t s = f + a;
      const double ax = Fx[a] * IM[s] + gx, ay = Fy[a] * IM[s] + gy;
      if constexpr (V == 0) {
        verlet_correct(VX[s], p.DX[0][s], ax, dt);
        verlet_correct(VY[s], p.DY[0][s], ay, dt);
      } else {
        gear_correct<V>(X[s], VX[s], p.DX, s, ax, half_dt2, inv_dt, p.gc.c);
        gear_correct<V>(Yp[s], VY[s], p.DY, s, ay, half_dt2, inv_dt, p.gc.c);
      }
      if constexpr (kRot) {
        // Torque -r F_t from every contact; disk: I = m r^2/2, so alpha = -2 sum(F_t)/(m r).
        const double alpha = kFric ? -2.0 * Tq[a] * IM[s] / p.R[s] : 0.0;
        if constexpr (V == 0) verlet_correct(OM[s], p.DT[0][s], alpha, dt);
        else gear_correct<V>(TH[s], OM[s], p.DT, s, alpha, half_dt2, inv_dt, p.gc.c);
      }
    }
  }

  // ---- the fused force + correction pass ----
  // Owner i's row holds only partners j > i, so once rows 0..i are done sphere i's force
  // is complete and no later row reads its predicted state: a grain is gathered and
  // corrected right after its own rows, while its slots and state are still in cache (one
  // pass over memory instead of two). Threads take contiguous blocks of grains; a grain
  // that is the partner of a row in an earlier thread's range waits until every thread has
  // finished its rows. Each grain's arithmetic is the same whenever it runs, so results do
  // not depend on the thread count.
  static constexpr std::size_t kBlockGrains = 256;  // unit of the diagnostic sums and of the thread split
  // Blocks per tile: the rows of a tile, then its corrections. Short tiles were slower than
  // separate loops (256 grains +8%, 2048 +3.5%; 1e5 disks, one thread): each switch
  // restarts the hardware prefetch streams. 16384 grains (~4 MB of state) still fit the LL.
  static constexpr std::size_t kTileBlocks = 64;
  std::vector<RowSums> blocks;
  std::vector<std::vector<std::uint32_t>> deferred, tile_list;

  // Grains list[0..count) or, without a list, g0..g0+count-1. The local copy of the
  // pointers cannot be reached through the state pointers, so it stays in registers.
  template <int V, bool kRot, bool kSprings, bool kFric, bool kRound>
  static void correct_grains(const CorrPtrs& p_in, const std::uint32_t* list, std::size_t g0, std::size_t count) {
    const CorrPtrs p = p_in;
    if (list)
      for (std::size_t q = 0; q < count; ++q) correct_grain<V, kRot, kSprings, kFric, kRound>(p, list[q]);
    else
      for (std::size_t q = 0; q < count; ++q) correct_grain<V, kRot, kSprings, kFric, kRound>(p, g0 + q);
  }

  template <class Fr, bool kRot, bool kMoving, int V, bool kSprings, bool kRound>
  void fused_step(const Fr& fr) {
    const law::NormalSpringDashpot nrm{cfg.contact.Y, cfg.contact.gamma, cfg.contact.clip_attractive};
    const PairPtrs pp = pair_ptrs<Fr, kRot, kMoving>();
    const CorrPtrs cp = corr_ptrs<kRot, Fr::kActive>();
    const double dt = dt_;
    const std::size_t G = grains.size();
    const std::size_t NB = (G + kBlockGrains - 1) / kBlockGrains;
    blocks.assign(NB, RowSums{});
    const int T = n() > 2000 ? std::max(1, std::min(threads(), static_cast<int>(NB))) : 1;
    deferred.resize(static_cast<std::size_t>(T));
    tile_list.resize(static_cast<std::size_t>(T));
    RowSums* BS = blocks.data();
    const GrainInfo* GR = grains.data();
    const std::uint32_t* cs = nl.col_start.data();
    const std::uint32_t* ce = nl.col_entry.data();
    const std::uint32_t* rs = nl.row_start.data();
    const auto N = static_cast<std::uint32_t>(n());
#pragma omp parallel num_threads(T) if (T > 1)
    {
      const auto t = static_cast<std::size_t>(omp_get_thread_num());
      const auto nt = static_cast<std::size_t>(omp_get_num_threads());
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
            pair_rows<Fr, kRot, kMoving, kRound>(pp, fr, nrm, dt, i0, i1, BS[b]);
          }
          const std::size_t ga = bt * kBlockGrains, ge = std::min(G, bt1 * kBlockGrains);
          if (t == 0) {  // no earlier rows: nothing waits
            correct_grains<V, kRot, kSprings, Fr::kActive, kRound>(cp, nullptr, ga, ge - ga);
            continue;
          }
          std::size_t cnt = 0;
          for (std::size_t gq = ga; gq < ge; ++gq) {
            const std::uint32_t f = GR[gq].first_sphere, e = f + GR[gq].sphere_count;
            bool wait = false;
            for (std::uint32_t s = f; s < e; ++s) wait = wait || (cs[s] < cs[s + 1] && ce[cs[s]] < slot_lo);
            if (wait) later.push_back(static_cast<std::uint32_t>(gq));
            else now[cnt++] = static_cast<std::uint32_t>(gq);
          }
          correct_grains<V, kRot, kSprings, Fr::kActive, kRound>(cp, now.data(), 0, cnt);
        }
      }
#pragma omp barrier
      correct_grains<V, kRot, kSprings, Fr::kActive, kRound>(cp, later.data(), 0, later.size());
    }
  }

  template <int V, bool kSprings, bool kRound>
  void fused_dispatch() {
    const bool rot = rotation(), mov = moving();
    auto run = [&](const auto& fr) {
      using Fr = std::decay_t<decltype(fr)>;
      if (rot && mov) fused_step<Fr, true, true, V, kSprings, kRound>(fr);
      else if (rot) fused_step<Fr, true, false, V, kSprings, kRound>(fr);
      else if (mov) fused_step<Fr, false, true, V, kSprings, kRound>(fr);
      else fused_step<Fr, false, false, V, kSprings, kRound>(fr);
    };
    with_friction_law(run);
  }

  template <int V, bool kRot>
  void predict_all() {
    const auto N = static_cast<std::int64_t>(n());
    const double dt = dt_, inv_dt = 1.0 / dt_;
    double* DX[4] = {nullptr, nullptr, nullptr, nullptr};
    double* DY[4] = {nullptr, nullptr, nullptr, nullptr};
    double* DT[4] = {nullptr, nullptr, nullptr, nullptr};
    for (int k = 0; k < nd; ++k) {
      DX[k] = dx[k].data();
      DY[k] = dy[k].data();
      if (kRot) DT[k] = dth[k].data();
    }
    double* __restrict X = x.data();
    double* __restrict Yp = y.data();
    double* __restrict VX = vx.data();
    double* __restrict VY = vy.data();
    double* __restrict TH = kRot ? th.data() : nullptr;
    double* __restrict OM = kRot ? om.data() : nullptr;
    const bool track = nl_valid && bx.size() == n();
    const double* BX = bx.data();
    const double* BY = by.data();
    double d2max = 0.0;
#pragma omp parallel for num_threads(threads()) schedule(static) reduction(max : d2max) if (N > 4096)
    for (std::int64_t i = 0; i < N; ++i) {
      const auto s = static_cast<std::size_t>(i);
      if constexpr (V == 0) {
        verlet_predict(X[s], VX[s], DX[0][s], dt);
        verlet_predict(Yp[s], VY[s], DY[0][s], dt);
        if constexpr (kRot) verlet_predict(TH[s], OM[s], DT[0][s], dt);
      } else {
        gear_predict<V>(X[s], VX[s], DX, s, dt, inv_dt);
        gear_predict<V>(Yp[s], VY[s], DY, s, dt, inv_dt);
        if constexpr (kRot) gear_predict<V>(TH[s], OM[s], DT, s, dt, inv_dt);
      }
      if (track) {  // displacement of the predicted position since the last list build
        const double ex = X[s] - BX[s], ey = Yp[s] - BY[s];
        d2max = std::max(d2max, ex * ex + ey * ey);
      }
    }
    pred_disp2 = track ? d2max : std::numeric_limits<double>::infinity();
  }
  double pred_disp2 = 0.0;  // max squared displacement of the predicted positions since the build

  template <int V>
  void step_v() {
    const bool rot = rotation();
    if (rot) predict_all<V, true>(); else predict_all<V, false>();
    if (moving())
      for (std::size_t q = 0; q < motions.size(); ++q) {
        motion_phi[q] += motions[q].omega * dt_;
        place_walls_of(static_cast<int>(q));
      }
    if (list_stale()) rebuild_list();
    const bool spr = cfg.effects.springs;
    if (spr) grain_diss.resize(grains.size());
    // Scenes of round grains alone take a loop with no test for pairs inside a grain
    // (fewer instantiations: springs imply the general loop).
    if (spr) fused_dispatch<V, true, false>();
    else if (n() == grains.size()) fused_dispatch<V, false, true>();
    else fused_dispatch<V, false, false>();
    // Ordered (serial) sums over fixed blocks of grains: identical for every thread count.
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
    if (spr) for (double v : grain_diss) diss += v;
    last_max_ovl = max_ovl;
    last_max_intra_ovl = max_intra;
    dissipated += diss;
    wall_work += work;
    last_contacts = nc;
    last_mean_ovl = nc ? ovl / static_cast<double>(nc) : 0.0;
    time_ += dt_;
    ++step_;
  }

  void step() {
    switch (cfg.integrator.scheme) {
      case Scheme::velocity_verlet: step_v<0>(); break;
      case Scheme::gear3: step_v<3>(); break;
      case Scheme::gear4: step_v<4>(); break;
      case Scheme::gear5: step_v<5>(); break;
      case Scheme::gear6: step_v<6>(); break;
    }
  }

  // ---- stability ----
  StabilityInfo stability() const {
    StabilityInfo s;
    double m_min = std::numeric_limits<double>::infinity();
    for (double v : m) m_min = std::min(m_min, v);
    const double rot_factor = rotation() ? 3.0 : 1.0;  // disks: 1/m + r^2/I = 3/m
    if (std::isfinite(m_min)) {
      // The lightest pair: two of the lightest spheres (m_eff = m/2); walls give m_eff = m.
      const double meff = 0.5 * m_min;
      s.omega_max = std::sqrt(cfg.contact.Y / meff);
      if (history()) s.omega_max = std::max(s.omega_max, std::sqrt(rot_factor * cfg.contact.k_t / meff));
      if (cfg.effects.springs) {
        bool any = false;
        double sp_meff = std::numeric_limits<double>::infinity();
        for (std::size_t q = 0; q < grains.size(); ++q) {
          if (!grains[q].composite) continue;
          any = true;
          const std::size_t f = grains[q].first_sphere;
          sp_meff = std::min({sp_meff, 0.5 * m[f], m[f] * m[f + 4] / (m[f] + m[f + 4])});
        }
        if (any) {
          // A sphere of a composite grain carries up to 3 springs and a centre contact besides
          // its outer contacts: the stiffest grain mode has ~3x the pair rate (Gershgorin
          // bound of the 5-sphere grain; measured: a loaded column of composite grains went
          // unstable at 0.28-0.36 of the pair-rate limit, docs/stability.md).
          s.omega_max = std::max(s.omega_max, std::sqrt(kCompositeFactor * std::max(cfg.spring.alpha, cfg.contact.Y) / sp_meff));
          s.gamma_max = std::max(s.gamma_max, kCompositeFactor * std::max(cfg.spring.gamma_sp, cfg.contact.gamma));
        }
      }
    }
    // Damped modes of a sphere with several contacts decay faster than one pair: a column
    // of frictional disks (Gear 6, Haff-Werner) fell into a limit cycle at 0.35 of the
    // pair-rate limit, i.e. its fastest mode ran at ~2.9x the pair rate (docs/stability.md).
    s.gamma_max = std::max(s.gamma_max, kPackingFactor * cfg.contact.gamma);
    if (friction()) s.gamma_max = std::max(s.gamma_max, kPackingFactor * rot_factor * cfg.contact.gamma_s);
    const SchemeLimits lim = scheme_limits(cfg.integrator.scheme, cfg.integrator.corrector);
    s.dt_limit = std::numeric_limits<double>::infinity();
    if (s.omega_max > 0) s.dt_limit = std::min(s.dt_limit, lim.omega_dt / s.omega_max);
    if (s.gamma_max > 0) s.dt_limit = std::min(s.dt_limit, lim.gamma_dt / s.gamma_max);
    s.safety = cfg.integrator.safety > 0 ? cfg.integrator.safety : lim.default_safety;
    s.dt_default = s.dt_limit * s.safety;
    return s;
  }

  void set_dt(double dt_new) {
    if (derivs_ready && dt_new != dt_ && cfg.integrator.scheme != Scheme::velocity_verlet) {
      // Scaled derivatives r_k carry dt^k: rescale by (dt_new/dt)^k.
      const double q = dt_new / dt_;
      double f = q * q;
      for (int k = 0; k < nd; ++k, f *= q) {
        for (auto& v : dx[k]) v *= f;
        for (auto& v : dy[k]) v *= f;
        if (rotation()) for (auto& v : dth[k]) v *= f;
      }
    }
    const bool first = !derivs_ready;
    dt_ = dt_new;
    derivs_ready = true;
    if (first)
      for (std::size_t i = 0; i < n(); ++i) init_derivs(i);
  }

  // Consistent start (Allen & Tildesley: derivatives from the forces at t = 0): evaluate
  // the forces once at the initial state and set r_2 = a dt^2/2 (Verlet: a). Higher
  // derivatives start at zero. A setup pass: friction springs are not advanced, and the
  // dissipation of this evaluation is not booked.
  void init_from_forces() {
    if (n() == 0) return;
    ensure_list();
    const std::size_t N = n();
    if (cfg.effects.springs) grain_diss.resize(grains.size());
    const std::vector<double> hist_keep = hist;
    forces();
    hist = hist_keep;
    // Run the corrector on a copy with a zero-length correction baseline: compute the
    // accelerations by gathering as correct_all() does, via a dedicated Verlet-style pass.
    std::vector<double> ax(N), ay(N), al(rotation() ? N : 0);
    gather_accelerations(ax, ay, al);
    const bool verlet = cfg.integrator.scheme == Scheme::velocity_verlet;
    const double s2 = verlet ? 1.0 : 0.5 * dt_ * dt_;
    for (std::size_t i = 0; i < N; ++i) {
      dx[0][i] = ax[i] * s2;
      dy[0][i] = ay[i] * s2;
      if (rotation()) dth[0][i] = al[i] * s2;
    }
  }

  // Accelerations (unit: L/T^2, rad/T^2) from the pair slots of the last force pass,
  // springs and gravity, summed in the same canonical order as correct_all().
  void gather_accelerations(std::vector<double>& ax, std::vector<double>& ay, std::vector<double>& al) {
    const Vec2 gg = g();
    const law::DampedSpring spring{cfg.spring.alpha, cfg.spring.gamma_sp};
    for (std::size_t q = 0; q < grains.size(); ++q) {
      const GrainInfo& gi = grains[q];
      double Fx[5] = {0, 0, 0, 0, 0}, Fy[5] = {0, 0, 0, 0, 0}, Tq[5] = {0, 0, 0, 0, 0};
      for (std::uint32_t a = 0; a < gi.sphere_count; ++a) {
        const std::uint32_t sI = gi.first_sphere + a;
        for (std::uint32_t c = nl.col_start[sI]; c < nl.col_start[sI + 1]; ++c) {
          const std::uint32_t k = nl.col_entry[c];
          Fx[a] -= pfx[k]; Fy[a] -= pfy[k];
          if (friction()) Tq[a] += pft[k];
        }
        for (std::uint32_t k = nl.row_start[sI]; k < nl.row_start[sI + 1]; ++k) {
          Fx[a] += pfx[k]; Fy[a] += pfy[k];
          if (friction()) Tq[a] += pft[k];
        }
      }
      if (cfg.effects.springs && gi.composite) {
        static constexpr int kPairs[8][2] = {{0, 1}, {1, 2}, {2, 3}, {3, 0}, {4, 0}, {4, 1}, {4, 2}, {4, 3}};
        const double L = grain_L[q];
        for (int p = 0; p < 8; ++p) {
          const int a = kPairs[p][0], b = kPairs[p][1];
          const std::size_t i = gi.first_sphere + static_cast<std::size_t>(a), j = gi.first_sphere + static_cast<std::size_t>(b);
          const double ex = x[i] - x[j], ey = y[i] - y[j];
          const double d = std::sqrt(ex * ex + ey * ey);
          const double inv_d = d > 0.0 ? 1.0 / d : 0.0;
          const double nx = ex * inv_d, ny = ey * inv_d;
          const double vn = (vx[i] - vx[j]) * nx + (vy[i] - vy[j]) * ny;
          const double fs = spring.force(p < 4 ? L : L / std::numbers::sqrt2, d, vn, 1.0 / (inv_m[i] + inv_m[j]));
          Fx[a] += fs * nx; Fy[a] += fs * ny;
          Fx[b] -= fs * nx; Fy[b] -= fs * ny;
        }
      }
      for (std::uint32_t a = 0; a < gi.sphere_count; ++a) {
        const std::uint32_t sI = gi.first_sphere + a;
        ax[sI] = Fx[a] * inv_m[sI] + gg.x;
        ay[sI] = Fy[a] * inv_m[sI] + gg.y;
        if (rotation()) al[sI] = -2.0 * Tq[a] * inv_m[sI] / r[sI];
      }
    }
  }

  std::optional<std::string> prepare() {
    const StabilityInfo s = stability();
    const std::string_view sn = scheme_name(cfg.integrator.scheme);
    double dt_new;
    if (cfg.integrator.dt > 0.0) {
      if (cfg.integrator.dt > s.dt_limit)
        return "dt = " + fmt(cfg.integrator.dt) + " exceeds the stability limit dt_limit = " + fmt(s.dt_limit) +
               " of " + std::string(sn) + " (omega_max = " + fmt(s.omega_max) + " 1/T, gamma_max = " +
               fmt(s.gamma_max) + " 1/T; limits omega*dt < " + fmt(scheme_limits(cfg.integrator.scheme, cfg.integrator.corrector).omega_dt) +
               ", gamma*dt < " + fmt(scheme_limits(cfg.integrator.scheme, cfg.integrator.corrector).gamma_dt) + ")";
      dt_new = cfg.integrator.dt;
    } else {
      if (!std::isfinite(s.dt_default) || !(s.dt_default > 0.0))
        return std::string("cannot derive dt: no stiffness or damping rate to bound it; set integrator.dt");
      dt_new = cfg.integrator.tolerance > 0.0
                   ? dt_for_tolerance(cfg.integrator.scheme, cfg.integrator.corrector, s, cfg.integrator.tolerance).dt
                   : s.dt_default;
    }
    const bool first = !derivs_ready;
    set_dt(dt_new);
    if (first) init_from_forces();
    if (!prepared) {
      const EnergyLedger e = energy_now();
      E_grav_start = e.gravitational;
      E_free_start = e.kinetic + e.rotational + e.elastic_contact + e.elastic_spring;
      E_start = E_grav_start + E_free_start;
    }
    prepared = true;
    prepared_dirty = false;
    return std::nullopt;
  }

  // ---- energy ----
  double grain_spring_energy(std::size_t q) const {
    const law::DampedSpring spring{cfg.spring.alpha, cfg.spring.gamma_sp};
    const std::size_t f = grains[q].first_sphere;
    const double L = grain_L[q];
    static constexpr int kPairs[8][2] = {{0, 1}, {1, 2}, {2, 3}, {3, 0}, {4, 0}, {4, 1}, {4, 2}, {4, 3}};
    double e = 0.0;
    for (int p = 0; p < 8; ++p) {
      const std::size_t i = f + static_cast<std::size_t>(kPairs[p][0]), j = f + static_cast<std::size_t>(kPairs[p][1]);
      const double d = std::hypot(x[i] - x[j], y[i] - y[j]);
      e += spring.energy(p < 4 ? L : L / std::numbers::sqrt2, d);
    }
    return e;
  }

  EnergyLedger energy_now() {
    ensure_list();
    EnergyLedger e;
    const Vec2 gg = g();
    for (std::size_t i = 0; i < n(); ++i) {
      e.kinetic += 0.5 * m[i] * (vx[i] * vx[i] + vy[i] * vy[i]);
      if (rotation()) e.rotational += 0.25 * m[i] * r[i] * r[i] * om[i] * om[i];
      e.gravitational -= m[i] * (gg.x * x[i] + gg.y * y[i]);
    }
    const law::NormalSpringDashpot nrm{cfg.contact.Y, cfg.contact.gamma, cfg.contact.clip_attractive};
    const law::CundallStrack cs{cfg.contact.k_t, cfg.contact.gamma_s, cfg.contact.mu};
    const auto nn = static_cast<std::uint32_t>(n());
    for (std::uint32_t i = 0; i < nn; ++i)
      for (auto k = nl.row_start[i]; k < nl.row_start[i + 1]; ++k) {
        const std::uint32_t j = nl.partner[k];
        const double xj = j < nn ? x[j] : wx[j - nn], yj = j < nn ? y[j] : wy[j - nn];
        const double rj = j < nn ? r[j] : wr[j - nn];
        const double ex = x[i] - xj, ey = y[i] - yj;
        const double ov = r[i] + rj - std::sqrt(ex * ex + ey * ey);  // not hypot: 5x slower
        if (ov > 0.0) e.elastic_contact += nrm.energy(ov);
        if (history()) e.elastic_contact += cs.energy(hist[k]);
      }
    if (cfg.effects.springs)
      for (std::size_t q = 0; q < grains.size(); ++q)
        if (grains[q].composite) e.elastic_spring += grain_spring_energy(q);
    e.dissipated = dissipated;
    e.wall_work = wall_work;
    e.inserted = inserted;
    e.removed = removed;
    const double E = e.kinetic + e.rotational + e.elastic_contact + e.elastic_spring + e.gravitational;
    if (prepared) {
      e.residual = (E + dissipated + removed) - (E_start + wall_work + inserted);
      const double free_now = E - e.gravitational;
      e.moved = std::max(E_free_start, free_now) + dissipated + std::abs(wall_work) + std::abs(inserted) +
                std::abs(removed) + std::abs(e.gravitational - E_grav_start);
    }
    return e;
  }

  // ---- health ----
  std::optional<std::string> health_check(bool energy_check) {
    const auto N = n();
    for (std::size_t i = 0; i < N; ++i) {
      if (!std::isfinite(x[i]) || !std::isfinite(y[i]) || !std::isfinite(vx[i]) || !std::isfinite(vy[i]) ||
          (rotation() && !std::isfinite(om[i])))
        return "non-finite state: sphere " + std::to_string(i) + " of grain " + std::to_string(grain_id[i]) +
               " at step " + std::to_string(step_);
    }
    if (energy_check) {
      // Mechanical energy above everything the sources supplied. The dissipation estimate
      // (power at the predicted velocities, summed over steps) carries the integrator's
      // error, so it is not credited here: a false alarm would end good runs, and an
      // instability grows exponentially and crosses this bound quickly anyway.
      const EnergyLedger e = energy_now();
      const double gain = e.residual - e.dissipated;
      const double tol = cfg.health.max_energy_gain * e.moved + 1e-12 * (1.0 + e.moved);
      if (gain > tol)
        return "energy gain without a source at step " + std::to_string(step_) + ": E - (E_start + sources) = " +
               fmt(gain) + " > " + fmt(cfg.health.max_energy_gain) + " x energy moved " + fmt(e.moved);
    }
    return std::nullopt;
  }

  double predicted_error_now() const {
    const StabilityInfo s = stability();
    return predicted_error(error_model(cfg.integrator.scheme, cfg.integrator.corrector), s.omega_max, s.gamma_max, dt_);
  }
  // 0.8: dt_for_tolerance aims at 0.8 x the tolerance; re-derive only past the tolerance itself.
  bool tolerance_missed() const {
    return cfg.integrator.dt == 0.0 && cfg.integrator.tolerance > 0.0 && predicted_error_now() > cfg.integrator.tolerance;
  }

  StepStatus advance(std::uint64_t steps) {
    if (!prepared || prepared_dirty) {
      if (!prepared || cfg.integrator.dt > 0.0 || dt_ > stability().dt_limit || tolerance_missed()) {
        // Bodies changed: an explicit dt must still be below the limit; an auto dt is
        // re-derived only when the new bodies made the old one unstable, or (tolerance
        // runs) pushed its predicted error above the tolerance.
        if (auto err = prepare()) return {false, *err};
      }
      prepared_dirty = false;
    }
    if (n() == 0) {
      time_ += dt_ * static_cast<double>(steps);
      step_ += steps;
      return {};
    }
    for (std::uint64_t s = 0; s < steps; ++s) {
      if (cfg.reorder_interval > 0 && step_ % cfg.reorder_interval == 0 && step_ > 0) reorder();
      step();
      if (last_max_ovl > cfg.health.max_overlap_fraction)
        return {false, "overlap " + fmt(last_max_ovl) + " of the smaller radius exceeds the limit " +
                           fmt(cfg.health.max_overlap_fraction) + " at step " + std::to_string(step_)};
      if (step_ % kHealthInterval == 0 || s + 1 == steps)
        if (auto err = health_check(true)) return {false, *err};
    }
    return {};
  }

  // ---- checkpoint ----
  void write_config(ByteWriter& w) const {
    const auto& c = cfg;
    w.put(c.contact.Y); w.put(c.contact.gamma); w.put<std::uint8_t>(c.contact.clip_attractive);
    w.put(c.contact.gamma_s); w.put(c.contact.mu); w.put(c.contact.k_t);
    w.put(c.spring.alpha); w.put(c.spring.gamma_sp);
    w.put(c.gravity.x); w.put(c.gravity.y);
    w.put<std::uint8_t>(c.effects.gravity); w.put<std::uint8_t>(c.effects.springs);
    w.put<std::int32_t>(static_cast<std::int32_t>(c.effects.friction));
    w.put<std::uint8_t>(c.effects.rotation); w.put<std::uint8_t>(c.effects.moving_walls);
    w.put<std::int32_t>(static_cast<std::int32_t>(c.integrator.scheme));
    w.put<std::int32_t>(static_cast<std::int32_t>(c.integrator.corrector));
    w.put(c.integrator.dt); w.put(c.integrator.safety);
    w.put(c.health.max_overlap_fraction); w.put(c.health.max_energy_gain);
    w.put<std::int32_t>(c.threads);
    w.put(c.integrator.tolerance);
    w.put<std::uint64_t>(c.reorder_interval);
  }
  static SimulationConfig read_config(ByteReader& rd, std::uint32_t version) {
    SimulationConfig c;
    c.contact.Y = rd.get<double>(); c.contact.gamma = rd.get<double>(); c.contact.clip_attractive = rd.get<std::uint8_t>() != 0;
    c.contact.gamma_s = rd.get<double>(); c.contact.mu = rd.get<double>(); c.contact.k_t = rd.get<double>();
    c.spring.alpha = rd.get<double>(); c.spring.gamma_sp = rd.get<double>();
    c.gravity.x = rd.get<double>(); c.gravity.y = rd.get<double>();
    c.effects.gravity = rd.get<std::uint8_t>() != 0; c.effects.springs = rd.get<std::uint8_t>() != 0;
    const auto fr = rd.get<std::int32_t>();
    if (fr < 0 || fr > 2) rd.fail("bad friction model");
    c.effects.friction = static_cast<FrictionModel>(fr);
    c.effects.rotation = rd.get<std::uint8_t>() != 0; c.effects.moving_walls = rd.get<std::uint8_t>() != 0;
    const auto sc = rd.get<std::int32_t>();
    if (sc < 0 || sc > 4) rd.fail("bad scheme");
    c.integrator.scheme = static_cast<Scheme>(sc);
    const auto co = rd.get<std::int32_t>();
    if (co < 0 || co > 1) rd.fail("bad corrector");
    c.integrator.corrector = static_cast<Corrector>(co);
    c.integrator.dt = rd.get<double>(); c.integrator.safety = rd.get<double>();
    c.health.max_overlap_fraction = rd.get<double>(); c.health.max_energy_gain = rd.get<double>();
    c.threads = rd.get<std::int32_t>();
    if (version >= 2) c.integrator.tolerance = rd.get<double>();
    if (version >= 3) c.reorder_interval = rd.get<std::uint64_t>();
    return c;
  }

  std::vector<std::uint8_t> save() const {
    ByteWriter w(kMagic, kBlobVersion);
    write_config(w);
    w.put(dt_); w.put(time_); w.put(step_);
    w.put<std::uint8_t>(prepared); w.put<std::uint8_t>(derivs_ready); w.put<std::uint8_t>(prepared_dirty);
    w.put(next_grain_id); w.put(next_uid);
    put_grains(w, grains); w.vec(grain_L);
    w.vec(x); w.vec(y); w.vec(vx); w.vec(vy); w.vec(r); w.vec(m);
    for (int k = 0; k < nd; ++k) { w.vec(dx[k]); w.vec(dy[k]); }
    if (rotation()) { w.vec(th); w.vec(om); for (int k = 0; k < nd; ++k) w.vec(dth[k]); }
    w.vec(grain_id); w.vec(grain_index); w.vec(uid);
    w.vec(wx); w.vec(wy); w.vec(wr); w.vec(wx0); w.vec(wy0); w.vec(wmotion);
    if (moving()) { w.vec(wvx); w.vec(wvy); w.vec(wspin); }
    w.vec(motions); w.vec(motion_phi);
    // Friction springs, keyed by stable ids (the list itself is rebuilt on load).
    std::vector<HistEntry> store = hist_store;
    if (history() && nl_valid) {
      store.clear();
      for (std::uint32_t i = 0; i < nl.n; ++i)
        for (auto k = nl.row_start[i]; k < nl.row_start[i + 1]; ++k)
          if (hist[k] != 0.0) store.push_back({pair_key(uid[i], partner_uid(nl.partner[k])), hist[k]});
      std::sort(store.begin(), store.end());
    }
    w.vec(store);
    w.put(skin);
    w.put(dissipated); w.put(wall_work); w.put(inserted); w.put(removed);
    w.put(E_start); w.put(E_grav_start); w.put(E_free_start);
    w.put(last_max_ovl); w.put(last_mean_ovl); w.put<std::uint64_t>(last_contacts);
    w.put(last_max_intra_ovl);
    w.vec(user_data);
    return std::move(w).take();
  }

  std::vector<std::uint8_t> user_data;

  static std::unique_ptr<SimulationImpl> load(std::span<const std::uint8_t> blob) {
    ByteReader rd(blob, kMagic, 1, kBlobVersion, "checkpoint");
    const std::uint32_t ver = rd.version();
    auto s = std::make_unique<SimulationImpl>(read_config(rd, ver));
    s->dt_ = rd.get<double>(); s->time_ = rd.get<double>(); s->step_ = rd.get<std::uint64_t>();
    s->prepared = rd.get<std::uint8_t>() != 0; s->derivs_ready = rd.get<std::uint8_t>() != 0;
    s->prepared_dirty = rd.get<std::uint8_t>() != 0;
    s->next_grain_id = rd.get<std::int64_t>(); s->next_uid = rd.get<std::uint32_t>();
    rd.vec(s->grains); rd.vec(s->grain_L);
    rd.vec(s->x); rd.vec(s->y); rd.vec(s->vx); rd.vec(s->vy); rd.vec(s->r); rd.vec(s->m);
    for (int k = 0; k < s->nd; ++k) { rd.vec(s->dx[k]); rd.vec(s->dy[k]); }
    if (s->rotation()) { rd.vec(s->th); rd.vec(s->om); for (int k = 0; k < s->nd; ++k) rd.vec(s->dth[k]); }
    rd.vec(s->grain_id); rd.vec(s->grain_index); rd.vec(s->uid);
    rd.vec(s->wx); rd.vec(s->wy); rd.vec(s->wr); rd.vec(s->wx0); rd.vec(s->wy0); rd.vec(s->wmotion);
    if (s->moving()) { rd.vec(s->wvx); rd.vec(s->wvy); rd.vec(s->wspin); }
    rd.vec(s->motions); rd.vec(s->motion_phi);
    rd.vec(s->hist_store);
    s->skin = rd.get<double>();
    s->dissipated = rd.get<double>(); s->wall_work = rd.get<double>();
    s->inserted = rd.get<double>(); s->removed = rd.get<double>();
    s->E_start = rd.get<double>(); s->E_grav_start = rd.get<double>(); s->E_free_start = rd.get<double>();
    s->last_max_ovl = rd.get<double>(); s->last_mean_ovl = rd.get<double>();
    s->last_contacts = static_cast<std::size_t>(rd.get<std::uint64_t>());
    if (ver >= 2) s->last_max_intra_ovl = rd.get<double>();
    rd.vec(s->user_data);
    const std::size_t N = s->x.size();
    bool ok = s->y.size() == N && s->vx.size() == N && s->vy.size() == N && s->r.size() == N && s->m.size() == N &&
              s->grain_id.size() == N && s->grain_index.size() == N && s->uid.size() == N &&
              s->grain_L.size() == s->grains.size();
    for (int k = 0; k < s->nd; ++k) ok = ok && s->dx[k].size() == N && s->dy[k].size() == N;
    if (!ok) rd.fail("inconsistent array sizes");
    s->inv_m.resize(N);
    s->inv_r.resize(N);
    for (std::size_t i = 0; i < N; ++i) {
      s->inv_m[i] = 1.0 / s->m[i];
      s->inv_r[i] = 1.0 / s->r[i];
    }
    return s;
  }
};

// ======================================================================================
// Simulation (pimpl forwarding)

Simulation::Simulation(const SimulationConfig& config) : impl_(new SimulationImpl(config)) {}
Simulation::~Simulation() { delete impl_; }
Simulation::Simulation(Simulation&& o) noexcept : impl_(o.impl_) { o.impl_ = nullptr; }
Simulation& Simulation::operator=(Simulation&& o) noexcept {
  if (this != &o) {
    delete impl_;
    impl_ = o.impl_;
    o.impl_ = nullptr;
  }
  return *this;
}

std::int64_t Simulation::add_sphere_grain(Vec2 c, Vec2 v, double R, double rho) {
  return impl_->add_sphere_grain(c, v, R, rho);
}
std::int64_t Simulation::add_composite_grain(Vec2 c, Vec2 v, double L, double r, double angle, double rho) {
  return impl_->add_composite_grain(c, v, L, r, angle, rho);
}
int Simulation::add_wall_motion(const WallMotion& motion) {
  if (!std::isfinite(motion.omega) || !std::isfinite(motion.centre.x) || !std::isfinite(motion.centre.y))
    throw std::invalid_argument("wall motion needs a finite centre and omega");
  if (motion.omega != 0.0 && !impl_->moving())
    throw std::logic_error("a rotating wall needs effects.moving_walls");
  impl_->motions.push_back(motion);
  impl_->motion_phi.push_back(0.0);
  return static_cast<int>(impl_->motions.size()) - 1;
}
void Simulation::set_wall_omega(int motion, double omega) {
  if (motion < 0 || motion >= static_cast<int>(impl_->motions.size()))
    throw std::invalid_argument("unknown wall motion index");
  if (omega != 0.0 && !impl_->moving()) throw std::logic_error("a rotating wall needs effects.moving_walls");
  if (!std::isfinite(omega)) throw std::invalid_argument("omega must be finite");
  impl_->motions[static_cast<std::size_t>(motion)].omega = omega;
  if (impl_->moving()) impl_->place_walls_of(motion);
}
std::size_t Simulation::add_wall_sphere(Vec2 p, double radius, int motion) {
  return impl_->add_wall_sphere(p, radius, motion);
}
void Simulation::remove_grain(std::int64_t id) { impl_->remove_grain(id); }

StabilityInfo Simulation::stability() const { return impl_->stability(); }
std::optional<std::string> Simulation::prepare() { return impl_->prepare(); }
double Simulation::dt() const { return impl_->dt_; }
std::string_view Simulation::dt_source() const {
  const auto& ic = impl_->cfg.integrator;
  return ic.dt > 0.0 ? "explicit" : ic.tolerance > 0.0 ? "tolerance" : "default";
}
double Simulation::predicted_error() const { return impl_->predicted_error_now(); }
StepStatus Simulation::advance(std::uint64_t steps) { return impl_->advance(steps); }
double Simulation::time() const { return impl_->time_; }
std::uint64_t Simulation::step_count() const { return impl_->step_; }

std::size_t Simulation::sphere_count() const { return impl_->n(); }
std::span<const double> Simulation::x() const { return impl_->x; }
std::span<const double> Simulation::y() const { return impl_->y; }
std::span<const double> Simulation::vx() const { return impl_->vx; }
std::span<const double> Simulation::vy() const { return impl_->vy; }
std::span<const double> Simulation::radius() const { return impl_->r; }
std::span<const double> Simulation::mass() const { return impl_->m; }
std::span<const double> Simulation::angle() const { return impl_->th; }
std::span<const double> Simulation::omega() const { return impl_->om; }
std::span<const std::int64_t> Simulation::grain_of() const { return impl_->grain_id; }
std::span<const GrainInfo> Simulation::grains() const { return impl_->grains; }
std::size_t Simulation::wall_sphere_count() const { return impl_->wx.size(); }
std::span<const double> Simulation::wall_x() const { return impl_->wx; }
std::span<const double> Simulation::wall_y() const { return impl_->wy; }
std::span<const double> Simulation::wall_radius() const { return impl_->wr; }

EnergyLedger Simulation::energy() const { return impl_->energy_now(); }
std::size_t Simulation::contact_count() const { return impl_->last_contacts; }
double Simulation::max_overlap_fraction() const { return impl_->last_max_ovl; }
// Mean over the contacts between different bodies of the last step.
double Simulation::mean_overlap_fraction() const { return impl_->last_mean_ovl; }
double Simulation::max_intra_grain_overlap_fraction() const { return impl_->last_max_intra_ovl; }
std::size_t Simulation::neighbor_rebuilds() const { return impl_->rebuilds; }
std::size_t Simulation::reorders() const { return impl_->reorders; }
std::size_t Simulation::neighbor_pairs() const { return impl_->nl.size(); }

std::vector<std::string> Simulation::active_effects() const {
  const auto& e = impl_->cfg.effects;
  std::vector<std::string> out{"spring_dashpot"};
  if (e.gravity) out.emplace_back("gravity");
  if (e.springs) out.emplace_back("damped_spring");
  if (e.friction != FrictionModel::none) out.emplace_back(friction_name(e.friction));
  if (e.rotation) out.emplace_back("rotation");
  if (e.moving_walls) out.emplace_back("moving_walls");
  return out;
}
const SimulationConfig& Simulation::config() const { return impl_->cfg; }
void Simulation::set_threads(int threads) { impl_->cfg.threads = std::max(1, threads); }

void Simulation::set_user_data(std::span<const std::uint8_t> data) {
  impl_->user_data.assign(data.begin(), data.end());
}
std::span<const std::uint8_t> Simulation::user_data() const { return impl_->user_data; }

std::vector<std::uint8_t> Simulation::save() const { return impl_->save(); }
Simulation Simulation::load(std::span<const std::uint8_t> blob) {
  auto impl = SimulationImpl::load(blob);
  Simulation s(impl->cfg);
  delete s.impl_;
  s.impl_ = impl.release();
  return s;
}

}  // namespace granular::engine
