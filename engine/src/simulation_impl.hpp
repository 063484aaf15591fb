// The engine's run object behind Simulation (pimpl): which parts a run holds and which file
// owns each of its operations. Private to engine/src.
//
// Step pipeline (one force evaluation per step; step.cpp):
//   1. predict positions/velocities (the scheme's predictor), move the walls to t + dt,
//      rebuild the Verlet list when some sphere moved more than half the skin since the last
//      build (pair_list.cpp);
//   2. pair kernel (pair_kernel.hpp): one force per listed pair, written to the pair's slot
//      (no races);
//   3. per grain: gather the pair forces of each sphere in partner-index order (the canonical
//      order that makes results independent of thread count and of when the list was
//      rebuilt; grain_forces.hpp), add springs and gravity, correct.
//   2 and 3 run in one pass over blocks of grains (fused_step): a grain is corrected right
//   after its own rows while its data is in cache, or after a barrier when a row of an
//   earlier thread still needs its predicted state.
#pragma once

#include <algorithm>
#include <array>
#include <cstdint>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "contact_history.hpp"
#include "granular/engine/codec.hpp"
#include "granular/engine/neighbor.hpp"
#include "granular/engine/simulation.hpp"
#include "law_dispatch.hpp"
#include "particles.hpp"
#include "walls.hpp"

namespace granular::engine {

/// Diagnostics of a range of owner rows, summed in pair_rows' fixed order.
struct RowSums {
  double diss = 0.0, work = 0.0, ovl = 0.0, ovl_max = 0.0, intra_max = 0.0;
  std::uint64_t nc = 0;
  /// A touching pair with overlap / smaller radius frac: between bodies (other), or inside a
  /// grain, where it is a shape strain the springs hold, not bodies passing through each other.
  void touching(bool other, double frac) {
    if (other) {
      ovl_max = std::max(ovl_max, frac);
      ovl += frac;
      ++nc;
    } else {
      intra_max = std::max(intra_max, frac);
    }
  }
};

/// The energy books (unit: M L^2/T^2): cumulative flows and the energy at prepare().
struct EnergyBooks {
  double dissipated = 0.0, wall_work = 0.0, inserted = 0.0, removed = 0.0, gravity_work = 0.0;
  double literal_dissipated = 0.0, literal_injected = 0.0;  // only a law::kInjects normal law books these
  double E_start = 0.0, E_grav_start = 0.0, E_free_start = 0.0;
};

class SimulationImpl {
 public:
  explicit SimulationImpl(const SimulationConfig& c);

  SimulationConfig cfg;
  NormalLawChoice normal;  // cfg.contact's normal law, resolved once
  bool injects = false;    // that law's dashpot can inject energy (law::kInjects): books split
  Particles ps;
  Walls walls;

  // ---- time ----
  double dt_ = 0.0, time_ = 0.0;
  std::uint64_t step_ = 0;
  bool prepared = false;
  bool derivs_ready = false;    // derivatives scaled for dt_
  bool prepared_dirty = false;  // bodies changed since prepare(): re-check dt

  // ---- neighbours and pair slots (pair_list.cpp) ----
  NeighborList nl;
  NeighborScratch ns;
  bool nl_valid = false;
  double skin = 0.0;
  std::vector<double> bx, by, bwx, bwy;  // positions at the last build
  std::uint64_t rebuilds = 0;
  double pred_disp2 = 0.0;  // max squared displacement of the predicted positions since the build
  std::vector<double> pfx, pfy, pft;  // force on the owner per listed pair; pft only with friction
  std::vector<double> pair_meff;      // m_eff of each listed pair (unit: M), set at the list build
  ContactHistory hist;                // only with Cundall-Strack
  NeighborList nl_prev;               // Cundall-Strack: the list before the last rebuild, and
  std::vector<double> slot_prev;      // its springs, while they are carried to the new one

  // ---- diagnostics of the last step ----
  std::vector<double> grain_diss;  // per-grain spring dissipation
  double last_max_ovl = 0.0, last_mean_ovl = 0.0;
  double last_max_intra_ovl = 0.0;  // corner-centre overlaps inside composite grains
  std::size_t last_contacts = 0;
  std::uint64_t reorders = 0;

  EnergyBooks books;
  // gravity_ramp: sum of m x, m y (unit: M L) after step ramp_moment_step, for the ramp's work
  // (recomputed when it is not of the present state: after a load or a change of bodies).
  Vec2 ramp_moment;
  std::uint64_t ramp_moment_step = ~std::uint64_t{0};
  std::vector<std::uint8_t> user_data;

