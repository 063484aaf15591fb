// Builders of the drum and heap scenes and ScenarioRun, which drives the engine through the
// scene's phases while sampling the paper's observables. See docs/scenes.md for every
// choice the paper leaves open (wall radii, settling criterion, surface layer, avalanches).
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <limits>
#include <numbers>
#include <sstream>
#include <stdexcept>

#include "granular/scenes/analysis.hpp"
#include "granular/scenes/scenario.hpp"

namespace granular::scenes {
namespace {

using engine::Vec2;

// ---- deterministic random numbers (own transforms: std distributions are implementation-defined) ----
struct Rng {
  std::uint64_t s[4]{};  // xoshiro256** state
  explicit Rng(std::uint64_t seed = 1) {
    std::uint64_t z = seed;
    for (auto& v : s) {  // splitmix64 seeding
      z += 0x9e3779b97f4a7c15ULL;
      std::uint64_t x = z;
      x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ULL;
      x = (x ^ (x >> 27)) * 0x94d049bb133111ebULL;
      v = x ^ (x >> 31);
    }
  }
  static std::uint64_t rotl(std::uint64_t x, int k) { return (x << k) | (x >> (64 - k)); }
  std::uint64_t next() {
    const std::uint64_t r = rotl(s[1] * 5, 7) * 9, t = s[1] << 17;
    s[2] ^= s[0], s[3] ^= s[1], s[1] ^= s[2], s[0] ^= s[3], s[2] ^= t, s[3] = rotl(s[3], 45);
    return r;
  }
  double uniform() { return static_cast<double>(next() >> 11) * 0x1.0p-53; }  // [0, 1)
  double normal() {  // Box-Muller, one value per call (no cached state)
    const double u1 = 1.0 - uniform(), u2 = uniform();
    return std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * std::numbers::pi * u2);
  }
  /// Normal(mean, sd) truncated to [lo, hi] by redrawing.
  double truncated(double mean, double sd, double lo, double hi) {
    if (!(sd > 0.0)) return std::clamp(mean, lo, hi);
    for (int i = 0; i < 100000; ++i) {
      const double v = mean + sd * normal();
      if (v >= lo && v <= hi) return v;
    }
    return std::clamp(mean, lo, hi);  // unreachable for validated windows
  }
};

// ---- binary checkpoint helpers ----
struct Writer {
  std::vector<std::uint8_t> out;
  template <class T>
  void pod(const T& v) {
    const auto* p = reinterpret_cast<const std::uint8_t*>(&v);
    out.insert(out.end(), p, p + sizeof(T));
  }
  void str(const std::string& s) {
    pod<std::uint64_t>(s.size());
    out.insert(out.end(), s.begin(), s.end());
  }
  template <class T>
  void vec(const std::vector<T>& v) {
    pod<std::uint64_t>(v.size());
    for (const auto& x : v) pod(x);
  }
};
struct Reader {
  std::span<const std::uint8_t> in;
  std::size_t pos = 0;
  template <class T>
  T pod() {
    if (pos + sizeof(T) > in.size()) throw std::runtime_error("scenes checkpoint: truncated");
    T v;
    std::memcpy(&v, in.data() + pos, sizeof(T));
    pos += sizeof(T);
    return v;
  }
  std::string str() {
    const auto n = pod<std::uint64_t>();
    if (pos + n > in.size()) throw std::runtime_error("scenes checkpoint: truncated");
    std::string s(reinterpret_cast<const char*>(in.data() + pos), n);
    pos += n;
    return s;
  }
  template <class T>
  std::vector<T> vec() {
    const auto n = pod<std::uint64_t>();
    if (n > in.size()) throw std::runtime_error("scenes checkpoint: bad length");
    std::vector<T> v(n);
    for (auto& x : v) x = pod<T>();
    return v;
  }
};

constexpr std::uint32_t kMagic = 0x4e435347;  // "GSCN"
constexpr std::uint32_t kVersion = 2;  // 2: avalanche detector (quiet-interval rule)

enum class Phase : std::uint8_t { settling, rotating, dropping, done };

std::string_view phase_name(Phase p) {
  switch (p) {
    case Phase::settling: return "settling";
    case Phase::rotating: return "rotating";
    case Phase::dropping: return "dropping";
    case Phase::done: return "done";
  }
  return "done";
}

engine::SimulationConfig make_config(const ScenarioParams& p) {
  engine::SimulationConfig c;
  c.contact.Y = p.material.Y;
  c.contact.gamma = p.material.gamma;
  c.contact.clip_attractive = p.material.clip_attractive;
  c.contact.gamma_s = p.material.gamma_s;
  c.contact.mu = p.material.mu;
  c.contact.k_t = p.material.k_t;
  c.spring.alpha = p.material.alpha;
  c.spring.gamma_sp = p.material.gamma_sp;
  c.gravity = {0.0, -p.material.g};
  c.effects.gravity = p.material.g > 0.0;
  c.effects.springs = p.grains.model == GrainModel::composite;
  c.effects.friction = p.grains.model == GrainModel::sphere ? p.grains.friction : engine::FrictionModel::none;
  c.effects.rotation = c.effects.friction != engine::FrictionModel::none;
  c.effects.moving_walls = p.scenario == Scenario::drum;
  c.integrator.scheme = p.integrator.scheme;
  c.integrator.corrector = p.integrator.corrector;
  c.integrator.dt = p.integrator.dt;
  c.integrator.safety = p.integrator.safety;
  c.integrator.tolerance = p.integrator.tolerance;
  c.threads = p.threads;
  c.health.max_overlap_fraction = p.health.max_overlap;
  // Grains circulate in a drum and pile up in drop order on a heap: renumbering them by
  // cell keeps partners close in memory (~2x at 1e5 spheres, ~10x at 1e6 when mixed;
  // docs/engine.md). Every 2000 steps costs well under 1% of the steps between.
  c.reorder_interval = 2000;
  return c;
}

/// L/r actually used by composite grains (from S when S is given).
double ratio_of(const GrainSpec& g) { return g.shape > 0.0 ? ratio_from_shape(g.shape, g.shape_branch_above) : g.L_over_r; }

/// Radius of the disk around a grain's centre that contains all of it (unit: L).
double bound_radius(const GrainSpec& g, double size) {
  return g.model == GrainModel::composite ? size / std::numbers::sqrt2 + size / ratio_of(g) : size;
}

/// Half-side of an axis-aligned box holding the grain tilted by up to 0.1 rad (unit: L).
double half_extent(const GrainSpec& g, double size) {
  if (g.model == GrainModel::sphere) return size;
  const double r = size / ratio_of(g), r_m = size / std::numbers::sqrt2 - r;
  const double e = std::max(size / 2 + r, r_m);
  return e * (std::cos(0.1) + std::sin(0.1));
}

std::string fmt_num(double v) {
  std::ostringstream o;
  o << v;
  return o.str();
}

double draw_size(Rng& rng, const GrainSpec& g) {
  return rng.truncated(g.size_mean, g.size_sd, g.size_min, g.size_max);
}

std::int64_t add_grain(engine::Simulation& sim, const GrainSpec& g, Vec2 at, double size, double angle) {
  if (g.model == GrainModel::sphere) return sim.add_sphere_grain(at, {0, 0}, size, g.density);
  const double x = ratio_of(g);
  const double rho = g.density * (g.fixed_mass ? fixed_mass_density_factor(x) : 1.0);
  return sim.add_composite_grain(at, {0, 0}, size, size / x, angle, rho);
}

double unbounded_plane_length(const ScenarioParams& p) {
  // Long enough that a heap spread down to a 5 degree slope still fits (docs/scenes.md).
  const auto& g = p.grains;
  const double ext = 2.0 * bound_radius(g, g.size_mean);
  const double area = static_cast<double>(g.count) * ext * ext * 0.8;
  return std::max(200.0 * g.size_mean, 2.0 * std::sqrt(area / std::tan(5.0 * std::numbers::pi / 180.0)));
}

/// Ring of touching wall spheres whose innermost points lie on the circle of diameter D.
void build_ring(engine::Simulation& sim, Rng& rng, double D, double mean, double rel_sd, int motion) {
  const double sd = rel_sd * mean, lo = mean - 2 * sd, hi = mean + 2 * sd;
  std::vector<double> radii, angles;
  double a = 0;
  double prev = rng.truncated(mean, sd, lo, hi);
  radii.push_back(prev);
  angles.push_back(0);
  while (true) {
    const double r = rng.truncated(mean, sd, lo, hi);
    // Angle between neighbouring centres at distances D/2 + r_i from the centre that puts
    // the two disks in contact (law of cosines).
    const double ri = D / 2 + prev, rj = D / 2 + r, d = prev + r;
    const double c = std::clamp((ri * ri + rj * rj - d * d) / (2 * ri * rj), -1.0, 1.0);
    const double da = std::acos(c);
    if (a + da > 2 * std::numbers::pi - 0.5 * da) break;
    a += da;
    radii.push_back(r);
    angles.push_back(a);
    prev = r;
  }
  // Close the ring: spread the last gap evenly (neighbours then touch or overlap slightly).
  const double ri = D / 2 + radii.back(), rj = D / 2 + radii.front(), d = radii.back() + radii.front();
  const double close = std::acos(std::clamp((ri * ri + rj * rj - d * d) / (2 * ri * rj), -1.0, 1.0));
  const double stretch = 2 * std::numbers::pi / (angles.back() + close);
  for (std::size_t i = 0; i < radii.size(); ++i) {
    const double ang = angles[i] * stretch, rc = D / 2 + radii[i];
    sim.add_wall_sphere({rc * std::cos(ang), rc * std::sin(ang)}, radii[i], motion);
  }
}

}  // namespace

