// The smoke preset of `granulard reproduce`: a few runs of seconds that pass through the same
// dispatch and report as the real presets, for the tests of `reproduce --url` (tests/studies,
// tests/slurm). It measures nothing.
#include "plan.hpp"

#include "drum/drum.hpp"
#include "heap/heap.hpp"
#include "granular/studies/sweeps.hpp"

namespace granular::studies {

using namespace scenes;

Plan smoke_plan(const ReproduceOptions& o) {
  Plan plan;
  plan.seeds = o.seeds;
  // A drum of 20 composite grains (tests/service/harness.hpp's tiny_drum) turned 0.02
  // revolution at two Omegas: Theta(Omega) and fig. 2's series.
  ScenarioParams drum = *preset("drum", "quick");
  use_model(drum, GrainModel::composite);
  drum.grains.count = 20;
  drum_spec(drum).diameter = 50;
  drum_spec(drum).settle_max_time = 0.5;
  drum.duration.revolutions = 0.02;
  drum.sampling.interval = 0.05;
  plan.omegas = {0.05, 0.1};
  plan.jobs = theta_omega_jobs(drum, plan.omegas, o.seeds);
  // A heap of 12 composite grains on a short platform: domain events (avalanche) and the
  // heap's series.
  ScenarioParams heap = *preset("heap", "quick");
  use_model(heap, GrainModel::composite);
  heap.grains.count = 12;
  heap_spec(heap).platform_length = 20.0;
  for (int s = 1; s <= o.seeds; ++s) plan.jobs.push_back(seeded_job(heap, s, "heap_platform", 1.0));
  return plan;
}

}  // namespace granular::studies
