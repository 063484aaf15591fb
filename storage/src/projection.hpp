// The projections (runs, series, samples, sample_blocks, and the row tables of declared
// event types such as avalanches) as a function of the events and their declared types.
// The live append path and the rebuild call the same apply_event, so a rebuilt database
// equals the live one by construction; tests check it anyway.
#pragma once

#include <optional>
#include <string>

#include "granular/storage/event_types.hpp"
#include "granular/storage/store.hpp"
#include "sqlite.hpp"

namespace granular::storage::detail {

/// Samples per row of sample_blocks (bucketed reads touch ~1/kBlockSize of the rows).
inline constexpr int kBlockSize = 64;

/// Status a run has after an event of `type` is appended in `status` (nullopt: no run
/// yet). Throws ConflictError for an illegal transition. Returns `status` when unchanged.
std::string next_status(const std::string& run_id, const std::optional<std::string>& status, const EventType& type);
/// Updates the projections for one stored event (inside the caller's transaction). An
/// event of a type not declared here (a log written with other declarations) only
/// advances its run's version.
void apply_event(Conn& conn, const EventTypes& types, const EventRecord& event);
/// Drops and recreates the projection tables (keeping their current DDL) and replays
/// all events in seq order. Caller holds a write transaction. Returns events replayed.
std::int64_t rebuild_projections(Conn& conn, const EventTypes& types);
/// Throws StoreError unless every row table of `types` exists with seq, run_id, t and
/// its declared columns.
void check_row_tables(Conn& conn, const EventTypes& types);

}  // namespace granular::storage::detail