struct ScenarioRun::State {
  ScenarioParams params;
  engine::Simulation sim;
  Rng rng;
  Phase phase = Phase::settling;
  std::string failure;

  // cadence (in steps, so a checkpointed run continues on the same schedule)
  std::uint64_t check_every = 1, sample_every = 1;

  // drum
  int wall_motion = -1;
  double settle_min_time = 0, rotate_start = -1, rotate_end = 0;
  std::vector<double> pending_sizes;  // drum grains still to pour, in order
  std::size_t next_pending = 0;
  double last_insert = 0, row_wait = 0;
  // heap
  double plane_lo = 0, plane_hi = 0, base_y = 0, remove_below = 0;
  std::int64_t dropped = 0, removed = 0;
  double removed_mass = 0, last_drop = 0, min_fall_time = 0;
  AvalancheDetector av;  // losses -> avalanches (quiet-interval rule); its state is checkpointed
  std::vector<double> avalanche_sizes, avalanche_masses, avalanche_times;
  std::vector<double> phi_n, phi_deg, phi_err;  // Phi against grains on the platform, at rest
  double next_phi_time = 0;

  // accumulators
  std::vector<double> theta_t, theta_v, vbar_v;
  double max_overlap = 0;
  double wall_seconds = 0;
  std::uint64_t steps_run = 0;
  std::vector<Sample> samples;
  std::vector<DomainEvent> events;

  State(const ScenarioParams& p, engine::Simulation s) : params(p), sim(std::move(s)), rng(p.seed) {}

  std::uint64_t steps_for(double t) const {
    return std::max<std::uint64_t>(1, static_cast<std::uint64_t>(std::llround(t / sim.dt())));
  }

  // Per-grain centre of mass and velocity.
  struct GrainState {
    std::vector<double> x, y, vx, vy, m;
  };
  GrainState grain_state() const {
    GrainState gs;
    const auto X = sim.x(), Y = sim.y(), VX = sim.vx(), VY = sim.vy(), M = sim.mass();
    for (const auto& g : sim.grains()) {
      double m = 0, x = 0, y = 0, vx = 0, vy = 0;
      for (std::uint32_t k = g.first_sphere; k < g.first_sphere + g.sphere_count; ++k) {
        m += M[k], x += M[k] * X[k], y += M[k] * Y[k], vx += M[k] * VX[k], vy += M[k] * VY[k];
      }
      if (!(m > 0)) continue;
      gs.x.push_back(x / m), gs.y.push_back(y / m), gs.vx.push_back(vx / m), gs.vy.push_back(vy / m);
      gs.m.push_back(m);
    }
    return gs;
  }

  double max_grain_speed() const {
    const auto VX = sim.vx(), VY = sim.vy();
    const auto G = sim.grain_of();
    double v2 = 0;
    for (std::size_t i = 0; i < VX.size(); ++i)
      if (i >= G.size() || G[i] >= 0) v2 = std::max(v2, VX[i] * VX[i] + VY[i] * VY[i]);
    return std::sqrt(v2);
  }

  double kinetic() const {
    const auto e = sim.energy();
    return e.kinetic + e.rotational;
  }

  void push(std::string name, double v) { samples.push_back({std::move(name), sim.time(), v}); }

  void sample_drum() {
    const auto gs = grain_state();
    double M = 0, cx = 0, cy = 0;
    for (std::size_t i = 0; i < gs.m.size(); ++i) M += gs.m[i], cx += gs.m[i] * gs.x[i], cy += gs.m[i] * gs.y[i];
    if (!(M > 0)) return;
    const double theta = drum_theta(cx / M, cy / M, 0.0, 0.0);
    // Surface layer: columns two mean sizes wide, grains within one mean size of the top.
    const double s = params.grains.size_mean * (params.grains.model == GrainModel::composite ? 1.0 : 2.0);
    const auto layer = surface_layer(gs.x, gs.y, 0.0, 0.0, theta, 2.0 * s, s);
    double vbar = 0;
    for (auto i : layer) vbar += std::hypot(gs.vx[i], gs.vy[i]);
    if (!layer.empty()) vbar /= static_cast<double>(layer.size());
    const double deg = theta * 180.0 / std::numbers::pi;
    push("theta", deg);
    push("v_bar", vbar);
    push("kinetic_energy", kinetic());
    push("contacts", static_cast<double>(sim.contact_count()));
    if (phase == Phase::rotating) {
      theta_t.push_back(sim.time());
      theta_v.push_back(deg);
      vbar_v.push_back(vbar);
    }
  }

