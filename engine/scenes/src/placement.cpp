// Shared machinery the scenes call: the seeded RNG, grain sizes and placement, rings and
// floors of wall spheres, and per-grain views of the engine state.
#include <algorithm>
#include <cmath>
#include <numbers>
#include <sstream>

#include "granular/scenes/analysis.hpp"
#include "granular/scenes/scene.hpp"

namespace granular::scenes {

using engine::Vec2;

Rng::Rng(std::uint64_t seed) {
  std::uint64_t z = seed;
  for (auto& v : s) {  // splitmix64 seeding
    z += 0x9e3779b97f4a7c15ULL;
    std::uint64_t x = z;
    x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ULL;
    x = (x ^ (x >> 27)) * 0x94d049bb133111ebULL;
    v = x ^ (x >> 31);
  }
}

namespace {
std::uint64_t rotl(std::uint64_t x, int k) { return (x << k) | (x >> (64 - k)); }
}  // namespace

std::uint64_t Rng::next() {
  const std::uint64_t r = rotl(s[1] * 5, 7) * 9, t = s[1] << 17;
  s[2] ^= s[0], s[3] ^= s[1], s[1] ^= s[2], s[0] ^= s[3], s[2] ^= t, s[3] = rotl(s[3], 45);
  return r;
}

double Rng::normal() {
  const double u1 = 1.0 - uniform(), u2 = uniform();
  return std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * std::numbers::pi * u2);
}

double Rng::truncated(double mean, double sd, double lo, double hi) {
  if (!(sd > 0.0)) return std::clamp(mean, lo, hi);
  for (int i = 0; i < 100000; ++i) {
    const double v = mean + sd * normal();
    if (v >= lo && v <= hi) return v;
  }
  return std::clamp(mean, lo, hi);  // unreachable for validated windows
}

std::uint64_t steps_for(double t, double dt) {
  return std::max<std::uint64_t>(1, static_cast<std::uint64_t>(std::llround(t / dt)));
}

std::uint64_t RunCore::steps_for(double t) const { return scenes::steps_for(t, sim.dt()); }

double ratio_of(const GrainSpec& g) { return g.shape > 0.0 ? ratio_from_shape(g.shape, g.shape_branch_above) : g.L_over_r; }

double bound_radius(const GrainSpec& g, double size) {
  return g.model == GrainModel::composite ? size / std::numbers::sqrt2 + size / ratio_of(g) : size;
}

double half_extent(const GrainSpec& g, double size) {
  if (g.model == GrainModel::sphere) return size;
  const double r = size / ratio_of(g), r_m = size / std::numbers::sqrt2 - r;
  const double e = std::max(size / 2 + r, r_m);
  return e * (std::cos(0.1) + std::sin(0.1));
}

std::string fmt_num(double v, int precision) {
  std::ostringstream o;
  o.precision(precision);
  o << v;
  return o.str();
}

double draw_size(Rng& rng, const GrainSpec& g) { return rng.truncated(g.size_mean, g.size_sd, g.size_min, g.size_max); }

std::int64_t add_grain(engine::Simulation& sim, const GrainSpec& g, Vec2 at, double size, double angle, Vec2 v) {
  if (g.model == GrainModel::sphere) return sim.add_sphere_grain(at, v, size, g.density);
  const double x = ratio_of(g);
  const double rho = g.density * (g.fixed_mass ? fixed_mass_density_factor(x) : 1.0);
  return sim.add_composite_grain(at, v, size, size / x, angle, rho);
}

void build_ring(engine::Simulation& sim, Rng& rng, double D, double mean, double rel_sd, int motion,
                const std::atomic<bool>* cancel) {
  const double sd = rel_sd * mean, lo = mean - 2 * sd, hi = mean + 2 * sd;
  std::vector<double> radii, angles;
  double a = 0;
  double prev = rng.truncated(mean, sd, lo, hi);
  radii.push_back(prev);
  angles.push_back(0);
  while (true) {
    if (radii.size() % 1024 == 1) check_cancel(cancel);  // the first time round, then every 1024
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

double build_floor(engine::Simulation& sim, Rng& rng, double length, double mean, double rel_sd,
                   const std::atomic<bool>* cancel) {
  const double sd = rel_sd * mean;
  // Centres at y = r: neighbours touch at horizontal distance 2 sqrt(r_i r_j).
  double x = -length / 2;
  double r_prev = rng.truncated(mean, sd, mean - 2 * sd, mean + 2 * sd);
  double top_sum = 0;
  int n = 0;
  sim.add_wall_sphere({x, r_prev}, r_prev, -1);
  top_sum += 2 * r_prev, ++n;
  while (x < length / 2) {
    if (n % 1024 == 1) check_cancel(cancel);  // the first time round, then every 1024
    const double r = rng.truncated(mean, sd, mean - 2 * sd, mean + 2 * sd);
    x += 2 * std::sqrt(r * r_prev);
    if (x > length / 2 + r) break;
    sim.add_wall_sphere({x, r}, r, -1);
    top_sum += 2 * r, ++n;
    r_prev = r;
  }
  return top_sum / n;
}

GrainState grain_state(const engine::Simulation& sim) {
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

double max_grain_speed(const engine::Simulation& sim) {
  const auto VX = sim.vx(), VY = sim.vy();
  const auto G = sim.grain_of();
  double v2 = 0;
  for (std::size_t i = 0; i < VX.size(); ++i)
    if (i >= G.size() || G[i] >= 0) v2 = std::max(v2, VX[i] * VX[i] + VY[i] * VY[i]);
  return std::sqrt(v2);
}

double kinetic_energy(const engine::Simulation& sim) {
  const auto e = sim.energy();
  return e.kinetic + e.rotational;
}

double grain_top(const engine::Simulation& sim, double floor) {
  const auto Y = sim.y(), R = sim.radius();
  double top = floor;
  for (std::size_t i = 0; i < Y.size(); ++i) top = std::max(top, Y[i] + R[i]);
  return top;
}

}  // namespace granular::scenes
