// The daemon's event-type declarations: the warning the scheduler emits and the scenes'
// domain events, which are recomputable (a resumed run emits them again) and not fsynced.
#include "granular/service/event_types.hpp"

#include "granular/scenes/scenario.hpp"
#include "slurm_internal.hpp"

namespace granular::service {
namespace {

// Domain event types that schema v1 gave a projection table of their own (columns beyond
// seq, run_id and t). A new type needs no line here: its events live in the log.
struct RowTable {
  const char* type;
  const char* table;
  std::vector<std::string> columns;
};
const RowTable kRowTables[] = {{"avalanche", "avalanches", {"size_grains", "mass"}}};

}  // namespace

std::vector<storage::EventType> declared_event_types() {
  std::vector<storage::EventType> out;
  out.push_back({"warning", "something the run reported that needs no action (a domain event no scene declares)",
                 {"running"}, "", false, storage::Projection::none, {}, {}});
  out.push_back({"checkpoint_skipped",
                 "a kept checkpoint failed its checksum or did not restore; the run resumes from an older one "
                 "(or starts over)",
                 {"interrupted"}, "", true, storage::Projection::none, {}, {}});
  for (auto& t : slurm_event_types()) out.push_back(std::move(t));
  for (const auto& info : scenes::domain_event_types()) {
    storage::EventType t{info.type, info.description, {"running"}, "", false, storage::Projection::none, {}, {}};
    for (const auto& r : kRowTables)
      if (info.type == r.type) t.projection = storage::Projection::row, t.table = r.table, t.columns = r.columns;
    out.push_back(std::move(t));
  }
  return out;
}

bool is_domain_event_type(const std::string& type) {
  static const std::vector<scenes::EventTypeInfo> declared = scenes::domain_event_types();
  for (const auto& info : declared)
    if (info.type == type) return true;
  return false;
}

storage::StoreOptions store_options() {
  storage::StoreOptions o;
  o.event_types = declared_event_types();
  return o;
}

}  // namespace granular::service
