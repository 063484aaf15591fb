// Appending events and reading the log: the payload and transition checks every append
// passes, and the one insert that also updates the projections in the same transaction.
#include "projection.hpp"
#include "sqlite_store.hpp"

namespace granular::storage::detail {
namespace {

void check_payload(Conn& c, const std::string& type, const std::string& payload) {
  // CASE keeps json_type from seeing malformed text (it would raise an SQL error).
  auto q = c.query("SELECT CASE WHEN json_valid(?1) THEN json_type(?1) END, "
                   "CASE WHEN json_valid(?1) THEN json_type(?1, '$.params') END");
  q.bind(1, payload);
  q.step();
  if (q.text(0) != "object") throw InvalidInputError("payload of '" + type + "' must be a JSON object");
  if (type == "submitted" && q.text(1) != "object")
    throw InvalidInputError("payload of 'submitted' needs a \"params\" object");
}

}  // namespace

EventRecord SqliteStore::append(const std::string& run_id, std::int64_t expected_version, const std::string& type,
                                const std::string& payload) {
  const EventType* declared = types_.find(type);
  if (!declared) throw InvalidInputError("unknown event type '" + type + "'");
  if (declared->projection == Projection::samples)
    throw InvalidInputError("append '" + type + "' events with append_samples()");
  if (declared->projection == Projection::checkpoint)
    throw InvalidInputError("append '" + type + "' events with put_checkpoint()");
  EventRecord out;
  // Frequent, recomputable events (progress, avalanches, ...) are declared not durable.
  submit(declared->durable, [&](Conn& c) {
    check_payload(c, type, payload);
    out = insert_event(c, run_id, expected_version, type, payload);
  });
  return out;
}

EventRecord SqliteStore::insert_event(Conn& c, const std::string& run_id, std::int64_t expected_version,
                                      const std::string& type, const std::string& payload) {
  if (run_id.empty()) throw InvalidInputError("empty run id");
  std::optional<std::string> status;
  std::int64_t version = 0;
  {
    auto q = c.query("SELECT status, version FROM runs WHERE id = ?1");
    q.bind(1, run_id);
    if (q.step()) status = q.text(0), version = q.int64(1);
  }
  if (version != expected_version)
    throw ConflictError("run '" + run_id + "' is at version " + std::to_string(version) + ", not the expected " +
                        std::to_string(expected_version));
  const EventType* declared = types_.find(type);
  if (!declared) throw InvalidInputError("unknown event type '" + type + "'");
  next_status(run_id, status, *declared);
  EventRecord e{0, run_id, version + 1, type, payload, now_ms()};
  c.query("INSERT INTO events (run_id, version, type, payload, timestamp_ms) VALUES (?1, ?2, ?3, ?4, ?5)")
      .bind(1, run_id).bind(2, e.version).bind(3, type).bind(4, payload).bind(5, e.timestamp_ms).run();
  e.seq = c.last_insert_rowid();
  apply_event(c, types_, e);
  return e;
}

std::vector<EventRecord> SqliteStore::events(const std::string& run_id, std::int64_t after_seq, int limit) {
  auto lease = reader();
  // run_id "" reads the global log (all runs) in seq order.
  auto q = lease->query(run_id.empty()
      ? "SELECT seq, run_id, version, type, payload, timestamp_ms FROM events WHERE seq > ?2 ORDER BY seq LIMIT ?3"
      : "SELECT seq, run_id, version, type, payload, timestamp_ms FROM events WHERE run_id = ?1 AND seq > ?2 ORDER BY seq LIMIT ?3");
  if (!run_id.empty()) q.bind(1, run_id);
  q.bind(2, after_seq).bind(3, limit > 0 ? static_cast<std::int64_t>(limit) : std::int64_t{-1});
  std::vector<EventRecord> out;
  while (q.step()) out.push_back({q.int64(0), q.text(1), q.int64(2), q.text(3), q.text(4), q.int64(5)});
  return out;
}

}  // namespace granular::storage::detail