  void heap_counts(double& mass, std::int64_t& n) const {
    const auto gs = grain_state();
    mass = 0, n = 0;
    for (std::size_t i = 0; i < gs.m.size(); ++i)
      if (gs.x[i] >= plane_lo && gs.x[i] <= plane_hi && gs.y[i] > base_y - params.grains.size_max) {
        mass += gs.m[i];
        ++n;
      }
  }

  void sample_heap() {
    double mass = 0;
    std::int64_t n = 0;
    heap_counts(mass, n);
    push("heap_mass", mass);
    push("grains_on_platform", static_cast<double>(n));
    push("kinetic_energy", kinetic());
    push("contacts", static_cast<double>(sim.contact_count()));
  }

  SlopeFit current_slope() const {
    const auto G = sim.grain_of();
    const auto X = sim.x(), Y = sim.y(), R = sim.radius();
    std::vector<double> x, y, r;
    for (std::size_t i = 0; i < X.size(); ++i)
      if (i >= G.size() || G[i] >= 0) x.push_back(X[i]), y.push_back(Y[i]), r.push_back(R[i]);
    const double w = params.grains.size_mean * (params.grains.model == GrainModel::composite ? 1.0 : 2.0);
    return heap_slope(heap_profile(x, y, r, plane_lo, plane_hi, w, base_y));
  }

  void record_avalanche(const std::optional<Avalanche>& a) {
    if (!a) return;
    events.push_back({"avalanche", a->start,
                      {{"size_grains", static_cast<double>(a->grains)}, {"mass", a->mass},
                       {"end_time", a->end}}});
    avalanche_sizes.push_back(static_cast<double>(a->grains));
    avalanche_masses.push_back(a->mass);
    avalanche_times.push_back(a->start);
  }

  // Highest point of any grain sphere, at least `floor` (unit: L).
  double grain_top(double floor) const {
    const auto Y = sim.y(), R = sim.radius();
    double top = floor;
    for (std::size_t i = 0; i < Y.size(); ++i) top = std::max(top, Y[i] + R[i]);
    return top;
  }
  // The drum's next row, just above the highest grain point; returns the grains placed.
  std::size_t pour_next_row() { return pour_row(grain_top(-params.drum.diameter / 2) + 0.02 * params.grains.size_mean); }

  void drop_grain() {
    const auto& g = params.grains;
    double top = grain_top(base_y);
    const double size = draw_size(rng, g);
    const double jitter = (rng.uniform() - 0.5) * g.size_mean;
    const double angle = rng.uniform() * 0.5 * std::numbers::pi;
    const double rb = bound_radius(g, size);
    // The plane's spheres count too: a tall one under an empty drop point.
    const auto WX = sim.wall_x(), WY = sim.wall_y(), WR = sim.wall_radius();
    for (std::size_t i = 0; i < WX.size(); ++i)
      if (std::fabs(WX[i] - jitter) < rb + WR[i]) top = std::max(top, WY[i] + WR[i]);
    const double at_y = top + params.heap.drop_height + rb;
    add_grain(sim, g, {jitter, at_y}, size, angle);
    ++dropped;
    last_drop = sim.time();
  }

  void remove_lost() {
    // Grains whose centre fell below the plane, or far beyond its ends, left the platform.
    const auto gs_list = sim.grains();
    std::vector<std::int64_t> lost;
    std::vector<double> lost_mass;
    const auto X = sim.x(), Y = sim.y(), M = sim.mass();
    for (const auto& g : gs_list) {
      double m = 0, x = 0, y = 0;
      for (std::uint32_t k = g.first_sphere; k < g.first_sphere + g.sphere_count; ++k)
        m += M[k], x += M[k] * X[k], y += M[k] * Y[k];
      x /= m, y /= m;
      if (y < remove_below || x < plane_lo - 4 * params.grains.size_max || x > plane_hi + 4 * params.grains.size_max) {
        lost.push_back(g.id);
        lost_mass.push_back(m);
      }
    }
    for (std::size_t i = 0; i < lost.size(); ++i) {
      sim.remove_grain(lost[i]);
      record_avalanche(av.loss(sim.time(), lost_mass[i]));
      ++removed;
      removed_mass += lost_mass[i];
    }
  }

  void record_phi() {
    double mass = 0;
    std::int64_t n = 0;
    heap_counts(mass, n);
    const SlopeFit f = current_slope();
    if (!f.ok) return;
    phi_n.push_back(static_cast<double>(n));
    phi_deg.push_back(f.phi_deg);
    phi_err.push_back(f.phi_err_deg);
    push("phi", f.phi_deg);
  }

  void check() {
    max_overlap = std::max(max_overlap, sim.max_overlap_fraction());
    const double t = sim.time();
    const auto& P = params;
    if (P.scenario == Scenario::drum) {
      if (phase == Phase::settling) {
        if (next_pending < pending_sizes.size()) {
          if (t - last_insert >= row_wait - 0.5 * sim.dt()) {
            if (pour_next_row() == 0) {
              failure = "pouring: no room above the bed for the remaining " +
                        std::to_string(pending_sizes.size() - next_pending) + " grains (/grains/count)";
              phase = Phase::done;
            }
          }
          return;
        }
        // Settled: kinetic energy per grain below the threshold once the last row has had
        // its fall time, or settle_max_time after the last row went in.
        const double n = static_cast<double>(std::max<std::size_t>(1, sim.grains().size()));
        const bool calm = P.drum.settle_ke_per_grain > 0 && t >= settle_min_time &&
                          kinetic() / n < P.drum.settle_ke_per_grain;
        if (calm || t - last_insert >= P.drum.settle_max_time - 0.5 * sim.dt()) {
          phase = Phase::rotating;
          rotate_start = t;
          const double duration = P.duration.sim_time > 0 ? P.duration.sim_time
                                                          : P.duration.revolutions * 2.0 * std::numbers::pi / P.drum.omega;
          rotate_end = t + duration;
          sim.set_wall_omega(wall_motion, -P.drum.omega);  // engine: negative = clockwise
          events.push_back({"rotation_started", t, {{"omega", P.drum.omega}}});
        }
      } else if (phase == Phase::rotating && t >= rotate_end - 0.5 * sim.dt()) {
        phase = Phase::done;
      }
      return;
    }
    // heap
    remove_lost();
    record_avalanche(av.poll(t));
    const double since = t - last_drop;
    const bool landed = dropped == 0 || since >= min_fall_time;
    const bool at_rest = landed && max_grain_speed() < P.heap.v_max;
    const bool timed_out = since >= P.heap.max_wait;
    if (P.duration.sim_time > 0 && t >= P.duration.sim_time - 0.5 * sim.dt()) {
      record_avalanche(av.flush());
      record_phi();
      phase = Phase::done;
      return;
    }
    if (at_rest || timed_out) {
      // Phi before each drop (at most once per interval), also before a drop forced by
      // max_wait: a heap that rarely comes to rest would otherwise have no Phi(N).
      if (t >= next_phi_time || dropped >= P.grains.count) {
        record_phi();
        next_phi_time = t + P.sampling.interval;
      }
      if (dropped >= P.grains.count) {
        record_avalanche(av.flush());
        phase = Phase::done;
        return;
      }
      drop_grain();
    }
  }

