// The sweeps of figures 3 and 6: their jobs (one per value and seed) and the seed means
// and fit of their results.
#include "granular/studies/sweeps.hpp"

#include <algorithm>
#include <cstdio>
#include <map>
#include <numbers>
#include <random>

#include "drum/drum.hpp"

namespace granular::studies {

using namespace scenes;

std::vector<Job> theta_omega_jobs(const ScenarioParams& base, const std::vector<double>& omegas, int seeds) {
  std::vector<Job> jobs;
  for (double om : omegas) {
    ScenarioParams p = base;
    drum_spec(p).omega = om;
    // The steady-state protocol (no duration) at its cap, as the estimate counts it.
    const double turns = base.duration.revolutions > 0 ? base.duration.revolutions : drum_spec(base).max_revolutions;
    const double rot = base.duration.sim_time > 0 ? base.duration.sim_time : turns * 2 * std::numbers::pi / om;
    const double per_grain = base.grains.model == GrainModel::composite ? 5.0 : 3.0;  // spheres x dt penalty
    const double cost = per_grain * base.grains.count * (drum_spec(base).settle_max_time + rot);
    for (int s = 1; s <= seeds; ++s) jobs.push_back(seeded_job(p, s, "theta_omega", cost));
  }
  return jobs;
}

CriticalFit fit_theta_omega(const std::vector<SweepPoint>& points) {
  std::vector<double> om, th, er;
  for (const auto& p : points) {
    om.push_back(p.x);
    th.push_back(p.y.mean);
    // Seed-to-seed standard error; floor 0.1 deg so one lucky agreement does not get
    // an infinite weight.
    er.push_back(std::max(0.1, p.y.sem));
  }
  CriticalFit f = fit_critical(om, th, er);
  // fit_critical scans 1/m over [kCriticalScanLo, kCriticalScanHi]; an optimum on its edge is no minimum.
  if (f.ok && (f.m > 0.98 * kCriticalScanHi || f.m < 1.02 * kCriticalScanLo)) {
    f.ok = false;
    f.reason = "m at the edge of the scanned range [0.02, 50]";
  }
  return f;
}

CriticalBootstrap bootstrap_theta_omega(const std::vector<SweepPoint>& points, int resamples, std::uint64_t seed) {
  CriticalBootstrap b;
  b.resamples = resamples;
  const auto fit = fit_theta_omega(points);
  std::mt19937_64 gen(seed);  // its output is fixed by the standard; the index is drawn by modulo (bias < 1e-17)
  std::vector<double> ms, tcs;
  std::vector<SweepPoint> draw = points;
  for (int k = 0; k < resamples; ++k) {
    for (std::size_t i = 0; i < points.size(); ++i) {
      const auto& v = points[i].values;
      std::vector<double> x(v.size());
      for (auto& a : x) a = v[static_cast<std::size_t>(gen() % v.size())];
      draw[i].values = x;
      draw[i].y = mean_sd(x);
    }
    const auto f = fit_theta_omega(draw);
    if (f.ok) ms.push_back(f.m), tcs.push_back(f.theta_c);
  }
  b.converged = static_cast<int>(ms.size());
  const auto percentile = [](std::vector<double> v, double q) {
    std::sort(v.begin(), v.end());
    const double pos = q * static_cast<double>(v.size() - 1);
    const auto i = static_cast<std::size_t>(pos);
    return i + 1 < v.size() ? v[i] + (pos - static_cast<double>(i)) * (v[i + 1] - v[i]) : v.back();
  };
  if (!ms.empty()) {
    b.m_lo = percentile(ms, 0.025), b.m_hi = percentile(ms, 0.975);
    b.theta_c_lo = percentile(tcs, 0.025), b.theta_c_hi = percentile(tcs, 0.975);
  }
  std::size_t fewest = points.empty() ? 0 : points.front().values.size();
  for (const auto& p : points) fewest = std::min(fewest, p.values.size());
  std::string why;
  if (!fit.ok) why = "the fit does not converge (" + fit.reason + ")";
  else if (fewest < CriticalBootstrap::kMinRuns)
    why = "fewer than " + std::to_string(CriticalBootstrap::kMinRuns) + " runs at an Omega (" + std::to_string(fewest) +
          "): resampling them says nothing of the scatter";
  else if (b.converged < 0.9 * resamples)
    why = "only " + std::to_string(b.converged) + " of " + std::to_string(resamples) + " resamples converge";
  else if (!(b.m_lo > 0) || b.m_hi > CriticalBootstrap::kMaxSpan * b.m_lo)
    why = "its 95 % bootstrap interval spans more than a factor of 3";
  b.determined = why.empty();
  char buf[320];
  if (b.determined)
    std::snprintf(buf, sizeof buf, "m = %.2f (95 %% bootstrap %.2f-%.2f), Theta_c = %.1f deg (%.1f-%.1f)", fit.m, b.m_lo,
                  b.m_hi, fit.theta_c, b.theta_c_lo, b.theta_c_hi);
  else if (!ms.empty())
    std::snprintf(buf, sizeof buf, "m not determined: %s (fit m = %.2f, bootstrap %.2f-%.2f)", why.c_str(), fit.m, b.m_lo, b.m_hi);
  else
    std::snprintf(buf, sizeof buf, "m not determined: %s", why.c_str());
  b.verdict = buf;
  return b;
}

ThetaOmegaSweep theta_omega_analyse(const std::vector<const RunOutput*>& runs) {
  ThetaOmegaSweep sw;
  std::map<double, std::vector<double>> by;
  for (const auto* r : runs)
    if (r->error.empty()) by[drum_spec(r->params).omega].push_back(r->get("theta_mean_deg"));
  for (auto& [o, v] : by) {
    SweepPoint p;
    p.x = o;
    p.values = v;
    p.y = mean_sd(v);
    sw.points.push_back(p);
  }
  sw.fit = fit_theta_omega(sw.points);
  sw.boot = bootstrap_theta_omega(sw.points);
  return sw;
}

double phi_shape_stiffening(double L_over_r) { return std::max(1.0, (L_over_r / 4.0) * (L_over_r / 4.0)); }

std::vector<Job> phi_shape_jobs(const ScenarioParams& base, const std::vector<double>& ratios, int seeds, double stiffening) {
  std::vector<Job> jobs;
  for (double x : ratios) {
    ScenarioParams p = base;
    p.grains.model = GrainModel::composite;
    p.grains.L_over_r = x;
    p.grains.shape = 0.0;
    p.grains.fixed_mass = true;
    p.material.Y *= stiffening;
    p.material.alpha *= stiffening;
    for (int s = 1; s <= seeds; ++s) jobs.push_back(seeded_job(p, s, "phi_shape", 5.0 * base.grains.count * base.grains.count));
  }
  return jobs;
}

PhiShapeSweep phi_shape_analyse(const std::vector<const RunOutput*>& runs) {
  PhiShapeSweep sw;
  std::map<double, std::vector<double>> by;
  for (const auto* r : runs)
    if (r->error.empty() && r->get("phi_grains", 0) > 0) by[r->params.grains.L_over_r].push_back(r->get("phi_mean_deg", r->get("phi_deg")));
  double best = -1e300;
  for (auto& [x, v] : by) {
    SweepPoint p;
    p.x = shape_value(x);
    p.values = v;
    p.y = mean_sd(v);
    if (x <= kShapeRatioMax + 1e-9) sw.below.push_back(p);
    if (x >= kShapeRatioMax - 1e-9) sw.above.push_back(p);
    if (p.y.mean > best) {
      best = p.y.mean;
      sw.s_at_max = p.x;
      sw.ratio_at_max = x;
      sw.phi_max = p.y;
    }
  }
  return sw;
}

}  // namespace granular::studies
