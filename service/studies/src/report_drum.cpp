// The drum sections of the report: Theta(t) and v_bar(t) (fig. 2), Theta(Omega) and its
// critical fit (fig. 3), and the LAMMPS cross-check.
#include <cmath>
#include <numbers>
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

/// drum_runs.csv (every run), drum_timeseries.csv and fig. 2 (the runs at Omega_0).
void drum_time_series(const Runs& runs, double om0, const std::filesystem::path& out) {
  std::ostringstream drum_csv, ts_csv;
  drum_csv << "model,omega,seed,theta_mean_deg,theta_sd_deg,v_bar_mean,dt,steps,wall_seconds,energy_residual_relative,max_overlap,error\n";
  ts_csv << "model,seed,t_since_rotation,theta_rad,v_bar\n";
  for (const auto* r : runs.select("theta_omega")) {
    drum_csv << model_label(r->params) << ',' << drum_spec(r->params).omega << ',' << r->params.seed << ','
             << r->get("theta_mean_deg") << ',' << r->get("theta_sd_deg") << ',' << r->get("v_bar_mean") << ','
             << r->get("dt") << ',' << r->get("steps") << ',' << r->wall_seconds << ','
             << r->get("energy_residual_relative") << ',' << r->get("max_overlap") << ",\"" << r->error << "\"\n";
  }
  PlotSpec fig2a{"Fig. 2: slope Theta(t) at Omega = " + f3(om0, 5) + " 1/T (seed 1)", "t since rotation start (T)",
                 "Theta (rad)", {}, false, false, 760, 440};
  PlotSpec fig2b{"Fig. 2: mean surface speed v_bar(t) (seed 1)", "t since rotation start (T)", "v_bar (L/T)", {}, false, false, 760, 440};
  for (auto m : {GrainModel::composite, GrainModel::sphere}) {
    for (const auto* r : runs.select("theta_omega", m)) {
      if (drum_spec(r->params).omega != om0) continue;
      std::vector<double> t;
      const auto th = samples_of(*r, "theta", &t);
      const auto vb = samples_of(*r, "v_bar");
      const double t_rot = r->get("rotation_start");
      Series a{(m == GrainModel::composite ? "(a) composite" : "(b) spheres, Haff-Werner"), {}, {}, {}, false};
      Series b = a;
      for (std::size_t i = 0; i < th.size() && i < vb.size(); ++i) {
        if (t[i] < t_rot) continue;
        ts_csv << model_label(r->params) << ',' << r->params.seed << ',' << t[i] - t_rot << ',' << th[i] / kDeg << ','
               << vb[i] << '\n';
        if (r->params.seed == 1) {
          a.x.push_back(t[i] - t_rot), a.y.push_back(th[i] / kDeg);
          b.x.push_back(t[i] - t_rot), b.y.push_back(vb[i]);
        }
      }
      if (!a.x.empty()) fig2a.series.push_back(a), fig2b.series.push_back(b);
    }
  }
  write_file(out / "fig2_theta_t.svg", plot::render_plot(fig2a));
  write_file(out / "fig2_vbar_t.svg", plot::render_plot(fig2b));
  write_file(out / "drum_runs.csv", drum_csv.str());
  write_file(out / "drum_timeseries.csv", ts_csv.str());
}

/// Fig. 3 and theta_omega.csv: seed means per Omega with the fit drawn over their range.
void theta_omega_figure(const ThetaOmegaSweep& sw_c, const ThetaOmegaSweep& sw_s, const std::filesystem::path& out) {
  std::ostringstream to_csv;
  PlotSpec fig3{"Fig. 3: Theta against Omega (mean ± sd over seeds) and fit Omega ~ (Theta - Theta_c)^m",
                "Omega (1/T)", "Theta (deg)", {}, false, false, 760, 460};
  to_csv << "model,omega,theta_mean_deg,theta_sd_deg,n\n";
  for (const auto* sw : {&sw_c, &sw_s}) {
    const bool comp = sw == &sw_c;
    Series s{comp ? "composite" : "spheres, Haff-Werner", {}, {}, {}, true};
    for (const auto& p : sw->points) {
      s.x.push_back(p.x), s.y.push_back(p.y.mean), s.y_err.push_back(p.y.sd);
      to_csv << (comp ? "composite" : "sphere_haff_werner") << ',' << p.x << ',' << p.y.mean << ',' << p.y.sd << ','
             << p.y.n << '\n';
    }
    fig3.series.push_back(s);
    if (sw->fit.ok && !sw->points.empty()) {
      Series f{std::string(comp ? "fit composite" : "fit spheres") + ": m = " + f3(sw->fit.m, 2), {}, {}, {}, false};
      const double lo = sw->points.front().x, hi = sw->points.back().x;
      for (int k = 0; k <= 60; ++k) {
        const double om = lo * std::pow(hi / lo, k / 60.0);
        f.x.push_back(om), f.y.push_back(sw->fit.theta_c + sw->fit.amplitude * std::pow(om, 1.0 / sw->fit.m));
      }
      fig3.series.push_back(f);
    }
  }
  write_file(out / "fig3_theta_omega.svg", plot::render_plot(fig3));
  write_file(out / "theta_omega.csv", to_csv.str());
}

}  // namespace

DrumFindings report_drum(const Runs& runs, double omega0, const std::filesystem::path& out) {
  drum_time_series(runs, omega0, out);
  DrumFindings f;
  f.composite = theta_omega_analyse(runs.select("theta_omega", GrainModel::composite));
  f.sphere = theta_omega_analyse(runs.select("theta_omega", GrainModel::sphere));
  theta_omega_figure(f.composite, f.sphere, out);
  std::vector<double> th_c, th_s;
  for (const auto* r : runs.select("theta_omega"))
    if (drum_spec(r->params).omega == omega0 && r->error.empty())
      (r->params.grains.model == GrainModel::composite ? th_c : th_s).push_back(r->get("theta_mean_deg"));
  f.theta_composite = mean_sd(th_c);
  f.theta_sphere = mean_sd(th_s);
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
