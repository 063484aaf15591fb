// The drum sections of the report: Theta(t) and v_bar(t) (fig. 2), Theta(Omega) and its
// critical fit (fig. 3), and the LAMMPS cross-check.
#include <algorithm>
#include <cmath>
#include <map>
#include <tuple>
#include <numbers>
#include <set>
#include <sstream>

#include "drum/drum.hpp"
#include "granular/plot/svg.hpp"
#include "report.hpp"

namespace granular::studies {

using namespace scenes;
using plot::PlotSpec;
using plot::Series;

namespace {

constexpr double kDeg = 180.0 / std::numbers::pi;

/// The drum models of the report, by model_label, with their names in the figures.
struct DrumModel {
  const char* label;
  const char* name;
  plot::Marker shape;  ///< as in the Xi map, so that the models stay apart in grey print
};
constexpr DrumModel kDrumModels[] = {{"composite", "composite", plot::Marker::triangle},
                                     {"sphere_haff_werner", "spheres, Haff-Werner", plot::Marker::circle},
                                     {"sphere_cundall_strack", "spheres, Cundall-Strack", plot::Marker::square}};

std::vector<const RunOutput*> select_label(const Runs& runs, const std::string& tag, const std::string& label) {
  std::vector<const RunOutput*> v;
  for (const auto* r : runs.select(tag))
    if (model_label(r->params) == label) v.push_back(r);
  return v;
}

}  // namespace

std::pair<PlotSpec, PlotSpec> fig2_panels(const Runs& runs, const std::string& tag, double om, const std::string& theta_title,
                                          const std::string& vbar_title, std::ostream* ts_csv) {
  PlotSpec theta{theta_title, "t since rotation start (T)", "Theta (rad)", {}, false, false, 760, 440};
  PlotSpec vbar{vbar_title, "t since rotation start (T)", "v_bar (L/T)", {}, false, false, 760, 440};
  int colour = 0;
  for (const auto& dm : kDrumModels) {
    for (const auto* r : select_label(runs, tag, dm.label)) {
      if (drum_spec(r->params).omega != om) continue;
      std::vector<double> t;
      const auto th = samples_of(*r, "theta", &t);
      const auto vb = samples_of(*r, "v_bar");
      const double t_rot = r->get("rotation_start");
      Series a{dm.name, {}, {}, {}, false};
      a.colour = colour;
      Series b = a;
      double lo = 1e300, hi = -1e300;
      for (std::size_t i = 0; i < th.size() && i < vb.size(); ++i) {
        if (t[i] < t_rot) continue;
        if (ts_csv)
          *ts_csv << model_label(r->params) << ',' << r->params.seed << ',' << t[i] - t_rot << ',' << th[i] / kDeg << ',' << vb[i] << '\n';
        if (r->params.seed == 1) {
          a.x.push_back(t[i] - t_rot), a.y.push_back(th[i] / kDeg);
          b.x.push_back(t[i] - t_rot), b.y.push_back(vb[i]);
          lo = std::min(lo, th[i] / kDeg), hi = std::max(hi, th[i] / kDeg);
        }
      }
      if (a.x.empty()) continue;
      theta.series.push_back(a), vbar.series.push_back(b);
      if (r->get("steady_state") > 0) {
        const double ts = r->get("transient_time");
        Series mark{"", {ts, ts}, {lo, hi}, {}, false};
        mark.colour = colour, mark.dashed = true;
        theta.series.push_back(mark);
      }
    }
    ++colour;
  }
  return {theta, vbar};
}

namespace {

/// drum_runs.csv (every run, with the protocol's transient and measured revolutions),
/// drum_timeseries.csv and fig. 2 (seed 1 of each model at Omega_0, its transient's end
/// marked by a dashed line in its colour).
void drum_time_series(const Runs& runs, double om0, const std::filesystem::path& out) {
  std::ostringstream drum_csv, ts_csv;
  drum_csv << "tag,model,omega,stiffening,seed,steady_state,transient_time,transient_revolutions,revolutions_measured,theta_mean_deg,"
              "theta_sem_deg,theta_sd_deg,slip_events,slip_size_mean_deg,v_bar_mean,creep_number,dt,steps,wall_seconds,"
              "energy_residual_relative,max_overlap,error\n";
  ts_csv << "model,seed,t_since_rotation,theta_rad,v_bar\n";
  for (const char* tag : {"theta_omega", "theta_stiffness", "xi_map", "paper_drum"})
    for (const auto* r : runs.select(tag)) {
      const double om = drum_spec(r->params).omega;
      drum_csv << tag << ',' << model_label(r->params) << ',' << om << ',' << drum_stiffening(r->params) << ',' << r->params.seed << ',' << r->get("steady_state")
               << ',' << r->get("transient_time") << ',' << r->get("transient_time") * om / (2 * std::numbers::pi) << ','
               << r->get("revolutions_measured") << ',' << r->get("theta_mean_deg") << ',' << r->get("theta_sem_deg") << ','
               << r->get("theta_sd_deg") << ',' << r->get("slip_events") << ',' << r->get("slip_size_mean_deg") << ','
               << r->get("v_bar_mean") << ',' << r->get("creep_number") << ',' << r->get("dt") << ',' << r->get("steps") << ','
               << r->wall_seconds << ',' << r->get("energy_residual_relative") << ',' << r->get("max_overlap") << ",\""
               << r->error << "\"\n";
    }
  const auto [fig2a, fig2b] = fig2_panels(runs, "theta_omega", om0,
                                          "Fig. 2: slope Theta(t) at Omega = " + f3(om0, 5) + " 1/T (seed 1; dashed: end of the transient)",
                                          "Fig. 2: mean surface speed v_bar(t) (seed 1)", &ts_csv);
  write_file(out / "fig2_theta_t.svg", plot::render_plot(fig2a));
  write_file(out / "fig2_vbar_t.svg", plot::render_plot(fig2b));
  write_file(out / "drum_runs.csv", drum_csv.str());
  write_file(out / "drum_timeseries.csv", ts_csv.str());
}

/// Fig. 3 and theta_omega.csv: seed means per Omega (error bars: standard error over the
/// seeds) with the fit drawn over their range when m is determined.
void theta_omega_figure(const DrumFindings& f, const std::filesystem::path& out) {
  std::ostringstream to_csv;
  PlotSpec fig3{"Fig. 3: Theta(Omega), mean ± s.e. over seeds (no bar: n = 1); fit Omega ~ (Theta - Theta_c)^m",
                "Omega (1/T)", "Theta (deg)", {}, true, false, 760, 460};
  to_csv << "model,omega,theta_mean_deg,theta_sd_deg,theta_sem_deg,n\n";
  const ThetaOmegaSweep* sweeps[] = {&f.composite, &f.sphere, &f.sphere_cs};
  for (int k = 0; k < 3; ++k) {
    const auto& sw = *sweeps[k];
    if (sw.points.empty()) continue;
    Series s{kDrumModels[k].name, {}, {}, {}, true};
    s.colour = k, s.shape = kDrumModels[k].shape;
    for (const auto& p : sw.points) {
      s.x.push_back(p.x), s.y.push_back(p.y.mean), s.y_err.push_back(seed_error(p.y));
      to_csv << kDrumModels[k].label << ',' << p.x << ',' << p.y.mean << ',' << csv_error(p.y.sd, p.y.n) << ','
             << csv_error(p.y.sem, p.y.n) << ',' << p.y.n << '\n';
    }
    fig3.series.push_back(s);
    // The legend says only m and its interval (or that it is not determined); results.md
    // has the whole verdict.
    const std::string m_text = sw.boot.determined ? "m = " + f3(sw.fit.m, 2) + " [" + f3(sw.boot.m_lo, 2) + ", " + f3(sw.boot.m_hi, 2) + "]"
                                                  : "m not determined";
    Series fit{"fit: " + m_text, {}, {}, {}, false};
    fit.colour = k, fit.dashed = true;
    if (sw.fit.ok && sw.boot.determined) {
      const double lo = sw.points.front().x, hi = sw.points.back().x;
      for (int i = 0; i <= 60; ++i) {
        const double om = lo * std::pow(hi / lo, i / 60.0);
        fit.x.push_back(om), fit.y.push_back(sw.fit.theta_c + sw.fit.amplitude * std::pow(om, 1.0 / sw.fit.m));
      }
    }
    fig3.series.push_back(fit);  // the verdict is in the legend even when no curve is drawn
  }
  write_file(out / "fig3_theta_omega.svg", plot::render_plot(fig3));
  write_file(out / "theta_omega.csv", to_csv.str());
}

/// The Xi map (issue 15, item 4): mean Theta of the sphere drums (Theta(Omega) and xi_map)
/// against their creep number Xi; xi_map.svg and xi_map.csv. The plan varies mu, Omega and
/// gamma_s at once, so points are drawn as one line per (law, mu, Omega) through its gamma_s
/// values in Xi order: colour per (law, mu), marker per law, line style per Omega. Composite
/// grains have no gamma_s and so no Xi: they are drawn as horizontal references per Omega.
/// Only the Xi map's own Omegas and Omega_0 are drawn (Theta(Omega)'s other Omegas added a
/// legend entry each, and the legend covered the plot); xi_map.csv has every Omega.
void xi_map_figure(const Runs& runs, double om0, const std::filesystem::path& out) {
  std::set<double> drawn{om0};
  for (const auto* r : runs.select("xi_map")) drawn.insert(drum_spec(r->params).omega);
  struct Law {
    const char* label;
    const char* name;
    plot::Marker shape;
    int colours[4];  ///< palette indices by the law's mu values, ascending
  };
  constexpr Law kLaws[] = {{"sphere_haff_werner", "Haff-Werner", plot::Marker::circle, {0, 9, 4, 8}},
                           {"sphere_cundall_strack", "Cundall-Strack", plot::Marker::square, {1, 3, 5, 6}}};
  // (mu, Omega) -> gamma_s -> (Xi, Theta per seed); std::map keeps mu and Omega ascending.
  using Cell = std::pair<double, std::vector<double>>;
  using Group = std::map<std::pair<double, double>, std::map<double, Cell>>;
  auto collect = [&](const char* label) {
    Group g;
    for (const char* tag : {"theta_omega", "xi_map"})
      for (const auto* r : select_label(runs, tag, label)) {
        if (!r->error.empty() || !(r->get("creep_number") > 0)) continue;
        auto& cell = g[{r->params.material.mu, drum_spec(r->params).omega}][r->params.material.gamma_s];
        cell.first = r->get("creep_number");
        cell.second.push_back(r->get("theta_mean_deg"));
      }
    return g;
  };
  std::ostringstream csv;
  csv << "law,mu,omega,gamma_s,xi,theta_mean_deg,theta_sem_deg,n,theta_sd_deg\n";
  // Line style per Omega, over the Omegas with a line (two or more gamma_s): the lowest solid.
  std::map<double, bool> dashed_at;
  std::vector<std::pair<const Law*, Group>> groups;
  for (const auto& law : kLaws) {
    groups.emplace_back(&law, collect(law.label));
    for (const auto& [mo, cells] : groups.back().second)
      if (cells.size() > 1 && drawn.count(mo.second)) dashed_at.emplace(mo.second, false);
  }
  bool first = true;
  for (auto& [om, d] : dashed_at) d = !first, first = false;
  PlotSpec fig{"Theta against Xi = 4 mu g / (gamma_s Omega D): lines join gamma_s at equal (law, mu, Omega)",
               "Xi, creep number (dimensionless; only a label for Cundall-Strack)", "Theta (deg), mean ± s.e. over seeds (no bar: one seed)", {},
               true, false, 780, 520};
  double xlo = 1e300, xhi = -1e300;
  for (const auto& [law, g] : groups) {
    std::map<double, int> colour_of_mu;
    for (const auto& [mo, cells] : g) colour_of_mu.emplace(mo.first, 0);
    int c = 0;
    for (auto& [mu, col] : colour_of_mu) col = law->colours[std::min(c++, 3)];
    std::map<double, bool> labelled;
    for (const auto& [mo, cells] : g) {
      const auto [mu, om] = mo;
      Series s{"", {}, {}, {}, true};
      s.colour = colour_of_mu[mu], s.shape = law->shape, s.joined = cells.size() > 1;
      s.dashed = s.joined && dashed_at[om];
      std::vector<std::pair<double, MeanSd>> pts;  // in Xi order, i.e. gamma_s descending
      for (const auto& [gs, cell] : cells) {
        const auto m = mean_sd(cell.second);
        pts.emplace_back(cell.first, m);
        csv << law->label << ',' << mu << ',' << om << ',' << gs << ',' << cell.first << ',' << m.mean << ','
            << csv_error(m.sem, m.n) << ',' << m.n << ',' << csv_error(m.sd, m.n) << '\n';
      }
      if (!drawn.count(om)) continue;
      std::sort(pts.begin(), pts.end(), [](const auto& p, const auto& q) { return p.first < q.first; });
      for (const auto& [x, m] : pts) {
        s.x.push_back(x), s.y.push_back(m.mean), s.y_err.push_back(seed_error(m));
        xlo = std::min(xlo, x), xhi = std::max(xhi, x);
      }
      // One legend entry per (law, mu); lone points (one gamma_s) say so.
      if (!labelled[mu])
        s.label = std::string(law->name) + ", mu = " + f3(mu, 2) + (s.joined ? "" : " (one gamma_s: a point per Omega)"),
        labelled[mu] = true;
      fig.series.push_back(s);
    }
  }
  for (const auto& [om, d] : dashed_at) {  // legend-only samples of the line styles
    Series key{"Omega = " + f3(om, 4) + " 1/T", {}, {}, {}, false};
    key.colour = 7, key.dashed = d;
    fig.series.push_back(key);
  }
  // Composite grains: mean Theta per Omega over all their drum runs, drawn across the
  // spheres' Xi range with its standard error at both ends.
  std::map<double, std::vector<double>> comp;
  for (const char* tag : {"theta_omega", "xi_map"})
    for (const auto* r : select_label(runs, tag, "composite"))
      if (r->error.empty() && std::isfinite(r->get("theta_mean_deg"))) comp[drum_spec(r->params).omega].push_back(r->get("theta_mean_deg"));
  for (const auto& [om, v] : comp) {
    const auto m = mean_sd(v);
    csv << "composite,," << om << ",,," << m.mean << ',' << csv_error(m.sem, m.n) << ',' << m.n << ',' << csv_error(m.sd, m.n) << '\n';
    if (!(xlo < xhi) || !drawn.count(om)) continue;
    // In the line style of the spheres' lines at its Omega; dotted at an Omega without any.
    Series s{"composite, Omega = " + f3(om, 4) + " 1/T (no Xi: a level)" + (m.n == 1 ? ", n = 1" : ""),
             {xlo, xhi}, {m.mean, m.mean}, {seed_error(m), seed_error(m)}, true};
    s.colour = 2, s.shape = plot::Marker::triangle, s.joined = true;
    const auto style = dashed_at.find(om);
    if (style == dashed_at.end()) s.dotted = true;
    else s.dashed = style->second;
    fig.series.push_back(s);
  }
  write_file(out / "xi_map.svg", plot::render_plot(fig));
  write_file(out / "xi_map.csv", csv.str());
}

/// The stiffness check (theta_stiffness.svg, theta_stiffness.csv): Theta at Omega_0 per model
/// against the drum's stiffening, mean ± s.e. over seeds 1 to kStiffnessSeeds; the x 4 point
/// is theta_omega's own runs of those seeds (seeds 4 and 5 there are left out, so that every
/// factor has the same seeds).
void stiffness_figure(const Runs& runs, double om0, DrumFindings& f, const std::filesystem::path& out) {
  std::map<std::string, std::map<double, std::vector<double>>> by;
  for (const char* tag : {"theta_omega", "theta_stiffness"})
    for (const auto* r : runs.select(tag))
      if (r->error.empty() && drum_spec(r->params).omega == om0 && r->params.seed <= static_cast<std::uint64_t>(kStiffnessSeeds))
        by[model_label(r->params)][drum_stiffening(r->params)].push_back(r->get("theta_mean_deg"));
  std::ostringstream csv;
  csv << "model,stiffening,theta_mean_deg,theta_sd_deg,theta_sem_deg,n\n";
  PlotSpec fig{"Theta at Omega = " + f3(om0, 5) + " 1/T against the stiffness, mean ± s.e. over seeds (no bar: one seed)",
               "stiffening: Y, alpha and k_t over the quick material's (factor)", "Theta (deg)", {}, true, false, 760, 460};
  int k = 0;
  for (const auto& dm : kDrumModels) {
    const auto it = by.find(dm.label);
    if (it != by.end()) {
      Series s{dm.name, {}, {}, {}, true};
      s.colour = k, s.shape = dm.shape, s.joined = it->second.size() > 1;
      std::string ns;
      for (const auto& [factor, v] : it->second) {
        const auto m = mean_sd(v);
        f.stiffness[dm.label][factor] = m;
        csv << dm.label << ',' << factor << ',' << m.mean << ',' << csv_error(m.sd, m.n) << ',' << csv_error(m.sem, m.n) << ','
            << m.n << '\n';
        s.x.push_back(factor), s.y.push_back(m.mean), s.y_err.push_back(seed_error(m));
        ns += (ns.empty() ? "" : ", ") + std::to_string(m.n);
      }
      s.label += " (n = " + ns + ")";
      fig.series.push_back(s);
    }
    ++k;
  }
  write_file(out / "theta_stiffness.svg", plot::render_plot(fig));
  write_file(out / "theta_stiffness.csv", csv.str());
}

}  // namespace

DrumFindings report_drum(const Runs& runs, double omega0, const std::filesystem::path& out) {
  drum_time_series(runs, omega0, out);
  DrumFindings f;
  f.composite = theta_omega_analyse(select_label(runs, "theta_omega", "composite"));
  f.sphere = theta_omega_analyse(select_label(runs, "theta_omega", "sphere_haff_werner"));
  f.sphere_cs = theta_omega_analyse(select_label(runs, "theta_omega", "sphere_cundall_strack"));
  theta_omega_figure(f, out);
  xi_map_figure(runs, omega0, out);
  stiffness_figure(runs, omega0, f, out);
  std::map<std::string, std::vector<double>> at0;
  for (const auto* r : runs.select("theta_omega"))
    if (drum_spec(r->params).omega == omega0 && r->error.empty()) at0[model_label(r->params)].push_back(r->get("theta_mean_deg"));
  f.theta_composite = mean_sd(values_of(at0, std::string("composite")));
  f.theta_sphere = mean_sd(values_of(at0, std::string("sphere_haff_werner")));
  f.theta_sphere_cs = mean_sd(values_of(at0, std::string("sphere_cundall_strack")));
  for (const char* tag : {"theta_omega", "theta_stiffness", "xi_map", "paper_drum"})
    for (const auto* r : runs.select(tag)) f.runs.push_back(r);
  return f;
}

std::map<engine::FrictionModel, std::vector<double>> report_lammps(const Runs& runs, const std::filesystem::path& out) {
  std::map<engine::FrictionModel, std::vector<double>> lmp;
  std::ostringstream lc;
  lc << "law,seed,theta_mean_deg,theta_sd_deg,dt,error\n";
  for (const auto* r : runs.select("lammps")) {
    lc << engine::friction_name(r->params.grains.friction) << ',' << r->params.seed << ',' << r->get("theta_mean_deg") << ','
       << r->get("theta_sd_deg") << ',' << r->get("dt") << ",\"" << r->error << "\"\n";
    if (r->error.empty()) lmp[r->params.grains.friction].push_back(r->get("theta_mean_deg"));
  }
  write_file(out / "lammps_check.csv", lc.str());
  return lmp;
}

}  // namespace granular::studies
