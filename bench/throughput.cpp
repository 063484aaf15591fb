// `granulard bench throughput [--json] [--max-spheres N] [--min-spheres N] [--seconds S]
//                             [--steps N] [--threads T] [--scene NAME]`
//
// Engine throughput on packings built here (a box of wall spheres twice as wide as high,
// grains on a lattice compressed to the static overlap of the bed, then settled for a
// fixed number of untimed steps), at ~1e3..1e6 spheres on 1 and 2 threads:
//   - frictional disks (Haff-Werner, rotation, velocity Verlet): hexagonal lattice, ~3
//     contacts per sphere at every size,
//   - composite grains (springs, Gear 6): square lattice, grains face to face, ~0.8,
// plus the 300-disk drum of the LAMMPS reference (same parameters, settled 20 s, then
// timed while rotating). Timings are wall clock on a shared machine: noisy. --steps fixes
// the work (for profilers and whole-process timing) instead of the time.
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

#include "granular/bench/bench.hpp"
#include "granular/engine/simulation.hpp"
#include "cli.hpp"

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
  std::size_t reorders = 0;  // renumberings since the packing was built (settling included)
  double sphere_steps_per_s() const { return static_cast<double>(spheres) * static_cast<double>(steps) / seconds; }
  double ns_per_sphere_step() const { return 1e9 / sphere_steps_per_s(); }
};

// Settles a freshly built packing with the walls at rest: untimed, a fixed number of
// steps (a few contact times and one damping time 2/gamma).
// The timed scenes' engine: the kernel a drum uses (moving walls, at rest unless the scene
// turns them), damping 20, and either frictional disks (Haff-Werner, rotating) or
// composite grains (springs).
// --implicit: every packing with implicit_damping at its default safety and the paper's
// damping (gamma = 1.5e4, gamma_sp = gamma_s = 3e4, overdamped), the regime it is for.
bool implicit_scheme = false;

SimulationConfig timed_config(Scheme scheme, bool composite) {
  SimulationConfig c;
  c.integrator.scheme = implicit_scheme ? Scheme::implicit_damping : scheme;
  c.effects.moving_walls = true;
  c.effects.springs = composite;
  if (!composite) c.effects.friction = FrictionModel::haff_werner, c.effects.rotation = true;
  if (implicit_scheme) return c;  // the defaults are the paper's damping
  c.contact.gamma = 20.0;
  (composite ? c.spring.gamma_sp : c.contact.gamma_s) = 20.0;
  return c;
}

void settle(Simulation& s, std::uint64_t steps) {
  s.set_threads(2);
  const auto st = s.advance(steps);
  if (!st.ok) std::fprintf(stderr, "bench: settling ended: %s\n", st.reason.c_str());
}

Result measure(Simulation& s, const std::string& scene, int threads, double seconds_target,
               std::uint64_t fixed_steps, double max_steps = 2e6) {
  s.set_threads(threads);
  // Warm-up (list built, caches hot), then a probe to size the timed run (unless fixed).
  s.advance(5);
  std::uint64_t steps = fixed_steps;
  if (steps == 0) {
    const auto t0 = std::chrono::steady_clock::now();
    s.advance(10);
    const double probe = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() / 10.0;
    steps = static_cast<std::uint64_t>(std::clamp(seconds_target / std::max(probe, 1e-9), 20.0, max_steps));
  }
  const std::size_t rebuilds0 = s.neighbor_rebuilds();
  const auto t0 = std::chrono::steady_clock::now();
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
  r.reorders = s.reorders();
  return r;
}

// Static overlaps at the bottom of the bed, as a fraction of a radius: the stiffness grows
// with the bed's depth so this fraction (and with it the share of closed contacts) is the
// same at every size.
constexpr double kBottomOverlap = 0.02;
// --reorder K: SimulationConfig::reorder_interval of every packing (0 = never, the engine's default).
std::uint64_t reorder_interval = 0;
constexpr double kG = 9.81;

