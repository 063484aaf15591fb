// Checkpoint blobs: stored beside their "checkpoint" event (which keeps size and checksum),
// pruned to the last K per run, verified against the checksum on every read.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <span>
#include <string_view>

#include "json_text.hpp"
#include "sqlite_store.hpp"

namespace granular::storage::detail {
namespace {

std::uint64_t fnv1a64(std::span<const std::uint8_t> data) {
  std::uint64_t h = 1469598103934665603ull;
  for (const auto b : data) {
    h ^= b;
    h *= 1099511628211ull;
  }
  return h;
}

std::string hex64(std::uint64_t v) {
  char buf[17];
  std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(v));
  return buf;
}

}  // namespace

EventRecord SqliteStore::put_checkpoint(const std::string& run_id, std::int64_t expected_version,
                                        const Checkpoint& cp) {
  if (!std::isfinite(cp.sim_time)) throw InvalidInputError("put_checkpoint: non-finite sim_time");
  std::string payload = "{\"step\":" + std::to_string(cp.step) + ",\"sim_time\":";
  append_double(payload, cp.sim_time);
  payload += ",\"bytes\":" + std::to_string(cp.blob.size()) + ",\"fnv1a64\":\"" + hex64(fnv1a64(cp.blob)) + "\"}";
  EventRecord out;
  submit(true, [&](Conn& c) {
    out = insert_event(c, run_id, expected_version, "checkpoint", payload);
    c.query("INSERT INTO checkpoints (run_id, seq, step, sim_time, blob) VALUES (?1, ?2, ?3, ?4, ?5)")
        .bind(1, run_id).bind(2, out.seq).bind(3, cp.step).bind(4, cp.sim_time).bind_blob(5, cp.blob).run();
    c.query("DELETE FROM checkpoints WHERE run_id = ?1 AND seq NOT IN "
            "(SELECT seq FROM checkpoints WHERE run_id = ?1 ORDER BY seq DESC LIMIT ?2)")
        .bind(1, run_id).bind(2, std::max(1, options_.checkpoints_kept)).run();
  });
  return out;
}

std::optional<Checkpoint> SqliteStore::latest_checkpoint(const std::string& run_id) {
  return read_checkpoint(
      "SELECT c.run_id, c.step, c.sim_time, c.blob, e.payload ->> '$.fnv1a64' FROM checkpoints c "
      "JOIN events e ON e.seq = c.seq WHERE c.run_id = ?1 ORDER BY c.seq DESC LIMIT 1",
      run_id, 0.0);
}

std::optional<Checkpoint> SqliteStore::checkpoint_back(const std::string& run_id, int n) {
  return read_checkpoint(
      "SELECT c.run_id, c.step, c.sim_time, c.blob, e.payload ->> '$.fnv1a64' FROM checkpoints c "
      "JOIN events e ON e.seq = c.seq WHERE c.run_id = ?1 ORDER BY c.seq DESC LIMIT 1 OFFSET CAST(?2 AS INTEGER)",
      run_id, static_cast<double>(std::max(0, n)));
}

std::optional<Checkpoint> SqliteStore::checkpoint_nearest(const std::string& run_id, double sim_time) {
  return read_checkpoint(
      "SELECT c.run_id, c.step, c.sim_time, c.blob, e.payload ->> '$.fnv1a64' FROM checkpoints c "
      "JOIN events e ON e.seq = c.seq WHERE c.run_id = ?1 ORDER BY abs(c.sim_time - ?2), c.seq DESC LIMIT 1",
      run_id, sim_time);
}

std::optional<Checkpoint> SqliteStore::read_checkpoint(const char* sql, const std::string& run_id, double t) {
  auto lease = reader();
  auto q = lease->query(sql);
  q.bind(1, run_id);
  if (std::string_view(sql).find("?2") != std::string_view::npos) q.bind(2, t);
  if (!q.step()) return std::nullopt;
  Checkpoint cp;
  cp.run_id = q.text(0);
  cp.step = q.int64(1);
  cp.sim_time = q.real(2);
  const auto blob = q.blob(3);
  cp.blob.assign(blob.begin(), blob.end());
  if (q.text(4) != hex64(fnv1a64(cp.blob)))
    throw CorruptCheckpointError("checkpoint of run '" + run_id + "' at step " + std::to_string(cp.step) +
                     " does not match the checksum in its event");
  return cp;
}

}  // namespace granular::storage::detail
