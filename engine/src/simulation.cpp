// The public Simulation (pimpl forwarding) and the run's building operations: grains, walls,
// removal, and advance() with its per-step health checks.
#include "granular/engine/simulation.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <stdexcept>

#include "granular/engine/integrator.hpp"
#include "simulation_impl.hpp"

namespace granular::engine {

namespace {
constexpr std::uint64_t kHealthInterval = 64;  // steps between energy/finite checks
}  // namespace

namespace {
// The schemes' limits on a run's effects (the constructor's and set_integrator's).
void check_integrator(const SimulationConfig& cfg) {
  if (cfg.integrator.scheme == Scheme::implicit_damping) {
    // Its half kicks read g at the step's start; a growing g would lag there by a step.
    if (cfg.gravity_ramp > 0.0) throw std::invalid_argument("implicit_damping does not support gravity_ramp yet");
    // Not yet in its solve (docs/implicit.md): the friction spring's history and the clipped
    // normal force would need their own nonlinear treatment.
    if (cfg.effects.friction == FrictionModel::cundall_strack)
      throw std::invalid_argument("implicit_damping does not support cundall_strack friction yet (use haff_werner or an explicit scheme)");
    if (cfg.contact.clip_attractive)
      throw std::invalid_argument("implicit_damping does not support clip_attractive yet");
    // Its solve takes the dashpot as -c v_n with c > 0; the literal term has c < 0 on unloading.
    if (cfg.contact.normal_law == "linear_literal_damping")
      throw std::invalid_argument("implicit_damping does not support the linear_literal_damping normal law");
  }
}
}  // namespace

SimulationImpl::SimulationImpl(const SimulationConfig& c) : cfg(c), normal(resolve_normal_law(c.contact)) {
  law::NormalLaws::with(normal.index, [&](auto tag) { injects = law::kInjects<typename decltype(tag)::type>; });
  if (cfg.threads < 1) cfg.threads = 1;
  if (cfg.effects.friction == FrictionModel::cundall_strack && !(cfg.contact.k_t > 0))
    throw std::invalid_argument("cundall_strack friction needs k_t > 0");
  if (!(cfg.gravity_ramp >= 0.0) || !std::isfinite(cfg.gravity_ramp))
    throw std::invalid_argument("gravity_ramp must be a finite time >= 0 (unit: T)");
  check_integrator(cfg);
  ps.nd = scheme_values(cfg.integrator.scheme) - 2;
  ps.rotation = cfg.effects.rotation;
  walls.moving = cfg.effects.moving_walls;
}

// Derivatives of a sphere added now: free fall (r_2 = g dt^2/2, or a = g), higher zero.
void SimulationImpl::init_derivs(std::size_t i) {
  const Vec2 gg = g();
  if (ps.nd == 0) return;  // implicit_damping: nothing stored
  const double s = derivs_ready ? acceleration_scale(cfg.integrator.scheme, dt_) : 0.0;
  ps.dx[0][i] = gg.x * s;
  ps.dy[0][i] = gg.y * s;
  for (int k = 1; k < ps.nd; ++k) ps.dx[k][i] = ps.dy[k][i] = 0.0;
  if (rotation())
    for (int k = 0; k < ps.nd; ++k) ps.dth[k][i] = 0.0;
}

void SimulationImpl::grain_added(std::size_t first) {
  for (std::size_t i = first; i < n(); ++i) init_derivs(i);
  harvest_history();
  nl_valid = false;
  if (prepared) {
    for (std::size_t i = first; i < n(); ++i) books.inserted += sphere_mech_energy(i);
    books.inserted += contact_energy_of(first, n() - first);  // a grain dropped into contact
  }
  prepared_dirty = prepared;
  ramp_moment_step = ~std::uint64_t{0};  // the masses changed
}

void SimulationImpl::set_integrator(const IntegratorConfig& ic) {
  SimulationConfig next = cfg;
  next.integrator = ic;
  check_integrator(next);
  // What changes, kept to put back if prepare() refuses the new dt rule: a refused switch
  // leaves the run as it was.
  const IntegratorConfig old_ic = cfg.integrator;
  const int old_nd = ps.nd;
  const bool old_ready = derivs_ready;
  const double old_dt = dt_;
  auto old_dx = std::move(ps.dx), old_dy = std::move(ps.dy), old_dth = std::move(ps.dth);
  auto old_vhalf = imp.vhalf_uid;
  cfg.integrator = ic;
  ps.nd = scheme_values(ic.scheme) - 2;
  for (int k = 0; k < 4; ++k) {
    const std::size_t len = k < ps.nd ? n() : 0;
    ps.dx[k].assign(len, 0.0);
    ps.dy[k].assign(len, 0.0);
    ps.dth[k].assign(rotation() ? len : 0, 0.0);
  }
  // The derivatives start again from the forces at this state (prepare(): set_dt, then
  // init_from_forces); the books carry on, as prepared is kept.
  derivs_ready = false;
  if (!prepared) return;
  const std::optional<std::string> err = prepare();
  if (!err) {
    // implicit_damping's kept v_1/2 is its own last step's at its dt: a start for the next
    // solve only under the same scheme and dt.
    if (ic.scheme != old_ic.scheme || dt_ != old_dt) imp.vhalf_uid.clear();
    return;
  }
  cfg.integrator = old_ic;
  ps.nd = old_nd;
  derivs_ready = old_ready;
  dt_ = old_dt;
  ps.dx = std::move(old_dx), ps.dy = std::move(old_dy), ps.dth = std::move(old_dth);
  imp.vhalf_uid = std::move(old_vhalf);
  throw std::invalid_argument(*err);
}

std::int64_t SimulationImpl::add_sphere_grain(Vec2 c, Vec2 v, double R, double rho) {
  if (!(rho > 0.0)) throw std::invalid_argument("grain density rho must be > 0");
  const std::int64_t id = ps.next_grain_id;
  GrainInfo gi{id, false, static_cast<std::uint32_t>(n()), 1};
  ps.push_sphere(c, v, R, rho * std::numbers::pi * R * R, id, static_cast<std::uint32_t>(ps.grains.size()));
  ++ps.next_grain_id;
  ps.grains.push_back(gi);
  ps.grain_L.push_back(0.0);
  grain_added(gi.first_sphere);
  return id;
}

std::int64_t SimulationImpl::add_composite_grain(Vec2 c, Vec2 v, double L, double rc, double angle, double rho) {
  const double rm = L / std::numbers::sqrt2 - rc;
  if (!(L > 0.0) || !(rc > 0.0) || !(rm > 0.0) || !(rho > 0.0))
    throw std::invalid_argument("composite grain needs L > 0, r > 0, r_m = L/sqrt(2) - r > 0, rho > 0");
  const std::int64_t id = ps.next_grain_id;
  GrainInfo gi{id, true, static_cast<std::uint32_t>(n()), 5};
  const auto gidx = static_cast<std::uint32_t>(ps.grains.size());
  const double h = L / std::numbers::sqrt2;  // centre-corner distance
  const double mc = rho * std::numbers::pi * rc * rc;
  // Corners in counter-clockwise order, so edges are (0,1), (1,2), (2,3), (3,0).
  for (int k = 0; k < 4; ++k) {
    const double a = angle + std::numbers::pi / 4.0 + k * std::numbers::pi / 2.0;
    ps.push_sphere({c.x + h * std::cos(a), c.y + h * std::sin(a)}, v, rc, mc, id, gidx);
  }
  ps.push_sphere(c, v, rm, rho * std::numbers::pi * rm * rm, id, gidx);
  if (rotation())  // spheres of a composite grain start with the grain's orientation
    for (std::size_t i = gi.first_sphere; i < n(); ++i) ps.th[i] = angle;
  ++ps.next_grain_id;
  ps.grains.push_back(gi);
  ps.grain_L.push_back(L);
  grain_added(gi.first_sphere);
  return id;
}

std::size_t SimulationImpl::add_wall_sphere(Vec2 p, double radius, int motion) {
  const std::size_t w = walls.add_sphere(p, radius, motion);
  harvest_history();
  nl_valid = false;
  return w;
}

void SimulationImpl::remove_grain(std::int64_t id) {
  const auto& grains = ps.grains;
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
  if (prepared) books.removed += e;
  ps.erase_grain(gpos);
  ramp_moment_step = ~std::uint64_t{0};
  // The removed spheres' springs stay in the store: their uids never come back.
}

StepStatus SimulationImpl::advance(std::uint64_t steps) {
  if (!prepared || prepared_dirty) {
    const StabilityInfo st = prepared ? stability() : StabilityInfo{};
    // implicit_damping with an auto dt: re-derived (downwards: bodies were added) also when
    // the new bodies put dt above the safety's fraction of their limit, so that a run asked for
    // safety s runs at <= s of its limit however light its later grains are (the paper drum ran
    // at 0.77 asked 0.25: its first row's lightest grain is ~3x heavier than later ones). Only
    // this scheme: the explicit schemes' safety is a rule for the elastic collisions' accuracy
    // measured with the first rule, and their golden series would move (docs/implicit.md).
    const bool over_safety = prepared && cfg.integrator.scheme == Scheme::implicit_damping &&
                             cfg.integrator.dt == 0.0 && cfg.integrator.tolerance == 0.0 && dt_ > st.dt_default;
    if (!prepared || cfg.integrator.dt > 0.0 || dt_ > st.dt_limit || over_safety || tolerance_missed()) {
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
int Simulation::add_wall_motion(const WallMotion& motion) { return impl_->walls.add_motion(motion); }
void Simulation::set_wall_omega(int motion, double omega) { impl_->walls.set_omega(motion, omega); }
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
std::span<const double> Simulation::x() const { return impl_->ps.x; }
std::span<const double> Simulation::y() const { return impl_->ps.y; }
std::span<const double> Simulation::vx() const { return impl_->ps.vx; }
std::span<const double> Simulation::vy() const { return impl_->ps.vy; }
std::span<const double> Simulation::radius() const { return impl_->ps.r; }
std::span<const double> Simulation::mass() const { return impl_->ps.m; }
std::span<const double> Simulation::angle() const { return impl_->ps.th; }
std::span<const double> Simulation::omega() const { return impl_->ps.om; }
std::span<const std::int64_t> Simulation::grain_of() const { return impl_->ps.grain_id; }
std::span<const GrainInfo> Simulation::grains() const { return impl_->ps.grains; }
std::size_t Simulation::wall_sphere_count() const { return impl_->walls.size(); }
std::span<const double> Simulation::wall_x() const { return impl_->walls.wx; }
std::span<const double> Simulation::wall_y() const { return impl_->walls.wy; }
std::span<const double> Simulation::wall_radius() const { return impl_->walls.wr; }

EnergyLedger Simulation::energy() const { return impl_->energy_now(); }
std::size_t Simulation::contact_count() const { return impl_->last_contacts; }
double Simulation::max_overlap_fraction() const { return impl_->last_max_ovl; }
// Mean over the contacts between different bodies of the last step.
double Simulation::mean_overlap_fraction() const { return impl_->last_mean_ovl; }
double Simulation::max_intra_grain_overlap_fraction() const { return impl_->last_max_intra_ovl; }
std::size_t Simulation::neighbor_rebuilds() const { return impl_->rebuilds; }
std::size_t Simulation::reorders() const { return impl_->reorders; }
SolverStats Simulation::solver_stats() const { return impl_->solver; }
std::size_t Simulation::neighbor_pairs() const { return impl_->nl.size(); }

std::vector<std::string> Simulation::active_effects() const {
  const auto& e = impl_->cfg.effects;
  std::vector<std::string> out{std::string(normal_laws()[impl_->normal.index].effect)};
  if (e.gravity) out.emplace_back("gravity");
  if (e.springs) out.emplace_back("damped_spring");
  if (e.friction != FrictionModel::none) out.emplace_back(friction_name(e.friction));
  if (e.rotation) out.emplace_back("rotation");
  if (e.moving_walls) out.emplace_back("moving_walls");
  return out;
}
const SimulationConfig& Simulation::config() const { return impl_->cfg; }
void Simulation::set_integrator(const IntegratorConfig& integrator) { impl_->set_integrator(integrator); }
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