// Frictional disks, radii U(0.999, 1.0), on a hexagonal lattice in a box (twice as wide
// as high) whose floor and side walls are wall spheres on the lattice's own sites, so
// every row is held at both ends and the bed cannot slump (a lattice in a round drum
// slid apart: Haff-Werner friction has no static part). Rows are compressed to the static
// overlap under the weight above: ~3 contacts per sphere at every size.
Simulation sphere_packing(std::size_t n, std::uint64_t settle_steps, bool shuffled) {
  SimulationConfig c = timed_config(Scheme::velocity_verlet, false);
  if (!implicit_scheme) c.integrator.dt = 4e-4;  // as the LAMMPS reference
  c.health.max_overlap_fraction = 1.0;  // a timing run
  c.reorder_interval = reorder_interval;
  const double r_lo = 0.999, r_mean = 0.9995, m = std::numbers::pi * r_mean * r_mean;
  const auto H = static_cast<std::size_t>(std::max(1.0, std::round(std::sqrt(static_cast<double>(n) / 2.0))));
  const std::size_t W = (n + H - 1) / H;
  const std::size_t rows = (n + W - 1) / W;
  // A sphere rests on two below at 60 deg: F = W_above / sqrt(3) per contact.
  c.contact.Y = m * kG * static_cast<double>(rows) / std::sqrt(3.0) / (kBottomOverlap * r_mean);
  const double Y = c.contact.Y;
  // Horizontal contacts carry any uniform load (the side walls hold it): a preload of the
  // radius spread keeps them closed. Diagonal ones carry the weight above and no more (a
  // vertical preload would make the free surface jump and the bed ring).
  const double a = 2.0 * r_lo - 0.002;
  auto dy_below = [&](std::size_t row) {  // from row - 1 (or the floor) to row
    const double F = m * kG * static_cast<double>(rows - row) / std::sqrt(3.0);
    const double ad = 2.0 * r_mean - F / Y;
    return std::sqrt(ad * ad - 0.25 * a * a);
  };
  auto shift = [](long row) { return (row % 2 != 0) ? 0.5 : 0.0; };
  Simulation s(c);
  const double x0 = -0.5 * a * static_cast<double>(W);
  double y = 0.0;
  for (long j = -1; j <= static_cast<long>(W); ++j) s.add_wall_sphere({x0 + (static_cast<double>(j) + 0.5) * a, y}, r_mean);
  std::mt19937_64 rng(1);
  std::uniform_real_distribution<double> U(r_lo, 1.0);
  struct Site { Vec2 p; double r; };
  std::vector<Site> sites;
  for (std::size_t row = 0; sites.size() < n; ++row) {
    y += dy_below(row);
    const double sh = shift(static_cast<long>(row));
    s.add_wall_sphere({x0 + (sh - 1.0) * a, y}, r_mean);
    s.add_wall_sphere({x0 + (sh + static_cast<double>(W)) * a, y}, r_mean);
    for (std::size_t j = 0; j < W && sites.size() < n; ++j) sites.push_back({{x0 + (static_cast<double>(j) + sh) * a, y}, U(rng)});
  }
  if (shuffled) std::shuffle(sites.begin(), sites.end(), rng);
  for (const Site& q : sites) s.add_sphere_grain(q.p, {0.0, 0.0}, q.r, 1.0);
  if (auto err = s.prepare()) std::fprintf(stderr, "bench: %s\n", err->c_str());
  settle(s, settle_steps);
  return s;
}

