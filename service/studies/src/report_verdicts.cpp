// The report's verdicts: slope ratios and their errors, a verdict from a number and its
// error, the stiffness check, and results.md's "Verdicts" section - per claim of the paper
// what the complete parts show, generated from the runs.
#include <algorithm>
#include <cmath>
#include <map>
#include <sstream>
#include <tuple>

#include "drum/drum.hpp"
#include "drum/drum_state.hpp"
#include "plan.hpp"
#include "verdicts.hpp"

namespace granular::studies {

using namespace scenes;

SlopeRatio slope_ratio(const MeanSd& Tc, const MeanSd& Ts) {
  SlopeRatio r;
  r.n_composite = Tc.n, r.n_sphere = Ts.n;
  r.value = Tc.n > 0 && Ts.n > 0 && Ts.mean != 0 ? Tc.mean / Ts.mean : std::nan("");
  r.error = Tc.n < 2 || Ts.n < 2 ? std::nan("")
                                 : std::fabs(r.value) * std::hypot(Tc.mean != 0 ? Tc.sem / Tc.mean : 0, Ts.mean != 0 ? Ts.sem / Ts.mean : 0);
  return r;
}

SlopeRatio composite_over_sphere(const DrumFindings& d, bool cundall_strack) {
  return slope_ratio(d.theta_composite, cundall_strack ? d.theta_sphere_cs : d.theta_sphere);
}

std::string ratio_text(const SlopeRatio& r) {
  if (!std::isfinite(r.value)) return "- (a model not measured)";
  if (!std::isfinite(r.error))
    return f3(r.value, 2) + " (n = " + std::to_string(r.n_composite) + " composite, " + std::to_string(r.n_sphere) + " spheres: no error)";
  return f3(r.value, 2) + " ± " + f3(r.error, 2);
}

Verdict not_determined(const std::string& why) { return {"not determined (" + why + ")"}; }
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

MeanSd stiffness_at(const DrumFindings& d, const std::string& label, double factor) {
  const auto it = d.stiffness.find(label);
  if (it == d.stiffness.end()) return {};
  const auto p = it->second.find(factor);
  return p == it->second.end() ? MeanSd{} : p->second;
}
Convergence stiffness_convergence(const DrumFindings& d, const std::string& label, double from, double to) {
  const auto a = stiffness_at(d, label, from), b = stiffness_at(d, label, to);
  const std::string xa = "x " + f3(from, 0), xb = "x " + f3(to, 0);
  const auto seeds = static_cast<std::size_t>(kStiffnessSeeds);
  for (const auto& [m, x] : {std::pair{a, xa}, std::pair{b, xb}})
    if (m.n < seeds)
      return {"pending: part theta_stiffness not complete (" + x + ": " + std::to_string(m.n) + " of " + std::to_string(seeds) + " seeds)", false};
  const double diff = a.mean - b.mean, err = std::hypot(a.sem, b.sem);
  const std::string d_text = xa + " - " + xb + " = " + f3(diff, 2) + " ± " + f3(err, 2) + " deg";
  if (std::fabs(diff) <= 2 * err) return {"yes: " + d_text + ", within 2 s.e.", true};
  return {"no: " + d_text + ", beyond 2 s.e.", false};
}
std::vector<double> factors_of(const std::string& label) {
  std::vector<double> f{kDrumStiffening};
  const auto more = stiffness_factors(label == "composite" ? GrainModel::composite : GrainModel::sphere);
  f.insert(f.end(), more.begin(), more.end());
  return f;
}
double stiffest_measured(const DrumFindings& d, const std::string& label) {
  double best = kDrumStiffening;
  for (double x : factors_of(label))
    if (stiffness_at(d, label, x).n >= static_cast<std::size_t>(kStiffnessSeeds)) best = x;
  return best;
}
Convergence stiffness_convergence(const DrumFindings& d, const std::string& label) {
  const double to = stiffest_measured(d, label);
  if (to == kDrumStiffening) return stiffness_convergence(d, label, kDrumStiffening, factors_of(label).back());
  return stiffness_convergence(d, label, kDrumStiffening, to);
}


namespace {

constexpr double kPaperRatio = 19.0 / 7.0;     ///< the paper's composite / sphere drum slope
constexpr double kPaperStickSlipM = 1.25;      ///< its exponent m of Theta(Omega) in stick-slip
constexpr double kPaperAvalancheExponent = -1.4;
constexpr int kMinSlips = 5;                   ///< issue 15: at least 5 slip events a slow composite run

/// "pending: part X not complete (n of N runs)" for the first of `parts` that is partial or
/// not in this report's plan (--only without it); empty when every one is complete.
std::string pending(const Completeness& c, std::initializer_list<const char*> parts) {
  for (const char* tag : parts) {
    const auto it = c.parts.find(tag);
    if (it == c.parts.end()) return "pending: part " + std::string(tag) + " not complete (not in this report's plan: none of its runs read)";
    if (it->second.done < it->second.planned)
      return "pending: part " + std::string(tag) + " not complete (" + std::to_string(it->second.done) + " of " +
             std::to_string(it->second.planned) + " runs)";
  }
  return {};
}

/// "mean ± s.e. (n = N)", one seed without an error.
std::string se(const MeanSd& m, int prec = 2) {
  if (m.n == 0) return "not measured";
  if (m.n == 1) return f3(m.mean, prec) + " (n = 1, no error)";
  return f3(m.mean, prec) + " ± " + f3(m.sem, prec) + " (s.e., n = " + std::to_string(m.n) + ")";
}

const char* drum_labels[] = {"composite", "sphere_haff_werner", "sphere_cundall_strack"};

/// A summary field over the successful runs of `tag` and model `label` at Omega = om.
std::vector<double> field_of(const Runs& runs, const char* tag, const std::string& label, double om, const char* field) {
  std::vector<double> v;
  for (const auto* r : runs.select(tag))
    if (r->error.empty() && model_label(r->params) == label && drum_spec(r->params).omega == om) v.push_back(r->get(field));
  return v;
}

std::string stick_slip(const Runs& runs, const Completeness& c, double om0, double om_max) {
  std::ostringstream md;
  md << "### Stick-slip in a slow drum\n\n- Paper: at its lowest Omega the composite drum moves by stick-slip (Theta "
        "rises with the drum and falls in avalanches).\n- Measured (theta_omega at Omega_0 = "
     << f3(om0, 5) << " 1/T; a slip is a fall of Theta of at least " << f3(DrumState::kSlipDropDeg, 0) << " deg within "
     << f3(DrumState::kSlipMaxRevolutions, 2) << " revolution, fixed before the study): ";
  std::vector<double> comp;
  for (const char* label : drum_labels) {
    const auto slips = field_of(runs, "theta_omega", label, om0, "slip_events");
    const auto size = mean_sd(field_of(runs, "theta_omega", label, om0, "slip_size_mean_deg"));
    const auto m = mean_sd(slips);
    if (std::string(label) == "composite") comp = slips;
    md << label << " " << pm(m, 1) << " slip events a run over its revolution measured"
       << (slips.empty() ? std::string() : " (range " + f3(*std::min_element(slips.begin(), slips.end()), 0) + "-" + f3(*std::max_element(slips.begin(), slips.end()), 0) + ")")
       << ", mean drop " << se(size, 1) << " deg; ";
  }
  if (om_max > om0 && !c.partial("theta_omega")) {
    const auto fast = mean_sd(field_of(runs, "theta_omega", "composite", om_max, "slips_per_revolution"));
    md << "composite at " << f3(om_max, 4) << " 1/T: " << se(fast, 1) << " slips per revolution.";
  }
  md << "\n- Verdict: ";
  if (const auto p = pending(c, {"theta_omega@Omega_0"}); !p.empty()) md << p;
  else if (comp.empty()) md << "not determined (not measured)";
  else {
    const double lo = *std::min_element(comp.begin(), comp.end()), hi = *std::max_element(comp.begin(), comp.end());
    if (lo >= kMinSlips) md << "**holds**: every composite run at Omega_0 has at least " << kMinSlips << " slip events (" << f3(lo, 0) << "-" << f3(hi, 0) << ").";
    else if (hi < kMinSlips) md << "**does not hold**: no composite run at Omega_0 has " << kMinSlips << " slip events.";
    else md << "not determined (" << f3(lo, 0) << "-" << f3(hi, 0) << " slip events: some runs below " << kMinSlips << ").";
    md << " The spheres slip at Omega_0 too (above): stick-slip alone does not tell the models apart here.";
  }
  md << "\n\n";
  return md.str();
}

std::string slope_ratio_claim(const DrumFindings& d, const Completeness& c) {
  std::ostringstream md;
  md << "### Theta of composite grains against spheres: 19 deg against 7 deg\n\n- Paper: composite grains " << 19
     << " deg, Coulomb (Haff-Werner) spheres 7 deg at its lowest Omega, a ratio of " << f3(kPaperRatio, 2)
     << ".\n- Measured at the study's stiffness (Y x " << f3(kDrumStiffening, 0) << ", theta_omega at Omega_0): composite "
     << se(d.theta_composite) << ", Haff-Werner " << se(d.theta_sphere) << ", Cundall-Strack " << se(d.theta_sphere_cs)
     << " deg; ratios " << ratio_text(composite_over_sphere(d)) << " (Haff-Werner) and " << ratio_text(composite_over_sphere(d, true))
     << " (Cundall-Strack).\n";
  const double xc = stiffest_measured(d, "composite");
  const auto Tc = stiffness_at(d, "composite", xc);
  // The paper's claim is about its Coulomb (Haff-Werner) spheres; Cundall-Strack's stiff limit
  // is reported beside it but does not hold the claim's verdict back.
  bool hw_converged = false, cs_converged = false, all_below = true;
  std::string open_parts;
  double largest = 0.0;
  // Below the paper's ratio beyond 2 s.e. at x kDrumStiffening and at the stiffest measured.
  const auto below = [&](const SlopeRatio& r) {
    largest = std::max(largest, r.value);
    return std::isfinite(r.error) && r.value + 2 * r.error < kPaperRatio;
  };
  all_below = below(composite_over_sphere(d)) && below(composite_over_sphere(d, true));
  for (const char* label : {"sphere_haff_werner", "sphere_cundall_strack"}) {
    const double xs = stiffest_measured(d, label);
    const auto Ts = stiffness_at(d, label, xs);
    const auto f = factors_of(label);
    const auto conv = stiffness_convergence(d, label, f[f.size() - 2], f.back());
    (std::string(label) == "sphere_haff_werner" ? hw_converged : cs_converged) = conv.converged;
    all_below = below(slope_ratio(Tc, Ts)) && all_below;
    md << "- " << label << " at its stiffest factor measured (x " << f3(xs, 0) << ", seeds 1-" << kStiffnessSeeds << "): "
       << se(Ts) << " deg; composite at x " << f3(xc, 0) << " " << se(Tc) << "; ratio " << ratio_text(slope_ratio(Tc, Ts))
       << ". Its stiff limit (x " << f3(f[f.size() - 2], 0) << " against x " << f3(f.back(), 0) << "): " << conv.verdict << ".";
    if (!conv.converged) {
      // How far the slope still has to fall for the paper's ratio, and the last measured fall.
      md << " The paper's ratio needs " << f3(Tc.mean / kPaperRatio, 1) << " deg";
      std::vector<double> measured;
      for (double x : f)
        if (stiffness_at(d, label, x).n >= static_cast<std::size_t>(kStiffnessSeeds)) measured.push_back(x);
      if (measured.size() >= 2) {
        const double a = measured[measured.size() - 2], b = measured.back();
        const auto A = stiffness_at(d, label, a), B = stiffness_at(d, label, b);
        md << "; from x " << f3(a, 0) << " to x " << f3(b, 0) << " it fell " << f3(A.mean - B.mean, 2) << " ± "
           << f3(std::hypot(A.sem, B.sem), 2) << " deg";
      }
      md << ".";
    }
    md << "\n";
    if (!conv.converged && conv.verdict.rfind("pending", 0) == 0) open_parts = conv.verdict;
  }
  md << "- Verdict: ";
  if (const auto p = pending(c, {"theta_omega@Omega_0"}); !p.empty()) md << p;
  else if (!open_parts.empty())
    md << open_parts << "; at x " << f3(kDrumStiffening, 0) << " and at the stiffest factor measured the ratio "
       << (all_below ? "lies below " + f3(kPaperRatio, 2) + " beyond 2 s.e. for both sphere laws (largest " + f3(largest, 2) + ")"
                     : "does not lie below " + f3(kPaperRatio, 2) + " beyond 2 s.e. everywhere")
       << ", and it grows with the stiffness.";
  else if (!hw_converged) md << "not determined (the Haff-Werner spheres' slope is not converged in Y at the stiffest factor planned).";
  else {
    const auto r = slope_ratio(Tc, stiffness_at(d, "sphere_haff_werner", stiffest_measured(d, "sphere_haff_werner")));
    const double lo = r.value - 2 * r.error, hi = r.value + 2 * r.error;
    md << (lo <= kPaperRatio && kPaperRatio <= hi ? "**holds**" : "**does not hold**") << ": composite / Haff-Werner "
       << ratio_text(r) << " in the stiff limit against " << f3(kPaperRatio, 2) << ".";
    if (!cs_converged)
      md << " The Cundall-Strack spheres (not tried by the paper) are not converged in Y at the stiffest factor planned: their"
            " ratio there is not their stiff limit.";
  }
  md << "\n\n";
  return md.str();
}

std::string exponent_claim(const DrumFindings& d, const Completeness& c) {
  std::ostringstream md;
  md << "### Theta(Omega): the exponent m of Omega ~ (Theta - Theta_c)^m\n\n- Paper: m about " << f3(kPaperStickSlipM, 2)
     << " for its composite grains in stick-slip (the experiment cited: 0.5 ± 0.1, continuous flow).\n- Measured (theta_omega, "
     << d.composite.points.size() << " Omega, 95 % bootstrap): composite " << d.composite.boot.verdict << "; Haff-Werner "
     << d.sphere.boot.verdict << "; Cundall-Strack " << d.sphere_cs.boot.verdict << ".\n- Verdict: ";
  const auto& b = d.composite.boot;
  if (const auto p = pending(c, {"theta_omega"}); !p.empty()) md << p;
  else if (!b.determined) md << "not determined (m of the composite grains not determined)";
  else {
    md << (b.m_lo <= kPaperStickSlipM && kPaperStickSlipM <= b.m_hi ? "**holds**" : "**does not hold**") << ": the composite "
       << "interval " << f3(b.m_lo, 2) << "-" << f3(b.m_hi, 2) << (b.m_lo <= kPaperStickSlipM && kPaperStickSlipM <= b.m_hi ? " contains " : " excludes ")
       << f3(kPaperStickSlipM, 2) << " (and " << (b.m_lo <= 0.5 && 0.5 <= b.m_hi ? "contains" : "excludes") << " the continuous 0.5).";
  }
  md << "\n\n";
  return md.str();
}

std::string phi_claim(const PhiShapeSweep& ps, const Completeness& c) {
  std::ostringstream md;
  md << "### Phi(S): a maximum near S_m = " << f3(kShapeMax, 3) << "\n\n- Paper: the heap slope is highest for grains of "
        "S_m (23.1 deg).\n- Measured (phi_shape, 1000 grains): ";
  if (ps.phi_max.n == 0) md << "no heap.";
  else md << "steepest mean at S = " << f3(ps.s_at_max, 3) << " (L/r = " << f3(ps.ratio_at_max, 2) << "), Phi = " << se(ps.phi_max) << " deg.";
  md << "\n- Verdict: ";
  if (const auto p = pending(c, {"phi_shape"}); !p.empty()) md << p;
  else md << phi_max_verdict(ps).text;
  md << "\n\n";
  return md.str();
}

std::string avalanche_claim(const AvalancheFindings& av, const Completeness& c) {
  const auto lsq = mean_sd(values_of(av.lsq, GrainModel::composite)), mle = mean_sd(values_of(av.mle, GrainModel::composite));
  const auto cnt_s = values_of(av.counts, GrainModel::sphere);
  const double decades = decades_spanned(av.sizes_composite);
  const auto within = [](const MeanSd& m, double x) { return m.n > 1 && std::fabs(m.mean - x) <= 2 * m.sem; };
  std::ostringstream md;
  md << "### Avalanche sizes on a platform\n\n- Paper: sizes of composite-grain avalanches follow a power law of exponent "
        "about " << f3(kPaperAvalancheExponent, 1) << " over about 1.5 decades; its spheres had no avalanches.\n"
        "- Measured (heap_platform, per seed): exponent by count-weighted least squares " << se(lsq) << ", by maximum likelihood "
     << se(mle) << "; pooled sizes span " << f3(decades, 2) << " decades; sphere heaps " << se(mean_sd(cnt_s), 0)
     << " avalanches a run.\n- Verdict: ";
  if (const auto p = pending(c, {"heap_platform"}); !p.empty()) md << p;
  else {
    const bool a = within(lsq, kPaperAvalancheExponent), b = within(mle, kPaperAvalancheExponent);
    md << "exponent " << (a && b ? "**holds**" : !a && !b ? "**does not hold**" : "not determined (the estimators disagree")
       << (a != b ? std::string(": ") + (a ? "least squares" : "maximum likelihood") + " within 2 s.e. of " + f3(kPaperAvalancheExponent, 1) +
                        ", " + (a ? "maximum likelihood" : "least squares") + " not)"
                  : "")
       << "; span " << (decades >= 1.5 ? "**holds**" : "**does not hold**") << " (" << f3(decades, 2) << " >= 1.5 decades); "
       << "the spheres' \"no avalanches\": ";
    const bool all = !cnt_s.empty() && std::all_of(cnt_s.begin(), cnt_s.end(), [](double n) { return n > 0; });
    md << (cnt_s.empty() ? "not determined (not measured)" : all ? "**does not hold** (every sphere run avalanches)" : "not determined (some sphere runs have none)") << ".";
  }
  md << "\n\n";
  return md.str();
}

/// One cell of the Xi map: a sphere drum's Theta over seeds at (law, mu, Omega, gamma_s), its
/// Xi, and the composite drum at the same Omega over it.
struct XiCell {
  std::string label;
  double mu = 0, omega = 0, gamma_s = 0, xi = 0;
  MeanSd theta;
  SlopeRatio ratio;
};

std::vector<XiCell> xi_cells(const Runs& runs) {
  std::map<double, std::vector<double>> comp;  // composite Theta by Omega
  std::map<std::tuple<std::string, double, double, double>, std::pair<XiCell, std::vector<double>>> cells;
  for (const char* tag : {"theta_omega", "xi_map"})
    for (const auto* r : runs.select(tag)) {
      if (!r->error.empty()) continue;
      const auto label = model_label(r->params);
      const double om = drum_spec(r->params).omega, mu = r->params.material.mu, gs = r->params.material.gamma_s;
      if (label == "composite") {
        comp[om].push_back(r->get("theta_mean_deg"));
        continue;
      }
      if (!(r->get("creep_number") > 0)) continue;
      auto& [cell, thetas] = cells[{label, mu, om, gs}];
      cell.label = label, cell.mu = mu, cell.omega = om, cell.gamma_s = gs, cell.xi = r->get("creep_number");
      thetas.push_back(r->get("theta_mean_deg"));
    }
  std::vector<XiCell> out;
  for (auto& [key, entry] : cells) {
    auto& [cell, thetas] = entry;
    cell.theta = mean_sd(thetas);
    cell.ratio = slope_ratio(mean_sd(values_of(comp, cell.omega)), cell.theta);
    out.push_back(cell);
  }
  return out;
}

std::string cell_text(const XiCell& c) {
  return "Xi = " + f3(c.xi, 4) + " (mu " + f3(c.mu, 2) + ", gamma_s " + f3(c.gamma_s, 0) + ", Omega " + f3(c.omega, 4) + "): Theta " +
         se(c.theta) + " deg, composite / sphere " + ratio_text(c.ratio);
}

std::string xi_claim(const Runs& runs, const Completeness& c, const DrumFindings& d) {
  const auto cells = xi_cells(runs);
  std::ostringstream md;
  md << "### Coulomb friction against geometry across the Xi map\n\n- Paper: spheres with Coulomb friction cannot hold the "
        "composite grains' slope; the grains' shape does. Xi = 4 mu g / (gamma_s Omega D) = v* / (Omega D/2) compares the "
        "speed v* below which the Haff-Werner force is viscous (above it, Coulomb's mu |F_n|) with the wall's: Xi << 1 "
        "Coulomb, Xi >> 1 viscous (a label only for Cundall-Strack, whose spring holds a contact at rest). Each cell is one "
        "(law, mu, gamma_s, Omega) against the composite drums at the same Omega.\n";
  for (const char* label : {"sphere_haff_werner", "sphere_cundall_strack"}) {
    const XiCell* top = nullptr;
    double steep_lo = 1e300, steep_hi = 0, like_lo = 1e300, like_hi = 0;
    int steep = 0, like = 0, n = 0;
    for (const auto& cell : cells) {
      if (cell.label != label || !std::isfinite(cell.ratio.value)) continue;
      ++n;
      if (!top || cell.ratio.value > top->ratio.value) top = &cell;
      const double e = std::isfinite(cell.ratio.error) ? cell.ratio.error : 0.0;
      if (cell.ratio.value - 2 * e > 1.5) ++steep, steep_lo = std::min(steep_lo, cell.xi), steep_hi = std::max(steep_hi, cell.xi);
      if (std::fabs(cell.ratio.value - 1.0) <= 0.2) ++like, like_lo = std::min(like_lo, cell.xi), like_hi = std::max(like_hi, cell.xi);
    }
    md << "- " << label << ", " << n << " cells: ";
    if (!top) {
      md << "not measured.\n";
      continue;
    }
    md << "steepest ratio at " << cell_text(*top) << "; composite more than 1.5 x steeper (beyond 2 s.e.) in " << steep << " cells"
       << (steep ? " (Xi " + f3(steep_lo, 4) + " to " + f3(steep_hi, 4) + ")" : "") << "; within 20 % of the composite slope in "
       << like << " cells" << (like ? " (Xi " + f3(like_lo, 4) + " to " + f3(like_hi, 4) + ")" : "") << ".\n";
  }
  md << "- The map is at the study's stiffness (Y x " << f3(kDrumStiffening, 0) << "), where the spheres' slope is "
     << (stiffness_convergence(d, "sphere_haff_werner").converged ? "" : "not ") << "shown converged in Y (Stiffness convergence).\n"
     << "- Verdict: ";
  if (const auto p = pending(c, {"xi_map", "theta_omega"}); !p.empty()) {
    md << p << "\n\n";
    return md.str();
  }
  const auto reaches = [&](const XiCell& cell) {
    const double e = std::isfinite(cell.ratio.error) ? cell.ratio.error : 0.0;
    return cell.label == "sphere_haff_werner" && cell.ratio.value + 2 * e >= kPaperRatio;
  };
  double lo = 1e300, hi = 0;
  int k = 0;
  for (const auto& cell : cells)
    if (reaches(cell)) ++k, lo = std::min(lo, cell.xi), hi = std::max(hi, cell.xi);
  md << "the paper's ratio " << f3(kPaperRatio, 2) << " "
     << (k ? "**appears** in " + std::to_string(k) + " Haff-Werner cells (Xi " + f3(lo, 4) + " to " + f3(hi, 4) + ")"
           : std::string("**appears nowhere** on the map (no Haff-Werner cell within 2 s.e. of it)"))
     << "; \"Cundall-Strack spheres hold slopes like the composite grains\": ";
  bool cs_like = true;
  int cs = 0;
  for (const auto& cell : cells)
    if (cell.label == "sphere_cundall_strack" && std::isfinite(cell.ratio.value)) {
      ++cs;
      const double e = std::isfinite(cell.ratio.error) ? cell.ratio.error : 0.0;
      cs_like = cs_like && cell.ratio.value - 2 * e <= 1.5;
    }
  md << (cs == 0 ? "not determined (not measured)" : cs_like ? "**holds** (no cell where the composite grains are 1.5 x steeper beyond 2 s.e.)"
                                                            : "**does not hold** (a cell where the composite grains are 1.5 x steeper beyond 2 s.e.)")
     << ".\n\n";
  return md.str();
}

}  // namespace

std::string verdicts_markdown(const Runs& runs, const Findings& f, const Completeness& c, double omega0) {
  double om_max = omega0;
  for (const auto& p : f.drum.composite.points) om_max = std::max(om_max, p.x);
  std::ostringstream md;
  md << "## Verdicts\n\nPer claim of the paper, what the complete parts of this study show, generated from the stored "
        "runs (errors: standard errors over seeds; a verdict reads a number's 2-s.e. interval against the claim). A claim "
        "whose part is missing or partial says \"pending: part X not complete\". The study runs on the quick material, "
        "not the paper's (units: below), so the slopes are compared as ratios and laws, not as degrees.\n\n"
     << stick_slip(runs, c, omega0, om_max) << slope_ratio_claim(f.drum, c) << exponent_claim(f.drum, c)
     << phi_claim(f.phi_shape.stiffened, c) << avalanche_claim(f.avalanches, c) << xi_claim(runs, c, f.drum);
  return md.str();
}

}  // namespace granular::studies
