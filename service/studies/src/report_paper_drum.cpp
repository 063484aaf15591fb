// results.md's section on fig. 2 at the paper's own material (issue 15, item 5): the paper
// preset's drum (D = 260, 1000 grains, Omega = 0.002, Y = 1e4, gamma = 1.5e4) on
// implicit_damping by the steady-state protocol, Theta per model against the paper's 19 and
// 7 deg and their ratio against its 2.7, and fig. 2's panels for these runs.
#include <algorithm>
#include <cmath>
#include <map>
#include <numbers>
#include <sstream>

#include "drum/drum.hpp"
#include "plan.hpp"
#include "report.hpp"
#include "verdicts.hpp"

namespace granular::studies {

using namespace scenes;

namespace {

/// A model's Theta over its runs: the seeds' mean and standard error, or with one seed the
/// run's own block-averaged standard error (which knows nothing of the seed-to-seed spread).
struct ModelTheta {
  MeanSd m;
  bool run_error = false;  ///< sem is one run's block-averaged error
};

ModelTheta model_theta(const std::vector<const RunOutput*>& runs) {
  std::vector<double> v;
  double run_sem = std::nan("");
  for (const auto* r : runs)
    if (r->error.empty() && r->get("steady_state") > 0)
      v.push_back(r->get("theta_mean_deg")), run_sem = r->get("theta_sem_deg", std::nan(""));
  ModelTheta t{mean_sd(v)};
  if (t.m.n == 1) t.m.sem = run_sem, t.run_error = true;
  return t;
}

/// `ran`: the model has runs in the table (then none in steady state, where n = 0).
std::string theta_text(const ModelTheta& t, bool ran) {
  if (t.m.n == 0) return ran ? "no run in steady state (listed above)" : "not run";
  if (!std::isfinite(t.m.sem)) return f3(t.m.mean, 1) + " (n = 1; no error recorded)";
  return f3(t.m.mean, 1) + " ± " + f3(t.m.sem, 1) + (t.run_error ? " (n = 1; the run's block-averaged s.e.)" : " (n = " + std::to_string(t.m.n) + ")");
}

std::string reads_text(const ModelTheta& t, double paper) {
  if (t.m.n == 0) return "-";
  MeanSd m = t.m;
  if (!std::isfinite(m.sem)) m.sem = 0.0;  // the 2 deg floor alone
  return reads_as(m, paper) ? "yes" : "no";
}

}  // namespace

std::string paper_drum_markdown(const Runs& runs, const Plan& plan, const Completeness& c, const std::filesystem::path& out) {
  const auto job = std::find_if(plan.jobs.begin(), plan.jobs.end(), [](const Job& j) { return j.tag == "paper_drum"; });
  if (job == plan.jobs.end()) return {};
  const auto all = runs.select("paper_drum");
  const ScenarioParams& p = job->params;  // the drum and material the part plans, run or not
  const double om = drum_spec(p).omega;
  const auto& mat = p.material;
  const auto [theta, vbar] = fig2_panels(runs, "paper_drum", om,
                                         "Fig. 2, paper's material: Theta(t) at Omega = " + f3(om, 4) + " 1/T (seed 1; dashed: transient's end)",
                                         "Fig. 2, paper's material: mean surface speed v_bar(t) (seed 1)", nullptr);
  write_file(out / "fig2_paper_theta_t.svg", plot::render_plot(theta));
  write_file(out / "fig2_paper_vbar_t.svg", plot::render_plot(vbar));

  std::ostringstream md;
  md << "\n## Fig. 2 on the paper's own material (issue 15, item 5)" << c.mark("paper_drum") << "\n\n"
     << "The paper preset's drum (D = " << f3(drum_spec(p).diameter, 0) << ", " << p.grains.count << " grains, Omega = " << f3(om, 4)
     << " 1/T; Y = " << mat.Y << ", gamma = " << mat.gamma << ", alpha = " << mat.alpha << ", gamma_sp = " << mat.gamma_sp
     << ", gamma_s = " << mat.gamma_s << ", mu = " << mat.mu << ", rho = " << p.grains.density << ", g = " << mat.g
     << "), poured, settled and turned by the steady-state protocol (one revolution after the detected transient, at most "
     << f3(kPaperDrumMaxRevolutions, 0) << "), on implicit_damping at the fraction of its limit the accuracy check "
        "validated per model (docs/accuracy.md): " << f3(kPaperDrumSafetyComposite, 2) << " for composite grains, "
     << f3(kPaperDrumSafetySphere, 2) << " for Haff-Werner spheres. Those fractions were validated on small drums turned "
        "fast (D = 34 and 48 at Omega = 0.2): applied here they are an extrapolation to fig. 2's slow drum. One engine "
        "thread a run. Theta: the steady-state mean with its block-averaged standard error (deg); a run that did not reach "
        "steady state is listed and not counted. Figures: fig2_paper_theta_t.svg, fig2_paper_vbar_t.svg, "
        "snapshot_paper_drum_*.svg.\n\n"
     << "| model | seed | dt / limit | steady | transient (rev) | measured (rev) | Theta (deg) | slips | largest overlap | wall (h) | CPU (h) |\n"
        "|---|---|---|---|---|---|---|---|---|---|---|\n";
  const double rev = 2 * std::numbers::pi / om;
  for (const auto* r : all) {
    md << "| " << model_label(r->params) << " | " << r->params.seed << " | ";
    if (!r->error.empty()) {
      md << "failed: " << r->error << " | | | | | | | | |\n";
      continue;
    }
    md << f3(r->get("dt_over_limit"), 3) << " | " << (r->get("steady_state") > 0 ? "yes" : "NO") << " | "
       << f3(r->get("transient_time") / rev, 3) << " | " << f3(r->get("revolutions_measured"), 3) << " | "
       << f3(r->get("theta_mean_deg"), 2) << " ± " << f3(r->get("theta_sem_deg"), 2) << " | " << f3(r->get("slip_events"), 0)
       << " | " << f3(r->get("max_overlap"), 3) << " | " << f3(r->wall_seconds / 3600.0, 2) << " | "
       << (std::isfinite(r->cpu_seconds) ? f3(r->cpu_seconds / 3600.0, 2) : std::string("-")) << " |\n";
  }
  if (all.empty()) md << "| (no run done yet) | | | | | | | | | | |\n";
  std::map<std::string, std::vector<const RunOutput*>> by;
  for (const auto* r : all) by[model_label(r->params)].push_back(r);
  const ModelTheta tc = model_theta(values_of(by, std::string("composite")));
  const ModelTheta ts = model_theta(values_of(by, std::string("sphere_haff_werner")));
  md << "\n| quantity | paper | ours | reads as the paper's (within 2 s.e. or 2 deg) |\n|---|---|---|---|\n"
     << "| Theta_ns, composite grains (deg) | 19 | " << theta_text(tc, by.contains("composite")) << " | " << reads_text(tc, 19.0) << " |\n"
     << "| Theta_sp, Haff-Werner spheres (deg) | 7 | " << theta_text(ts, by.contains("sphere_haff_werner")) << " | "
     << reads_text(ts, 7.0) << " |\n";
  // A verdict needs the seed-to-seed spread (verdicts.hpp): with one seed a model the runs' own
  // block-averaged errors give an indicative interval, not a verdict. (slope_ratio gives a
  // ratio of one seed no error at all, so the error is propagated here.)
  std::string ratio = "- (a model not measured)", verdict = not_determined("a model not measured").text;
  if (tc.m.n > 0 && ts.m.n > 0 && ts.m.mean != 0) {
    const double r = tc.m.mean / ts.m.mean, e = std::fabs(r) * std::hypot(tc.m.sem / tc.m.mean, ts.m.sem / ts.m.mean);
    ratio = std::isfinite(e) ? f3(r, 2) + " ± " + f3(e, 2) : f3(r, 2) + " (no error)";
    verdict = !(tc.run_error || ts.run_error) ? verdict_bound(r, e, 1.5, true).text
              : std::isfinite(e)
                  ? not_determined("one seed a model; from the runs' own block-averaged errors, which leave out the "
                                   "seed-to-seed spread, the 2-sigma interval is " + f3(r - 2 * e, 2) + " to " + f3(r + 2 * e, 2))
                        .text
                  : not_determined("one seed a model, no error recorded").text;
  }
  md << "| ratio composite / spheres | 2.7 (19/7) | " << ratio << " | |\n\n"
     << "Composite slope >= 1.5 x sphere slope on the paper's material: " << verdict_text({verdict}, c, {"paper_drum"}) << ".\n";
  return md.str();
}

}  // namespace granular::studies
