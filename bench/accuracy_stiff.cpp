// The stiff case of the accuracy study: the paper's damping (gamma = 1.5e4, gamma_sp = 3e4
// against omega0 ~ 1e2) bounds every explicit scheme's dt. Measured here: the engine's
// schemes on an overdamped two-sphere collision, a settling packing of composite grains
// and a small drum with the paper's material, against the implicit-dashpot prototype of
// accuracy_extra.hpp (bench-only code, not in the engine).
#include <algorithm>
#include <chrono>
#include <cmath>
#include <numbers>
#include <sstream>
#include <variant>

#include "accuracy_extra.hpp"
#include "granular/bench/accuracy_study.hpp"
#include "granular/engine/simulation.hpp"
#include "drum/drum.hpp"
#include "granular/scenes/analysis.hpp"
#include "granular/scenes/scenario.hpp"

namespace granular::bench::accuracy {

using nlohmann::json;

// ---------------------------------------------------------------------------------------
// prototype

void ProtoSystem::add_composite(double cx, double cy, double L, double r, double angle, double rho, int grain) {
  const int first = static_cast<int>(b.size());
  const double h = L / std::numbers::sqrt2, rm = h - r;
  for (int k = 0; k < 4; ++k) {
    const double a = angle + std::numbers::pi / 4.0 + k * std::numbers::pi / 2.0;
    b.push_back({cx + h * std::cos(a), cy + h * std::sin(a), 0, 0, r, rho * std::numbers::pi * r * r, grain});
  }
  b.push_back({cx, cy, 0, 0, rm, rho * std::numbers::pi * rm * rm, grain});
  for (int k = 0; k < 4; ++k) springs.push_back({first + k, first + (k + 1) % 4, L});
  for (int k = 0; k < 4; ++k) springs.push_back({first + 4, first + k, h});
}

void ProtoSystem::step(double h) {
  struct Damp {
    int i, j;  // j < 0: wall -j-1
    double nx, ny, meff, gam, wvx, wvy, lambda;
  };
  const std::size_t n = b.size();
  std::vector<double> fx(n, 0.0), fy(n, 0.0), wx(walls.size()), wy(walls.size()), wvx(walls.size()), wvy(walls.size());
  const double c = std::cos(wall_phi), s = std::sin(wall_phi);
  for (std::size_t w = 0; w < walls.size(); ++w) {
    const auto& W = walls[w];
    wx[w] = W.rotating ? c * W.x0 - s * W.y0 : W.x0;
    wy[w] = W.rotating ? s * W.x0 + c * W.y0 : W.y0;
    wvx[w] = W.rotating ? -wall_omega * wy[w] : 0.0;
    wvy[w] = W.rotating ? wall_omega * wx[w] : 0.0;
  }
  std::vector<Damp> damp;
  double maxov = 0.0;
  for (std::size_t i = 0; i < n; ++i) fy[i] -= b[i].m * g;
  for (std::size_t i = 0; i < n; ++i) {
    for (std::size_t j = i + 1; j < n; ++j) {
      const double ex = b[i].x - b[j].x, ey = b[i].y - b[j].y, rs = b[i].r + b[j].r;
      const double d2 = ex * ex + ey * ey;
      if (!(d2 < rs * rs)) continue;
      const double d = std::sqrt(d2), nx = ex / d, ny = ey / d, xi = rs - d;
      fx[i] += Y * xi * nx, fy[i] += Y * xi * ny, fx[j] -= Y * xi * nx, fy[j] -= Y * xi * ny;
      damp.push_back({static_cast<int>(i), static_cast<int>(j), nx, ny, b[i].m * b[j].m / (b[i].m + b[j].m), gamma, 0, 0, 0});
      maxov = std::max(maxov, xi / std::min(b[i].r, b[j].r));
    }
    for (std::size_t w = 0; w < walls.size(); ++w) {
      const double ex = b[i].x - wx[w], ey = b[i].y - wy[w], rs = b[i].r + walls[w].r;
      const double d2 = ex * ex + ey * ey;
      if (!(d2 < rs * rs)) continue;
      const double d = std::sqrt(d2), nx = ex / d, ny = ey / d, xi = rs - d;
      fx[i] += Y * xi * nx, fy[i] += Y * xi * ny;
      damp.push_back({static_cast<int>(i), -static_cast<int>(w) - 1, nx, ny, b[i].m, gamma, wvx[w], wvy[w], 0});
      maxov = std::max(maxov, xi / std::min(b[i].r, walls[w].r));
    }
  }
  for (const auto& sp : springs) {
    auto& A = b[static_cast<std::size_t>(sp.i)];
    auto& B = b[static_cast<std::size_t>(sp.j)];
    const double ex = A.x - B.x, ey = A.y - B.y, d = std::hypot(ex, ey), nx = ex / d, ny = ey / d;
    const double f = alpha * (sp.C - d);
    fx[static_cast<std::size_t>(sp.i)] += f * nx, fy[static_cast<std::size_t>(sp.i)] += f * ny;
    fx[static_cast<std::size_t>(sp.j)] -= f * nx, fy[static_cast<std::size_t>(sp.j)] -= f * ny;
    damp.push_back({sp.i, sp.j, nx, ny, A.m * B.m / (A.m + B.m), gamma_sp, 0, 0, 0});
  }
  // Explicit kick with the conservative forces.
  for (std::size_t i = 0; i < n; ++i) b[i].vx += h * fx[i] / b[i].m, b[i].vy += h * fy[i] / b[i].m;
  // Implicit dashpots: Gauss-Seidel on (M + h Gamma) v' = M v*, impulse lambda per pair.
  for (int sw = 0; sw < sweeps; ++sw)
    for (auto& p : damp) {
      auto& A = b[static_cast<std::size_t>(p.i)];
      double u = (A.vx - p.wvx) * p.nx + (A.vy - p.wvy) * p.ny;
      ProtoBody* B = p.j >= 0 ? &b[static_cast<std::size_t>(p.j)] : nullptr;
      if (B) u -= B->vx * p.nx + B->vy * p.ny;
      const double hg = h * p.gam;
      const double lam = (hg * p.lambda - hg * p.meff * u) / (1.0 + hg);
      const double dl = lam - p.lambda;
      p.lambda = lam;
      A.vx += dl * p.nx / A.m, A.vy += dl * p.ny / A.m;
      if (B) B->vx -= dl * p.nx / B->m, B->vy -= dl * p.ny / B->m;
    }
  for (auto& q : b) q.x += h * q.vx, q.y += h * q.vy;
  t += h;
  wall_phi += wall_omega * h;
  max_overlap_fraction = maxov;
}

namespace {

double now_s() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

// Paper's material on an overdamped head-on collision of two unit disks (rho = 1).
struct OverdampedExact {
  double v0 = 1.0, l1, l2, t_star, t_slow, xi_max;
  explicit OverdampedExact(double Y, double gamma, double meff) {
    const double w02 = Y / meff, q = std::sqrt(0.25 * gamma * gamma - w02);
    l1 = -0.5 * gamma + q, l2 = -0.5 * gamma - q;
    t_star = std::log(l2 / l1) / (l1 - l2);
    t_slow = -1.0 / l1;
    xi_max = xi(t_star);
  }
  double xi(double t) const { return v0 / (l1 - l2) * (std::exp(l1 * t) - std::exp(l2 * t)); }
};

/// Prototype on the collision: |xi - xi_exact|/xi_max at t_slow (and at t_star if resolved).
json proto_collision(double h, const OverdampedExact& ex) {
  ProtoSystem p;
  p.g = 0.0;
  const double m = std::numbers::pi;
  p.b.push_back({-1.0, 0, 0.5, 0, 1.0, m, 0});
  p.b.push_back({1.0, 0, -0.5, 0, 1.0, m, 1});  // touching at t = 0
  double pt = 0, pxi = 0, xi_slow = -1, xi_star = -1;
  const auto steps = static_cast<long>(std::ceil(1.01 * ex.t_slow / h)) + 2;
  for (long k = 0; k < steps; ++k) {
    p.step(h);
    const double xi = 2.0 - (p.b[1].x - p.b[0].x);
    for (auto [tp, dst] : {std::pair{ex.t_star, &xi_star}, std::pair{ex.t_slow, &xi_slow}})
      if (*dst < 0 && tp > pt && tp <= p.t) *dst = pxi + (xi - pxi) * (tp - pt) / (p.t - pt);
    pt = p.t, pxi = xi;
  }
  return {{"variant", "implicit_dashpot"}, {"dt", h}, {"ok", xi_slow >= 0},
          {"xi_err_slow", std::abs(xi_slow - ex.xi(ex.t_slow)) / ex.xi_max},
          {"xi_err_star", std::abs(xi_star - ex.xi(ex.t_star)) / ex.xi_max}};
}

// ---- packing of composite grains settling in a box (the paper's material) ----
struct PackingSetup {
  int grains = 10;
  double sim_time = 3.0;
};
struct GrainPlace {
  double x, y, L, angle;
};
std::vector<GrainPlace> packing_places(const PackingSetup& ps) {
  std::vector<GrainPlace> out;
  const double sizes[] = {3.0, 2.2, 3.8, 2.6, 3.4, 2.0, 4.2, 3.1, 2.8, 3.6, 2.4, 3.9};
  // Two columns 8.2 apart, rows 8.2 apart: more than twice the largest grain's bounding
  // radius (L/sqrt(2) + L/4 = 4.02 at L = 4.2), so no two grains overlap at the start (the
  // four-column layout did from the second row on, and every run of the full study ended on
  // the overlap limit).
  for (int k = 0; k < ps.grains; ++k) {
    const int col = k % 2, row = k / 2;
    out.push_back({-4.1 + 8.2 * col + 0.3 * row, 5.0 + 8.2 * row, sizes[k % 12], 0.07 * k});
  }
  return out;
}
constexpr double kBoxHalf = 10.0;
template <class AddWall>
void packing_walls(AddWall add) {
  for (double x = -kBoxHalf - 1.0; x <= kBoxHalf + 1.0 + 1e-9; x += 2.0) add(x, -1.0);
  for (double y = 1.0; y <= 50.0; y += 2.0) add(-kBoxHalf - 1.0, y), add(kBoxHalf + 1.0, y);
}
/// Mean height of the grains' centres of mass (unit: L).
template <class Xs, class Ys, class Ms>
double mean_com_y(const Xs&, const Ys& Y, const Ms& M, int grains) {
  double s = 0;
  for (int g = 0; g < grains; ++g) {
    double m = 0, y = 0;
    for (int k = 0; k < 5; ++k) m += M[static_cast<std::size_t>(5 * g + k)], y += M[static_cast<std::size_t>(5 * g + k)] * Y[static_cast<std::size_t>(5 * g + k)];
    s += y / m;
  }
  return s / grains;
}

struct PackResult {
  bool ok = false;
  std::string failure;
  double com_y = 0, max_overlap = 0, wall = 0, sps = 0;
  std::uint64_t steps = 0;
};

/// dt = `frac` x the engine's own stability limit for this packing when frac > 0, else -frac.
PackResult engine_packing(const Variant& v, const PackingSetup& ps, double frac, double* dt_used = nullptr) {
  engine::SimulationConfig c;
  c.effects.springs = true;
  c.integrator.scheme = v.scheme;
  c.integrator.corrector = v.corrector;
  engine::Simulation s(c);
  for (const auto& gp : packing_places(ps)) s.add_composite_grain({gp.x, gp.y}, {0, 0}, gp.L, gp.L / 4.0, gp.angle, 1.0);
  packing_walls([&](double x, double y) { s.add_wall_sphere({x, y}, 1.0); });
  PackResult out;
  const double dt = frac > 0 ? frac * s.stability().dt_limit : -frac;
  if (dt_used) *dt_used = dt;
  c.integrator.dt = dt;
  engine::Simulation s2(c);
  for (const auto& gp : packing_places(ps)) s2.add_composite_grain({gp.x, gp.y}, {0, 0}, gp.L, gp.L / 4.0, gp.angle, 1.0);
  packing_walls([&](double x, double y) { s2.add_wall_sphere({x, y}, 1.0); });
  s = std::move(s2);
  if (auto e = s.prepare()) {
    out.failure = *e;
    return out;
  }
  const auto steps = static_cast<std::uint64_t>(std::llround(ps.sim_time / dt));
  const double t0 = now_s();
  double mo = 0;
  for (std::uint64_t done = 0; done < steps;) {
    const std::uint64_t k = std::min<std::uint64_t>(256, steps - done);
    const auto st = s.advance(k);
    if (!st.ok) {
      out.failure = st.reason;
      return out;
    }
    mo = std::max(mo, s.max_overlap_fraction());
    done += k;
  }
  out.wall = now_s() - t0;
  out.ok = true;
  out.steps = steps;
  out.max_overlap = mo;
  out.com_y = mean_com_y(s.x(), s.y(), s.mass(), ps.grains);
  out.sps = static_cast<double>(s.sphere_count()) * static_cast<double>(steps) / out.wall;
  return out;
}

PackResult proto_packing(const PackingSetup& ps, double h) {
  ProtoSystem p;
  int g = 0;
  for (const auto& gp : packing_places(ps)) p.add_composite(gp.x, gp.y, gp.L, gp.L / 4.0, gp.angle, 1.0, g++);
  packing_walls([&](double x, double y) { p.walls.push_back({x, y, 1.0, false}); });
  PackResult out;
  const auto steps = static_cast<std::uint64_t>(std::llround(ps.sim_time / h));
  const double t0 = now_s();
  double mo = 0;
  for (std::uint64_t k = 0; k < steps; ++k) {
    p.step(h);
    mo = std::max(mo, p.max_overlap_fraction);
  }
  out.wall = now_s() - t0;
  std::vector<double> Y, M;
  for (const auto& q : p.b) {
    Y.push_back(q.y), M.push_back(q.m);
    if (!std::isfinite(q.y)) {
      out.failure = "non-finite state";
      return out;
    }
  }
  out.ok = mo < 0.5;
  if (!out.ok) out.failure = "overlap above half a radius";
  out.steps = steps;
  out.max_overlap = mo;
  out.com_y = mean_com_y(Y, Y, M, ps.grains);
  out.sps = static_cast<double>(p.b.size()) * static_cast<double>(steps) / out.wall;
  return out;
}

// ---- drum with the paper's material: explicit schemes, and the prototype continuing from
// the engine's settled state ----
struct ProtoDrum {
  bool ok = false;
  double theta = 0, wall = 0, sps = 0;
};
ProtoDrum proto_drum_from(const engine::Simulation& sim, double omega, double rotate_time, double h) {
  ProtoSystem p;
  const auto X = sim.x(), Y = sim.y(), VX = sim.vx(), VY = sim.vy(), R = sim.radius(), M = sim.mass();
  for (const auto& g : sim.grains()) {
    const int first = static_cast<int>(p.b.size());
    for (std::uint32_t k = g.first_sphere; k < g.first_sphere + g.sphere_count; ++k)
      p.b.push_back({X[k], Y[k], VX[k], VY[k], R[k], M[k], static_cast<int>(g.id)});
    const double L = 4.0 * R[g.first_sphere];  // the scenes' composite grains: r = L/4
    for (int k = 0; k < 4; ++k) p.springs.push_back({first + k, first + (k + 1) % 4, L});
    for (int k = 0; k < 4; ++k) p.springs.push_back({first + 4, first + k, L / std::numbers::sqrt2});
  }
  const auto WX = sim.wall_x(), WY = sim.wall_y(), WR = sim.wall_radius();
  for (std::size_t w = 0; w < WX.size(); ++w) p.walls.push_back({WX[w], WY[w], WR[w], true});
  p.wall_omega = -omega;  // clockwise, as the scenes turn it
  const auto steps = static_cast<long>(std::llround(rotate_time / h));
  const long every = std::max(1L, std::lround(0.05 / h));
  std::vector<double> th;
  const double t0 = now_s();
  for (long k = 1; k <= steps; ++k) {
    p.step(h);
    if (k % every == 0 && p.t >= 0.5 * rotate_time) {
      double m = 0, cx = 0, cy = 0;
      for (const auto& q : p.b) m += q.m, cx += q.m * q.x, cy += q.m * q.y;
      th.push_back(scenes::drum_theta(cx / m, cy / m, 0.0, 0.0) * 180.0 / std::numbers::pi);
    }
  }
  ProtoDrum out;
  out.wall = now_s() - t0;
  out.sps = static_cast<double>(p.b.size()) * static_cast<double>(steps) / out.wall;
  double s = 0;
  for (double v : th) s += v;
  out.theta = th.empty() ? NAN : s / static_cast<double>(th.size());
  out.ok = std::isfinite(out.theta) && p.max_overlap_fraction < 0.5;
  for (const auto& q : p.b) out.ok = out.ok && std::isfinite(q.x);
  return out;
}

}  // namespace

json stiff_study(bool quick, const Log& log) {
  json out;
  const double Y = 1e4, gamma = 1.5e4, meff = std::numbers::pi / 2.0, w0 = std::sqrt(Y / meff);
  const OverdampedExact ex(Y, gamma, meff);
  auto variants = all_variants();
  if (quick) variants = {variants[0], variants[6]};

  // ---- 1. collision ----
  {
    json rows = json::array();
    CollisionCase c{"paper_overdamped", Y, gamma};
    for (const auto& v : variants) {
      const double lim = dt_limit(v, w0, gamma);
      for (double f : {0.9, 0.3, 0.1}) {
        const auto r = collide(v, c, f * lim, 2);
        rows.push_back({{"variant", v.name}, {"dt", f * lim}, {"dt_over_limit", f}, {"ok", r.ok},
                        {"xi_err", r.ok ? r.xi_err_max : -1.0}, {"failure", r.failure}});
      }
    }
    for (double h : {1e-5, 1e-4, 1e-3, 3e-3, 1e-2, 2e-2}) rows.push_back(proto_collision(h, ex));
    out["collision"] = {{"Y", Y}, {"gamma", gamma}, {"m_eff", meff}, {"omega0", w0}, {"t_star", ex.t_star},
                        {"t_slow", ex.t_slow}, {"rows", rows},
                        {"note", "xi_err: |xi - xi_exact| / xi_max, the larger at t_star (the fast peak) and t_slow = 1/|lambda_slow| "
                                 "for the engine; the prototype reports both separately"}};
    log("stiff: collision done");
  }

  // ---- 2. packing ----
  {
    PackingSetup ps;
    if (quick) ps.grains = 4, ps.sim_time = 2.0;
    const Variant vv = all_variants()[0];
    double ref_dt = 0;
    const auto ref = engine_packing(vv, ps, 1.0 / (quick ? 8.0 : 16.0), &ref_dt);
    json rows = json::array();
    auto add = [&](const std::string& name, double dt, double over, const PackResult& r) {
      rows.push_back({{"variant", name}, {"dt", dt}, {"dt_over_limit", over}, {"ok", r.ok}, {"failure", r.failure},
                      {"com_y", r.com_y}, {"com_y_err_grains", r.ok ? std::abs(r.com_y - ref.com_y) / 3.0 : -1.0},
                      {"max_overlap", r.max_overlap}, {"wall_seconds", r.wall}, {"sphere_steps_per_s", r.sps},
                      {"wall_per_sim_s", r.wall / ps.sim_time}});
    };
    for (const auto& v : variants)
      for (double f : quick ? std::vector<double>{0.99, 0.3} : std::vector<double>{0.99, 0.5, 0.3}) {
        double dt = 0;
        const auto r = engine_packing(v, ps, f, &dt);
        add(v.name, dt, f, r);
      }
    for (double h : quick ? std::vector<double>{3e-4, 1e-3} : std::vector<double>{1e-4, 3e-4, 1e-3, 2e-3, 4e-3})
      add("implicit_dashpot", h, -1.0, proto_packing(ps, h));
    out["packing"] = {{"grains", ps.grains}, {"sim_time", ps.sim_time}, {"reference", "velocity_verlet"},
                      {"reference_dt", ref_dt}, {"reference_com_y", ref.com_y},
                      {"reference_ok", ref.ok}, {"reference_wall_seconds", ref.wall}, {"rows", rows}};
    log("stiff: packing done");
    (void)dt_limit;
  }

  // ---- 3. small drum with the paper's material ----
  {
    DrumSetup ds;
    ds.paper_material = true;
    ds.grains = 12;
    ds.rotate_time = quick ? 0.5 : 1.0;
    ds.settle_max_time = quick ? 0.5 : 1.0;
    json rows = json::array();
    double best_sps = 0;
    for (const auto& v : variants) {
      const auto si = drum_stability(v, ds);
      for (double f : {0.99}) {
        const auto r = drum(v, ds, f * si.dt_limit);
        rows.push_back({{"variant", v.name}, {"dt", f * si.dt_limit}, {"dt_limit", si.dt_limit}, {"dt_over_limit", f},
                        {"ok", r.ok}, {"failure", r.failure}, {"theta_mean_deg", r.theta_mean_deg},
                        {"max_overlap", r.max_overlap}, {"energy_residual_relative", r.energy_residual_relative},
                        {"kinetic_end", r.kinetic_end}, {"wall_seconds", r.wall_seconds},
                        {"sphere_steps_per_s", r.sphere_steps_per_s}, {"spheres", r.spheres}});
        if (r.ok) best_sps = std::max(best_sps, r.sphere_steps_per_s);
      }
      log("stiff: drum " + v.name + " done");
    }
    // The prototype continues from the engine's settled state; the engine continues the same
    // state at a small dt as the reference.
    json proto = json::array();
    double ref_theta = NAN, ref_wall = 0;
    {
      const Variant vv = all_variants()[0];
      const auto si = drum_stability(vv, ds);
      scenes::ScenarioParams p = *scenes::preset("drum", "quick");
      p.material = scenes::MaterialSpec{};
      p.seed = ds.seed, p.grains.count = ds.grains, scenes::drum_spec(p).diameter = ds.diameter, scenes::drum_spec(p).omega = ds.omega;
      scenes::drum_spec(p).settle_max_time = ds.settle_max_time, p.duration.sim_time = ds.rotate_time, p.duration.revolutions = 0;
      p.integrator.scheme = vv.scheme, p.integrator.dt = 0.25 * si.dt_limit;
      // Sample as often as the prototype (every 0.05 T): at the preset's 0.5 T the second half
      // of a 0.5-1 T rotation held no Theta sample, and the reference came out NaN.
      p.sampling.interval = 0.05;
      auto built = scenes::ScenarioRun::build(p);
      if (auto* run = std::get_if<scenes::ScenarioRun>(&built)) {
        while (!run->finished() && run->progress().phase != "rotating") run->advance(1000);
        // The wall starts turning in the check after the phase change; copy the state now.
        const engine::Simulation& sim = run->simulation();
        std::vector<ProtoDrum> pr;
        for (double h : quick ? std::vector<double>{1e-3} : std::vector<double>{2e-4, 1e-3, 3e-3}) {
          const auto r = proto_drum_from(sim, ds.omega, ds.rotate_time, h);
          proto.push_back({{"variant", "implicit_dashpot"}, {"dt", h}, {"ok", r.ok}, {"theta_mean_deg", r.theta},
                           {"wall_seconds", r.wall}, {"sphere_steps_per_s", r.sps}});
        }
        const double t0 = now_s();
        while (!run->finished())
          if (!run->advance(10000).ok) break;
        ref_wall = now_s() - t0;
        for (const auto& [k, val] : run->summary())
          if (k == "theta_mean_deg") ref_theta = val;
      }
    }
    for (auto& q : proto) q["theta_err_deg"] = std::abs(q["theta_mean_deg"].get<double>() - ref_theta);
    out["drum"] = {{"grains", ds.grains}, {"diameter", ds.diameter}, {"omega", ds.omega}, {"rotate_time", ds.rotate_time},
                   {"material", "paper (Y = 1e4, gamma = 1.5e4, alpha = 1e4, gamma_sp = 3e4)"}, {"rows", rows},
                   {"prototype", proto}, {"prototype_reference_theta_deg", ref_theta},
                   {"prototype_reference", "velocity_verlet at 0.25 dt_limit from the same settled state"},
                   {"prototype_reference_wall_seconds", ref_wall}};
    // Figure 2 cost: 1000 composite grains (5000 spheres) for one revolution at Omega = 0.002
    // (the paper's text gives no duration for fig. 2; one revolution is the unit here).
    json fig2 = json::array();
    const double rev = 2.0 * std::numbers::pi / 0.002;
    for (const auto& r : rows) {
      if (!r["ok"].get<bool>()) continue;
      const double sps = r["sphere_steps_per_s"].get<double>();
      fig2.push_back({{"variant", r["variant"]}, {"dt", r["dt"]}, {"steps_per_revolution", rev / r["dt"].get<double>()},
                      {"wall_hours_per_revolution", rev / r["dt"].get<double>() * 5000.0 / sps / 3600.0}});
    }
    out["fig2"] = fig2;
    out["fig2_note"] = "5000 spheres x (2 pi / 0.002) / dt steps at the sphere-steps/s measured on the small drum";
    log("stiff: drum done");
  }
  return out;
}

std::string stiff_markdown(const json& j) {
  std::ostringstream m;
  const auto g = g3;
  m << "## Stiff case: overdamped collision (paper's Y, gamma; m_eff = pi/2)\n\n| variant | dt | dt/limit | xi error |\n|---|---|---|---|\n";
  for (const auto& r : j["collision"]["rows"])
    m << "| " << r["variant"].get<std::string>() << " | " << g(r["dt"]) << " | " << (r.contains("dt_over_limit") ? g(r["dt_over_limit"]) : "-")
      << " | " << (r.contains("xi_err") ? g(r["xi_err"]) : "slow " + g(r["xi_err_slow"]) + ", peak " + g(r["xi_err_star"])) << " |\n";
  m << "\n## Stiff case: packing of " << j["packing"]["grains"].get<int>() << " composite grains settling "
    << g(j["packing"]["sim_time"]) << " T (reference COM height " << g(j["packing"]["reference_com_y"]) << ")\n\n"
    << "| variant | dt | dt/limit | ok | COM height error (grain sizes) | max overlap | sphere-steps/s | wall s / sim s |\n|---|---|---|---|---|---|---|---|\n";
  for (const auto& r : j["packing"]["rows"])
    m << "| " << r["variant"].get<std::string>() << " | " << g(r["dt"]) << " | " << g(r["dt_over_limit"]) << " | "
      << (r["ok"].get<bool>() ? "yes" : "no") << " | " << g(r["com_y_err_grains"]) << " | " << g(r["max_overlap"]) << " | "
      << g(r["sphere_steps_per_s"]) << " | " << g(r["wall_per_sim_s"]) << " |\n";
  m << "\n## Stiff case: drum D = " << g(j["drum"]["diameter"]) << ", " << j["drum"]["grains"].get<int>()
    << " composite grains, paper's material\n\n| variant | dt | dt/limit | ok | Theta (deg) | max overlap | sphere-steps/s | failure |\n|---|---|---|---|---|---|---|---|\n";
  for (const auto& r : j["drum"]["rows"])
    m << "| " << r["variant"].get<std::string>() << " | " << g(r["dt"]) << " | " << g(r["dt_over_limit"]) << " | "
      << (r["ok"].get<bool>() ? "yes" : "no") << " | " << g(r["theta_mean_deg"]) << " | " << g(r["max_overlap"]) << " | "
      << g(r["sphere_steps_per_s"]) << " | " << r["failure"].get<std::string>().substr(0, 80) << " |\n";
  m << "\nPrototype from the engine's settled state (reference Theta " << g(j["drum"]["prototype_reference_theta_deg"]) << " deg):\n\n"
    << "| dt | ok | Theta (deg) | error (deg) | sphere-steps/s |\n|---|---|---|---|---|\n";
  for (const auto& r : j["drum"]["prototype"])
    m << "| " << g(r["dt"]) << " | " << (r["ok"].get<bool>() ? "yes" : "no") << " | " << g(r["theta_mean_deg"]) << " | "
      << g(r["theta_err_deg"]) << " | " << g(r["sphere_steps_per_s"]) << " |\n";
  m << "\n## Figure 2 cost per revolution (5000 spheres, Omega = 0.002)\n\n| variant | dt | steps/rev | wall hours/rev |\n|---|---|---|---|\n";
  for (const auto& r : j["fig2"])
    m << "| " << r["variant"].get<std::string>() << " | " << g(r["dt"]) << " | " << g(r["steps_per_revolution"]) << " | "
      << g(r["wall_hours_per_revolution"]) << " |\n";
  return m.str();
}

}  // namespace granular::bench::accuracy
