// The projections (runs, series, samples, sample_blocks, avalanches) as a function of
// the events. The live append path and the rebuild call the same apply_event, so a
// rebuilt database equals the live one by construction; tests check it anyway.
#pragma once

#include <optional>
#include <string>

#include "granular/storage/store.hpp"
#include "sqlite.hpp"

namespace granular::storage::detail {

/// Samples per row of sample_blocks (bucketed reads touch ~1/kBlockSize of the rows).
inline constexpr int kBlockSize = 64;

/// True for every event type the store accepts.
bool known_event_type(const std::string& type);
/// Status a run has after `type` is appended in `status` (nullopt: no run yet).
/// Throws ConflictError for an illegal transition. Returns `status` when unchanged.
std::string next_status(const std::string& run_id, const std::optional<std::string>& status,
                        const std::string& type);
/// Updates the projections for one stored event (inside the caller's transaction).
void apply_event(Conn& conn, const EventRecord& event);
/// Drops and recreates the projection tables (keeping their current DDL) and replays
/// all events in seq order. Caller holds a write transaction. Returns events replayed.
std::int64_t rebuild_projections(Conn& conn);

}  // namespace granular::storage::detail
