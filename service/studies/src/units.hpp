// The unit hypotheses (issue 15, item 6): the paper gives Y (kg/s^2) and gamma (1/s) but no
// length unit, density or g. Each hypothesis fixes them in advance; the drum then depends
// only on dimensionless groups, computed here per hypothesis, and the plan part `units`
// runs the study's own drum at each healthy hypothesis' point.
#pragma once

#include <string>
#include <vector>

#include "granular/scenes/scenario.hpp"
#include "granular/studies/pool.hpp"

namespace granular::studies {

struct UnitHypothesis {
  std::string name;     ///< short key, e.g. "mm_glass"
  std::string lengths;  ///< what one L of the paper is
  double g = 9.81;      ///< L/T^2 (T = s)
  double density = 1.0; ///< rho of a grain's disks (unit: kg/L^2, M = kg)
  std::string density_why;
  /// Order in the plan (lower first): mm_glass, the only one in Xi's viscous regime (Xi > 1),
  /// before the two in the Coulomb regime.
  int rank = 0;
};
/// The hypotheses, fixed before any run: m with rho = 1 (the paper preset's open choice),
/// m with glass disks, mm with glass disks, g = 1.
const std::vector<UnitHypothesis>& unit_hypotheses();

/// The drum's dimensionless groups at a hypothesis, for one drum's parameters.
struct UnitGroups {
  double froude = 0;         ///< Omega sqrt(D/g)
  double strain = 0;         ///< m g / (Y R) of a sphere of R = 1 L under its own weight
  double damping_ratio = 0;  ///< gamma / (2 sqrt(Y / m_eff)), two spheres of R = 1 (m_eff = m/2)
  double mu = 0;
  double xi = 0;             ///< the creep number 4 mu g / (gamma_s Omega D) (m/m_eff = 2)
  double base_overlap = 0;   ///< predicted static overlap at the bed's base over the smallest radius
  bool healthy = false;      ///< base_overlap below the health limit
  /// ...and below a quarter of it, as the heaps are kept ("well inside", issue 15, item 3). The
  /// turning drum's largest overlaps are 3-4 times the static base prediction (composite, Y x 4:
  /// predicted 0.069, measured 0.20-0.27), so a hypothesis healthy but not well inside may fail.
  bool well_inside = false;
};
UnitGroups unit_groups(const scenes::ScenarioParams& drum);
/// The drum's predicted static overlap at its base over the smallest radius: the bed's
/// depth from its grains' area (as the heap estimate packs them), its weight over one grain
/// width shared by two contacts, with the heaps' measured force concentration.
double drum_base_overlap(const scenes::ScenarioParams& drum);

/// `base` (a drum) at hypothesis `h`: the paper's material (Y, gamma, alpha, gamma_sp,
/// gamma_s, mu, k_t), h's g and rho; Omega and the drum's size as `base`'s; the settling
/// cap and threshold scaled to keep the same number of fall times and the same energy per
/// grain weight.
scenes::ScenarioParams at_hypothesis(const scenes::ScenarioParams& base, const UnitHypothesis& h);
/// The hypothesis a run's parameters are at (by g and rho), or nullptr.
const UnitHypothesis* hypothesis_of(const scenes::ScenarioParams& p);

/// One hypothesis' line of the plan: its groups on the study's drum and on fig. 2's
/// (D = 260, 1000 grains, Omega = 0.002), what fig. 2 would cost by the dry-run estimate,
/// and whether its comparison is run or cut (and why).
struct UnitPoint {
  UnitHypothesis hypothesis;
  UnitGroups study, paper;
  double fig2_seconds = 0;       ///< dry-run estimate of one composite fig. 2 run (one core)
  double run_seconds_max = 0;    ///< the dearest planned run of the comparison (one core)
  double total_seconds = 0;      ///< every planned run of the hypothesis (one core)
  bool planned = false;          ///< its comparison's runs are in the plan
  std::string why_not;           ///< unhealthy or too costly: what the report says instead
};
/// The part's jobs (tag "units", seeds 1..seeds for the plain law, 1..variant_seeds for
/// clip_attractive and the literal damping) and its points, one per
/// hypothesis: theta_omega's composite and Haff-Werner drums at Omega_0 (the study's own
/// drum) at each healthy hypothesis, plain, with clip_attractive and with the literal
/// damping; `paper_drum` is fig. 2's (the paper preset's drum), only estimated.
std::vector<Job> units_jobs(const scenes::ScenarioParams& composite_drum, const scenes::ScenarioParams& sphere_drum,
                            const scenes::ScenarioParams& paper_drum, int seeds, int variant_seeds,
                            std::vector<UnitPoint>& points);
/// The largest estimated one-core time of one run that the part plans (unit: s).
inline constexpr double kUnitsRunCap = 6.0 * 3600.0;
/// The units drums' cap on revolutions (the protocol ends them at transient + 1).
inline constexpr double kUnitsMaxRevolutions = 2.5;
/// The cut that fits (issue 15, item 8: "state their cost, run what fits ... or cut it, and
/// say which"). At Omega_0 (fig. 2's Fr) with seeds 1-3 for every configuration the part was
/// 54 runs, 173.3 h of one core by the dry run (the paper's material needs dt ~5e-6 T:
/// 0.8-1.6e9 steps a run). Cut: the drums turn at kUnitsOmegaFactor x Omega_0 = fig. 2's
/// Omega x 260/80, where Xi = 4 mu g / (gamma_s Omega D), the number the issue says decides
/// the claim, is fig. 2's at every hypothesis (mm_glass 1.26, on the viscous side, as the
/// paper's drum) and Fr is sqrt(260/80) = 1.8 x fig. 2's (0.019 at g = 9.81: still the
/// rolling regime), where a smaller drum cannot keep both; the plain law with seeds 1-2
/// (kUnitsSeeds), clip_attractive and the literal damping seed 1 (kUnitsVariantSeeds): their
/// question is whether a reading moves the slopes by degrees, not a fraction of one.
inline constexpr double kUnitsOmegaFactor = 1.8027756377319946;  // sqrt(260 / 80)
/// Seeds of the plain law and of each variant (clip_attractive, literal damping).
inline constexpr int kUnitsSeeds = 2;
inline constexpr int kUnitsVariantSeeds = 1;

/// The configuration of a units run: "composite" or "spheres_haff_werner", then
/// " clip_attractive" or " literal_damping" when set.
std::string units_config(const scenes::ScenarioParams& p);

}  // namespace granular::studies
