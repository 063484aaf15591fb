// The unit hypotheses of issue 15, item 6 (units.hpp): their dimensionless groups, the
// drum's predicted base overlap, and the plan part `units`.
#include "units.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>

#include "drum/drum.hpp"
#include "granular/scenes/scene.hpp"
#include "heap/heap.hpp"
#include "heap/heap_overlap.hpp"
#include "report.hpp"

namespace granular::studies {

using namespace scenes;

const std::vector<UnitHypothesis>& unit_hypotheses() {
  // Glass is 2500 kg/m^3; a 2D disk's rho is that times a thickness, here the mean sphere's
  // diameter (2 L), so that a disk weighs about what a glass bead of its size does.
  static const std::vector<UnitHypothesis> h = {
      {"m_rho1", "1 L = 1 m", 9.81, 1.0,
       "rho = 1 kg/m^2, the paper preset's open choice (no thickness stated: a sphere of R = 1 m weighs 3.1 kg)", 1},
      {"m_glass", "1 L = 1 m", 9.81, 5000.0, "glass disks 2 m thick: 2500 kg/m^3 x 2 m = 5000 kg/m^2 (R = 1 m: 15.7 t)", 3},
      {"mm_glass", "1 L = 1 mm", 9810.0, 5e-6,
       "glass disks 2 mm thick: 2500 kg/m^3 x 2 mm = 5e-6 kg/mm^2 (R = 1 mm: 15.7 mg; a glass bead of 2 mm: 10.5 mg)", 0},
      {"g1", "lengths as the paper's numbers (unit unstated)", 1.0, 1.0, "rho = 1 kg/L^2 (R = 1: 3.1 kg)", 2},
  };
  return h;
}

const UnitHypothesis* hypothesis_of(const ScenarioParams& p) {
  for (const auto& h : unit_hypotheses())
    if (p.material.g == h.g && p.grains.density == h.density) return &h;
  return nullptr;
}

double drum_base_overlap(const ScenarioParams& P) {
  // The heap's prediction for the same grains and material (heap_overlap.hpp) scales with the
  // bed's depth alone: its base force is rho_b g H over one grain width, so the drum's is the
  // heap's times depth / H. Its area per grain follows from its height, H^2 = N a tan(slope).
  ScenarioParams heap = P;
  heap.scenario = "heap";
  heap.scene = SceneBlock{};
  heap_spec(heap).platform_length = 0.0;
  const StaticOverlap s = heap_static_overlap(heap);
  if (!s.predicted || !(s.height > 0)) return 0.0;
  const double area = s.height * s.height / (static_cast<double>(P.grains.count) * std::tan(kHeapSlope));
  // The level bed's depth: the circular segment of the drum (radius R) holding every grain.
  const double R = 0.5 * drum_spec(P).diameter, A = static_cast<double>(P.grains.count) * area;
  const auto segment = [R](double h) { return R * R * std::acos((R - h) / R) - (R - h) * std::sqrt(std::max(0.0, 2 * R * h - h * h)); };
  double lo = 0, hi = 2 * R;
  for (int i = 0; i < 60; ++i) (segment(0.5 * (lo + hi)) < A ? lo : hi) = 0.5 * (lo + hi);
  return s.overlap * 0.5 * (lo + hi) / s.height;
}

UnitGroups unit_groups(const ScenarioParams& p) {
  UnitGroups u;
  const auto& mat = p.material;
  const double m = std::numbers::pi * p.grains.density, D = drum_spec(p).diameter, om = drum_spec(p).omega;
  u.froude = om * std::sqrt(D / mat.g);
  u.strain = m * mat.g / mat.Y;
  u.damping_ratio = 0.5 * mat.gamma * std::sqrt(0.5 * m / mat.Y);
  u.mu = mat.mu;
  u.xi = 4 * mat.mu * mat.g / (mat.gamma_s * om * D);
  u.base_overlap = drum_base_overlap(p);
  u.healthy = u.base_overlap < p.health.max_overlap;
  u.well_inside = u.base_overlap < 0.25 * p.health.max_overlap;
  return u;
}

ScenarioParams at_hypothesis(const ScenarioParams& base, const UnitHypothesis& h) {
  ScenarioParams p = base;
  const MaterialSpec paper;  // the struct defaults are the paper's values
  p.material.Y = paper.Y, p.material.gamma = paper.gamma, p.material.alpha = paper.alpha;
  p.material.gamma_sp = paper.gamma_sp, p.material.gamma_s = paper.gamma_s, p.material.mu = paper.mu, p.material.k_t = paper.k_t;
  p.material.g = h.g;
  p.grains.density = h.density;
  auto& d = drum_spec(p);
  d.settle_max_time *= std::sqrt(base.material.g / h.g);
  d.settle_ke_per_grain *= (h.density * h.g) / (base.grains.density * base.material.g);
  return p;
}

std::string units_config(const ScenarioParams& p) {
  std::string s = p.grains.model == GrainModel::composite ? "composite" : "spheres_haff_werner";
  if (p.material.clip_attractive) s += " clip_attractive";
  if (p.material.normal_law == "linear_literal_damping") s += " literal_damping";
  return s;
}

namespace {

double estimated_seconds(const ScenarioParams& p) {
  const auto e = estimate(p);
  const auto* est = std::get_if<Estimate>(&e);
  return est ? est->wall_seconds : std::numeric_limits<double>::infinity();
}

std::string hours(double s) { return std::isfinite(s) ? f3(s / 3600.0, 1) + " h" : "no estimate"; }

}  // namespace

std::vector<Job> units_jobs(const ScenarioParams& composite_drum, const ScenarioParams& sphere_drum, const ScenarioParams& paper_drum,
                            int seeds, int variant_seeds, std::vector<UnitPoint>& points) {
  std::vector<Job> jobs;
  for (const auto& h : unit_hypotheses()) {
    UnitPoint pt;
    pt.hypothesis = h;
    ScenarioParams comp = at_hypothesis(composite_drum, h), sph = at_hypothesis(sphere_drum, h);
    // The study's drums end their transient within 0.125 revolution at Omega_0 (all 28 runs
    // at Y x 4, 16, 64) and within 0.125-0.25 at 4 Omega_0 (theta_omega's 15): a cap of 2.5
    // leaves room for more than 1 after it and costs 0.6 of 4.
    drum_spec(comp).max_revolutions = drum_spec(sph).max_revolutions = kUnitsMaxRevolutions;
    pt.study = unit_groups(comp);
    pt.study.base_overlap = std::max(pt.study.base_overlap, drum_base_overlap(sph));
    pt.study.healthy = pt.study.base_overlap < comp.health.max_overlap;
    pt.study.well_inside = pt.study.base_overlap < 0.25 * comp.health.max_overlap;
    const ScenarioParams fig2 = at_hypothesis(paper_drum, h);
    pt.paper = unit_groups(fig2);
    pt.fig2_seconds = estimated_seconds(fig2);
    if (!pt.study.healthy) {
      pt.why_not = "predicted static overlap at the base " + f3(pt.study.base_overlap, 2) +
                   " of the smallest radius, at or over the health limit " + f3(comp.health.max_overlap, 2) + ": not run";
      points.push_back(pt);
      continue;
    }
    std::string cut;
    for (const ScenarioParams* model : {&comp, &sph})
      for (int variant = 0; variant < 3; ++variant) {
        ScenarioParams p = *model;
        if (variant == 1) p.material.clip_attractive = true;
        if (variant == 2) p.material.normal_law = "linear_literal_damping";
        // Explicit for every configuration, as the study's drums: implicit_damping would be
        // about 11x cheaper for the plain runs at the paper's gamma, but it refuses
        // clip_attractive and the literal damping, and its frictional contacts exceed the
        // Coulomb cap (docs/implicit.md), so the comparison would mix in the scheme. The
        // estimate is per seed (a stiffness-bound dt follows the smallest grain drawn).
        std::vector<Job> runs;
        double dearest = 0;
        for (int s = 1; s <= (variant == 0 ? seeds : variant_seeds); ++s) {
          runs.push_back(seeded_job(p, s, "units", 0.0));
          runs.back().cost = estimated_seconds(runs.back().params);
          dearest = std::max(dearest, runs.back().cost);
        }
        if (dearest > kUnitsRunCap) {
          cut += (cut.empty() ? "" : "; ") + units_config(p) + " (" + hours(dearest) + " a run)";
          continue;
        }
        pt.run_seconds_max = std::max(pt.run_seconds_max, dearest);
        for (const auto& r : runs) pt.total_seconds += r.cost;
        pt.planned = true;
        jobs.insert(jobs.end(), runs.begin(), runs.end());
      }
    if (!cut.empty()) pt.why_not = "cut, over " + hours(kUnitsRunCap) + " of one core a run by the dry-run estimate: " + cut;
    points.push_back(pt);
  }
  return jobs;
}

}  // namespace granular::studies