// Composite grains, L = 3, r = L/4 (extent 4.5), on a square lattice in a box with grains
// face to face (corner against corner, 2 contacts per side: ~0.8 contacts per sphere);
// floor and side walls are wall spheres at the corners of the missing neighbours. Rows
// are compressed to the static overlap under the weight above, as for the disks. These
// frictionless stacks hold ~0.8 for ~1500 steps, then columns start to buckle (a
// brick-laid variant lost its contacts sooner): each row gets a fresh packing.
Simulation composite_packing(std::size_t n_spheres, std::uint64_t settle_steps, bool shuffled) {
  SimulationConfig c = timed_config(Scheme::gear6, true);
  c.health.max_overlap_fraction = 1.0;  // a timing run
  c.reorder_interval = reorder_interval;
  const std::size_t grains = std::max<std::size_t>(1, n_spheres / 5);
  const double L = 3.0, rc = 0.75, rm = L / std::numbers::sqrt2 - rc, extent = L + 2.0 * rc, h = 0.5 * L;
  const double mg = std::numbers::pi * (4.0 * rc * rc + rm * rm) * kG;
  const auto H = static_cast<std::size_t>(std::max(1.0, std::round(std::sqrt(static_cast<double>(grains) / 2.0))));
  const std::size_t W = (grains + H - 1) / H;
  const std::size_t rows = (grains + W - 1) / W;
  // A grain rests on two corner contacts: F = W_above / 2 per contact.
  c.contact.Y = mg * static_cast<double>(rows) / 2.0 / (kBottomOverlap * rc);
  c.spring.alpha = c.contact.Y;
  const double Y = c.contact.Y;
  const double a = extent - 0.002;  // horizontal: held by the side walls
  auto dy_below = [&](std::size_t row) {
    // Contact overlap and the squeeze of the two vertical edge springs below it.
    const double F = mg * static_cast<double>(rows - row) / 2.0;
    return extent - F / Y - F / c.spring.alpha;
  };
  Simulation s(c);
  const double x0 = -0.5 * a * static_cast<double>(W - 1);
  double y = -h;  // top corners of the missing row -1
  for (long j = -1; j <= static_cast<long>(W); ++j)
    for (double cx : {-h, h}) s.add_wall_sphere({x0 + static_cast<double>(j) * a + cx, y}, rc);
  y = -extent + h;
  std::vector<Vec2> sites;
  for (std::size_t row = 0; sites.size() < grains; ++row) {
    y += dy_below(row);
    for (double cy : {-h, h}) {
      s.add_wall_sphere({x0 - a + h, y + cy}, rc);
      s.add_wall_sphere({x0 + static_cast<double>(W) * a - h, y + cy}, rc);
    }
    for (std::size_t j = 0; j < W && sites.size() < grains; ++j) sites.push_back({x0 + static_cast<double>(j) * a, y});
  }
  if (shuffled) std::shuffle(sites.begin(), sites.end(), std::mt19937_64(1));
  for (const Vec2& q : sites) s.add_composite_grain(q, {0.0, 0.0}, L, rc, 0.0, 1.0);
  if (auto err = s.prepare()) std::fprintf(stderr, "bench: %s\n", err->c_str());
  settle(s, settle_steps);
  return s;
}

