// The reproduction's plan: every job of every experiment, in the order the report lists
// them, with the swept values the report needs.
#pragma once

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
};

/// Every experiment of `o.preset` with `o.seeds` seeds (the LAMMPS check has at least 3).
Plan make_plan(const ReproduceOptions& o);
/// The smoke preset's plan (plan_smoke.cpp): a few runs of seconds, for tests.
Plan smoke_plan(const ReproduceOptions& o);

}  // namespace granular::studies