  std::optional<BuildError> build_drum();
  std::size_t pour_row(double y_bottom);
  std::optional<BuildError> build_heap();

  void sample() {
    if (params.scenario == Scenario::drum) sample_drum();
    else sample_heap();
  }

  void save(Writer& w) const {
    for (auto v : rng.s) w.pod(v);
    w.pod(phase);
    w.str(failure);
    w.pod(check_every), w.pod(sample_every);
    w.pod(wall_motion), w.pod(settle_min_time), w.pod(rotate_start), w.pod(rotate_end);
    w.vec(pending_sizes), w.pod<std::uint64_t>(next_pending), w.pod(last_insert), w.pod(row_wait);
    w.pod(plane_lo), w.pod(plane_hi), w.pod(base_y), w.pod(remove_below);
    w.pod(dropped), w.pod(removed), w.pod(removed_mass), w.pod(last_drop), w.pod(min_fall_time);
    w.pod(av.quiet), w.pod<std::uint8_t>(av.open ? 1 : 0), w.pod(av.current.start), w.pod(av.current.end);
    w.pod<std::int64_t>(av.current.grains), w.pod(av.current.mass);
    w.vec(avalanche_sizes), w.vec(avalanche_masses), w.vec(avalanche_times);
    w.vec(phi_n), w.vec(phi_deg), w.vec(phi_err), w.pod(next_phi_time);
    w.vec(theta_t), w.vec(theta_v), w.vec(vbar_v);
    w.pod(max_overlap), w.pod(wall_seconds), w.pod(steps_run);
    w.pod<std::uint64_t>(samples.size());
    for (const auto& s : samples) w.str(s.name), w.pod(s.t), w.pod(s.value);
    w.pod<std::uint64_t>(events.size());
    for (const auto& e : events) {
      w.str(e.type), w.pod(e.t);
      w.pod<std::uint64_t>(e.fields.size());
      for (const auto& [k, v] : e.fields) w.str(k), w.pod(v);
    }
  }
  void load(Reader& r) {
    for (auto& v : rng.s) v = r.pod<std::uint64_t>();
    phase = r.pod<Phase>();
    failure = r.str();
    check_every = r.pod<std::uint64_t>(), sample_every = r.pod<std::uint64_t>();
    wall_motion = r.pod<int>(), settle_min_time = r.pod<double>(), rotate_start = r.pod<double>();
    rotate_end = r.pod<double>();
    pending_sizes = r.vec<double>(), next_pending = r.pod<std::uint64_t>(), last_insert = r.pod<double>();
    row_wait = r.pod<double>();
    plane_lo = r.pod<double>(), plane_hi = r.pod<double>(), base_y = r.pod<double>(), remove_below = r.pod<double>();
    dropped = r.pod<std::int64_t>(), removed = r.pod<std::int64_t>(), removed_mass = r.pod<double>();
    last_drop = r.pod<double>(), min_fall_time = r.pod<double>();
    av.quiet = r.pod<double>(), av.open = r.pod<std::uint8_t>() != 0;
    av.current.start = r.pod<double>(), av.current.end = r.pod<double>();
    av.current.grains = r.pod<std::int64_t>(), av.current.mass = r.pod<double>();
    avalanche_sizes = r.vec<double>(), avalanche_masses = r.vec<double>(), avalanche_times = r.vec<double>();
    phi_n = r.vec<double>(), phi_deg = r.vec<double>(), phi_err = r.vec<double>(), next_phi_time = r.pod<double>();
    theta_t = r.vec<double>(), theta_v = r.vec<double>(), vbar_v = r.vec<double>();
    max_overlap = r.pod<double>(), wall_seconds = r.pod<double>(), steps_run = r.pod<std::uint64_t>();
    samples.resize(r.pod<std::uint64_t>());
    for (auto& s : samples) s.name = r.str(), s.t = r.pod<double>(), s.value = r.pod<double>();
    events.resize(r.pod<std::uint64_t>());
    for (auto& e : events) {
      e.type = r.str(), e.t = r.pod<double>();
      e.fields.resize(r.pod<std::uint64_t>());
      for (auto& [k, v] : e.fields) k = r.str(), v = r.pod<double>();
    }
  }
};


std::optional<BuildError> ScenarioRun::State::build_drum() {
  auto& s = *this;
  const auto& P = s.params;
  const auto& g = P.grains;
  s.wall_motion = s.sim.add_wall_motion({{0.0, 0.0}, 0.0});  // at rest while settling
  build_ring(s.sim, s.rng, P.drum.diameter, g.size_mean, P.drum.wall_size_sd, s.wall_motion);
  // Grains are poured in rows, each grain in its own axis-aligned box (half-side
  // half_extent(), composite grains tilted by at most 0.1 rad), boxes a small gap apart,
  // so no two bodies overlap. Capacity check first: every grain must fit with the rows
  // stacked unsettled. Then the first row goes in at the bottom; settle_check() adds the
  // next row just above the bed each row_wait, so no grain falls further than about a
  // row (dropping a drum-full at once hits the wall at ~sqrt(2 g D) and overlaps deeply).
  pending_sizes.resize(static_cast<std::size_t>(g.count));
  for (auto& v : pending_sizes) v = draw_size(s.rng, g);
  const double gap = 0.02 * g.size_mean;
  const double R_in = P.drum.diameter / 2 - gap;
  const double h_max = half_extent(g, g.size_max);
  std::size_t fit = 0;
  double y_bottom = -R_in;
  while (fit < pending_sizes.size() && y_bottom + 2 * h_max <= R_in) {
    const double y_far = std::max(std::fabs(y_bottom), std::fabs(y_bottom + 2 * h_max));
    const double half_chord = std::sqrt(std::max(0.0, R_in * R_in - y_far * y_far));
    double x = -half_chord, row_h = 0;
    while (fit < pending_sizes.size()) {
      const double h = half_extent(g, pending_sizes[fit]);
      if (x + 2 * h > half_chord) break;
      x += 2 * h + gap;
      row_h = std::max(row_h, 2 * h);
      ++fit;
    }
    y_bottom += (row_h > 0 ? row_h : 2 * h_max) + gap;
  }
  if (fit < pending_sizes.size())
    return BuildError{"/grains/count", "is " + std::to_string(g.count) + "; only " + std::to_string(fit) +
                                           " grains fit in a drum of diameter " + fmt_num(P.drum.diameter) +
                                           " when placed without overlap; accepted: fewer grains or a larger "
                                           "/drum/diameter"};
  s.phase = Phase::settling;
  // A row falls about its own height 2 h_max; wait twice that fall time between rows.
  row_wait = P.material.g > 0 ? 2.0 * std::sqrt(2.0 * 2.0 * h_max / P.material.g) : 0.0;
  pour_row(-R_in);
  return std::nullopt;
}

