// The reproduction's plan: every job of every experiment, in the order the report lists
// them, with the swept values the report needs.
#pragma once

#include <string>
#include <vector>

#include "granular/studies/pool.hpp"
#include "granular/studies/reproduce.hpp"

namespace granular::studies {

/// The largest L/r of the reproduction's Phi(S), whose stiffening the whole series uses.
inline constexpr double kThinnestCornerRatio = 24.0;

struct Plan {
  std::vector<Job> jobs;
  std::vector<double> omegas;  ///< Theta(Omega); the first is fig. 2's Omega_0 (unit: 1/T)
  std::vector<double> ratios;  ///< Phi(S): the L/r of the stiffened series
  int seeds = 0;               ///< per point (standard: at least 5)
};

/// Every experiment of `o.preset` with `o.seeds` seeds (the LAMMPS check has at least 3;
/// standard at least 5 everywhere).
Plan make_plan(const ReproduceOptions& o);
/// The scene preset whose material a reproduction preset uses: standard runs on quick's.
std::string material_preset(const std::string& preset);
/// The smoke preset's plan (plan_smoke.cpp): a few runs of seconds, for tests.
Plan smoke_plan(const ReproduceOptions& o);

}  // namespace granular::studies
