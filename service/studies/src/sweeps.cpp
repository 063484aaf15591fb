// The sweeps of figures 3 and 6: their jobs (one per value and seed) and the seed means
// and fit of their results.
#include "granular/studies/sweeps.hpp"

#include <algorithm>
#include <map>
#include <numbers>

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

ThetaOmegaSweep theta_omega_analyse(const std::vector<const RunOutput*>& runs) {
  ThetaOmegaSweep sw;
  std::map<double, std::vector<double>> by;
  for (const auto* r : runs)
    if (r->error.empty()) by[drum_spec(r->params).omega].push_back(r->get("theta_mean_deg"));
  std::vector<double> om, th, er;
  for (auto& [o, v] : by) {
    SweepPoint p;
    p.x = o;
    p.values = v;
    p.y = mean_sd(v);
    sw.points.push_back(p);
    om.push_back(o);
    th.push_back(p.y.mean);
    // Seed-to-seed standard error; floor 0.1 deg so one lucky agreement does not get
    // an infinite weight.
    er.push_back(std::max(0.1, p.y.sem));
  }
  sw.fit = fit_critical(om, th, er);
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
      sw.phi_max = p.y.mean;
      sw.phi_max_sd = p.y.sd;
    }
  }
  return sw;
}

}  // namespace granular::studies