std::size_t ScenarioRun::State::pour_row(double y_bottom) {
  const auto& P = params;
  const auto& g = P.grains;
  const double gap = 0.02 * g.size_mean;
  const double R_in = P.drum.diameter / 2 - gap;
  const double h_max = half_extent(g, g.size_max);
  std::size_t placed = 0;
  // Raise the band until the chord holds at least the next grain (the bottom of a circle
  // holds nothing).
  auto chord_at = [&](double yb) {
    const double y_far = std::max(std::fabs(yb), std::fabs(yb + 2 * h_max));
    return std::sqrt(std::max(0.0, R_in * R_in - y_far * y_far));
  };
  if (next_pending < pending_sizes.size()) {
    const double need = 2 * half_extent(g, pending_sizes[next_pending]);
    while (y_bottom + 2 * h_max <= R_in && 2 * chord_at(y_bottom) < need) y_bottom += 0.1 * h_max;
  }
  const double half_chord = chord_at(y_bottom);
  double x = -half_chord;
  while (next_pending < pending_sizes.size()) {
    const double size = pending_sizes[next_pending];
    const double h = half_extent(g, size);
    if (x + 2 * h > half_chord) break;
    const double angle = g.model == GrainModel::composite ? (rng.uniform() - 0.5) * 0.2 : 0.0;
    add_grain(sim, g, {x + h, y_bottom + h}, size, angle);
    x += 2 * h + gap;
    ++next_pending;
    ++placed;
  }
  last_insert = sim.time();
  settle_min_time = last_insert + (P.material.g > 0 ? std::sqrt(2 * 2 * h_max / P.material.g) : 0.0);
  return placed;
}

std::optional<BuildError> ScenarioRun::State::build_heap() {
  auto& s = *this;
  const auto& P = s.params;
  const auto& g = P.grains;
  const double length = P.heap.platform_length > 0 ? P.heap.platform_length : unbounded_plane_length(P);
  const double mean = g.size_mean, sd = P.heap.wall_size_sd * mean;
  // Chain of touching fixed spheres resting on y = 0 (centres at y = r): neighbours at
  // horizontal distance 2 sqrt(r_i r_j).
  double x = -length / 2;
  double r_prev = s.rng.truncated(mean, sd, mean - 2 * sd, mean + 2 * sd);
  double top_sum = 0;
  int n = 0;
  s.sim.add_wall_sphere({x, r_prev}, r_prev, -1);
  top_sum += 2 * r_prev, ++n;
  while (x < length / 2) {
    const double r = s.rng.truncated(mean, sd, mean - 2 * sd, mean + 2 * sd);
    x += 2 * std::sqrt(r * r_prev);
    if (x > length / 2 + r) break;
    s.sim.add_wall_sphere({x, r}, r, -1);
    top_sum += 2 * r, ++n;
    r_prev = r;
  }
  s.plane_lo = -length / 2;
  s.plane_hi = length / 2;
  s.base_y = top_sum / n;  // mean top of the plane spheres
  s.remove_below = -2.0 * g.size_max;
  s.phase = Phase::dropping;
  // Avalanches: losses separated by more than avalanche_quiet grain-fall times sqrt(w/g)
  // (w = L or 2R of the mean grain, the Phi column width) are separate avalanches.
  {
    const double w = g.size_mean * (g.model == GrainModel::composite ? 1.0 : 2.0);
    s.av.quiet = P.heap.avalanche_quiet * (P.material.g > 0 ? std::sqrt(w / P.material.g) : 1.0);
  }
  s.min_fall_time = P.material.g > 0 ? std::sqrt(2 * (P.heap.drop_height + g.size_mean) / P.material.g) : 0.0;
  return std::nullopt;
}


ScenarioRun::ScenarioRun(std::unique_ptr<State> state) : state_(std::move(state)) {}
ScenarioRun::ScenarioRun(ScenarioRun&&) noexcept = default;
ScenarioRun& ScenarioRun::operator=(ScenarioRun&&) noexcept = default;
ScenarioRun::~ScenarioRun() = default;

std::variant<ScenarioRun, BuildError> ScenarioRun::build(const ScenarioParams& params) {
  const auto errors = validate(params);
  if (!errors.empty()) return BuildError{errors.front().pointer, errors.front().message};
  ScenarioRun run(std::make_unique<State>(params, engine::Simulation(make_config(params))));
  State* st = run.state_.get();
  const auto err = params.scenario == Scenario::drum ? st->build_drum() : st->build_heap();
  if (err) return *err;
  if (params.scenario == Scenario::heap) st->drop_grain();
  if (auto msg = st->sim.prepare()) return BuildError{"/integrator/dt", *msg};
  st->check_every = st->steps_for(std::min(0.02, params.sampling.interval));
  st->sample_every = st->steps_for(params.sampling.interval);
  st->sample_every = std::max<std::uint64_t>(1, st->sample_every / st->check_every) * st->check_every;
  st->sample();
  return run;
}

ScenarioRun ScenarioRun::restore(const ScenarioParams& params, std::span<const std::uint8_t> blob) {
  Reader r{blob};
  if (r.pod<std::uint32_t>() != kMagic) throw std::runtime_error("scenes checkpoint: wrong magic");
  if (const auto v = r.pod<std::uint32_t>(); v != kVersion)
    throw std::runtime_error("scenes checkpoint: unknown version " + std::to_string(v));
  const auto n = r.pod<std::uint64_t>();
  if (r.pos + n > blob.size()) throw std::runtime_error("scenes checkpoint: truncated engine state");
  auto sim = engine::Simulation::load(blob.subspan(r.pos, n));
  r.pos += n;
  ScenarioRun run(std::make_unique<State>(params, std::move(sim)));
  run.state_->load(r);
  return run;
}

