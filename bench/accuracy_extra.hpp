// Parts of `granulard bench accuracy` beyond the scheme/dt grid: the stiff case (the
// paper's damping; explicit schemes against an implicit-damping prototype) and the cost
// of each effect on one scene.
#pragma once

#include <cstdio>
#include <functional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "granular/engine/simulation.hpp"

namespace granular::bench::accuracy {

using Log = std::function<void(const std::string&)>;

/// A JSON number to 3 significant digits for the markdown tables; "-" when not a number.
inline std::string g3(const nlohmann::json& v) {
  if (!v.is_number()) return "-";
  char b[32];
  std::snprintf(b, sizeof b, "%.3g", v.get<double>());
  return b;
}

// ---- prototype: semi-implicit ("implicit dashpot") integrator for the paper's model ----
// Bodies are disks; composite grains are listed as 8 springs between their spheres. Per
// step h: conservative forces F_c(x) (Y xi, alpha (C - d), gravity) kick the velocities,
// v* = v + h F_c/m; then every dashpot (contacts gamma m_eff v_n, springs gamma_sp m_eff v_n)
// is solved implicitly (backward Euler) pair by pair, u' = u*/(1 + gamma h) for the pair's
// normal relative velocity, momentum conserved (two Gauss-Seidel sweeps); then x += h v'.
// With gamma h >> 1 the velocity of a contact tends to F_c/(gamma m_eff): the overdamped
// creep of the exact solution, so the damping no longer bounds h; the stiffness does
// (omega h < 2 for the explicit kick-drift).
struct ProtoBody {
  double x = 0, y = 0, vx = 0, vy = 0, r = 0, m = 0;
  int grain = 0;
};
struct ProtoSpring {
  int i = 0, j = 0;
  double C = 0;
};
struct ProtoWall {
  double x0 = 0, y0 = 0, r = 0;  ///< reference position at angle 0
  bool rotating = false;
};
struct ProtoSystem {
  double Y = 1e4, gamma = 1.5e4, alpha = 1e4, gamma_sp = 3e4, g = 9.81;
  double wall_omega = 0.0;  ///< rotation of `rotating` walls about the origin (1/T, CCW > 0)
  int sweeps = 2;
  std::vector<ProtoBody> b;
  std::vector<ProtoSpring> springs;
  std::vector<ProtoWall> walls;
  double t = 0.0, wall_phi = 0.0;
  void add_composite(double cx, double cy, double L, double r, double angle, double rho, int grain);
  void step(double h);
  double max_overlap_fraction = 0.0;  ///< of the last step
};

nlohmann::json stiff_study(bool quick, const Log& log);
/// Issue 14's accuracy check (accuracy_implicit.cpp): implicit_damping at `fractions` of its
/// limit against velocity Verlet at `reference_fraction` of its own (default 0.25; reference =
/// false skips the Verlet runs),
/// `seeds` seeds from `first_seed` on each of `scenes` ("drum", "spheres", "heap", "sphere_heap"); `revolutions` after the
/// drums' transient (0: 6 for the 12-grain drum, 1 for the spheres); `solver_tolerance` is
/// implicit_damping's /integrator/solver_tolerance (the run request's default unless given).
struct ImplicitOptions {
  int seeds = 5, first_seed = 1;
  std::vector<double> fractions;
  bool reference = true;
  double reference_fraction = 0.25;
  std::vector<std::string> scenes{"drum", "spheres", "heap"};
  double revolutions = 0.0;
  double solver_tolerance = engine::IntegratorConfig{}.solver_tolerance;
};
nlohmann::json implicit_study(const ImplicitOptions& o, const Log& log);
/// The same check by forks (`--implicit --forks`): per seed one run of implicit_damping at the
/// largest of `fractions`; from the drum's start of rotation on, every `fork_every` T its engine
/// state is forked (Simulation::set_integrator) into velocity Verlet at `reference_fraction`
/// of its limit and implicit_damping at each fraction, each turned `fork_span` T; per window
/// and scheme the largest overlap (of the smaller radius, every step) and whether the health
/// check stopped it. Paired by window, the schemes are compared from the same state, before
/// the chaos of the pile separates their trajectories.
struct ForkOptions {
  ImplicitOptions base;
  double fork_every = 2.0, fork_span = 1.5;  // unit: T
};
nlohmann::json fork_study(const ForkOptions& o, const Log& log);
/// The cost of fig. 2's drum with implicit_damping (the paper preset, `grains` if > 0, g if
/// > 0): pour for at most `pour_wall_cap` s of wall time, then time `steps_after` steps.
struct PaperCostOptions {
  int grains = 0, threads = 2;
  double safety = 0.25, g = 0.0, pour_wall_cap = 600.0;
  std::uint64_t steps_after = 300;
};
nlohmann::json paper_drum_cost(const PaperCostOptions& o, const Log& log);
std::string implicit_markdown(const nlohmann::json& j);
std::string stiff_markdown(const nlohmann::json& j);

/// `only`: one case, `steps` timed steps after `warmup` steps (0: none), for callgrind.
nlohmann::json effects_study(bool quick, const Log& log, const std::string& only = "", long steps = 0, long warmup = 0);
std::string effects_markdown(const nlohmann::json& j);

}  // namespace granular::bench::accuracy
