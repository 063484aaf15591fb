// What the report's tables and its Verdicts section (report_verdicts.cpp) share: slope ratios
// with their errors, verdicts read from a number and its error, and the stiffness check.
#pragma once

#include <initializer_list>
#include <string>
#include <vector>

#include "report.hpp"

namespace granular::studies {

struct SlopeRatio {
  double value = 0.0, error = 0.0;  ///< error NaN when a side has one seed (no error to propagate)
  std::size_t n_composite = 0, n_sphere = 0;
};
/// a / b with its error from the two standard errors (first order).
SlopeRatio slope_ratio(const scenes::MeanSd& a, const scenes::MeanSd& b);
/// Composite over sphere drum slope at Omega_0 (theta_omega's seeds).
SlopeRatio composite_over_sphere(const DrumFindings& d, bool cundall_strack = false);
/// "r ± e", or why there is no error.
std::string ratio_text(const SlopeRatio& r);

/// A check's verdict from its number and error (issue 15, item 9): the claim holds when the
/// number's 2-sigma interval lies wholly on the claim's side of the bound, does not hold when
/// it lies wholly on the other side, and is not determined otherwise, or without an error
/// (fewer than 2 seeds), or while its part of the plan is partial.
struct Verdict {
  std::string text;
};
Verdict not_determined(const std::string& why);
/// The claim bound <= x (at_least) or x <= bound, x = mean, err = its standard error.
Verdict verdict_bound(double x, double err, double bound, bool at_least);
/// The verdict, or "not determined (part X partial ...)" while one of `parts` is partial.
std::string verdict_text(const Verdict& v, const Completeness& c, std::initializer_list<const char*> parts);
/// "Phi(S) highest near S_m" (L/r 6 to 14), by more than 2 combined standard errors.
Verdict phi_max_verdict(const PhiShapeSweep& ps);

/// The stiffness check (theta_stiffness): whether a model's Theta at factor `from` is within 2
/// standard errors of the difference (hypot of the two seed s.e.) of its Theta at `to`. "yes"
/// says the two are not shown to differ; "no" that the slope moves with Y beyond its errors.
/// A factor with fewer than kStiffnessSeeds seeds is pending (its runs not done).
struct Convergence {
  std::string verdict;  ///< "yes ...", "no ..." or "pending ..."
  bool converged = false;
};
scenes::MeanSd stiffness_at(const DrumFindings& d, const std::string& label, double factor);
Convergence stiffness_convergence(const DrumFindings& d, const std::string& label, double from, double to);
/// The planned factors of a model by model_label (theta_omega's x kDrumStiffening first).
std::vector<double> factors_of(const std::string& label);
/// The stiffest factor of a model measured with every seed (kDrumStiffening when none is).
double stiffest_measured(const DrumFindings& d, const std::string& label);
/// The study's x kDrumStiffening against the stiffest factor measured: is its slope the model's?
Convergence stiffness_convergence(const DrumFindings& d, const std::string& label);

/// results.md's "Verdicts": per claim of the paper what the complete parts show, with numbers
/// and errors from the runs, and "pending: part X not complete" where a part is missing.
std::string verdicts_markdown(const Runs& runs, const Findings& f, const Completeness& c, double omega0);

}  // namespace granular::studies
