// `granulard bench peers [--json] [--seeds N] [--scene NAME] [--lmp PATH] [--keep DIR]
//                        [--cpu N | --no-pin]`
//
// granulard against LAMMPS on the same scene, run by this command: it builds a drum
// (geometry, radii and wall ring from a seed), writes it as a LAMMPS data file with an
// input that has the same force law, damping, dt, settling and turning protocol, runs
// Debian's `lmp` on it, runs the engine on the identical initial state, and prints both
// rates, their ratio and the two mean slopes Theta. Both are timed the same way: the wall
// time of the stepping loops only (LAMMPS's "Loop time" of its two runs, the engine's
// advance() calls), settling and turning together, one core each. Seeds alternate the two
// codes (LAMMPS, then granulard, per seed), so every seed is one timed pair; ratios are
// medians over the pairs. The slopes must agree within their scatter over the seeds, or
// the speed comparison is void (a different scene would be timed). The command pins itself
// to one CPU before it starts either code (lmp inherits the mask through fork and exec), so
// both run on the same core: on this 2-core VM unpinned pairs put the two codes in different
// machine states.
#include <algorithm>
#include <chrono>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <numbers>
#include <optional>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include <sched.h>
#include <unistd.h>

#include <nlohmann/json.hpp>

#include "granular/bench/bench.hpp"
#include "granular/engine/simulation.hpp"
#include "granular/scenes/analysis.hpp"
#include "cli.hpp"

