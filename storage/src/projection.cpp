#include "projection.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <string_view>
#include <utility>
#include <vector>

namespace granular::storage::detail {
namespace {

// Row tables of declared event types come on top of these.
constexpr std::array<std::string_view, 4> kProjectionTables = {"runs", "series", "samples", "sample_blocks"};

[[noreturn]] void illegal(const std::string& run_id, const std::optional<std::string>& status,
                          const std::string& type) {
  if (!status) throw ConflictError("run '" + run_id + "' does not exist; its first event must be 'submitted', not '" + type + "'");
  throw ConflictError("cannot append '" + type + "' to run '" + run_id + "' in status '" + *status + "'");
}

// Discards samples and event rows (avalanches, ...) after sim time `t` (they will be
// recomputed) and repairs the block that straddles `t`. Blocks are disjoint in t, so the
// samples left in [t_first, t] of that block are exactly its remaining members.
void truncate_after(Conn& c, const EventTypes& types, const std::string& run_id, double t) {
  c.query("DELETE FROM samples WHERE series_id IN (SELECT id FROM series WHERE run_id = ?1) AND t > ?2")
      .bind(1, run_id).bind(2, t).run();
  c.query("DELETE FROM sample_blocks WHERE series_id IN (SELECT id FROM series WHERE run_id = ?1) AND t_first > ?2")
      .bind(1, run_id).bind(2, t).run();
  c.query(
       "UPDATE sample_blocks SET (t_last, n, vmin, vmax, vsum) = "
       "(SELECT max(x.t), count(*), min(x.value), max(x.value), sum(x.value) FROM samples x "
       " WHERE x.series_id = sample_blocks.series_id AND x.t >= sample_blocks.t_first AND x.t <= ?2) "
       "WHERE series_id IN (SELECT id FROM series WHERE run_id = ?1) AND t_last > ?2")
      .bind(1, run_id).bind(2, t).run();
  c.query("UPDATE series SET t_last = (SELECT max(t) FROM samples WHERE series_id = series.id) WHERE run_id = ?1")
      .bind(1, run_id).run();
  for (const auto& table : types.row_tables())
    c.query("DELETE FROM " + table + " WHERE run_id = ?1 AND t > ?2").bind(1, run_id).bind(2, t).run();
}

void apply_samples(Conn& c, const EventRecord& e) {
  // Payload: {"series": {"<name>": [[t, value], ...], ...}}, t strictly increasing per
  // name and beyond the series' t_last (checked by the live append path).
  c.query("INSERT OR IGNORE INTO series (run_id, name) SELECT ?1, key FROM json_each(?2, '$.series')")
      .bind(1, e.run_id).bind(2, e.payload).run();
  c.query(
       "INSERT INTO samples (series_id, t, value) "
       "SELECT s.id, r.value ->> 0, r.value ->> 1 "
       "FROM json_each(?2, '$.series') AS j JOIN series AS s ON s.run_id = ?1 AND s.name = j.key, "
       "     json_each(j.value) AS r")
      .bind(1, e.run_id).bind(2, e.payload).run();
  // The new rows are those beyond the old t_last, cut into blocks of kBlockSize.
  c.query(
       "INSERT INTO sample_blocks (series_id, t_first, t_last, n, vmin, vmax, vsum) "
       "SELECT series_id, min(t), max(t), count(*), min(value), max(value), sum(value) FROM ("
       "  SELECT x.series_id, x.t, x.value, "
       "         (row_number() OVER (PARTITION BY x.series_id ORDER BY x.t) - 1) / ?3 AS blk "
       "  FROM series AS s JOIN samples AS x ON x.series_id = s.id AND x.t > coalesce(s.t_last, -9e999) "
       "  WHERE s.run_id = ?1 AND s.name IN (SELECT key FROM json_each(?2, '$.series'))) "
       "GROUP BY series_id, blk")
      .bind(1, e.run_id).bind(2, e.payload).bind(3, kBlockSize).run();
  c.query(
       "UPDATE series SET t_last = (SELECT max(t) FROM samples WHERE series_id = series.id) "
       "WHERE run_id = ?1 AND name IN (SELECT key FROM json_each(?2, '$.series'))")
      .bind(1, e.run_id).bind(2, e.payload).run();
}

}  // namespace

std::string next_status(const std::string& run_id, const std::optional<std::string>& status, const EventType& type) {
  if (type.allowed_in.empty()) {  // the run's first event
    if (status) illegal(run_id, status, type.name);
    return type.status_after;
  }
  if (!status) illegal(run_id, status, type.name);
  if (std::find(type.allowed_in.begin(), type.allowed_in.end(), *status) == type.allowed_in.end())
    illegal(run_id, status, type.name);
  return type.status_after.empty() ? *status : type.status_after;
}

void apply_event(Conn& c, const EventTypes& types, const EventRecord& e) {
  const EventType* type = types.find(e.type);
  if (type && type->projection == Projection::create_run) {
    c.query(
         "INSERT INTO runs (id, scenario, status, grain_model, params, param_hash, seed, "
         "                  engine_version, version, last_seq, created_ms, updated_ms) "
         "VALUES (?1, ?2 ->> '$.params.scenario', ?6, ?2 ->> '$.params.grains.model', "
         "        coalesce(?2 -> '$.params', '{}'), coalesce(?2 ->> '$.param_hash', ''), "
         "        ?2 ->> '$.seed', ?2 ->> '$.engine_version', ?3, ?4, ?5, ?5)")
        .bind(1, e.run_id).bind(2, e.payload).bind(3, e.version).bind(4, e.seq)
        .bind(5, e.timestamp_ms).bind(6, type->status_after).run();
    return;
  }
  {
    auto q = c.query(
        "UPDATE runs SET version = ?2, last_seq = ?3, updated_ms = ?4, status = coalesce(?5, status) "
        "WHERE id = ?1");
    q.bind(1, e.run_id).bind(2, e.version).bind(3, e.seq).bind(4, e.timestamp_ms);
    if (type && !type->status_after.empty()) q.bind(5, type->status_after); else q.bind_null(5);
    q.run();
  }
  if (!type) return;
  switch (type->projection) {
    case Projection::progress:
      c.query("UPDATE runs SET progress = json(?2) WHERE id = ?1").bind(1, e.run_id).bind(2, e.payload).run();
      break;
    case Projection::summary:
      c.query("UPDATE runs SET summary = coalesce(?2 -> '$.summary', '{}') WHERE id = ?1")
          .bind(1, e.run_id).bind(2, e.payload).run();
      break;
    case Projection::reason:
      c.query("UPDATE runs SET failure_reason = coalesce(?2 ->> '$.reason', '') WHERE id = ?1")
          .bind(1, e.run_id).bind(2, e.payload).run();
      break;
    case Projection::cancel_flag:
      c.query("UPDATE runs SET cancel_requested = 1 WHERE id = ?1").bind(1, e.run_id).run();
      break;
    case Projection::samples: apply_samples(c, e); break;
    case Projection::row: {
      std::string columns = "seq, run_id, t", values = "?1, ?2, ?3 ->> '$.t'";
      for (const auto& col : type->columns) {
        columns += ", " + col;
        values += ", ?3 ->> '$." + col + "'";
      }
      c.query("INSERT INTO " + type->table + " (" + columns + ") VALUES (" + values + ")")
          .bind(1, e.seq).bind(2, e.run_id).bind(3, e.payload).run();
      break;
    }
    case Projection::restart:
      // Restart from scratch after an interruption: the old observables are recomputed.
      truncate_after(c, types, e.run_id, -HUGE_VAL);
      break;
    case Projection::resume: {
      // Resuming from a checkpoint at sim_time: what came after it is recomputed.
      auto q = c.query("SELECT ?1 ->> '$.sim_time'");
      q.bind(1, e.payload);
      if (q.step() && !q.is_null(0)) {
        const double t = q.real(0);
        q.run();
        truncate_after(c, types, e.run_id, t);
      }
      break;
    }
    case Projection::create_run:
    case Projection::checkpoint:
    case Projection::none: break;
  }
}

void check_row_tables(Conn& c, const EventTypes& types) {
  for (const auto& t : types.all()) {
    if (t.projection != Projection::row) continue;
    std::vector<std::string> have;
    auto q = c.query_once("SELECT name FROM pragma_table_info('" + t.table + "')");
    while (q.step()) have.push_back(q.text(0));
    std::vector<std::string> need = {"seq", "run_id", "t"};
    need.insert(need.end(), t.columns.begin(), t.columns.end());
    for (const auto& col : need)
      if (std::find(have.begin(), have.end(), col) == have.end())
        throw StoreError("event type '" + t.name + "' projects into " + t.table + "." + col + ", which the schema does not have");
  }
}

std::int64_t rebuild_projections(Conn& c, const EventTypes& types) {
  std::vector<std::string> tables(kProjectionTables.begin(), kProjectionTables.end());
  for (const auto& t : types.row_tables()) tables.push_back(t);
  // Keep whatever DDL the migrations produced: read it back before dropping.
  std::vector<std::pair<std::string, std::string>> ddl;  // (type, sql), tables first
  {
    std::string in;
    for (const auto& t : tables) in += (in.empty() ? "'" : ",'") + t + "'";
    auto q = c.query("SELECT type, sql FROM sqlite_master WHERE sql IS NOT NULL AND type IN ('table','index') "
                     "AND tbl_name IN (" + in + ") ORDER BY type = 'index', rowid");
    while (q.step()) ddl.emplace_back(q.text(0), q.text(1));
  }
  for (const auto& t : tables) c.exec("DROP TABLE IF EXISTS " + t);
  for (auto& [type, sql] : ddl) c.exec(sql);

  std::int64_t n = 0;
  auto q = c.query("SELECT seq, run_id, version, type, payload, timestamp_ms FROM events ORDER BY seq");
  while (q.step()) {
    EventRecord e{q.int64(0), q.text(1), q.int64(2), q.text(3), q.text(4), q.int64(5)};
    apply_event(c, types, e);
    ++n;
  }
  return n;
}

}  // namespace granular::storage::detail
