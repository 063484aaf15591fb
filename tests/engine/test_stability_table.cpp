// Long validation (label "long"): re-measures each scheme's enforced region on a coarser grid
// and checks the committed table (engine/src/stability_table.cpp) against it.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "granular/engine/stability_region.hpp"

using namespace granular::engine;

namespace {

TEST(StabilityTable, RemeasuredOnACoarserGridAgreesWithTheCommittedTable) {
  for (const SchemeVariant& v : scheme_variants()) {
    // implicit_damping's table is analytic (ImplicitDamping.LimitIsTheSpringsAloneAtAnyDamping
    // checks it against the measured spectral radius).
    if (v.scheme == Scheme::implicit_damping) continue;
    const Scheme s = v.scheme;
    const Corrector c = v.corrector;
    const RegionPolicy p = region_policy(s, c);
    const RegionTable fresh = region_table_from(measure_core(s, c, p.rho_tolerance, 1000, 1e-3));
    const RegionTable& t = region_table(s, c);
    // The table was measured on 4000 cells of gamma*dt; 1000 cells move a corner along its
    // ray by about one cell, 1/1000 of the pure damper's limit in relative terms.
    constexpr double kTol = 5e-3;
    double worst = 0.0;
    for (int k = 0; k < RegionTable::kRays; ++k) {
      const double r = t.omega_dt[static_cast<std::size_t>(k)] / fresh.omega_dt[static_cast<std::size_t>(k)];
      EXPECT_NEAR(r, 1.0, kTol) << v.name << " ray " << k;
      worst = std::max(worst, std::abs(r - 1.0));
    }
    EXPECT_NEAR(t.omega_dt_axis / fresh.omega_dt_axis, 1.0, 1e-5) << v.name;
    EXPECT_NEAR(t.gamma_dt_axis / fresh.gamma_dt_axis, 1.0, 1e-5) << v.name;
    std::printf("%-16s table / re-measured within %.2e on every ray\n", std::string(v.name).c_str(), worst);
  }
}

}  // namespace