std::vector<std::uint8_t> ScenarioRun::checkpoint() const {
  Writer w;
  w.pod(kMagic);
  w.pod(kVersion);
  const auto blob = state_->sim.save();
  w.pod<std::uint64_t>(blob.size());
  w.out.insert(w.out.end(), blob.begin(), blob.end());
  state_->save(w);
  return std::move(w.out);
}

engine::StepStatus ScenarioRun::advance(std::uint64_t max_steps) {
  auto& s = *state_;
  engine::StepStatus status;
  if (s.phase == Phase::done) {
    if (!s.failure.empty()) status = {false, s.failure};
    return status;
  }
  const auto t0 = std::chrono::steady_clock::now();
  std::uint64_t done = 0;
  while (done < max_steps && s.phase != Phase::done) {
    const std::uint64_t step = s.sim.step_count();
    const std::uint64_t to_check = s.check_every - step % s.check_every;
    const std::uint64_t chunk = std::min(to_check, max_steps - done);
    status = s.sim.advance(chunk);
    done += chunk;
    s.steps_run += chunk;
    if (!status.ok) {
      s.failure = status.reason;
      s.phase = Phase::done;
      break;
    }
    const std::uint64_t now = s.sim.step_count();
    if (now % s.check_every == 0) s.check();
    if (now % s.sample_every == 0) s.sample();
  }
  s.wall_seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return status;
}

bool ScenarioRun::finished() const { return state_->phase == Phase::done; }

Progress ScenarioRun::progress() const {
  const auto& s = *state_;
  Progress p;
  p.phase = std::string(phase_name(s.phase));
  p.step = s.sim.step_count();
  p.sim_time = s.sim.time();
  const auto& P = s.params;
  if (P.scenario == Scenario::drum) {
    const double rot = P.duration.sim_time > 0 ? P.duration.sim_time
                                               : (P.drum.omega > 0 ? P.duration.revolutions * 2 * std::numbers::pi / P.drum.omega : 0);
    p.sim_time_end = s.rotate_start >= 0 ? s.rotate_end : P.drum.settle_max_time + rot;
    p.fraction = p.sim_time_end > 0 ? std::min(1.0, p.sim_time / p.sim_time_end) : 0.0;
  } else {
    const double per_grain = s.dropped > 0 ? p.sim_time / static_cast<double>(s.dropped) : s.min_fall_time;
    p.sim_time_end = P.duration.sim_time > 0 ? P.duration.sim_time : per_grain * P.grains.count;
    p.fraction = std::min(1.0, static_cast<double>(s.dropped) / std::max(1, P.grains.count));
    if (P.duration.sim_time > 0) p.fraction = std::max(p.fraction, std::min(1.0, p.sim_time / P.duration.sim_time));
  }
  if (s.phase == Phase::done) p.fraction = 1.0;
  return p;
}

std::vector<Sample> ScenarioRun::drain_samples() { return std::exchange(state_->samples, {}); }
std::vector<DomainEvent> ScenarioRun::drain_events() { return std::exchange(state_->events, {}); }

Summary ScenarioRun::summary() const {
  const auto& s = *state_;
  Summary out;
  const auto& P = s.params;
  if (P.scenario == Scenario::drum) {
    // Statistics over the second half of the rotation (the first builds up the slope).
    std::vector<double> th, vb;
    const double from = s.rotate_start + 0.5 * (s.rotate_end - s.rotate_start);
    for (std::size_t i = 0; i < s.theta_t.size(); ++i)
      if (s.theta_t[i] >= from) th.push_back(s.theta_v[i]), vb.push_back(s.vbar_v[i]);
    const auto T = mean_sd(th), V = mean_sd(vb);
    out.emplace_back("theta_mean_deg", T.mean);
    out.emplace_back("theta_sd_deg", T.sd);
    out.emplace_back("theta_samples", static_cast<double>(T.n));
    out.emplace_back("v_bar_mean", V.mean);
    out.emplace_back("v_bar_sd", V.sd);
    out.emplace_back("rotation_start", s.rotate_start);
    out.emplace_back("rotation_end", s.rotate_end);
    out.emplace_back("omega", P.drum.omega);
  } else {
    if (!s.phi_deg.empty()) {
      out.emplace_back("phi_deg", s.phi_deg.back());
      out.emplace_back("phi_err_deg", s.phi_err.back());
      out.emplace_back("phi_grains", s.phi_n.back());
      // Phi when the heap held about half the final number of grains.
      const double half = 0.5 * s.phi_n.back();
      std::size_t best = 0;
      for (std::size_t i = 0; i < s.phi_n.size(); ++i)
        if (std::fabs(s.phi_n[i] - half) < std::fabs(s.phi_n[best] - half)) best = i;
      out.emplace_back("phi_half_deg", s.phi_deg[best]);
      out.emplace_back("phi_half_grains", s.phi_n[best]);
      // One heap's slope jumps by several degrees from drop to drop (docs/reproduction.md):
      // means over a window of the growth, at (0.8 .. 1] and (0.4 .. 0.5] of the final count.
      const auto window_mean = [&](double lo, double hi, const char* name) {
        std::vector<double> in_window;
        for (std::size_t i = 0; i < s.phi_n.size(); ++i)
          if (s.phi_n[i] > lo * s.phi_n.back() && s.phi_n[i] <= hi * s.phi_n.back()) in_window.push_back(s.phi_deg[i]);
        if (in_window.empty()) return;
        const auto w = mean_sd(in_window);
        out.emplace_back(std::string(name) + "_deg", w.mean);
        out.emplace_back(std::string(name) + "_sd_deg", w.sd);
        out.emplace_back(std::string(name) + "_samples", static_cast<double>(w.n));
      };
      window_mean(0.8, 1.0, "phi_mean");
      window_mean(0.4, 0.5, "phi_half_mean");
    }
    out.emplace_back("grains_dropped", static_cast<double>(s.dropped));
    out.emplace_back("grains_removed", static_cast<double>(s.removed));
    out.emplace_back("mass_removed", s.removed_mass);
    double mass = 0;
    std::int64_t n = 0;
    s.heap_counts(mass, n);
    out.emplace_back("heap_mass", mass);
    out.emplace_back("grains_on_platform", static_cast<double>(n));
    out.emplace_back("avalanche_quiet_time", s.av.quiet);
    out.emplace_back("avalanches", static_cast<double>(s.avalanche_sizes.size()));
    if (!s.avalanche_sizes.empty()) {
      out.emplace_back("avalanche_max", *std::max_element(s.avalanche_sizes.begin(), s.avalanche_sizes.end()));
      out.emplace_back("avalanche_decades", decades_spanned(s.avalanche_sizes));
      const auto mle = fit_power_law_mle(s.avalanche_sizes);
      if (mle.ok) {
        out.emplace_back("avalanche_exponent_mle", mle.exponent);
        out.emplace_back("avalanche_exponent_mle_err", mle.error);
        out.emplace_back("avalanche_exponent_mle_xmin", mle.x_min);
      }
      const auto lsq = fit_power_law_lsq(s.avalanche_sizes);
      if (lsq.ok) {
        out.emplace_back("avalanche_exponent_lsq", lsq.exponent);
        out.emplace_back("avalanche_exponent_lsq_err", lsq.error);
      }
    }
  }
  const auto e = s.sim.energy();
  out.emplace_back("dt", s.sim.dt());
  const auto stab = s.sim.stability();
  out.emplace_back("dt_limit", stab.dt_limit);
  out.emplace_back("dt_over_limit", stab.dt_limit > 0 ? s.sim.dt() / stab.dt_limit : 0.0);
  out.emplace_back("dt_from_tolerance", s.sim.dt_source() == "tolerance" ? 1.0 : 0.0);
  if (s.params.integrator.tolerance > 0) out.emplace_back("tolerance", s.params.integrator.tolerance);
  out.emplace_back("predicted_error", s.sim.predicted_error());
  out.emplace_back("steps", static_cast<double>(s.sim.step_count()));
  out.emplace_back("sim_time", s.sim.time());
  out.emplace_back("energy_residual", e.residual);
  out.emplace_back("energy_residual_relative", e.moved > 0 ? e.residual / e.moved : 0.0);
  out.emplace_back("max_overlap", std::max(s.max_overlap, s.sim.max_overlap_fraction()));
  out.emplace_back("mean_overlap", s.sim.mean_overlap_fraction());
  if (s.params.grains.model == GrainModel::composite)
    out.emplace_back("max_intra_grain_overlap", s.sim.max_intra_grain_overlap_fraction());
  out.emplace_back("wall_seconds", s.wall_seconds);
  out.emplace_back("spheres", static_cast<double>(s.sim.sphere_count()));
  out.emplace_back("grains", static_cast<double>(s.sim.grains().size()));
  out.emplace_back("wall_spheres", static_cast<double>(s.sim.wall_sphere_count()));
  out.emplace_back("sphere_steps_per_second",
                   s.wall_seconds > 0 ? static_cast<double>(s.sim.sphere_count()) * static_cast<double>(s.steps_run) / s.wall_seconds : 0.0);
  for (const auto& eff : s.sim.active_effects()) out.emplace_back("effect_" + eff, 1.0);
  out.emplace_back("failed", s.failure.empty() ? 0.0 : 1.0);
  return out;
}