// The LAMMPS reference drum (reference/lammps_drum/README.md): 300 disks, radii N(1, 0.2)
// truncated to [0.6, 1.4] by redrawing, drum diameter 60 of touching wall disks from the
// same law, Y = 1e4, gamma = 20, Haff-Werner gamma_t = 20, mu = 0.5, dt = 4e-4, settled
// 20 s at rest, timed while rotating clockwise at 0.02.
Simulation lammps_drum() {
  SimulationConfig c = timed_config(Scheme::velocity_verlet, false);
  c.integrator.dt = 4e-4;
  c.contact.Y = 1e4;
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
  double max_spheres = 1e6, min_spheres = 1e3, seconds = 1.0;
  std::uint64_t fixed_steps = 0, settle_steps = 400;
  int only_threads = 0;
  bool shuffled = false;
  std::string only_scene;
  auto usage = [](std::FILE* f) {
    std::fprintf(f,
                 "usage: granulard bench throughput [--json] [--max-spheres N (1e6)] [--min-spheres N (1e3)]\n"
                 "         [--seconds S (1.0)] [--steps N] [--settle N (400)] [--threads T] [--scene NAME]\n"
                 "  sphere-steps per second of boxed lattice packings of frictional disks (velocity Verlet) and\n"
                 "  composite grains (Gear 6), N = 1e3 .. max spheres by decades, on 1 and 2 threads.\n"
                 "  Packings are built at their static overlap and settled --settle untimed steps.\n"
                 "  --steps N times exactly N steps per row instead of about S seconds (fixed work,\n"
                 "  for profilers and whole-process timing); --threads T runs only T threads;\n"
                 "  --scene lammps_drum_300 | frictional_spheres | composite_grains runs only that scene.\n"
                 "  --order shuffled numbers the grains in random order (same sites): the memory order a\n"
                 "  well-mixed drum tends to, against the lattice order of the default (--order lattice).\n"
                 "  --reorder K renumbers the grains by cell every K steps (engine reorder_interval).\n"
                 "  --implicit: both packings with implicit_damping and the paper's damping instead\n"
                 "  (gamma = 1.5e4, gamma_sp = gamma_s = 3e4), at its default safety.\n");
  };
  auto count = [](std::uint64_t& into) {
    return [&into](const char* v) { return into = static_cast<std::uint64_t>(std::max(0.0, std::atof(v))), true; };
  };
  auto real = [](double& into) { return [&into](const char* v) { return into = std::atof(v), true; }; };
  if (auto stop = parse_cli(argc, argv, "throughput",
                            {{"--json", [&](const char*) { return json = true; }, true},
                             {"--max-spheres", real(max_spheres)},
                             {"--min-spheres", real(min_spheres)},
                             {"--seconds", real(seconds)},
                             {"--steps", count(fixed_steps)},
                             {"--settle", count(settle_steps)},
                             {"--threads", [&](const char* v) { return only_threads = std::atoi(v), true; }},
                             {"--scene", [&](const char* v) { return only_scene = v, true; }},
                             {"--order",
                              [&](const char* v) {
                                shuffled = std::strcmp(v, "shuffled") == 0;
                                return shuffled || std::strcmp(v, "lattice") == 0;
                              }},
                             {"--reorder", count(reorder_interval)},
                             {"--implicit", [&](const char*) { return implicit_scheme = true; }, true}},
                            usage))
    return *stop;
  if (!only_scene.empty() && only_scene != "lammps_drum_300" && only_scene != "frictional_spheres" &&
      only_scene != "composite_grains") {
    std::fprintf(stderr, "granulard bench throughput: unknown scene '%s'\n", only_scene.c_str());
    usage(stderr);
    return 2;
  }
  auto wanted = [&](const char* scene) { return only_scene.empty() || only_scene == scene; };
  std::vector<int> thread_counts{1, 2};
  if (only_threads > 0) thread_counts = {only_threads};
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
  if (wanted("lammps_drum_300")) {
    Simulation s = lammps_drum();
    report(measure(s, "lammps_drum_300", only_threads > 0 ? only_threads : 1, seconds, fixed_steps));  // too small to split
  }
  for (double n = min_spheres; n <= max_spheres * 1.0001; n *= 10.0) {
    if (wanted("frictional_spheres")) {
      Simulation s = sphere_packing(static_cast<std::size_t>(n), settle_steps, shuffled);
      for (int t : thread_counts) report(measure(s, "frictional_spheres", t, seconds, fixed_steps));
    }
    if (wanted("composite_grains"))
      for (int t : thread_counts) {
        // A fresh packing per row, timed at most 1000 steps: the frictionless stacks start to
        // buckle ~1500 steps after they are built.
        Simulation s = composite_packing(static_cast<std::size_t>(n), settle_steps, shuffled);
        report(measure(s, "composite_grains", t, seconds, fixed_steps, 1000.0));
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
                     {"neighbor_rebuilds", r.rebuilds},
                     {"reorders", r.reorders}});
    std::printf("%s\n", nlohmann::json{{"benchmark", "throughput"},
                                       {"engine", std::string(engine::engine_version())},
                                       {"note", "wall-clock timings on a shared machine"},
                                       {"order", shuffled ? "shuffled" : "lattice"},
                                       {"reorder_interval", reorder_interval},
                                       {"results", out}}
                            .dump(2)
                            .c_str());
  }
  return 0;
}

}  // namespace granular::bench
