// `granulard bench stability`: each scheme's stable region on the damped test equation,
// measured with the engine's kernels, against the table the engine enforces (docs/stability.md).
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "cli.hpp"
#include "granular/bench/bench.hpp"
#include "granular/engine/stability_region.hpp"
#include "granular/plot/svg.hpp"

namespace granular::bench {

namespace {

using nlohmann::json;
using namespace granular::engine;

struct Options {
  int cells = 4000;      // grid cells of gamma*dt up to the pure damper's limit
  double da = 1e-3;      // scan step of omega*dt
  bool json_out = false;
  std::string out, emit_table;
};

std::string fmt(const char* f, double v) {
  char b[40];
  std::snprintf(b, sizeof b, f, v);
  return b;
}

// The damping ratios of the tests (zeta = gamma/(2 omega), ray q = 2 zeta).
constexpr double kZetas[] = {0.0, 0.1, 1.0, 10.0, 70.0};

struct Measured {
  SchemeVariant var;
  RegionPolicy policy;
  CoreProfile core;
  RegionTable fresh;
  double seconds = 0.0;
};

// The region's boundary (first exit along gamma*dt = b) for the figure, on a coarser grid.
std::vector<std::pair<double, double>> exits(const Measured& m, int points) {
  std::vector<std::pair<double, double>> out;
  const double b_end = m.core.gamma_dt_axis;
  for (int j = 0; j <= points; ++j) {
    // Denser near b = 0, where Gear 5/6 change fastest.
    const double b = b_end * std::pow(static_cast<double>(j) / points, 2.0);
    out.emplace_back(horizontal_exit(m.var.scheme, m.var.corrector, b, m.policy.rho_tolerance, 2.2, 2e-3), b);
  }
  return out;
}

std::string region_svg(const Measured& m, const std::vector<std::pair<double, double>>& ex) {
  plot::PlotSpec spec;
  spec.title = std::string(m.var.name) + ": stable region of x'' + gamma x' + omega^2 x = 0";
  spec.x_label = "omega dt";
  spec.y_label = "gamma dt";
  plot::Series region{m.policy.strictly_stable ? "region: rho <= 1" : "region: rho <= 1 + 2.5e-9", {}, {}, {}, false};
  for (const auto& [a, b] : ex) region.x.push_back(a), region.y.push_back(b);
  plot::Series core{"enforced (table)", {}, {}, {}, false};
  const RegionTable& t = region_table(m.var.scheme, m.var.corrector);
  core.x.push_back(t.omega_dt_axis), core.y.push_back(0.0);
  for (int k = 0; k < RegionTable::kRays; ++k) {
    const double a = t.omega_dt[static_cast<std::size_t>(k)], b = region_ray(k) * a;
    core.x.push_back(a), core.y.push_back(b);
  }
  // implicit_damping's pure damper never leaves (gamma_dt_axis infinite): the plot ends at its last ray.
  if (std::isfinite(t.gamma_dt_axis)) core.x.push_back(0.0), core.y.push_back(t.gamma_dt_axis);
  const SchemeLimits old = scheme_limits(m.var.scheme, m.var.corrector);
  plot::Series rect{"before: the rectangle", {0.0, old.omega_dt, old.omega_dt},
                      {old.gamma_dt, old.gamma_dt, 0.0}, {}, false};
  spec.series = {region, core, rect};
  return plot::render_plot(spec);
}

std::string combined_svg(const std::vector<Measured>& ms) {
  plot::PlotSpec spec;
  spec.title = "Enforced stable regions (log axes): their boundaries in (omega dt, gamma dt)";
  spec.x_label = "omega dt";
  spec.y_label = "gamma dt";
  spec.log_x = spec.log_y = true;
  for (const auto& m : ms) {
    if (m.var.scheme == Scheme::gear3) continue;  // the same as velocity Verlet
    const RegionTable& t = region_table(m.var.scheme, m.var.corrector);
    plot::Series s{std::string(m.var.name), {}, {}, {}, false};
    for (int k = 0; k < RegionTable::kRays; ++k) {
      const double a = t.omega_dt[static_cast<std::size_t>(k)];
      s.x.push_back(a), s.y.push_back(region_ray(k) * a);
    }
    spec.series.push_back(s);
  }
  return plot::render_plot(spec);
}

// The table as written: one row a ray, one column a scheme (its values side by side, where
// Gear 5's or Gear 6's two correctors coincide can be read off), each scheme's two axis values
// beside its column's name.
std::string table_source(const std::vector<Measured>& ms, const Options& o) {
  constexpr int kRays = RegionTable::kRays;
  const auto same = [](const RegionTable& a, const RegionTable& b) {
    return a.omega_dt_axis == b.omega_dt_axis && a.gamma_dt_axis == b.gamma_dt_axis && a.omega_dt == b.omega_dt;
  };
  bool gear3_is_verlet = false;
  std::vector<const Measured*> cols;
  for (const auto& m : ms) {
    if (m.var.scheme == Scheme::implicit_damping) continue;  // analytic: implicit_damping_table()
    if (m.var.scheme == Scheme::gear3 && same(m.fresh, ms.front().fresh)) {
      gear3_is_verlet = true;  // Gear 3 with (0, 1, 1) is velocity Verlet's algebra
      continue;
    }
    cols.push_back(&m);
  }
  std::ostringstream s;
  s << "// The enforced region of each scheme as stable_dt() reads it (stability_region.hpp); generated\n"
       "// by `granulard bench stability --emit-table FILE` (--cells "
    << o.cells << " --da " << o.da
    << "): do not edit by hand.\n"
       "#include <algorithm>\n#include <iterator>\n\n"
       "#include \"granular/engine/stability_region.hpp\"\n\nnamespace granular::engine {\n\nnamespace {\n\n"
       "// k_rays's columns.\nenum Column {";
  for (std::size_t j = 0; j < cols.size(); ++j) s << (j ? ", " : " ") << "k_" << cols[j]->var.name;
  s << ", kColumns };\n\n"
       "// Row k: omega*dt on the ray q_k = 10^(-3 + k/64), k = 0..448, of each column.\n"
       "constexpr double k_rays[][kColumns] = {\n";
  for (int k = 0; k < kRays; ++k) {
    s << "    {";
    for (std::size_t j = 0; j < cols.size(); ++j)
      s << (j ? ", " : "") << fmt("%.6g", cols[j]->fresh.omega_dt[static_cast<std::size_t>(k)]);
    s << "},  // " << k << "\n";
  }
  s << "};\n"
       "// Every ray present, every value written (a short row would be filled with zeros).\n"
       "static_assert(std::size(k_rays) == RegionTable::kRays);\n"
       "static_assert(std::ranges::all_of(k_rays, [](const auto& row) {\n"
       "  return std::ranges::all_of(row, [](double v) { return v > 0; });\n}));\n\n"
       "struct Axes {\n  Column column;\n  double omega_dt_axis, gamma_dt_axis;\n};\n\n"
       "// Each column's values on the undamped and the pure-damper axis.\nconstexpr Axes k_axes[] = {\n";
  for (const Measured* m : cols)
    s << "    {k_" << m->var.name << ", " << fmt("%.6g", m->fresh.omega_dt_axis) << ", " << fmt("%.6g", m->fresh.gamma_dt_axis)
      << "},\n";
  s << "};\n\n"
       "constexpr std::array<RegionTable, kColumns> tables() {\n"
       "  std::array<RegionTable, kColumns> t{};\n"
       "  for (const Axes& a : k_axes) {\n"
       "    RegionTable& r = t[a.column];\n"
       "    r.omega_dt_axis = a.omega_dt_axis;\n"
       "    r.gamma_dt_axis = a.gamma_dt_axis;\n"
       "    for (std::size_t k = 0; k < r.omega_dt.size(); ++k) r.omega_dt[k] = k_rays[k][a.column];\n"
       "  }\n  return t;\n}\n\n"
       "constexpr std::array<RegionTable, kColumns> k_tables = tables();\n\n";
  if (gear3_is_verlet) s << "// gear3: measured the same as velocity_verlet (Gear 3 with c = (0, 1, 1) is its algebra).\n\n";
  s << "}  // namespace\n\nconst RegionTable& region_table(Scheme scheme, Corrector corrector) {\n"
       "  const bool vel = corrector == Corrector::velocity_dependent;\n"
       "  switch (scheme) {\n"
       "    case Scheme::velocity_verlet: return k_tables[k_velocity_verlet];\n"
    << "    case Scheme::gear3: return k_tables[" << (gear3_is_verlet ? "k_velocity_verlet" : "k_gear3") << "];\n"
       "    case Scheme::gear4: return k_tables[k_gear4];\n"
       "    case Scheme::gear5: return k_tables[vel ? k_gear5_vel : k_gear5_pos];\n"
       "    case Scheme::gear6: return k_tables[vel ? k_gear6_vel : k_gear6_pos];\n"
       "    case Scheme::implicit_damping: return implicit_damping_table();  // analytic (stability_region.cpp)\n"
       "  }\n  return k_tables[k_gear6_vel];\n}\n\n}  // namespace granular::engine\n";
  return s.str();
}

// Largest fraction f with (f omega_lim, f gamma_lim) inside the region: where the old
// rectangle's diagonal leaves it.
double diagonal_exit(const Measured& m) {
  const SchemeLimits old = scheme_limits(m.var.scheme, m.var.corrector);
  return ray_exit(m.var.scheme, m.var.corrector, old.gamma_dt / old.omega_dt, m.policy.rho_tolerance, 4.0, 1e-3) /
         old.omega_dt;
}

json measure_json(const Measured& m) {
  const RegionTable& t = region_table(m.var.scheme, m.var.corrector);
  json j = {{"variant", m.var.name}, {"strictly_stable", m.policy.strictly_stable},
            {"rho_tolerance", m.policy.rho_tolerance}, {"seconds", m.seconds},
            {"omega_dt_axis", m.fresh.omega_dt_axis}, {"gamma_dt_axis", m.fresh.gamma_dt_axis},
            {"old_diagonal_exit_fraction", diagonal_exit(m)}};
  // The committed table against this measurement: on the rays (rounding and grid), and
  // between them (the conservative interpolation), as enforced/measured.
  double on_min = 1e9, on_max = 0, mid_min = 1e9, mid_at = 0;
  for (int k = 0; k < RegionTable::kRays; ++k) {
    const double meas = core_on_ray(m.core, region_ray(k));
    const double r = t.omega_dt[static_cast<std::size_t>(k)] / meas;
    on_min = std::min(on_min, r), on_max = std::max(on_max, r);
    if (k + 1 < RegionTable::kRays) {
      const double q = std::sqrt(region_ray(k) * region_ray(k + 1));
      const double rm = stable_dt(m.var.scheme, m.var.corrector, 1.0, q) / core_on_ray(m.core, q);
      if (rm < mid_min) mid_min = rm, mid_at = q;
    }
  }
  j["table_over_measured_on_rays"] = {on_min, on_max};
  j["table_over_measured_between_rays_min"] = mid_min;
  j["table_over_measured_between_rays_min_at_q"] = mid_at;
  json rays = json::array();
  for (double zeta : kZetas) {
    const double q = 2.0 * zeta;
    const double enforced = stable_dt(m.var.scheme, m.var.corrector, 1.0, q);
    const double exit = q > 0 ? ray_exit(m.var.scheme, m.var.corrector, q, m.policy.rho_tolerance, 4.0, 1e-3)
                              : m.core.a_hat.front();
    rays.push_back({{"zeta", zeta}, {"omega_dt", enforced}, {"gamma_dt", q * enforced},
                    {"ray_exit_omega_dt", exit}});
  }
  j["zetas"] = rays;
  json axis = json::array();
  for (double a : {0.005, 0.01, 0.02, 0.05, 0.1, 0.2})
    axis.push_back({{"omega_dt", a}, {"rho_minus_1", spectral_radius(m.var.scheme, m.var.corrector, a, 0.0) - 1.0}});
  j["undamped_axis"] = axis;
  return j;
}

void write_file(const std::filesystem::path& p, const std::string& s) {
  std::ofstream f(p);
  f << s;
}

}  // namespace

int bench_stability(int argc, char** argv) {
  Options o;
  auto usage = [](std::FILE* f) {
    std::fputs(R"(usage: granulard bench stability [--cells N] [--da X] [--json] [--out DIR] [--emit-table FILE]
  measures each scheme's stable region on x'' + gamma x' + omega^2 x = 0 (spectral radius of
  the engine's one-step matrix) and compares it with the table stable_dt() enforces
  --cells N        grid cells of gamma*dt up to the pure damper's limit (default 4000)
  --da X           scan step of omega*dt (default 1e-3)
  --out DIR        write region_<scheme>.svg and regions_log.svg into DIR
  --emit-table F   write the measured table as C++ source (engine/src/stability_table.cpp)
)",
               f);
  };
  if (auto stop = parse_cli(argc, argv, "stability",
                            {flag_option("--json", o.json_out), number_option("--cells", o.cells),
                             number_option("--da", o.da), text_option("--out", o.out),
                             text_option("--emit-table", o.emit_table)},
                            usage))
    return *stop;
  if (o.cells < 10 || !(o.da > 0)) {
    std::fprintf(stderr, "bench stability: --cells >= 10 and --da > 0 required\n");
    return 2;
  }
  std::vector<Measured> ms;
  json out = json::array();
  for (const SchemeVariant& v : scheme_variants()) {
    const auto t0 = std::chrono::steady_clock::now();
    Measured m{v, region_policy(v.scheme, v.corrector), {}, {}, 0.0};
    m.core = measure_core(v.scheme, v.corrector, m.policy.rho_tolerance, o.cells, o.da);
    m.fresh = region_table_from(m.core);
    m.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    out.push_back(measure_json(m));
    if (!o.json_out) std::fprintf(stderr, "%s: %.1f s\n", std::string(v.name).c_str(), m.seconds);
    ms.push_back(std::move(m));
  }
  if (!o.emit_table.empty()) write_file(o.emit_table, table_source(ms, o));
  if (!o.out.empty()) {
    const std::filesystem::path dir(o.out);
    std::filesystem::create_directories(dir);
    for (const auto& m : ms)
      if (m.var.scheme != Scheme::gear3) write_file(dir / ("region_" + std::string(m.var.name) + ".svg"), region_svg(m, exits(m, 400)));
    write_file(dir / "regions_log.svg", combined_svg(ms));
  }
  std::printf("%s\n", out.dump(o.json_out ? -1 : 1).c_str());
  return 0;
}

}  // namespace granular::bench