Frame ScenarioRun::frame() const {
  const auto& sim = state_->sim;
  Frame f;
  f.t = sim.time();
  const auto X = sim.x(), Y = sim.y(), VX = sim.vx(), VY = sim.vy(), R = sim.radius();
  const auto G = sim.grain_of();
  bool walls_inside = false;
  for (std::size_t i = 0; i < X.size(); ++i) {
    f.x.push_back(X[i]), f.y.push_back(Y[i]), f.vx.push_back(VX[i]), f.vy.push_back(VY[i]);
    f.radius.push_back(R[i]);
    const std::int64_t g = i < G.size() ? G[i] : 0;
    f.grain.push_back(g);
    walls_inside = walls_inside || g < 0;
  }
  if (!walls_inside) {
    const auto WX = sim.wall_x(), WY = sim.wall_y(), WR = sim.wall_radius();
    for (std::size_t i = 0; i < WX.size(); ++i) {
      f.x.push_back(WX[i]), f.y.push_back(WY[i]), f.vx.push_back(0), f.vy.push_back(0);
      f.radius.push_back(WR[i]);
      f.grain.push_back(-1);
    }
  }
  return f;
}

const engine::Simulation& ScenarioRun::simulation() const { return state_->sim; }
const ScenarioParams& ScenarioRun::params() const { return state_->params; }

namespace {

/// Wall seconds per step of `run` (median of three timed stretches after a few warm-up
/// steps); about 1e6 sphere-steps in all, at least 30 and at most 600 steps.
double seconds_per_step(ScenarioRun& run) {
  const auto& sim = run.simulation();
  const double n = static_cast<double>(std::max<std::size_t>(1, sim.sphere_count()));
  const auto per = static_cast<std::uint64_t>(std::clamp(3.3e5 / n, 10.0, 200.0));
  run.advance(5);
  double t[3];
  for (double& v : t) {
    const auto s0 = sim.step_count();
    const auto t0 = std::chrono::steady_clock::now();
    run.advance(per);
    const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    const auto done = sim.step_count() - s0;
    v = done > 0 ? secs / static_cast<double>(done) : 0.0;
  }
  std::sort(t, t + 3);
  return t[1];
}

/// Heap slope assumed for the probe's pile and for what a finite platform holds (deg); the
/// quick heaps measure 25-40 deg (docs/reproduction.md).
constexpr double kHeapSlopeDeg = 30.0;
// Largest packing the estimate builds to time a step (a + b * spheres extrapolates beyond).
constexpr double kProbeSpheres = 5000.0;

/// Mean area a grain takes in a heap: L^2 (composite) or pi R^2 (sphere) over the truncated
/// size distribution, over a packing fraction of 0.85 (unit: L^2).
double grain_area_in_heap(const GrainSpec& g) {
  Rng rng(12345);
  double s2 = 0;
  constexpr int n = 2000;
  for (int i = 0; i < n; ++i) s2 += std::pow(draw_size(rng, g), 2) / n;
  return (g.model == GrainModel::composite ? s2 : std::numbers::pi * s2) / 0.85;
}

}  // namespace

