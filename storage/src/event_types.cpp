// The run lifecycle as event-type declarations, and the registry that adds the types the
// service and the scenes declare.
#include "granular/storage/event_types.hpp"

#include <algorithm>

#include "granular/storage/store.hpp"

namespace granular::storage {
namespace {

bool plain_identifier(const std::string& s) {
  return !s.empty() && std::all_of(s.begin(), s.end(), [](char c) {
    return (c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') || c == '_';
  });
}

}  // namespace

const std::vector<std::string>& run_statuses() {
  static const std::vector<std::string> s = {"queued", "running", "succeeded", "failed", "cancelled", "interrupted"};
  return s;
}

bool is_terminal_status(const std::string& status) {
  return status == "succeeded" || status == "failed" || status == "cancelled";
}

const std::vector<EventType>& lifecycle_event_types() {
  using P = Projection;
  static const std::vector<EventType> types = {
      {"submitted", "the run was accepted and queued", {}, "queued", true, P::create_run, {}, {}},
      // A second start is a restart from scratch, legal only after an interruption.
      {"started", "a worker built the scene and started it", {"queued", "interrupted"}, "running", true, P::restart, {}, {}},
      {"progress", "step, simulated time, fraction done, pace", {"running"}, "", false, P::progress, {}, {}},
      {"samples", "a batch of observable samples", {"running"}, "", false, P::samples, {}, {}},
      {"checkpoint", "a saved state (step, sim_time, size, checksum)", {"running"}, "", true, P::checkpoint, {}, {}},
      {"cancel_requested", "a cancel was asked for", {"queued", "running"}, "", true, P::cancel_flag, {}, {}},
      {"completed", "the run finished; its summary", {"running"}, "succeeded", true, P::summary, {}, {}},
      {"failed", "the run failed; the reason", {"queued", "running", "interrupted"}, "failed", true, P::reason, {}, {}},
      {"cancelled", "the run was cancelled", {"queued", "running", "interrupted"}, "cancelled", true, P::reason, {}, {}},
      {"interrupted", "the daemon stopped while it ran", {"running"}, "interrupted", true, P::none, {}, {}},
      {"resumed", "restarted from a checkpoint (step, sim_time)", {"interrupted"}, "running", true, P::resume, {}, {}},
  };
  return types;
}

EventTypes::EventTypes(const std::vector<EventType>& declared) : types_(lifecycle_event_types()) {
  const auto& statuses = run_statuses();
  auto known_status = [&](const std::string& s) { return std::find(statuses.begin(), statuses.end(), s) != statuses.end(); };
  for (const auto& t : declared) {
    if (!plain_identifier(t.name)) throw StoreError("event type '" + t.name + "': use lower-case letters, digits and '_'");
    if (find(t.name)) throw StoreError("event type '" + t.name + "' is declared twice");
    if (!t.status_after.empty() && !known_status(t.status_after))
      throw StoreError("event type '" + t.name + "': unknown status '" + t.status_after + "'");
    for (const auto& s : t.allowed_in)
      if (!known_status(s)) throw StoreError("event type '" + t.name + "': unknown status '" + s + "'");
    if (t.allowed_in.empty()) throw StoreError("event type '" + t.name + "': only 'submitted' starts a run");
    if (t.projection == Projection::create_run || t.projection == Projection::samples ||
        t.projection == Projection::checkpoint)
      throw StoreError("event type '" + t.name + "': that projection belongs to a lifecycle event");
    if (t.projection == Projection::row) {
      if (!plain_identifier(t.table)) throw StoreError("event type '" + t.name + "': a row projection needs its table");
      for (const auto& c : t.columns)
        if (!plain_identifier(c) || c == "seq" || c == "run_id" || c == "t")
          throw StoreError("event type '" + t.name + "': bad column '" + c + "'");
    }
    types_.push_back(t);
  }
}

const EventType* EventTypes::find(const std::string& name) const {
  for (const auto& t : types_)
    if (t.name == name) return &t;
  return nullptr;
}

std::vector<std::string> EventTypes::names() const {
  std::vector<std::string> out;
  for (const auto& t : types_) out.push_back(t.name);
  return out;
}

std::vector<std::string> EventTypes::row_tables() const {
  std::vector<std::string> out;
  for (const auto& t : types_)
    if (t.projection == Projection::row && std::find(out.begin(), out.end(), t.table) == out.end()) out.push_back(t.table);
  return out;
}

}  // namespace granular::storage
