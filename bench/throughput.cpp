// `granulard bench throughput [--json] [--max-spheres N] [--seconds S]`
//
// Engine throughput on settled drum-like packings built here (a half-filled drum of
// wall spheres, grains on a slightly compressed lattice so contacts are closed from the
// first step), at ~1e3..1e6 spheres on 1 and 2 threads:
//   - frictional disks (Haff-Werner, rotation, velocity Verlet),
//   - composite grains (springs, Gear 6),
// plus the 300-disk drum of the LAMMPS reference (same parameters, settled 20 s, then
// timed while rotating). Timings are wall clock on a shared machine: noisy.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <numbers>
#include <random>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "bench.hpp"
#include "granular/engine/simulation.hpp"

namespace granular::bench {

namespace {

using engine::FrictionModel;
using engine::Scheme;
using engine::Simulation;
using engine::SimulationConfig;
using engine::Vec2;

struct Result {
  std::string scene;
  std::string integrator;
  std::size_t spheres = 0;       // grain spheres (walls not counted)
  std::size_t wall_spheres = 0;
  int threads = 1;
  std::uint64_t steps = 0;
  double seconds = 0.0;      // wall clock
  double cpu_seconds = 0.0;  // process CPU time (all threads): less sensitive to other load
  double contacts_per_sphere = 0.0;  // contacts between different bodies / grain spheres
  std::size_t rebuilds = 0;
  double sphere_steps_per_s() const { return static_cast<double>(spheres) * static_cast<double>(steps) / seconds; }
  double ns_per_sphere_step() const { return 1e9 / sphere_steps_per_s(); }
};

void add_drum_ring(Simulation& s, double R, double rw, int motion) {
  const int count = static_cast<int>(std::ceil(std::numbers::pi * (R + rw) / rw));
  for (int k = 0; k < count; ++k) {
    const double a = 2.0 * std::numbers::pi * k / count;
    s.add_wall_sphere({(R + rw) * std::cos(a), (R + rw) * std::sin(a)}, rw, motion);
  }
}

// Lattice sites (spacing a, hexagonal rows) filling the lower half of a drum of radius R,
// row by row from the bottom, so consecutive spheres are neighbours in memory.
std::vector<Vec2> half_drum_sites(std::size_t n, double a, double margin, double& R_out) {
  const double area_per_site = std::sqrt(3.0) / 2.0 * a * a;
  double R = std::sqrt(2.0 * static_cast<double>(n) * area_per_site / std::numbers::pi) * 1.08 + margin;
  for (;;) {
    std::vector<Vec2> sites;
    const double dy = std::sqrt(3.0) / 2.0 * a;
    for (int row = 0; sites.size() < n; ++row) {
      const double y = -R + margin + dy * row;
      if (y > R - margin) break;
      const double half = std::sqrt(std::max(0.0, (R - margin) * (R - margin) - y * y));
      for (double x = -half + (row % 2) * 0.5 * a; x <= half && sites.size() < n; x += a) sites.push_back({x, y});
    }
    if (sites.size() >= n) {
      R_out = R;
      return sites;
    }
    R *= 1.05;
  }
}

Result measure(Simulation& s, const std::string& scene, int threads, double seconds_target) {
  s.set_threads(threads);
  // Warm-up (list built, caches hot), then a probe to size the timed run.
  s.advance(5);
  auto t0 = std::chrono::steady_clock::now();
  s.advance(10);
  double probe = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() / 10.0;
  const auto steps = static_cast<std::uint64_t>(std::clamp(seconds_target / std::max(probe, 1e-9), 20.0, 2e6));
  const std::size_t rebuilds0 = s.neighbor_rebuilds();
  t0 = std::chrono::steady_clock::now();
  const std::clock_t c0 = std::clock();
  const std::uint64_t step0 = s.step_count();
  const auto st = s.advance(steps);
  const double cpu = static_cast<double>(std::clock() - c0) / CLOCKS_PER_SEC;
  const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  if (!st.ok) std::fprintf(stderr, "bench %s: run ended: %s\n", scene.c_str(), st.reason.c_str());
  Result r;
  r.scene = scene;
  r.integrator = std::string(engine::scheme_name(s.config().integrator.scheme));
  r.spheres = s.sphere_count();
  r.wall_spheres = s.wall_sphere_count();
  r.threads = threads;
  r.steps = s.step_count() - step0;  // steps actually run (a health stop ends early)
  r.seconds = secs;
  r.cpu_seconds = cpu;
  r.contacts_per_sphere = static_cast<double>(s.contact_count()) / static_cast<double>(s.sphere_count());
  r.rebuilds = s.neighbor_rebuilds() - rebuilds0;
  return r;
}

// Frictional disks, radii U(0.95, 1.0) on a lattice of spacing 1.96: contacts closed.
Simulation sphere_packing(std::size_t n) {
  SimulationConfig c;
  c.integrator.scheme = Scheme::velocity_verlet;
  c.effects.friction = FrictionModel::haff_werner;
  c.effects.rotation = true;
  c.effects.moving_walls = true;
  c.contact.gamma = 20.0;
  c.contact.gamma_s = 20.0;
  c.integrator.dt = 4e-4;  // as the LAMMPS reference
  c.health.max_overlap_fraction = 1.0;  // a timing run: the lattice start may jolt
  double R = 0.0;
  const auto sites = half_drum_sites(n, 1.96, 1.0, R);
  // Stiffness grows with the depth of the bed so the static overlap at the bottom stays
  // ~2% of a radius (the paper's Y = 1e4 would let a 1e6-sphere bed sink into itself).
  c.contact.Y = std::max(1e4, 1000.0 * R / 1.7);
  Simulation s(c);
  const int motion = s.add_wall_motion({{0.0, 0.0}, -0.002});
  add_drum_ring(s, R, 1.0, motion);
  std::mt19937_64 rng(1);
  std::uniform_real_distribution<double> U(0.95, 1.0);
  for (const Vec2& p : sites) s.add_sphere_grain(p, {0.0, 0.0}, U(rng), 1.0);
  if (auto err = s.prepare()) std::fprintf(stderr, "bench: %s\n", err->c_str());
  return s;
}

// Composite grains, L = 3, r = L/4, on a square lattice of spacing 4.45 (extent 4.5).
Simulation composite_packing(std::size_t n_spheres) {
  SimulationConfig c;
  c.integrator.scheme = Scheme::gear6;
  c.effects.springs = true;
  c.effects.moving_walls = true;
  c.contact.gamma = 20.0;
  c.spring.gamma_sp = 20.0;
  c.health.max_overlap_fraction = 1.0;  // a timing run: the lattice start may jolt
  const std::size_t grains = n_spheres / 5;
  const double a = 4.45;
  double R = std::sqrt(2.0 * static_cast<double>(grains) * a * a / std::numbers::pi) * 1.1 + 3.0;
  std::vector<Vec2> sites;
  for (;;) {
    sites.clear();
    for (double y = -R + 3.0; y < R - 3.0 && sites.size() < grains; y += a) {
      const double half = std::sqrt(std::max(0.0, (R - 3.2) * (R - 3.2) - y * y)) - 2.3;
      for (double x = -half; x <= half && sites.size() < grains; x += a) sites.push_back({x, y});
    }
    if (sites.size() >= grains) break;
    R *= 1.05;
  }
  // Static overlaps ~5% of r at the bottom of the bed (see sphere_packing).
  c.contact.Y = std::max(1e4, 1300.0 * R / a);
  c.spring.alpha = c.contact.Y;
  Simulation s(c);
  const int motion = s.add_wall_motion({{0.0, 0.0}, -0.002});
  add_drum_ring(s, R, 1.0, motion);
  for (const Vec2& p : sites) s.add_composite_grain(p, {0.0, 0.0}, 3.0, 0.75, 0.0, 1.0);
  if (auto err = s.prepare()) std::fprintf(stderr, "bench: %s\n", err->c_str());
  return s;
}

// The LAMMPS reference drum (reference/lammps_drum/README.md): 300 disks, radii N(1, 0.2)
// truncated to [0.6, 1.4] by redrawing, drum diameter 60 of touching wall disks from the
// same law, Y = 1e4, gamma = 20, Haff-Werner gamma_t = 20, mu = 0.5, dt = 4e-4, settled
// 20 s at rest, timed while rotating clockwise at 0.02.
Simulation lammps_drum() {
  SimulationConfig c;
  c.integrator.scheme = Scheme::velocity_verlet;
  c.integrator.dt = 4e-4;
  c.effects.friction = FrictionModel::haff_werner;
  c.effects.rotation = true;
  c.effects.moving_walls = true;
  c.contact.Y = 1e4;
  c.contact.gamma = 20.0;
  c.contact.gamma_s = 20.0;
  c.contact.mu = 0.5;
  Simulation s(c);
  std::mt19937_64 rng(1);
  std::normal_distribution<double> N(1.0, 0.2);
  auto draw = [&] {
    for (;;) {
      const double r = N(rng);
      if (r >= 0.6 && r <= 1.4) return r;
    }
  };
  const double R = 30.0;
  const int motion = s.add_wall_motion({{0.0, 0.0}, 0.0});
  // Ring of touching wall disks with random radii around the inner circle R.
  double phi = 0.0;
  double r_prev = draw();
  const double phi0 = r_prev / (R + r_prev);
  while (true) {
    const double rw = r_prev;
    s.add_wall_sphere({(R + rw) * std::cos(phi), (R + rw) * std::sin(phi)}, rw, motion);
    const double r_next = draw();
    phi += (rw + r_next) / (R + 0.5 * (rw + r_next));
    if (phi > 2.0 * std::numbers::pi - phi0) break;
    r_prev = r_next;
  }
  // 300 grains on a loose lattice (spacing 2.9 > the largest diameter 2.8) from the bottom.
  int placed = 0;
  for (double y = -R + 1.6; placed < 300 && y < R - 1.6; y += 2.9) {
    const double half = std::sqrt((R - 1.6) * (R - 1.6) - y * y);
    for (double x = -half; placed < 300 && x <= half; x += 2.9) {
      s.add_sphere_grain({x, y}, {0.0, 0.0}, draw(), 1.0);
      ++placed;
    }
  }
  if (auto err = s.prepare()) std::fprintf(stderr, "bench: %s\n", err->c_str());
  s.advance(static_cast<std::uint64_t>(20.0 / 4e-4));  // settle at rest
  s.set_wall_omega(motion, -0.02);
  return s;
}

}  // namespace

int bench_throughput(int argc, char** argv) {
  bool json = false;
  double max_spheres = 1e6, seconds = 1.0;
  for (int i = 1; i < argc; ++i) {
    if (std::strcmp(argv[i], "--json") == 0) {
      json = true;
    } else if (std::strcmp(argv[i], "--max-spheres") == 0 && i + 1 < argc) {
      max_spheres = std::atof(argv[++i]);
    } else if (std::strcmp(argv[i], "--seconds") == 0 && i + 1 < argc) {
      seconds = std::atof(argv[++i]);
    } else {
      const bool help = std::strcmp(argv[i], "--help") == 0 || std::strcmp(argv[i], "-h") == 0;
      if (!help) std::fprintf(stderr, "granulard bench throughput: unknown option '%s'\n", argv[i]);
      std::fprintf(help ? stdout : stderr,
                   "usage: granulard bench throughput [--json] [--max-spheres N (1e6)] [--seconds S (1.0)]\n"
                   "  sphere-steps per second of drum packings of frictional disks (velocity Verlet) and\n"
                   "  composite grains (Gear 6), 1e3 .. N spheres, on 1 and 2 threads.\n");
      return help ? 0 : 2;
    }
  }
  std::vector<Result> results;
  auto report = [&](const Result& r) {
    results.push_back(r);
    if (!json)
      std::printf("%-20s %-16s spheres %8zu threads %d  %.3g sphere-steps/s  %.1f ns/sphere-step  "
                  "(%.3g per CPU-s)  %.2f contacts/sphere\n",
                  r.scene.c_str(), r.integrator.c_str(), r.spheres, r.threads, r.sphere_steps_per_s(),
                  r.ns_per_sphere_step(), static_cast<double>(r.spheres) * static_cast<double>(r.steps) / r.cpu_seconds,
                  r.contacts_per_sphere);
    std::fflush(stdout);
  };
  {
    Simulation s = lammps_drum();
    report(measure(s, "lammps_drum_300", 1, seconds));
  }
  for (double n = 1e3; n <= max_spheres * 1.0001; n *= 10.0) {
    {
      Simulation s = sphere_packing(static_cast<std::size_t>(n));
      for (int t : {1, 2}) report(measure(s, "frictional_spheres", t, seconds));
    }
    {
      Simulation s = composite_packing(static_cast<std::size_t>(n));
      for (int t : {1, 2}) report(measure(s, "composite_grains", t, seconds));
    }
  }
  if (json) {
    nlohmann::json out = nlohmann::json::array();
    for (const Result& r : results)
      out.push_back({{"scene", r.scene},
                     {"integrator", r.integrator},
                     {"spheres", r.spheres},
                     {"wall_spheres", r.wall_spheres},
                     {"threads", r.threads},
                     {"steps", r.steps},
                     {"seconds", r.seconds},
                     {"cpu_seconds", r.cpu_seconds},
                     {"sphere_steps_per_cpu_s", static_cast<double>(r.spheres) * static_cast<double>(r.steps) / r.cpu_seconds},
                     {"sphere_steps_per_s", r.sphere_steps_per_s()},
                     {"ns_per_sphere_step", r.ns_per_sphere_step()},
                     {"contacts_per_sphere", r.contacts_per_sphere},
                     {"neighbor_rebuilds", r.rebuilds}});
    std::printf("%s\n", nlohmann::json{{"benchmark", "throughput"},
                                       {"engine", std::string(engine::engine_version())},
                                       {"note", "wall-clock timings on a shared machine"},
                                       {"results", out}}
                            .dump(2)
                            .c_str());
  }
  return 0;
}

}  // namespace granular::bench
