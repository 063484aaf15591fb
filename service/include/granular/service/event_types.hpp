// The event types this daemon appends beyond storage's run lifecycle: the scheduler's own
// (warning) and every scene's domain events, as the scene registry declares them.
#pragma once

#include <string>
#include <vector>

#include "granular/storage/store.hpp"

namespace granular::service {

std::vector<storage::EventType> declared_event_types();
/// True for a domain event type some scene declares (appended under its own name; any
/// other domain event is recorded as a warning naming it).
bool is_domain_event_type(const std::string& type);
/// Store options carrying those declarations: serve, run --db and rebuild all open the
/// store with them, so a rebuild projects exactly what the live appends did.
storage::StoreOptions store_options();

}  // namespace granular::service
