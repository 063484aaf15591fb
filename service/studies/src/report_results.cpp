// results.md: the paper's numbers beside ours, the checks of issue 3 measured, the files
// written and the cost of every experiment.
#include <algorithm>
#include <cmath>
#include <numbers>
#include <sstream>

#include "drum/drum.hpp"
#include "plan.hpp"
#include "report.hpp"

namespace granular::studies {

using namespace scenes;

namespace {

struct SlopeRatio {
  double value = 0.0, error = 0.0;  ///< error NaN when a model has one seed (no error to propagate)
  std::size_t n_composite = 0, n_sphere = 0;
};

/// Composite over sphere drum slope at Omega_0, its error from the two standard errors
/// (first order).
SlopeRatio composite_over_sphere(const DrumFindings& d, bool cundall_strack = false) {
  const auto& Tc = d.theta_composite;
  const auto& Ts = cundall_strack ? d.theta_sphere_cs : d.theta_sphere;
  SlopeRatio r;
  r.n_composite = Tc.n, r.n_sphere = Ts.n;
  r.value = Tc.n > 0 && Ts.n > 0 && Ts.mean != 0 ? Tc.mean / Ts.mean : std::nan("");
  r.error = Tc.n < 2 || Ts.n < 2 ? std::nan("")
                                 : std::fabs(r.value) * std::hypot(Tc.mean != 0 ? Tc.sem / Tc.mean : 0, Ts.mean != 0 ? Ts.sem / Ts.mean : 0);
  return r;
}

std::string ratio_text(const SlopeRatio& r) {
  if (!std::isfinite(r.value)) return "- (a model not measured)";
  if (!std::isfinite(r.error))
    return f3(r.value, 2) + " (n = " + std::to_string(r.n_composite) + " composite, " + std::to_string(r.n_sphere) + " spheres: no error)";
  return f3(r.value, 2) + " ± " + f3(r.error, 2);
}

/// The bootstrap's verdict on m (sweeps.hpp), with the number of Omega values; a fit of a
/// partial part is said to be one.
std::string fit_text(const ThetaOmegaSweep& sw, const Completeness& c) {
  return (c.partial("theta_omega") ? "not final (part partial): " : "") + sw.boot.verdict + " [" +
         std::to_string(sw.points.size()) + " Omega]" + c.mark("theta_omega");
}

/// A check's verdict from its number and error (issue 15, item 9): the claim holds when the
/// number's 2-sigma interval lies wholly on the claim's side of the bound, does not hold when
/// it lies wholly on the other side, and is not determined otherwise, or without an error
/// (fewer than 2 seeds), or while its part of the plan is partial.
struct Verdict {
  std::string text;
};
Verdict not_determined(const std::string& why) { return {"not determined (" + why + ")"}; }
/// The claim lo_claim <= x (at_least) or x <= bound, x = mean, err = its standard error.
Verdict verdict_bound(double x, double err, double bound, bool at_least) {
  if (!std::isfinite(x)) return not_determined("not measured");
  if (!(err > 0) || !std::isfinite(err)) return not_determined("no error: fewer than 2 seeds");
  const double lo = x - 2 * err, hi = x + 2 * err;
  if (at_least ? lo >= bound : hi <= bound) return {"holds"};
  if (at_least ? hi < bound : lo > bound) return {"does not hold"};
  return not_determined("the 2-sigma interval " + f3(lo, 2) + " to " + f3(hi, 2) + " contains " + f3(bound, 2));
}
std::string verdict_text(const Verdict& v, const Completeness& c, std::initializer_list<const char*> parts) {
  for (const char* tag : parts)
    if (c.partial(tag)) return "not determined (part " + std::string(tag) + " partial: " + c.mark(tag).substr(11);
  return v.text;
}

/// "Phi(S) highest near S_m": the steepest heap at L/r in [6, 14] (the S_m grain or one of
/// its neighbours in L/r) and its Phi above every heap outside that window by more than
/// twice their combined standard error; does not hold when a heap outside the window is so
/// far above every heap inside it.
Verdict phi_max_verdict(const PhiShapeSweep& ps) {
  struct P { double ratio; MeanSd y; };
  std::vector<P> in, out;
  std::vector<double> seen;
  for (const auto* side : {&ps.below, &ps.above})
    for (const auto& p : *side) {
      const double ratio = ratio_from_shape(p.x, side == &ps.above);
      bool dup = false;
      for (double r : seen) dup = dup || std::fabs(r - ratio) < 1e-6;
      if (dup) continue;
      seen.push_back(ratio);
      (ratio >= 6.0 - 1e-6 && ratio <= 14.0 + 1e-6 ? in : out).push_back({ratio, p.y});
    }
  if (in.empty() || out.empty()) return not_determined("not measured on both sides of the window");
  for (const auto* v : {&in, &out})
    for (const auto& p : *v)
      if (p.y.n < 2) return not_determined("fewer than 2 seeds at L/r = " + f3(p.ratio, 2));
  const auto above = [](const MeanSd& a, const MeanSd& b) { return a.mean - b.mean > 2 * std::hypot(a.sem, b.sem); };
  const P* best = &in.front();
  for (const auto& p : in)
    if (p.y.mean > best->y.mean) best = &p;
  bool all = true;
  for (const auto& q : out) all = all && above(best->y, q.y);
  if (all) return {"holds"};
  for (const auto& q : out) {
    bool over = true;
    for (const auto& p : in) over = over && above(q.y, p.y);
    if (over) return {"does not hold"};
  }
  return not_determined("the steepest heap in the window is not 2 sigma above every heap outside it");
}

/// Whether a model's Theta at the study's stiffness (x kDrumStiffening) is within 2 standard
/// errors of the difference (hypot of the two seed s.e.) of its Theta at the stiffest factor:
/// the stiffness check's question (theta_stiffness). "yes" says the x 4 slope is not shown to
/// differ; "no" that it moves with Y beyond its errors.
struct Convergence {
  std::string verdict;  ///< "yes ...", "no ..." or "not determined (...)"
  bool converged = false;
};
Convergence stiffness_convergence(const DrumFindings& d, const std::string& label, const Completeness& c) {
  const double stiffest = std::end(kStiffnessFactors)[-1];
  const auto it = d.stiffness.find(label);
  const auto at = [&](double factor) {
    if (it == d.stiffness.end()) return MeanSd{};
    const auto p = it->second.find(factor);
    return p == it->second.end() ? MeanSd{} : p->second;
  };
  const auto a = at(kDrumStiffening), b = at(stiffest);
  const std::string x4 = "x " + f3(kDrumStiffening, 0), x64 = "x " + f3(stiffest, 0);
  if (c.partial("theta_stiffness")) return {"not determined (part theta_stiffness partial: " + c.mark("theta_stiffness").substr(11), false};
  if (a.n < static_cast<std::size_t>(kStiffnessSeeds))
    return {"not determined (" + x4 + ": " + std::to_string(a.n) + " of " + std::to_string(kStiffnessSeeds) + " seeds)", false};
  if (b.n < 2) return {"not determined (" + x64 + ": fewer than 2 seeds)", false};
  const double diff = a.mean - b.mean, err = std::hypot(a.sem, b.sem);
  const std::string d_text = x4 + " - " + x64 + " = " + f3(diff, 2) + " ± " + f3(err, 2) + " deg";
  if (std::fabs(diff) <= 2 * err) return {"yes: " + d_text + ", within 2 s.e.", true};
  return {"no: " + d_text + ", beyond 2 s.e. (not converged at " + x4 + ")", false};
}

/// The stiffness check: Theta at Omega_0 per model at every factor, and its verdict.
std::string stiffness_table(const DrumFindings& d, const Completeness& c, double om0) {
  if (!c.parts.contains("theta_stiffness")) return {};  // not in the plan (quick, paper, --only without it)
  std::ostringstream md;
  md << "## Stiffness convergence at Omega_0 (theta_stiffness)\n\n"
        "Theta at Omega = " << f3(om0, 5) << " 1/T, mean ± seed-to-seed standard deviation over seeds 1-"
     << kStiffnessSeeds << " (the x " << f3(kDrumStiffening, 0) << " runs are theta_omega's own), with Y, alpha and k_t "
        "times the factor over the quick material's; the question is whether the study's x "
     << f3(kDrumStiffening, 0) << " slope is within 2 standard errors of the stiffest one (theta_stiffness.svg, .csv).\n\n"
        "| model |";
  std::vector<double> factors{kDrumStiffening};
  factors.insert(factors.end(), std::begin(kStiffnessFactors), std::end(kStiffnessFactors));
  for (double x : factors) md << " Y x " << f3(x, 0) << " (deg) |";
  md << " x " << f3(kDrumStiffening, 0) << " within 2 s.e. of x " << f3(factors.back(), 0) << " |\n|---|";
  for (std::size_t i = 0; i <= factors.size(); ++i) md << "---|";
  md << "\n";
  for (const char* label : {"composite", "sphere_haff_werner", "sphere_cundall_strack"}) {
    md << "| " << label << " |";
    const auto it = d.stiffness.find(label);
    for (double x : factors) {
      MeanSd m;
      if (it != d.stiffness.end())
        if (const auto p = it->second.find(x); p != it->second.end()) m = p->second;
      md << " " << pm(m, 2) << " |";
    }
    md << " " << stiffness_convergence(d, label, c).verdict << " |\n";
  }
  md << "\n";
  return md.str();
}

/// " (sem x)" of a mean over seeds, nothing for one seed (no error).
std::string sem_text(const MeanSd& m) { return m.n > 1 ? " (sem " + f3(m.sem, 1) + ")" : ""; }

/// The ratio rows' note while the stiffness check has not shown the slopes converged in Y
/// (the ratio at x kDrumStiffening is that material's, not the model's).
std::string convergence_note(const DrumFindings& d, const Completeness& c, const char* sphere_label) {
  std::string unshown;
  for (const char* label : {"composite", sphere_label})
    if (!stiffness_convergence(d, label, c).converged) unshown += std::string(unshown.empty() ? "" : ", ") + label;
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
     << convergence_note(f.drum, c, "sphere_haff_werner") << " |\n"
     << "| ratio composite / spheres (Cundall-Strack) | not tried | | " << ratio_text(ratio_cs) << d0
     << convergence_note(f.drum, c, "sphere_cundall_strack") << " |\n"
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
  const auto v1 = !convergence_note(f.drum, c, "sphere_haff_werner").empty()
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
         stiffness_table(f.drum, totals.completeness, omega0) + drum_runs_table(f.drum) +
         issue_checks(f, totals.completeness) + cost_table(runs);
}

}  // namespace granular::studies
