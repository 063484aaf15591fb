// results.md: the paper's numbers beside ours, the checks of issue 3 measured, the files
// written and the cost of every experiment.
#include <algorithm>
#include <cmath>
#include <numbers>
#include <sstream>

#include "drum/drum.hpp"
#include "plan.hpp"
#include "verdicts.hpp"

namespace granular::studies {

using namespace scenes;

namespace {

/// The bootstrap's verdict on m (sweeps.hpp), with the number of Omega values; a fit of a
/// partial part is said to be one.
std::string fit_text(const ThetaOmegaSweep& sw, const Completeness& c) {
  return (c.partial("theta_omega") ? "not final (part partial): " : "") + sw.boot.verdict + " [" +
         std::to_string(sw.points.size()) + " Omega]" + c.mark("theta_omega");
}

/// The stiffness check: Theta at Omega_0 per model at every factor, and its verdicts.
std::string stiffness_table(const DrumFindings& d, const Completeness& c, double om0) {
  if (!c.parts.contains("theta_stiffness")) return {};  // not in the plan (quick, paper, --only without it)
  std::ostringstream md;
  md << "## Stiffness convergence at Omega_0 (theta_stiffness)" << c.mark("theta_stiffness") << "\n\n"
        "Theta at Omega = " << f3(om0, 5) << " 1/T, mean ± seed-to-seed standard deviation over seeds 1-"
     << kStiffnessSeeds << " (the x " << f3(kDrumStiffening, 0) << " runs are theta_omega's own), with Y, alpha and k_t "
        "times the factor over the quick material's. Two questions: is the study's x "
     << f3(kDrumStiffening, 0) << " slope within 2 standard errors of the stiffest one measured (is it the model's), and "
        "are the two stiffest factors planned within 2 standard errors of each other (is the stiff limit reached)? The "
        "spheres have one factor more (x " << f3(std::end(kSphereStiffnessFactors)[-1], 0) << "): at x 64 they had not "
        "converged (theta_stiffness.svg, .csv).\n\n"
        "| model |";
  std::vector<double> all = factors_of("sphere_haff_werner");
  for (double x : all) md << " Y x " << f3(x, 0) << " (deg) |";
  md << " x " << f3(kDrumStiffening, 0) << " within 2 s.e. of the stiffest measured | the two stiffest within 2 s.e. |\n|---|";
  for (std::size_t i = 0; i < all.size() + 2; ++i) md << "---|";
  md << "\n";
  for (const char* label : {"composite", "sphere_haff_werner", "sphere_cundall_strack"}) {
    md << "| " << label << " |";
    const auto planned = factors_of(label);
    for (double x : all) {
      const bool in_plan = std::find(planned.begin(), planned.end(), x) != planned.end();
      const auto m = stiffness_at(d, label, x);
      md << " " << (!in_plan ? std::string("not planned") : m.n == 0 ? std::string("pending (0 of ") + std::to_string(kStiffnessSeeds) + " seeds)" : pm(m, 2)) << " |";
    }
    const auto n = planned.size();
    md << " " << stiffness_convergence(d, label).verdict << " | "
       << stiffness_convergence(d, label, planned[n - 2], planned[n - 1]).verdict << " |\n";
  }
  md << "\n";
  return md.str();
}

/// " (sem x)" of a mean over seeds, nothing for one seed (no error).
std::string sem_text(const MeanSd& m) { return m.n > 1 ? " (sem " + f3(m.sem, 1) + ")" : ""; }

/// The ratio rows' note while the stiffness check has not shown the slopes converged in Y
/// (the ratio at x kDrumStiffening is that material's, not the model's).
std::string convergence_note(const DrumFindings& d, const char* sphere_label) {
  std::string unshown;
  for (const char* label : {"composite", sphere_label})
    if (!stiffness_convergence(d, label).converged) unshown += std::string(unshown.empty() ? "" : ", ") + label;
  return unshown.empty() ? "" : " (slope not shown converged in Y: " + unshown + "; see Stiffness convergence)";
}

/// Every drum run of the steady-state protocol: its transient and how much it measured.
std::string drum_runs_table(const DrumFindings& d) {
  std::ostringstream md;
  md << "## Drum runs (steady-state protocol, docs/scenes.md)\n\n"
        "| experiment | model | Omega (1/T) | seed | steady | transient (rev) | measured (rev) | Theta (deg) | slips |\n"
        "|---|---|---|---|---|---|---|---|---|\n";
  for (const auto* r : d.runs) {
    const double om = drum_spec(r->params).omega, rev = om > 0 ? 2 * std::numbers::pi / om : 0.0;
    md << "| " << r->tag << (r->tag == "theta_stiffness" ? " (Y x " + f3(drum_stiffening(r->params), 0) + ")" : "") << " | "
       << model_label(r->params) << " | " << f3(om, 5) << " | " << r->params.seed << " | ";
    if (!r->error.empty()) {
      md << "failed: " << r->error << " | | | | |\n";
      continue;
    }
    md << (r->get("steady_state") > 0 ? "yes" : "NO") << " | " << f3(rev > 0 ? r->get("transient_time") / rev : 0.0, 3)
       << " | " << f3(r->get("revolutions_measured"), 3) << " | " << f3(r->get("theta_mean_deg"), 2) << " ± "
       << f3(r->get("theta_sem_deg"), 2) << " | " << f3(r->get("slip_events"), 0) << " |\n";
  }
  md << "\n";
  return md.str();
}

std::string paper_table(const ReproduceOptions& o, const Runs& runs, const RunTotals& totals, double om0, const Findings& f) {
  const auto& c = totals.completeness;
  const std::string d0 = c.mark("theta_omega@Omega_0"), hp = c.mark("heap_platform"), hg = c.mark("heap_growth");
  const std::string ph = c.mark("phi_shape"), py = c.mark("phi_shape_paper_y"), lm = c.mark("lammps");
  const auto ratio = composite_over_sphere(f.drum);
  const auto ratio_cs = composite_over_sphere(f.drum, true);
  const auto& g = f.growth;
  const auto& av = f.avalanches;
  const auto& ps = f.phi_shape.stiffened;
  const auto dC = mean_sd(values_of(g.phi_change, GrainModel::composite)), dS = mean_sd(values_of(g.phi_change, GrainModel::sphere));
  const auto Pc_half = mean_sd(values_of(g.phi_half, GrainModel::composite)), Pc_full = mean_sd(values_of(g.phi_full, GrainModel::composite));
  const auto Ps_half = mean_sd(values_of(g.phi_half, GrainModel::sphere)), Ps_full = mean_sd(values_of(g.phi_full, GrainModel::sphere));
  MeanSd phi_sm;
  for (const auto& p : ps.below)
    if (std::fabs(p.x - kShapeMax) < 1e-6) phi_sm = p.y;
  const auto mle_c = mean_sd(values_of(av.mle, GrainModel::composite)), lsq_c = mean_sd(values_of(av.lsq, GrainModel::composite));
  const auto dec_c = mean_sd(values_of(av.decades, GrainModel::composite));
  const auto cnt_c = mean_sd(values_of(av.counts, GrainModel::composite)), cnt_s = mean_sd(values_of(av.counts, GrainModel::sphere));
  const auto l_hw = mean_sd(values_of(f.lammps, engine::FrictionModel::haff_werner));
  const auto l_cs = mean_sd(values_of(f.lammps, engine::FrictionModel::cundall_strack));
  const double pooled_decades = decades_spanned(av.sizes_composite);

  // Phi(S) at the paper's Y beside the stiffened series, ratio by ratio.
  std::string stiffness_rows;
  const double stiff = phi_shape_stiffening(kThinnestCornerRatio);
  for (const auto& p : f.phi_shape.paper_y.below) {
    std::string stiffer = "n/a";
    for (const auto& q : ps.below)
      if (std::fabs(q.x - p.x) < 1e-9) stiffer = pm(q.y);
    stiffness_rows += "| Phi at S = " + f3(p.x, 3) + ", paper's Y / Y x " + f3(stiff, 0) + " (deg) | | | " + pm(p.y) + " / " + stiffer + py + " |\n";
  }
  std::ostringstream md;
  md << "# Reproduction: preset `" << o.preset << "`, " << (o.preset == "standard" ? std::max(5, o.seeds) : o.seeds) << " seed(s)\n\n"
     << "Values are mean ± seed-to-seed standard deviation (n = number of seeds; one seed: its value, \"(n = 1)\", no spread). Runs: " << runs.all.size()
     << (c.complete() ? "" : " (PARTIAL: see \"Partial report\" below)") << ", failed: " << totals.failures << ", reused from runs/: "
     << totals.reused << ", run time of all runs " << f3(totals.run_seconds / 3600.0, 2) << " h (their wall times summed, one engine thread each), "
     << "CPU time " << f3(totals.cpu_seconds / 3600.0, 2) << " h (of the " << totals.cpu_known << " runs that recorded it); this "
     << "reproduce's wall time " << f3(totals.wall_seconds / 60.0, 1) << " min on " << o.workers << " worker(s).\n\n"
     << "| quantity | paper's simulation | experiment cited | ours |\n|---|---|---|---|\n"
     << "| mean drum slope, composite grains, Omega = " << f3(om0, 5) << " (deg) | 19 | about 27 | " << pm(f.drum.theta_composite) << d0 << " |\n"
     << "| mean drum slope, spheres with Coulomb friction (Haff-Werner) (deg) | 7 | | " << pm(f.drum.theta_sphere) << d0 << " |\n"
     << "| mean drum slope, spheres with static friction (Cundall-Strack) (deg) | not tried | | " << pm(f.drum.theta_sphere_cs) << d0 << " |\n"
     << "| ratio composite / spheres (Haff-Werner) | 2.7 (19/7) | | " << ratio_text(ratio) << d0
     << convergence_note(f.drum, "sphere_haff_werner") << " |\n"
     << "| ratio composite / spheres (Cundall-Strack) | not tried | | " << ratio_text(ratio_cs) << d0
     << convergence_note(f.drum, "sphere_cundall_strack") << " |\n"
     << "| exponent m in Omega ~ (Theta - Theta_c)^m, composite | about 1.25 (stick-slip) | 0.5 ± 0.1 (continuous) | "
     << fit_text(f.drum.composite, c) << " |\n"
     << "| exponent m, spheres (Haff-Werner) | | | " << fit_text(f.drum.sphere, c) << " |\n"
     << "| exponent m, spheres (Cundall-Strack) | not tried | | " << fit_text(f.drum.sphere_cs, c) << " |\n"
     << "| avalanche size exponent, maximum likelihood (per seed) | about -1.4 | -2.5, -2.134 | " << pm(mle_c, 2) << hp << " |\n"
     << "| avalanche size exponent, least squares on log bins (per seed) | about -1.4 | -2.5, -2.134 | " << pm(lsq_c, 2) << hp << " |\n"
     << "| avalanche size exponent, pooled seeds: MLE / LSQ | about -1.4 | | "
     << (av.pooled_mle.ok ? f3(av.pooled_mle.exponent, 2) + " ± " + f3(av.pooled_mle.error, 2) + " (x_min " + f3(av.pooled_mle.x_min, 0) + ")"
                          : "n/a")
     << " / " << (av.pooled_lsq.ok ? f3(av.pooled_lsq.exponent, 2) + " ± " + f3(av.pooled_lsq.error, 2) : "n/a") << hp << " |\n"
     << "| avalanches per run (composite / spheres) | spheres: none | | " << pm(cnt_c, 0) << " / " << pm(cnt_s, 0) << hp << " |\n"
     << "| decades spanned by avalanche sizes (per seed / pooled) | about 1.5 (fig. 5) | | " << pm(dec_c, 2) << " / "
     << f3(pooled_decades, 2) << hp << " |\n"
     << "| heap slope at S = S_m, Y x " << f3(stiff, 0) << " (deg) | 23.1 | about 25 | " << pm(phi_sm) << ph << " |\n"
     << stiffness_rows
     << "| S of the steepest heap, Y x " << f3(stiff, 0) << " | S_m = 0.255 | | "
     << (ps.phi_max.n == 0 ? pm(ps.phi_max)
                           : f3(ps.s_at_max, 3) + " (L/r = " + f3(ps.ratio_at_max, 2) + ", Phi = " + pm(ps.phi_max) + ")")
     << ph << " |\n"
     << "| heap of composite grains: Phi at N/2 -> N (deg) | independent of N | | " << pm(Pc_half) << " -> " << pm(Pc_full)
     << "; change " << pm(dC) << hg << " |\n"
     << "| heap of spheres: Phi at N/2 -> N (deg) | falls as the heap grows | | " << pm(Ps_half) << " -> " << pm(Ps_full)
     << "; change " << pm(dS) << hg << " |\n"
     << "| LAMMPS cross-check, Haff-Werner drum (deg) | LAMMPS 16.0 ± 0.8 | | " << pm(l_hw) << lm << " |\n"
     << "| LAMMPS cross-check, Cundall-Strack drum (deg) | LAMMPS 24.1 ± 1.5 | | " << pm(l_cs) << lm << " |\n\n";
  return md.str();
}

/// The checks of issue 3, measured, each with its verdict from the number and its error.
std::string issue_checks(const Findings& f, const Completeness& c) {
  const auto ratio = composite_over_sphere(f.drum);
  const auto dC = mean_sd(values_of(f.growth.phi_change, GrainModel::composite));
  const auto dS = mean_sd(values_of(f.growth.phi_change, GrainModel::sphere));
  const auto& sizes_c = f.avalanches.sizes_composite;
  const double pooled_decades = decades_spanned(sizes_c);
  const auto dec_c = mean_sd(values_of(f.avalanches.decades, GrainModel::composite));
  const auto& ps = f.phi_shape.stiffened;
  // The ratio is the models' only where both slopes are shown converged in Y.
  const auto v1 = !convergence_note(f.drum, "sphere_haff_werner").empty()
                      ? not_determined("a slope not shown converged in Y: see Stiffness convergence")
                      : verdict_bound(ratio.value, ratio.error, 1.5, true);
  // |change| <= 2: the interval of |mean| (|mean| +- 2 sem) against 2.
  const auto v2a = dC.n == 0 ? not_determined("not measured") : verdict_bound(std::fabs(dC.mean), dC.n > 1 ? dC.sem : 0.0, 2.0, false);
  const auto v2b = dS.n == 0 ? not_determined("not measured") : verdict_bound(dS.mean, dS.n > 1 ? dS.sem : 0.0, 0.0, false);
  // A span of sizes is a count, read without an error.
  const Verdict v3 = sizes_c.empty() ? not_determined("not measured") : Verdict{pooled_decades >= 1.5 ? "holds" : "does not hold"};
  const auto v4 = phi_max_verdict(ps);
  std::ostringstream md;
  md << "## Checks of issue 3\n\nA verdict reads the number with its error (mean ± 2 standard errors over the seeds): "
        "holds / does not hold when that interval lies wholly on one side of the bound, not determined otherwise.\n\n"
        "| check | measured | verdict |\n|---|---|---|\n"
     << "| composite drum slope >= 1.5 x sphere drum slope at the same Omega | ratio " << ratio_text(ratio)
     << " | " << verdict_text(v1, c, {"theta_omega@Omega_0"}) << " |\n"
     << "| composite heap slope steady within 2 deg as the grain count doubles | change " << pm(dC) << sem_text(dC) << " | "
     << verdict_text(v2a, c, {"heap_growth"}) << " |\n"
     << "| sphere heap slope falls as the grain count doubles | change " << pm(dS) << sem_text(dS) << " | "
     << verdict_text(v2b, c, {"heap_growth"}) << " |\n"
     << "| avalanche distribution spans >= 1.5 decades | pooled " << f3(pooled_decades, 2) << " decades (per seed " << pm(dec_c, 2)
     << ") | " << verdict_text(v3, c, {"heap_platform"}) << " |\n"
     << "| Phi(S) highest near S_m (L/r 6 to 14), by more than 2 sigma | steepest at S = " << f3(ps.s_at_max, 3) << " (L/r = "
     << f3(ps.ratio_at_max, 2) << ") | " << verdict_text(v4, c, {"phi_shape"}) << " |\n\n"
     << "Files: fig2_theta_t.svg, fig2_vbar_t.svg, fig3_theta_omega.svg, fig4_heap_mass.svg, fig5_avalanche_sizes.svg, "
        "fig6_phi_shape.svg, heap_growth.svg, phi_n.svg, xi_map.svg, theta_stiffness.svg, snapshot_*.svg; CSV: drum_runs, drum_timeseries, theta_omega, "
        "theta_stiffness, xi_map, heap_growth, phi_n, "
        "heap_mass, avalanches, avalanche_histogram, phi_shape, lammps_check.\n";
  return md.str();
}

/// Per-experiment cost, for the record, and which builds ran the runs (a study resumed over
/// several sessions may mix them).
std::string cost_table(const Runs& runs) {
  std::map<std::string, std::pair<double, double>> cost;
  for (const auto& r : runs.all) {
    auto& [secs, n] = cost[r.tag + " " + model_label(r.params)];
    secs += r.wall_seconds;
    n += 1;
  }
  std::ostringstream md;
  md << "\n## Cost\n\n| experiment | runs | wall s (sum) | dt (T) |\n|---|---|---|---|\n";
  for (const auto& [k, v] : cost) {
    double dt = 0;
    for (const auto& r : runs.all)
      if (r.tag + " " + model_label(r.params) == k) dt = r.get("dt");
    md << "| " << k << " | " << v.second << " | " << f3(v.first, 0) << " | " << dt << " |\n";
  }
  std::map<std::string, int> builds;
  for (const auto& r : runs.all) ++builds[r.built_by.empty() ? "unknown" : r.built_by];
  md << "\nRuns by build (commit, engine version):";
  for (const auto& [b, n] : builds) md << " " << b << ": " << n << ";";
  md << "\n";
  return md.str();
}

}  // namespace

std::string results_markdown(const ReproduceOptions& o, const Runs& runs, const RunTotals& totals, double omega0,
                             const Findings& f) {
  return paper_table(o, runs, totals, omega0, f) + partial_markdown(totals.completeness) +
         verdicts_markdown(runs, f, totals.completeness, omega0) + stiffness_table(f.drum, totals.completeness, omega0) + drum_runs_table(f.drum) +
         issue_checks(f, totals.completeness) + cost_table(runs);
}

}  // namespace granular::studies
