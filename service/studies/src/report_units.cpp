// results.md's section on the unit hypotheses (issue 15, item 6) and units.csv: per
// hypothesis its dimensionless groups, whether it is healthy, and Theta of the composite
// grains and the Haff-Werner spheres on the study's drum, plain, clipped and with the
// literal damping, with the ratio and what the literal damping's energy books say.
#include <cmath>
#include <map>
#include <sstream>

#include "report.hpp"
#include "units.hpp"

namespace granular::studies {

using namespace scenes;

namespace {

/// "mean ± sem (n = N)", or the single value with "(n = 1)", or "not run".
std::string with_sem(const MeanSd& m) {
  if (m.n == 0) return "not run";
  if (m.n == 1) return f3(m.mean, 1) + " (n = 1)";
  return f3(m.mean, 1) + " ± " + f3(m.sem, 1) + " (n = " + std::to_string(m.n) + ")";
}

std::string sci(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%.3g", v);
  return b;
}

/// Composite over spheres with the error of a ratio of two independent means.
std::string ratio_text(const MeanSd& c, const MeanSd& s) {
  if (c.n == 0 || s.n == 0 || !(s.mean != 0)) return "-";
  const double r = c.mean / s.mean;
  if (c.n < 2 || s.n < 2) return f3(r, 2) + " (no error: n = 1)";
  return f3(r, 2) + " ± " + f3(r * std::hypot(c.sem / c.mean, s.sem / s.mean), 2);
}

}  // namespace

std::string units_markdown(const Runs& runs, const std::vector<UnitPoint>& points, const Completeness& c,
                           const std::filesystem::path& out) {
  if (points.empty()) return {};
  // hypothesis -> configuration -> Theta per run; and the literal damping's books.
  std::map<std::string, std::map<std::string, std::vector<double>>> theta;
  std::map<std::string, std::map<std::string, std::vector<double>>> dissipated_per_work;
  std::ostringstream csv;
  csv << "hypothesis,config,seed,theta_mean_deg,theta_sem_deg,steady_state,revolutions_measured,max_overlap,dt,scheme,"
         "energy_dissipated,energy_wall_work,energy_literal_dissipated,energy_literal_injected,error\n";
  for (const auto* r : runs.select("units")) {
    const auto* h = hypothesis_of(r->params);
    if (!h) continue;
    const std::string cfg = units_config(r->params);
    csv << h->name << ',' << cfg << ',' << r->params.seed << ',' << r->get("theta_mean_deg") << ',' << r->get("theta_sem_deg") << ','
        << r->get("steady_state") << ',' << r->get("revolutions_measured") << ',' << r->get("max_overlap") << ',' << r->get("dt")
        << ',' << engine::scheme_name(r->params.integrator.scheme) << ',' << r->get("energy_dissipated", std::nan("")) << ','
        << r->get("energy_wall_work", std::nan("")) << ',' << r->get("energy_literal_dissipated", std::nan("")) << ','
        << r->get("energy_literal_injected", std::nan("")) << ",\"" << r->error << "\"\n";
    if (!r->error.empty()) continue;
    theta[h->name][cfg].push_back(r->get("theta_mean_deg"));
    const double w = r->get("energy_wall_work", std::nan(""));
    if (std::isfinite(w) && w > 0) dissipated_per_work[h->name][cfg].push_back(r->get("energy_dissipated", std::nan("")) / w);
  }
  write_file(out / "units.csv", csv.str());
  const auto seeds_text = [](int n) { return n == 1 ? std::string("seed 1") : "seeds 1-" + std::to_string(n); };
  std::ostringstream md;
  md << "\n## Unit hypotheses (issue 15, item 6)" << c.mark("units") << "\n\n"
     << "The paper gives Y = 1e4 kg/s^2 and gamma = 1.5e4 1/s but no length unit, density or g. Each hypothesis below "
        "was fixed before any run (service/studies/src/units.cpp). The drum depends only on dimensionless groups: "
        "Fr = Omega sqrt(D/g), the static strain m g / (Y R) of a sphere of R = 1 L, the damping ratio "
        "gamma / (2 sqrt(Y/m_eff)) of two such spheres, mu, and Xi = 4 mu g / (gamma_s Omega D). The runs are the study's "
        "own drum (D = 80, 100 grains) at Omega = " << f3(kUnitsOmegaFactor, 2) << " Omega_0 = fig. 2's Omega x 260/80, "
        "with the paper's material and the hypothesis' g and rho; the plain law " << seeds_text(kUnitsSeeds)
     << ", clip_attractive and the literal damping " << seeds_text(kUnitsVariantSeeds) << ". **Cut to fit** (issue 15, item 8): "
        "at Omega_0 (fig. 2's Omega sqrt(D/g)) with seeds 1-3 everywhere the part was 54 runs, 173 h of one core by the "
        "dry run. At this Omega Xi is fig. 2's at every hypothesis and Omega sqrt(D/g) is sqrt(260/80) = 1.8 times fig. "
        "2's (a smaller drum cannot keep both). A hypothesis whose predicted static overlap at "
        "the bed's base reaches the health limit is reported as such and not run. Theta: mean ± standard error over "
        "seeds (deg).\n\n";
  for (const auto& pt : points) {
    const auto& h = pt.hypothesis;
    md << "### " << h.name << ": " << h.lengths << ", g = " << sci(h.g) << " L/s^2, " << h.density_why << "\n\n"
       << "| group | study's drum (D = 80) | fig. 2's drum (D = 260) |\n|---|---|---|\n"
       << "| Omega sqrt(D/g) | " << sci(pt.study.froude) << " | " << sci(pt.paper.froude) << " |\n"
       << "| static strain m g / (Y R) | " << sci(pt.study.strain) << " | " << sci(pt.paper.strain) << " |\n"
       << "| damping ratio gamma / (2 sqrt(Y/m_eff)) | " << sci(pt.study.damping_ratio) << " | " << sci(pt.paper.damping_ratio) << " |\n"
       << "| mu | " << sci(pt.study.mu) << " | " << sci(pt.paper.mu) << " |\n"
       << "| Xi | " << sci(pt.study.xi) << " | " << sci(pt.paper.xi) << " |\n"
       << "| predicted static base overlap / smallest radius | " << sci(pt.study.base_overlap)
       << (!pt.study.healthy ? " (**over the limit**)" : pt.study.well_inside ? " (healthy)" : " (healthy, but over a quarter of the limit: the turning drum's largest overlaps are 3-4x this)")
       << " | " << sci(pt.paper.base_overlap) << (pt.paper.healthy ? " (healthy)" : " (**over the limit**)") << " |\n"
       << "| dry-run estimate, one core | "
       << (pt.planned ? "the comparison's runs: " + f3(pt.total_seconds / 3600.0, 1) + " h (dearest run " + f3(pt.run_seconds_max / 3600.0, 1) + " h)"
                      : std::string("not planned"))
       << " | fig. 2, 1000 composite grains: " << f3(pt.fig2_seconds / 3600.0, 0) << " h a run |\n\n";
    if (!pt.why_not.empty()) md << "**" << pt.why_not << ".**\n\n";
    if (!pt.planned) continue;
    md << "| configuration | Theta composite | Theta spheres (Haff-Werner) | ratio |\n|---|---|---|---|\n";
    const auto& by = theta[h.name];
    for (const char* variant : {"", " clip_attractive", " literal_damping"}) {
      const auto cm = mean_sd(values_of(by, std::string("composite") + variant));
      const auto sm = mean_sd(values_of(by, std::string("spheres_haff_werner") + variant));
      md << "| " << (*variant ? variant + 1 : "plain (linear, no clipping)") << " | " << with_sem(cm) << " | " << with_sem(sm) << " | "
         << ratio_text(cm, sm) << " |\n";
    }
    for (const char* model : {"composite", "spheres_haff_werner"}) {
      const auto& books = values_of(dissipated_per_work.count(h.name) ? dissipated_per_work.at(h.name) : std::map<std::string, std::vector<double>>{},
                                    std::string(model) + " literal_damping");
      if (!books.empty())
        md << "\nLiteral damping, " << model << ": net dissipation over the walls' work " << pm(mean_sd(books), 3)
           << " (1 in a steady drum; the books count loading's dissipation minus unloading's injection as one net).";
    }
    md << "\n\n";
  }
  // The paper's 19 and 7 deg: which hypothesis, if any, reads so (plain configuration).
  std::string gives;
  for (const auto& pt : points) {
    const auto& by = theta[pt.hypothesis.name];
    for (const char* variant : {"", " clip_attractive", " literal_damping"}) {
      const auto cm = mean_sd(values_of(by, std::string("composite") + variant));
      const auto sm = mean_sd(values_of(by, std::string("spheres_haff_werner") + variant));
      if (reads_as(cm, 19.0) && reads_as(sm, 7.0))
        gives += (gives.empty() ? "" : ", ") + pt.hypothesis.name + (*variant ? std::string(variant) : std::string(" plain"));
    }
  }
  md << "**Which hypothesis gives the paper's 19 and 7 deg** (composite and spheres each within 2 standard errors or "
        "2 deg of them, n >= 1): "
     << (!c.parts.count("units") ? std::string("not measured (the part is not in this reproduce's --only)")
         : c.partial("units")     ? "not determined (the part is partial)" + std::string(gives.empty() ? "" : "; so far: " + gives)
         : gives.empty()          ? std::string("none")
                                  : gives)
     << ".\n";
  return md.str();
}

}  // namespace granular::studies
