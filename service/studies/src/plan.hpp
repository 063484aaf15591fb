// The reproduction's plan: every job of every experiment, in the order the report lists
// them, with the swept values the report needs.
#pragma once

#include <string>
#include <vector>

#include "granular/studies/pool.hpp"
#include "granular/studies/reproduce.hpp"
#include "units.hpp"

namespace granular::studies {

/// The largest L/r of the reproduction's Phi(S), whose stiffening the whole series uses.
inline constexpr double kThinnestCornerRatio = 24.0;

/// Factor on Y and alpha of the quick and standard drums, both grain models (docs/scenes.md,
/// "Stiffness of the reproduction's drums"): at the quick material the composite drums'
/// overlaps under the turning pile reach 0.6-0.85 of the smaller radius (the 0.8 limit
/// failed 2 of 69 runs); they scale as 1/Y, and x 4 keeps them at 0.21-0.28, at the same dt
/// (the damping, not Y, bounds it there).
inline constexpr double kDrumStiffening = 4.0;

/// The stiffness check of the standard drums (tag theta_stiffness): the factors on the quick
/// material's Y, alpha and k_t run beside theta_omega's own kDrumStiffening, at Omega_0, with
/// seeds 1 to kStiffnessSeeds.
inline constexpr double kStiffnessFactors[] = {16.0, 64.0};
inline constexpr int kStiffnessSeeds = 3;
/// The spheres' further factors: their slope still fell by ~1.1 deg per factor 4 at x 64
/// (composite grains were flat from x 4), so their stiff limit needs x 256 (new keys only).
inline constexpr double kSphereStiffnessFactors[] = {256.0};

/// Fig. 2 on the paper's own material (tag paper_drum; issue 15, item 5): the paper preset's
/// drum on implicit_damping at the largest fraction of its limit that the accuracy check
/// validated for the grain model (docs/accuracy.md): 0.75 on the 12-grain composite drum, 0.5
/// on the 150 Haff-Werner spheres (0.75 met there on engine 1.5.0 over 19 seeds only, and not
/// before it; 0.5 over 38 and 47). One seed a model: a run
/// costs hours (the dry run says how many), and Theta's error is the run's own block-averaged
/// one; the protocol's cap is the scene's default of 3 revolutions.
inline constexpr double kPaperDrumSafetyComposite = 0.75;
inline constexpr double kPaperDrumSafetySphere = 0.5;
inline constexpr int kPaperDrumSeeds = 1;
/// g of the paper_drum runs (unit L/T^2): the unit hypothesis g1 (units.cpp; its predicted
/// static overlap at fig. 2's base 0.087 of the smallest radius, and fig. 2's revolution in
/// docs/implicit.md was measured there). The paper preset's own g = 9.81 at rho = 1 (m_rho1)
/// presses that base to 0.857, over the 0.8 limit: its composite run failed in pouring (overlap
/// 0.800122 at t = 58.9 T).
inline constexpr double kPaperDrumG = 1.0;
inline constexpr double kPaperDrumMaxRevolutions = 3.0;
/// The paper preset's drum set to implicit_damping at its model's validated fraction.
void on_validated_implicit_damping(scenes::ScenarioParams& p);

/// The stiffness check's factors of a grain model beyond theta_omega's kDrumStiffening:
/// kStiffnessFactors, and for spheres kSphereStiffnessFactors after them.
std::vector<double> stiffness_factors(scenes::GrainModel model);

/// A drum's Y over the quick material's (the factor theta_stiffness varies; 4 for
/// theta_omega's drums).
double drum_stiffening(const scenes::ScenarioParams& p);

struct Plan {
  std::vector<Job> jobs;
  std::vector<double> omegas;  ///< Theta(Omega); the first is fig. 2's Omega_0 (unit: 1/T)
  std::vector<double> ratios;  ///< Phi(S): the L/r of the stiffened series
  int seeds = 0;               ///< per point (standard: at least 5)
  std::vector<UnitPoint> units;  ///< standard: the unit hypotheses, run or not (part `units`)
};

/// Every experiment of `o.preset` with `o.seeds` seeds (the LAMMPS check has at least 3;
/// standard at least 5 everywhere).
Plan make_plan(const ReproduceOptions& o);
/// What the standard preset runs of part `tag` and what it cuts and why (the dry run's
/// line per part; issue 15, item 8); empty for other presets and tags.
std::string part_scope(const std::string& preset, const std::string& tag);
/// The scene preset whose material a reproduction preset uses: standard runs on quick's.
std::string material_preset(const std::string& preset);
/// The smoke preset's plan (plan_smoke.cpp): a few runs of seconds, for tests.
Plan smoke_plan(const ReproduceOptions& o);

}  // namespace granular::studies