namespace granular::bench {

namespace {

namespace fs = std::filesystem;
using engine::FrictionModel;

// The LAMMPS reference drum's material and protocol (reference/lammps_drum/README.md):
// Y = 1e4, gamma = gamma_t = 20, mu = 0.5, Cundall-Strack k_t = 2/7 Y, dt = 4e-4, g = 9.81,
// radii N(1, 0.2) truncated to [0.6, 1.4], 2D density 1, Omega = 0.02 clockwise.
constexpr double kY = 1e4, kGamma = 20.0, kMu = 0.5, kDt = 4e-4, kG = 9.81, kOmega = 0.02;
constexpr double kKt = 2.0 / 7.0 * kY;
constexpr double kRmin = 0.6, kRmax = 1.4;
// Both codes rebuild their neighbour lists when a sphere has moved half the skin; the
// engine's skin is 0.2 of the mean radius (pair_list.cpp), LAMMPS gets the same 0.2.
constexpr double kSkin = 0.2;
// Wall disks are of infinite mass in the engine's contacts; LAMMPS gets walls 1e12 times
// denser than grains, which changes m_eff by 1e-12 relative.
constexpr double kWallDensity = 1e12;
constexpr std::uint64_t kSampleEvery = 250;  // Theta every 0.1 T in both codes

struct Scene {
  const char* name;
  int grains;
  double diameter;
  FrictionModel friction;
  double settle_time, turn_time;  // T
  double ramp_time;  // T: g grows linearly from 0 over the first ramp_time of settling (0: at once)
};

// The 300-disk drums keep the reference's protocol, g at once. The 5000-disk bed (~120 L
// deep, Y = 1e4) released under full g fell into its own compression and overshot to about
// twice its static strain (a seed stopped at the 0.95 overlap bound): its compression wave
// crosses it in ~1 T (c ~ 2 r sqrt(Y/m) ~ 110 L/T), so its slowest mode has a period of
// ~4 H / c ~ 4.3 T. A linear ramp over t_r leaves that mode at most P / (pi t_r) of the static
// strain (undamped): 0.14 at t_r = 10 T, the first half of the settling; the second half
// settles at full g.
constexpr Scene kScenes[] = {
    {"drum300_haff_werner", 300, 60.0, FrictionModel::haff_werner, 20.0, 60.0, 0.0},
    {"drum300_cundall_strack", 300, 60.0, FrictionModel::cundall_strack, 20.0, 60.0, 0.0},
    {"drum5000_haff_werner", 5000, 200.0, FrictionModel::haff_werner, 20.0, 10.0, 10.0},
    {"drum5000_cundall_strack", 5000, 200.0, FrictionModel::cundall_strack, 20.0, 10.0, 10.0},
};
// The engine's largest overlap is sampled every this many steps (0.01 T) while settling.
constexpr std::uint64_t kOverlapEvery = 25;

struct Disk {
  double x, y, r;
};

struct Geometry {
  std::vector<Disk> walls, grains;
};

/// The wall ring (touching disks outside the circle of radius D/2) and the grains packed in
/// rows from the bottom, radii drawn per seed. Returns nothing when the grains do not fit.
std::optional<Geometry> build_geometry(const Scene& sc, std::uint64_t seed) {
  Geometry g;
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> N(1.0, 0.2);
  auto draw = [&] {
    for (;;)
      if (const double r = N(rng); r >= kRmin && r <= kRmax) return r;
  };
  const double R = sc.diameter / 2;
  // Rings of touching wall disks, closed: disks are added until the angle of their steps
  // (with the one from the last back to the first) reaches 2 pi, then every step is scaled
  // by 2 pi / total <= 1, so neighbours touch or overlap slightly and no gap is left where
  // the ring closes.
  auto ring = [&](double inner) {
    auto step = [&](double a, double b) { return (a + b) / (inner + 0.5 * (a + b)); };
    std::vector<double> radii{draw()};
    double total = 0.0;
    for (;;) {
      const double r = draw();
      if (total + step(radii.back(), r) + step(r, radii.front()) >= 2.0 * std::numbers::pi) {
        total += step(radii.back(), radii.front());
        break;
      }
      total += step(radii.back(), r);
      radii.push_back(r);
    }
    double phi = 0.0;
    for (std::size_t k = 0; k < radii.size(); ++k) {
      g.walls.push_back({(inner + radii[k]) * std::cos(phi), (inner + radii[k]) * std::sin(phi), radii[k]});
      if (k + 1 < radii.size()) phi += step(radii[k], radii[k + 1]) * 2.0 * std::numbers::pi / total;
    }
  };
  ring(R);
  // A second ring behind the cusps of the first: under the 5000-disk bed (Y = 1e4) force
  // chains pressed a small grain through two touching wall disks of a single ring, in both
  // codes (LAMMPS: "Lost atoms"). The 300-disk drum keeps the single ring of the reference.
  if (sc.grains > 1000) ring(R + 1.6 * kRmax);
  // Rows from the bottom, sqrt(3) r_max + 0.03 apart, each disk at the first x (in steps
  // of 0.02) where it keeps a gap of kGap to its left neighbour and to the row below: a
  // near-hexagonal start, so grains fall at most a few diameters while settling (from a
  // loose lattice filling D = 200, impacts at ~40 L/T pressed overlaps past half a radius).
  constexpr double kGap = 0.05;
  const double row = std::sqrt(3.0) * kRmax + 0.03, inner = R - kGap;
  std::vector<Disk> below, current;
  auto free_of = [&](double x, double y, double r, const std::vector<Disk>& others) {
    for (const Disk& o : others)
      if (std::hypot(o.x - x, o.y - y) < o.r + r + kGap) return false;
    return true;
  };
  for (double y = -inner + kRmax; static_cast<int>(g.grains.size()) < sc.grains && y < inner - kRmax; y += row) {
    current.clear();
    double r = draw();
    const double half = std::sqrt(std::max(0.0, (inner - r) * (inner - r) - y * y));
    double x = -half;
    while (static_cast<int>(g.grains.size()) < sc.grains && x <= half) {
      if (!free_of(x, y, r, below) || (!current.empty() && !free_of(x, y, r, {current.back()}))) {
        x += 0.02;
        continue;
      }
      if (std::hypot(x, y) > inner - r) break;
      current.push_back({x, y, r});
      g.grains.push_back(current.back());
      const double next = draw();
      x += r + next + kGap;
      r = next;
    }
    below = current;
  }
  if (static_cast<int>(g.grains.size()) < sc.grains) return std::nullopt;
  return g;
}

struct Run {
  double loop_seconds = 0;
  std::uint64_t steps = 0;
  std::uint64_t neighbor_builds = 0;
  double max_overlap = NAN;  // largest overlap / smaller radius seen (engine only)
  // Largest overlap / smaller radius at the end of settling and at the end of turning (both codes).
  double overlap_settled = NAN, overlap_end = NAN;
  std::vector<double> theta_t, theta_deg;  // during turning, t from the start of rotation
  std::string error;
  double rate(int grains) const { return grains * static_cast<double>(steps) / loop_seconds; }
  /// Mean Theta over the second half of the turning, as the LAMMPS reference reports it.
  double theta_mean(double turn_time) const {
    double s = 0;
    int n = 0;
    for (std::size_t i = 0; i < theta_t.size(); ++i)
      if (theta_t[i] > 0.5 * turn_time + 1e-9) s += theta_deg[i], ++n;
    return n ? s / n : NAN;
  }
};

/// Theta (deg): the angle between -y and the line from the drum centre to the grains'
/// centre of mass, positive towards -x (the side a clockwise drum lifts).
double theta_deg(double cx, double cy) { return std::atan2(-cx, -cy) * 180.0 / std::numbers::pi; }

Run run_granulard(const Scene& sc, const Geometry& g) {
  engine::SimulationConfig c;
  c.integrator.scheme = engine::Scheme::velocity_verlet;
  c.integrator.dt = kDt;
  c.effects.friction = sc.friction;
  c.effects.rotation = true;
  c.effects.moving_walls = true;
  c.gravity = {0.0, -kG};
  c.gravity_ramp = sc.ramp_time;
  c.contact.Y = kY;
  c.contact.gamma = kGamma;
  c.contact.gamma_s = kGamma;
  c.contact.mu = kMu;
  c.contact.k_t = kKt;
  c.threads = 1;
  // At Y = 1e4 the bed of the 5000-disk drum presses its bottom contacts to ~0.25 of a
  // radius at rest and ~0.5 while it settles (underdamped, zeta ~0.1): LAMMPS has no such
  // check, so the engine's health stop is moved out of the way, as in bench throughput.
  c.health.max_overlap_fraction = 0.95;
  engine::Simulation s(c);
  const int motion = s.add_wall_motion({{0.0, 0.0}, 0.0});
  for (const Disk& d : g.walls) s.add_wall_sphere({d.x, d.y}, d.r, motion);
  for (const Disk& d : g.grains) s.add_sphere_grain({d.x, d.y}, {0.0, 0.0}, d.r, 1.0);
  Run out;
  if (auto err = s.prepare()) {
    out.error = *err;
    return out;
  }
  auto timed = [&](std::uint64_t steps) {
    const std::uint64_t step0 = s.step_count();
    const auto t0 = std::chrono::steady_clock::now();
    const auto st = s.advance(steps);
    out.loop_seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    out.steps += s.step_count() - step0;  // a health stop ends early
    if (!st.ok && out.error.empty()) out.error = st.reason;
    out.max_overlap = std::isnan(out.max_overlap) ? s.max_overlap_fraction()
                                                  : std::max(out.max_overlap, s.max_overlap_fraction());
  };
  const auto settle = static_cast<std::uint64_t>(std::llround(sc.settle_time / kDt));
  const auto turn = static_cast<std::uint64_t>(std::llround(sc.turn_time / kDt));
  for (std::uint64_t done = 0; done < settle && out.error.empty(); done += kOverlapEvery)
    timed(std::min(kOverlapEvery, settle - done));
  if (out.error.empty()) out.overlap_settled = s.max_overlap_fraction();  // the last step's
  s.set_wall_omega(motion, -kOmega);
  for (std::uint64_t done = 0; done < turn && out.error.empty();) {
    const std::uint64_t chunk = std::min(kSampleEvery, turn - done);
    timed(chunk);
    done += chunk;
    double cx = 0, cy = 0, M = 0;
    const auto xs = s.x(), ys = s.y(), ms = s.mass();
    for (std::size_t i = 0; i < xs.size(); ++i) cx += ms[i] * xs[i], cy += ms[i] * ys[i], M += ms[i];
    out.theta_t.push_back(static_cast<double>(done) * kDt);
    out.theta_deg.push_back(theta_deg(cx / M, cy / M));
  }
  if (out.error.empty()) out.overlap_end = s.max_overlap_fraction();
  out.neighbor_builds = s.neighbor_rebuilds();
  return out;
}

// The overlaps after each run, outside the Loop time: every pair within the force cutoff with
// its atom ids and distance (the radii are the data file's), as a local dump written by the
// setup of a `run 0` (write_dump after a run refuses computes that are not current). That
// setup recomputes the forces of the same state and advances nothing (gran/hooke/history does
// not update its springs in a setup): the Theta series of seeds 1-3 of the 300-disk drum were
// identical to the last digit with and without it. The Theta print is removed before the last
// one, which would repeat the last sample. Sampled as often as the engine's (every 25 steps)
// the dump would write ~1e4 pairs each time inside the Loop time (LAMMPS has no per-pair
// overlap to reduce to a maximum).
std::string overlap_dump(const char* file) {
  return std::string("compute ovd all pair/local dist\ncompute ovp all property/local patom1 patom2\n") +
         "dump ov all local 1 " + file + " c_ovp[1] c_ovp[2] c_ovd\nrun 0\nundump ov\nuncompute ovd\nuncompute ovp\n";
}

void write_lammps(const Scene& sc, const Geometry& g, std::uint64_t seed, const fs::path& dir) {
  const double box = sc.diameter / 2 + 2 * kRmax + 1;
  std::ofstream data(dir / "drum.data");
  data.precision(17);
  data << "granulard bench peers: " << sc.name << " seed " << seed << "\n\n"
       << g.grains.size() + g.walls.size() << " atoms\n2 atom types\n\n"
       << -box << ' ' << box << " xlo xhi\n" << -box << ' ' << box << " ylo yhi\n-0.5 0.5 zlo zhi\n\n"
       << "Atoms # sphere\n\n";
  // atom_style sphere: id type diameter density x y z. read_data takes the density per
  // volume even in 2D (LAMMPS 29 Sep 2021): the input sets it per area with density/disc.
  std::size_t id = 1;
  for (const Disk& d : g.grains) data << id++ << " 1 " << 2 * d.r << " 1 " << d.x << ' ' << d.y << " 0\n";
  for (const Disk& d : g.walls) data << id++ << " 2 " << 2 * d.r << ' ' << kWallDensity << ' ' << d.x << ' ' << d.y << " 0\n";
  const auto settle = std::llround(sc.settle_time / kDt), turn = std::llround(sc.turn_time / kDt);
  std::ofstream in(dir / "in.drum");
  in.precision(17);
  in << "# granulard bench peers: " << sc.name << " seed " << seed << " (generated)\n"
     << "dimension 2\nunits lj\natom_style sphere\nboundary f f p\nnewton off\ncomm_modify vel yes\n"
     << "read_data drum.data\n"
     << "set type 1 density/disc 1\nset type 2 density/disc " << kWallDensity << "\n"
     << "neighbor " << kSkin << " bin\nneigh_modify delay 0 every 1 check yes\n";
  // gran/hooke: F_n = Y xi - gamma m_eff v_n, F_t = -min(mu |F_n|, gamma_t m_eff |v_t|)
  // (Haff-Werner); gran/hooke/history adds the tangential spring k_t (Cundall-Strack).
  // dampflag 1: the tangential damping is on.
  if (sc.friction == FrictionModel::cundall_strack)
    in << "pair_style gran/hooke/history " << kY << ' ' << kKt << ' ' << kGamma << ' ' << kGamma << ' ' << kMu << " 1\n";
  else
    in << "pair_style gran/hooke " << kY << " NULL " << kGamma << ' ' << kGamma << ' ' << kMu << " 1\n";
  in << "pair_coeff * *\ntimestep " << kDt << "\n"
     << "group grains type 1\ngroup walls type 2\n"
     << "fix integrate grains nve/sphere disc\n";
  // The engine's gravity_ramp: g(t) = g min(1, t / t_r), evaluated by fix gravity every step
  // at the step's force time (LAMMPS's `time`, which runs on through the second run). Debian's
  // LAMMPS has no two-argument min() in formulas: the comparisons are 1 or 0.
  if (sc.ramp_time > 0)
    in << "variable gmag equal " << kG << "*(time/" << sc.ramp_time << "*(time<" << sc.ramp_time << ")+(time>="
       << sc.ramp_time << "))\n"
       << "fix gravity grains gravity v_gmag vector 0 -1 0\n";
  else
    in << "fix gravity grains gravity " << kG << " vector 0 -1 0\n";
  in << "fix plane all enforce2d\n"
     << "fix walls walls move linear 0 0 0\n"
     << "thermo 10000\nthermo_style custom step atoms ke\n"
     << "run " << settle << "\n"
     << overlap_dump("overlap_settled.txt")
     << "unfix walls\n"
     << "fix walls walls move rotate 0 0 0 0 0 -1 " << 2 * std::numbers::pi / kOmega << "\n"
     << "compute com grains com\n"
     << "variable tr equal (step-" << settle << ")*dt\n"
     << "variable theta equal atan2(-c_com[1],-c_com[2])*180/PI\n"
     << "fix out all print " << kSampleEvery << " \"${tr} ${theta}\" file theta.txt screen no\n"
     << "run " << turn << "\n"
     << "unfix out\n"
     << overlap_dump("overlap_end.txt");
}

/// The largest overlap / smaller radius in the last snapshot of a local dump of (id, id,
/// distance), over grain-grain and grain-wall pairs (ids 1..grains are the grains, then the
/// walls, as in write_lammps); NaN without the file.
double lammps_overlap(const fs::path& file, const Geometry& g) {
  std::ifstream in(file);
  if (!in) return NAN;
  std::string line;
  bool entries = false;
  double worst = 0.0;
  const std::size_t G = g.grains.size(), W = g.walls.size();
  auto radius = [&](unsigned long long id) { return id <= G ? g.grains[id - 1].r : g.walls[id - 1 - G].r; };
  while (std::getline(in, line)) {
    if (line.rfind("ITEM: TIMESTEP", 0) == 0) entries = false, worst = 0.0;
    if (line.rfind("ITEM: ENTRIES", 0) == 0) {
      entries = true;
      continue;
    }
    if (!entries) continue;
    unsigned long long a = 0, b = 0;
    double d = 0;
    if (std::sscanf(line.c_str(), "%llu %llu %lf", &a, &b, &d) != 3) continue;
    if (a == 0 || b == 0 || a > G + W || b > G + W || (a > G && b > G)) continue;  // wall-wall: not a contact
    const double ra = radius(a), rb = radius(b);
    worst = std::max(worst, (ra + rb - d) / std::min(ra, rb));
  }
  return entries ? worst : NAN;
}

struct Lammps {
  std::string binary, version;
};

std::optional<Lammps> find_lammps(const std::string& wanted) {
  std::vector<std::string> names;
  if (!wanted.empty()) names.push_back(wanted);
  else names = {"lmp", "lmp_serial"};
  for (const auto& n : names) {
    const std::string cmd = "command -v '" + n + "' >/dev/null 2>&1";
    if (std::system(cmd.c_str()) == 0) return Lammps{n, ""};
  }
  return std::nullopt;
}

Run run_lammps(const Lammps& l, const fs::path& dir, const Geometry& g, std::string& version) {
  Run out;
  // One process, one OpenMP thread: the same single core the engine gets.
  const std::string cmd = "cd '" + dir.string() + "' && OMP_NUM_THREADS=1 '" + l.binary +
                          "' -nocite -in in.drum -log log.lammps -screen none >/dev/null 2>&1";
  if (std::system(cmd.c_str()) != 0) {
    out.error = "lmp failed (see log.lammps; run with --keep DIR to look at it)";
    return out;
  }
  std::ifstream log(dir / "log.lammps");
  std::string line;
  bool timed_run = false;  // the overlap dumps' `run 0`s are not counted
  while (std::getline(log, line)) {
    if (line.rfind("LAMMPS (", 0) == 0 && version.empty()) version = line;
    double secs = 0;
    int procs = 0;
    unsigned long long steps = 0;
    if (std::sscanf(line.c_str(), "Loop time of %lf on %d procs for %llu steps", &secs, &procs, &steps) == 3) {
      timed_run = steps > 0;
      if (timed_run) out.loop_seconds += secs, out.steps += steps;
    }
    unsigned long long builds = 0;
    if (timed_run && std::sscanf(line.c_str(), "Neighbor list builds = %llu", &builds) == 1) out.neighbor_builds += builds;
  }
  std::ifstream th(dir / "theta.txt");
  while (std::getline(th, line)) {
    double t = 0, v = 0;
    if (line.empty() || line[0] == '#') continue;
    if (std::sscanf(line.c_str(), "%lf %lf", &t, &v) == 2) out.theta_t.push_back(t), out.theta_deg.push_back(v);
  }
  if (out.steps == 0) out.error = "no loop time in log.lammps";
  out.overlap_settled = lammps_overlap(dir / "overlap_settled.txt", g);
  out.overlap_end = lammps_overlap(dir / "overlap_end.txt", g);
  return out;
}

// ---- one CPU for both codes ----
struct Pinning {
  int asked = -1;        // the CPU asked for with --cpu, -1 for the default
  bool off = false;      // --no-pin
  int cpu = -1;          // the CPU the process runs on from here, -1 when unpinned
  std::string allowed;   // the allowed set before pinning, as a list ("0-1")
  std::string how;       // why this CPU
  std::string error;     // why pinning failed (the command goes on unpinned)
};

std::string cpu_list(const cpu_set_t& set) {
  std::string out;
  for (int c = 0; c < CPU_SETSIZE; ++c) {
    if (!CPU_ISSET(c, &set)) continue;
    int e = c;
    while (e + 1 < CPU_SETSIZE && CPU_ISSET(e + 1, &set)) ++e;
    if (!out.empty()) out += ',';
    out += std::to_string(c);
    if (e > c) out += '-' + std::to_string(e);
    c = e;
  }
  return out;
}

/// Pins this process to one CPU of its allowed set: `asked`, or by default the first of the
/// set. Never fails the command: an error is returned in the result and the run goes on
/// unpinned.
Pinning pin_process(int asked, bool off) {
  Pinning p;
  p.asked = asked;
  p.off = off;
  if (off) {
    p.how = "not pinned (--no-pin)";
    return p;
  }
  cpu_set_t set;
  CPU_ZERO(&set);
  if (sched_getaffinity(0, sizeof set, &set) != 0) {
    p.error = std::string("could not read this process's CPU set (") + std::strerror(errno) + "): running unpinned";
    return p;
  }
  p.allowed = cpu_list(set);
  int cpu = asked;
  if (cpu < 0) {
    // The first CPU of the allowed set: the same core in every run (reruns and scenes time the
    // same CPU), inside any set the caller gave (taskset, cgroups), and the one the pinned
    // comparison in docs/engine.md used (taskset -c 0); on this VM it also takes few of the
    // device interrupts (the disk's queue is served by CPU 1).
    for (int c = 0; c < CPU_SETSIZE && cpu < 0; ++c)
      if (CPU_ISSET(c, &set)) cpu = c;
    p.how = "the first CPU of the allowed set " + p.allowed + " (--cpu N to choose, --no-pin for none)";
  } else {
    p.how = "asked with --cpu (allowed set " + p.allowed + ")";
  }
  if (cpu < 0 || !CPU_ISSET(cpu, &set)) {
    p.error = "CPU " + std::to_string(cpu) + " is not in this process's allowed set (" + p.allowed +
              "): running unpinned";
    return p;
  }
  cpu_set_t one;
  CPU_ZERO(&one);
  CPU_SET(cpu, &one);
  if (sched_setaffinity(0, sizeof one, &one) != 0) {
    p.error = "could not pin to CPU " + std::to_string(cpu) + " (" + std::strerror(errno) + "): running unpinned";
    return p;
  }
  // Read back: what lmp will inherit.
  cpu_set_t now;
  CPU_ZERO(&now);
  if (sched_getaffinity(0, sizeof now, &now) != 0 || !CPU_EQUAL(&now, &one)) {
    p.error = "pinning to CPU " + std::to_string(cpu) + " did not take (the set reads " + cpu_list(now) +
              "): running unpinned";
    sched_setaffinity(0, sizeof set, &set);
    return p;
  }
  p.cpu = cpu;
  return p;
}

std::string describe_pinning(const Pinning& p) {
  if (p.cpu >= 0) return "CPU " + std::to_string(p.cpu) + ", " + p.how;
  if (p.off) return p.how;
  return "unpinned: " + p.error;
}

nlohmann::json number_or_null(double v) { return std::isnan(v) ? nlohmann::json(nullptr) : nlohmann::json(v); }

double median(std::vector<double> v) {
  if (v.empty()) return NAN;
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

// Mean and sd of the seeds' slopes; undefined (NaN) without a seed, the sd without two.
scenes::MeanSd seed_stats(const std::vector<double>& v) {
  scenes::MeanSd r = scenes::mean_sd(v);
  if (r.n == 0) r.mean = NAN;
  if (r.n < 2) r.sd = NAN;
  return r;
}

}  // namespace

int bench_peers(int argc, char** argv) {
  bool json = false;
  int seeds = 5;
  bool no_pin = false;
  std::string only, lmp_name, keep;
  std::optional<std::string> cpu_text;
  auto usage = [](std::FILE* f) {
    std::fprintf(f,
                 "usage: granulard bench peers [--json] [--seeds N (5, at least 3)] [--scene NAME] [--lmp PATH]\n"
                 "         [--keep DIR] [--cpu N | --no-pin]\n"
                 "  granulard against LAMMPS (Debian's lmp) on the same drum: the same initial state, force law,\n"
                 "  damping, dt 4e-4, 20 T settling and then turning at Omega = 0.02, one core each. Per seed one\n"
                 "  LAMMPS run and one granulard run in turn (a timed pair); prints rates (grain-steps per second of\n"
                 "  loop time, wall disks not counted), their median ratio and the mean slopes Theta of both codes.\n"
                 "  Scenes: drum300_haff_werner, drum300_cundall_strack (300 disks, D = 60, 60 T turning),\n"
                 "  drum5000_haff_werner, drum5000_cundall_strack (5000 disks, D = 200, g ramped from 0 over the first\n"
                 "  10 T of settling, 10 T turning); default all.\n"
                 "  --keep DIR leaves the LAMMPS inputs, data and logs there (one folder per scene and seed).\n"
                 "  The command pins itself to one CPU before it starts either code, so that both run on the same\n"
                 "  core (lmp inherits the pinning): by default the first CPU of its allowed set, --cpu N that one,\n"
                 "  --no-pin none. The CPU is printed with the fixed settings; when pinning fails (a CPU outside the\n"
                 "  allowed set, an error) the command says so and runs unpinned.\n"
                 "  Overlaps (largest overlap / smaller radius over grain-grain and grain-wall pairs) are printed for\n"
                 "  both codes at the end of settling and at the end of turning; the engine's also as its largest\n"
                 "  over the run (sampled every 25 steps while settling, 250 while turning).\n");
  };
  auto text = [](std::string& into) { return [&into](const char* v) { return into = v, true; }; };
  if (auto stop = parse_cli(argc, argv, "peers",
                            {{"--json", [&](const char*) { return json = true; }, true},
                             {"--seeds", [&](const char* v) { return seeds = std::atoi(v), true; }},
                             {"--scene", text(only)},
                             {"--lmp", text(lmp_name)},
                             {"--keep", text(keep)},
                             {"--cpu", [&](const char* v) { return cpu_text = v, true; }},
                             {"--no-pin", [&](const char*) { return no_pin = true; }, true}},
                            usage))
    return *stop;
  int cpu = -1;
  if (cpu_text) {
    char* end = nullptr;
    errno = 0;
    const long v = std::strtol(cpu_text->c_str(), &end, 10);
    if (errno != 0 || end == cpu_text->c_str() || *end != '\0' || v < 0 || v >= CPU_SETSIZE) {
      std::fprintf(stderr, "granulard bench peers: --cpu must be a CPU number 0..%d (got '%s')\n", CPU_SETSIZE - 1,
                   cpu_text->c_str());
      return 2;
    }
    cpu = static_cast<int>(v);
  }
  if (no_pin && cpu >= 0) {
    std::fprintf(stderr, "granulard bench peers: --cpu and --no-pin exclude each other\n");
    return 2;
  }
  if (seeds < 3 || seeds > 100) {
    std::fprintf(stderr, "granulard bench peers: --seeds must be 3..100 (a slope's scatter needs 3)\n");
    return 2;
  }
  std::vector<const Scene*> scenes;
  for (const Scene& s : kScenes)
    if (only.empty() || only == s.name) scenes.push_back(&s);
  if (scenes.empty()) {
    std::fprintf(stderr, "granulard bench peers: unknown scene '%s'\n", only.c_str());
    usage(stderr);
    return 2;
  }
  // Before either code starts: lmp, started by std::system, inherits the mask.
  const Pinning pin = pin_process(cpu, no_pin);
  if (!pin.error.empty()) std::fprintf(stderr, "granulard bench peers: %s\n", pin.error.c_str());
  if (!json) std::printf("pinning: %s\n", describe_pinning(pin).c_str());
  const auto lammps = find_lammps(lmp_name);
  if (!lammps)
    std::fprintf(stderr,
                 "granulard bench peers: LAMMPS is not installed (no %s on PATH; on Debian: apt-get install lammps).\n"
                 "Running granulard alone: there is no ratio to report.\n",
                 lmp_name.empty() ? "lmp" : lmp_name.c_str());
  std::string version;
  nlohmann::json out_scenes = nlohmann::json::array();
  int failures = 0;
  for (const Scene* sc : scenes) {
    std::vector<double> ratios, ours, theirs, th_ours, th_theirs;
    nlohmann::json rows = nlohmann::json::array();
    if (!json)
      std::printf("%s: %d disks, D = %g, %s, settle %g T (g ramped over %g T), turn %g T at Omega = %g, dt %g\n",
                  sc->name, sc->grains, sc->diameter,
                  sc->friction == FrictionModel::cundall_strack ? "Cundall-Strack" : "Haff-Werner", sc->settle_time,
                  sc->ramp_time, sc->turn_time, kOmega, kDt);
    for (int k = 1; k <= seeds; ++k) {
      const auto seed = static_cast<std::uint64_t>(k);
      const auto g = build_geometry(*sc, seed);
      if (!g) {
        std::fprintf(stderr, "bench peers %s: %d grains do not fit the drum\n", sc->name, sc->grains);
        return 1;
      }
      nlohmann::json row{{"seed", seed}, {"wall_disks", g->walls.size()}};
      std::optional<Run> lr;
      if (lammps) {
        const fs::path dir = keep.empty() ? fs::temp_directory_path() / ("granulard-peers-" + std::to_string(::getpid()))
                                          : fs::path(keep) / (std::string(sc->name) + "_seed" + std::to_string(seed));
        fs::create_directories(dir);
        write_lammps(*sc, *g, seed, dir);
        lr = run_lammps(*lammps, dir, *g, version);
        if (keep.empty()) fs::remove_all(dir);
      }
      const Run gr = run_granulard(*sc, *g);
      auto describe = [&](const Run& r) {
        return nlohmann::json{{"loop_seconds", r.loop_seconds},
                              {"steps", r.steps},
                              {"neighbor_builds", r.neighbor_builds},
                              {"grain_steps_per_s", r.rate(sc->grains)},
                              {"theta_mean_deg", r.theta_mean(sc->turn_time)},
                              {"max_overlap", number_or_null(r.max_overlap)},
                              {"overlap_settled", number_or_null(r.overlap_settled)},
                              {"overlap_end", number_or_null(r.overlap_end)},
                              {"error", r.error}};
      };
      row["granulard"] = describe(gr);
      if (lr) row["lammps"] = describe(*lr);
      // A run that ended early timed another scene: the pair is reported, not counted.
      const bool counted = gr.error.empty() && (!lr || lr->error.empty());
      if (!counted) ++failures;
      if (counted) {
        ours.push_back(gr.rate(sc->grains));
        th_ours.push_back(gr.theta_mean(sc->turn_time));
      }
      if (lr && counted) {
        theirs.push_back(lr->rate(sc->grains));
        th_theirs.push_back(lr->theta_mean(sc->turn_time));
        ratios.push_back(ours.back() / theirs.back());
        row["ratio"] = ratios.back();
      }
      if (!json) {
        std::printf("  seed %d: granulard %.3g grain-steps/s, Theta %.2f deg, %llu list builds, max overlap %.3f", k,
                    gr.rate(sc->grains), gr.theta_mean(sc->turn_time), static_cast<unsigned long long>(gr.neighbor_builds),
                    gr.max_overlap);
        if (lr)
          std::printf(" | LAMMPS %.3g, Theta %.2f deg, %llu list builds | ratio %.2f", lr->rate(sc->grains),
                      lr->theta_mean(sc->turn_time), static_cast<unsigned long long>(lr->neighbor_builds),
                      gr.rate(sc->grains) / lr->rate(sc->grains));
        std::printf(" | overlap settled %.3f, end %.3f", gr.overlap_settled, gr.overlap_end);
        if (lr) std::printf(" (LAMMPS %.3f, %.3f)", lr->overlap_settled, lr->overlap_end);
        if (!counted) std::printf(" | not counted");
        if (!gr.error.empty()) std::printf(" | granulard: %s", gr.error.c_str());
        if (lr && !lr->error.empty()) std::printf(" | LAMMPS: %s", lr->error.c_str());
        std::printf("\n");
        std::fflush(stdout);
      }
      rows.push_back(row);
    }
    const scenes::MeanSd to = seed_stats(th_ours), tl = seed_stats(th_theirs);
    // The slopes agree when their difference is within two standard errors of it.
    const double se = std::sqrt(to.sd * to.sd / static_cast<double>(to.n) + (tl.n ? tl.sd * tl.sd / static_cast<double>(tl.n) : 0.0));
    const bool agree = lammps && to.n >= 3 && tl.n >= 3 && std::fabs(to.mean - tl.mean) <= 2.0 * se;
    nlohmann::json s{{"scene", sc->name},
                     {"grains", sc->grains},
                     {"diameter", sc->diameter},
                     {"settle_time", sc->settle_time},
                     {"gravity_ramp", sc->ramp_time},
                     {"turn_time", sc->turn_time},
                     {"seeds", rows},
                     {"granulard_median_rate", median(ours)},
                     {"granulard_theta_deg", {{"mean", to.mean}, {"sd", to.sd}, {"n", to.n}}}};
    if (lammps) {
      s["lammps_median_rate"] = median(theirs);
      s["lammps_theta_deg"] = {{"mean", tl.mean}, {"sd", tl.sd}, {"n", tl.n}};
      s["median_ratio"] = median(ratios);
      s["min_ratio"] = ratios.empty() ? NAN : *std::min_element(ratios.begin(), ratios.end());
      s["max_ratio"] = ratios.empty() ? NAN : *std::max_element(ratios.begin(), ratios.end());
      s["slopes_agree"] = agree;
    }
    if (!json) {
      std::printf("  median: granulard %.3g", median(ours));
      if (lammps)
        std::printf(", LAMMPS %.3g grain-steps/s, ratio %.2f (pairs %.2f..%.2f)\n  Theta: granulard %.2f +- %.2f, "
                    "LAMMPS %.2f +- %.2f deg (mean +- sd of %d seeds): %s\n",
                    median(theirs), median(ratios), s["min_ratio"].get<double>(), s["max_ratio"].get<double>(), to.mean,
                    to.sd, tl.mean, tl.sd, static_cast<int>(to.n),
                    agree ? "the slopes agree" : "the slopes DISAGREE: the speed comparison is void");
      else
        std::printf(" grain-steps/s; Theta %.2f +- %.2f deg\n", to.mean, to.sd);
    }
    out_scenes.push_back(s);
  }
  if (json) {
    nlohmann::json lj = nullptr;
    if (lammps)
      lj = {{"binary", lammps->binary},
            {"version", version},
            {"settings",
             {{"units", "lj"},
              {"neighbor", std::to_string(kSkin) + " bin"},
              {"neigh_modify", "delay 0 every 1 check yes"},
              {"newton", "off"},
              {"thermo", 10000},
              {"threads", "one process, OMP_NUM_THREADS=1"},
              {"cpu", pin.cpu >= 0 ? nlohmann::json(pin.cpu) : nlohmann::json("unpinned")}}}};
    nlohmann::json affinity{{"pinned", pin.cpu >= 0},
                            {"cpu", pin.cpu >= 0 ? nlohmann::json(pin.cpu) : nlohmann::json(nullptr)},
                            {"asked", pin.asked >= 0 ? nlohmann::json(pin.asked) : nlohmann::json(nullptr)},
                            {"allowed", pin.allowed},
                            {"how", pin.how},
                            {"error", pin.error.empty() ? nlohmann::json(nullptr) : nlohmann::json(pin.error)}};
    std::printf("%s\n", nlohmann::json{{"benchmark", "peers"},
                                       {"engine", std::string(engine::engine_version())},
                                       {"timing", "wall time of the stepping loops (LAMMPS Loop time), settling and "
                                                  "turning, one core each, seeds alternating the two codes"},
                                       {"affinity", affinity},
                                       {"lammps", lj},
                                       {"scenes", out_scenes}}
                            .dump(2)
                            .c_str());
  } else if (lammps) {
    std::printf("LAMMPS: %s (%s), neighbor %g bin, neigh_modify delay 0 every 1 check yes, newton off, thermo 10000, "
                "OMP_NUM_THREADS=1; both codes on %s\n",
                lammps->binary.c_str(), version.c_str(), kSkin,
                pin.cpu >= 0 ? ("CPU " + std::to_string(pin.cpu)).c_str() : "no pinned CPU");
  } else {
    std::printf("granulard on %s\n", describe_pinning(pin).c_str());
  }
  return failures ? 1 : 0;
}

}  // namespace granular::bench
