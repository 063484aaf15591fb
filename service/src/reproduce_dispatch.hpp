// `granulard reproduce --url`: the plan's runs submitted to a daemon, so that they fan out
// through its executor (local threads or Slurm jobs) and are stored there; the report is
// built from what the daemon stored.
#pragma once

#include <ostream>
#include <string>

#include "granular/studies/reproduce.hpp"

namespace granular::service {

/// A plan runner that submits every job to the daemon at `url` (bearer `token` when not
/// empty) with an Idempotency-Key derived from its resolved request and seed, waits for them
/// and reads back their summary, observables, domain events and final frame. A rerun after an
/// interruption finds the runs it submitted before (finished or not) instead of new ones.
studies::PlanRunner daemon_runner(std::string url, std::string token, std::ostream& log);

/// The Idempotency-Key of a run request: "reproduce-" + SHA-256 of its canonical JSON.
std::string reproduce_key(const std::string& body);

}  // namespace granular::service