std::variant<Estimate, BuildError> estimate(const ScenarioParams& params, const Estimate* cost_from) {
  auto built = ScenarioRun::build(params);
  if (auto* e = std::get_if<BuildError>(&built)) return *e;
  auto& run = std::get<ScenarioRun>(built);
  auto& st = *run.state_;
  const auto& sim = st.sim;
  Estimate est;
  est.dt = sim.dt();
  est.dt_limit = sim.stability().dt_limit;
  est.dt_source = std::string(sim.dt_source());
  est.tolerance = params.integrator.tolerance;
  est.predicted_error = sim.predicted_error();
  const auto& g = params.grains;
  const double per_grain = g.model == GrainModel::composite ? 5.0 : 1.0;
  const double dt = est.dt;
  const double check = static_cast<double>(st.check_every) * dt;  // the scene's rules act on checks
  const auto round_up = [&](double t) { return std::ceil(t / check - 1e-9) * check; };

  // Cost per step measured twice: on the scene as built (first row, first drop: per-step
  // overhead dominates) and with the final packing poured or piled in at once; a line
  // through the two gives seconds per step = a + b * spheres.
  const double n0 = static_cast<double>(sim.sphere_count());
  double a = 0, b = 0;
  const bool probe = cost_from == nullptr;
  const double t0 = probe ? seconds_per_step(run) : 0.0;

  double steps = 0, sphere_steps = 0, t_end = 0, n_max = 0;
  if (params.scenario == Scenario::drum) {
    // Pour every row now, each just above the last (the capacity check's layout); the
    // real run pours one every row_wait. Up to kProbeSpheres: inserting a grain costs
    // O(spheres) (its contact energy is booked), so a full pour of a large drum would make
    // every POST /runs slow; beyond the cap the rows are counted in proportion.
    std::size_t rows = 1;
    while (st.next_pending < st.pending_sizes.size() && static_cast<double>(sim.sphere_count()) < kProbeSpheres) {
      if (st.pour_next_row() == 0) break;
      ++rows;
    }
    double rows_all = static_cast<double>(rows);
    if (st.next_pending < st.pending_sizes.size() && st.next_pending > 0)
      rows_all = std::ceil(rows_all * static_cast<double>(st.pending_sizes.size()) / static_cast<double>(st.next_pending));
    const double pour = (rows_all - 1) * st.row_wait;
    const double rot = params.duration.sim_time > 0 ? params.duration.sim_time
                                                    : params.duration.revolutions * 2 * std::numbers::pi / std::max(1e-300, params.drum.omega);
    // Settling: the cap settle_max_time after the last row (the kinetic-energy rule may end
    // it earlier), then the rotation.
    t_end = round_up(round_up(round_up(pour) + params.drum.settle_max_time) + rot);
    n_max = static_cast<double>(g.count) * per_grain;
    steps = std::ceil(t_end / dt);
    const double pour_steps = std::min(steps, pour / dt);
    sphere_steps = pour_steps * 0.5 * n_max + (steps - pour_steps) * n_max;  // rows fill the drum linearly
  } else {
    // Drops: the settle rule (State::check) drops the next grain at the first check after
    // min_fall_time at which no grain is faster than v_max, or after max_wait. On a growing
    // heap something is nearly always still sliding: the quick heaps averaged 0.87-1.0 of
    // max_wait per drop (docs/reproduction.md), so each drop is taken to last max_wait.
    const double per_drop = round_up(params.heap.max_wait);  // a timed-out drop does not wait for the landing
    // What the platform holds: a triangle at kHeapSlopeDeg over its length; beyond that the
    // surplus spills off the ends and is removed. An unbounded plane holds every grain.
    double cap = g.count;
    if (params.heap.platform_length > 0) {
      const double half = params.heap.platform_length / 2;
      cap = std::min(cap, std::max(1.0, half * half * std::tan(kHeapSlopeDeg * std::numbers::pi / 180) / grain_area_in_heap(g)));
    }
    // The run ends after the last drop's wait, or at duration.sim_time when that comes first.
    double drops = g.count;
    t_end = drops * per_drop;
    if (params.duration.sim_time > 0 && params.duration.sim_time < t_end) {
      t_end = params.duration.sim_time;
      drops = std::ceil(t_end / per_drop);
    }
    steps = std::ceil(t_end / dt);
    // Grains present during drop k: min(k, cap); sum over k = 1..drops.
    const double c = std::min(cap, drops);
    const double grain_drops = c * (c + 1) / 2 + (drops - c) * c;
    sphere_steps = grain_drops * per_grain * (steps / std::max(1.0, drops));
    n_max = c * per_grain;
    if (probe) {
      // Pile the cap grains (at most kProbeSpheres, as for the drum) on the plane as a
      // triangle at kHeapSlopeDeg around the drop point, in rows of non-overlapping boxes.
      const double gap = 0.02 * g.size_mean;
      const double c_probe = std::min(c, std::max(1.0, std::floor(kProbeSpheres / per_grain)));
      const double H = std::sqrt(c_probe * grain_area_in_heap(g) * std::tan(kHeapSlopeDeg * std::numbers::pi / 180));
      const double cot = 1.0 / std::tan(kHeapSlopeDeg * std::numbers::pi / 180);
      const double x_lim = std::min(std::fabs(st.plane_lo), st.plane_hi);
      // The pile replaces the first drop and starts just above the tallest plane sphere.
      for (const auto& grain : std::vector(sim.grains().begin(), sim.grains().end())) st.sim.remove_grain(grain.id);
      double y = st.base_y;
      {
        const auto WY = sim.wall_y(), WR = sim.wall_radius();
        for (std::size_t i = 0; i < WY.size(); ++i) y = std::max(y, WY[i] + WR[i]);
      }
      y += gap;
      auto left = static_cast<std::int64_t>(c_probe);
      while (left > 0) {
        const double half_w = std::clamp((H - (y - st.base_y)) * cot, half_extent(g, g.size_max), x_lim);
        double x = -half_w, row_h = 0;
        while (left > 0) {
          const double size = draw_size(st.rng, g);
          const double h = half_extent(g, size);
          if (x + 2 * h > half_w && row_h > 0) break;
          add_grain(st.sim, g, {x + h, y + h}, size, 0.0);
          x += 2 * h + gap;
          row_h = std::max(row_h, 2 * h);
          --left;
        }
        y += row_h + gap;
      }
    }
  }
  if (probe) {
    const double n1 = static_cast<double>(sim.sphere_count());
    const double t1 = n1 > n0 ? seconds_per_step(run) : t0;
    if (!(t1 > 0)) {
      b = t0 / std::max(1.0, n0);  // the packing failed the health check: the first probe alone
    } else if (n1 > 1.5 * n0 && t1 > t0) {
      b = std::max(0.0, (t1 - t0) / (n1 - n0));
      a = std::max(0.0, t0 - b * n0);
    } else {
      b = t1 / std::max(1.0, n1);
    }
    // Memory: the checkpoint of the probe's packing, scaled to the largest packing of the run.
    est.memory_bytes = static_cast<std::size_t>(static_cast<double>(run.checkpoint().size()) * std::max(1.0, n_max) / std::max(1.0, n1) * 3);
  } else {
    a = cost_from->step_seconds;
    b = cost_from->sphere_step_seconds;
    est.memory_bytes = static_cast<std::size_t>(static_cast<double>(run.checkpoint().size()) * std::max(1.0, n_max) / std::max(1.0, n0) * 3);
  }
  est.sim_time = t_end;
  // A cast of a double at or beyond 2^64 is undefined (and reads 0 on x86-64, which would
  // pass the max_steps check): saturate.
  est.steps = steps < 1.8e19 ? static_cast<std::uint64_t>(steps) : std::numeric_limits<std::uint64_t>::max();
  est.spheres = static_cast<std::size_t>(std::llround(steps > 0 ? sphere_steps / steps : 0.0));
  est.step_seconds = a;
  est.sphere_step_seconds = b;
  est.wall_seconds = steps * a + sphere_steps * b;
  return est;
}

}  // namespace granular::scenes