  // ---- implicit_damping (implicit_step.cpp): scratch per listed pair, per sphere, per spring ----
  // A contact between two grains in implicit_damping's matrix: sphere i's row, sphere j's
  // column, pair slot k, and whether i is the slot's owner (implicit_solve.hpp's apply).
  struct ImplicitCoupling {
    std::uint32_t i, j, k;
    bool owner;
  };
  struct ImplicitScratch {
    std::vector<double> nx, ny, cn, ct, ctn, ct0, fel, wn, wt, fdx, fdy, fdt, gap, cspec;  // per pair slot
    std::vector<double> wb;   // per pair slot: m.wn before the drift's gap rate (the books' wall velocity)
    std::vector<double> wc;   // per pair slot: the wall's normal velocity the first half kick's cap reads
    std::vector<double> fn1;  // per pair slot: the normal force the first half kick applied (the second's cap)
    std::vector<std::uint32_t> rs1, pj1;  // the first half kick's list rows, where the drift rebuilds it
    std::vector<std::uint8_t> spec;  // per pair slot: apart at x in the first half kick (speculative dashpot)
    std::vector<double> cap, fts;    // per pair slot: Haff-Werner's fixed cap; a sliding contact's force at it
    std::vector<double> vpx, vpy, vpu;  // per sphere: the previous Newton iterate (implicit_coulomb.hpp)
    std::vector<double> ox, oy, ou, sx, sy, su, bx, by, bu, rx, ry, ru, zx, zy, zu, px, py, pu, qx, qy,
        qu;                                                             // per sphere
    std::vector<double> bpx, bpy, bpu;  // per sphere: the grain blocks' part of A p (solve()'s recursion)
    std::vector<double> snx, sny, sc, sfel;                             // per spring (8 per grain)
    std::array<std::vector<double>, 2> part;  // two sums per block of grains, two buffers (implicit_solve.hpp's sum_blocks2)
    std::vector<double> binv;                                           // per grain: inverse of its block of A
    std::vector<double> bmat;                                           // per grain: its block of A (layout of binv)
    std::vector<std::vector<ImplicitCoupling>> cpl;                     // per block of grains: A's couplings between grains
    std::vector<std::uint32_t> owner;                                   // per pair slot: its owner sphere (the list's row)
    // The spheres (uids, in order) whose m.o{x,y,u} hold the last step's v_1/2, from which the
    // next first half kick's solve starts (checkpointed, version 8); any other: a cold start.
    std::vector<std::uint32_t> vhalf_uid;
    std::uint64_t owner_of = ~std::uint64_t{0};                         // the list build (rebuilds) owner is of
    std::vector<std::size_t> boff;                                      // offset of each grain's block in binv and bmat
    std::vector<std::array<double, 2>> turn;                            // per wall motion: cos, sin at t + dt
    std::uint64_t boff_list = ~std::uint64_t{0};                        // the list build (rebuilds) boff is of
  } imp;
  SolverStats solver;

  // ---- scratch of the fused step ----
  std::vector<RowSums> blocks;
  // law::kInjects laws only: per block of `blocks`, the dashpot's work taken and given (two
  // doubles a block, apart from RowSums: two more fields there cost the other laws' pair loop
  // 0.3 % more instructions on the composite lattice).
  std::vector<double> split_blocks;
  std::vector<std::vector<std::uint32_t>> deferred, tile_list;
  // Per thread t: 1 + the largest sphere listed as a partner in the rows of threads before t
  // (grains from there on never wait), for the list build and team size `wait_end_of`.
  std::vector<std::uint32_t> wait_end;
  std::uint64_t wait_end_of = ~std::uint64_t{0};

  std::size_t n() const { return ps.n(); }
  int threads() const { return cfg.threads; }
  bool rotation() const { return cfg.effects.rotation; }
  bool friction() const { return cfg.effects.friction != FrictionModel::none; }
  bool history() const { return cfg.effects.friction == FrictionModel::cundall_strack; }
  bool moving() const { return cfg.effects.moving_walls; }
  /// Gravity at time t (unit: L/T^2): cfg.gravity, grown linearly over cfg.gravity_ramp.
  Vec2 g_at(double t) const {
    if (!cfg.effects.gravity) return {0.0, 0.0};
    if (!(t < cfg.gravity_ramp)) return cfg.gravity;
    const double f = t / cfg.gravity_ramp;
    return {cfg.gravity.x * f, cfg.gravity.y * f};
  }
  Vec2 g() const { return g_at(time_); }  // of the present state
  bool ramping() const { return cfg.effects.gravity && time_ < cfg.gravity_ramp; }
  Vec2 mass_moment() const;  // sum of m x, m y over the spheres, in index order

  // ---- building (simulation.cpp) ----
  void init_derivs(std::size_t i);
  std::int64_t add_sphere_grain(Vec2 c, Vec2 v, double R, double rho);
  std::int64_t add_composite_grain(Vec2 c, Vec2 v, double L, double rc, double angle, double rho);
  std::size_t add_wall_sphere(Vec2 p, double radius, int motion);
  void remove_grain(std::int64_t id);
  void grain_added(std::size_t first);
  StepStatus advance(std::uint64_t steps);

  // ---- memory order (reorder.cpp) ----
  void reorder();

  // ---- Verlet list and pair slots (pair_list.cpp) ----
  void harvest_history();
  void rebuild_list();
  void ensure_list() {
    if (!nl_valid) rebuild_list();
  }
  // True when the list may lack a pair that touches now or, with the reaches (each body's largest
  // further displacement: implicit_damping's drift at its present speed), after that motion.
  bool list_stale(double sphere_reach = 0.0, double wall_reach = 0.0) const;

  // ---- forces and the step (step.cpp) ----
  void forces();  // pair forces alone (the setup pass)
  void step();
  void implicit_step();  // implicit_step.cpp
  void book_step(bool spring_diss);  // the block sums of the step just taken into the books
  void gather_accelerations(std::vector<double>& ax, std::vector<double>& ay, std::vector<double>& al) const;

  // ---- time step (stability.cpp) ----
  StabilityInfo stability() const;
  void set_dt(double dt_new);
  void init_from_forces();
  std::optional<std::string> prepare();
  void set_integrator(const IntegratorConfig& ic);
  double predicted_error_now() const;
  bool tolerance_missed() const;

  // ---- energy books and health (energy.cpp) ----
  double sphere_mech_energy(std::size_t i) const;
  double contact_energy_of(std::size_t f, std::size_t cnt) const;
  double grain_spring_energy(std::size_t q) const;
  EnergyLedger energy_now();
  std::optional<std::string> health_check(bool energy_check);

  // ---- checkpoint (checkpoint.cpp) ----
  std::vector<std::uint8_t> save() const;
  static std::unique_ptr<SimulationImpl> load(std::span<const std::uint8_t> blob);
};

/// A number for messages (6 significant digits).
std::string fmt(double v);

}  // namespace granular::engine
