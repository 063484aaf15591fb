// SqliteStore: the Store on one SQLite file. All writes go through one writer thread
// owning the only write connection (no SQLITE_BUSY between our own writers, and the WAL
// reset bug of SQLite < 3.51.3 needs two writing connections); readers take a
// connection from a small pool.
#include <algorithm>
#include <charconv>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstdio>
#include <deque>
#include <exception>
#include <future>
#include <functional>
#include <map>
#include <mutex>
#include <thread>

#include "granular/storage/store.hpp"
#include "migrations.hpp"
#include "projection.hpp"
#include "sqlite.hpp"

namespace granular::storage {
namespace {

using detail::Conn;
using detail::Query;

std::int64_t now_ms() {
  return std::chrono::duration_cast<std::chrono::milliseconds>(
             std::chrono::system_clock::now().time_since_epoch()).count();
}

void append_json_string(std::string& out, std::string_view s) {
  out += '"';
  for (const char ch : s) {
    const auto u = static_cast<unsigned char>(ch);
    if (ch == '"' || ch == '\\') {
      out += '\\';
      out += ch;
    } else if (u < 0x20) {
      char buf[8];
      std::snprintf(buf, sizeof buf, "\\u%04x", u);
      out += buf;
    } else {
      out += ch;
    }
  }
  out += '"';
}

// Shortest decimal that parses back to the same double (SQLite 3.40's parser on x86-64
// round-trips these; a unit test checks hard cases).
void append_double(std::string& out, double v) {
  char buf[32];
  const auto r = std::to_chars(buf, buf + sizeof buf, v);
  out.append(buf, r.ptr);
}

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

// Opaque cursor: hex of "<created_ms>:<id>" of the last row of the previous page.
std::string encode_token(std::int64_t created_ms, const std::string& id) {
  const std::string raw = std::to_string(created_ms) + ":" + id;
  static constexpr char kHex[] = "0123456789abcdef";
  std::string out;
  for (const char ch : raw) {
    const auto u = static_cast<unsigned char>(ch);
    out += kHex[u >> 4];
    out += kHex[u & 15];
  }
  return out;
}

std::pair<std::int64_t, std::string> decode_token(const std::string& token) {
  auto bad = [] { return InvalidInputError("invalid page_token"); };
  if (token.size() % 2 != 0) throw bad();
  std::string raw;
  for (std::size_t i = 0; i < token.size(); i += 2) {
    unsigned v = 0;
    const auto r = std::from_chars(token.data() + i, token.data() + i + 2, v, 16);
    if (r.ec != std::errc() || r.ptr != token.data() + i + 2) throw bad();
    raw += static_cast<char>(v);
  }
  const auto colon = raw.find(':');
  if (colon == std::string::npos || colon == 0) throw bad();
  std::int64_t created = 0;
  const auto r = std::from_chars(raw.data(), raw.data() + colon, created);
  if (r.ec != std::errc() || r.ptr != raw.data() + colon) throw bad();
  return {created, raw.substr(colon + 1)};
}

// Range key -> (projection column, JSON path). "$.a.b" and "params.a.b" address the
// resolved parameters, "summary.x" and "progress.x" the summary and latest progress.
std::pair<std::string, std::string> parse_range_key(const std::string& key) {
  std::string column = "params", rest;
  if (key.rfind("$", 0) == 0) rest = key.substr(1);
  else if (key.rfind("params.", 0) == 0) rest = key.substr(6);
  else if (key.rfind("summary.", 0) == 0) column = "summary", rest = key.substr(7);
  else if (key.rfind("progress.", 0) == 0) column = "progress", rest = key.substr(8);
  else throw InvalidInputError("range key '" + key + "' must start with '$.', 'params.', 'summary.' or 'progress.'");
  // Accept only .name and [index] segments, so the path is never a JSON-path error.
  std::size_t i = 0;
  if (rest.empty()) throw InvalidInputError("range key '" + key + "' names no field");
  while (i < rest.size()) {
    if (rest[i] == '.') {
      std::size_t j = i + 1;
      while (j < rest.size() && (std::isalnum(static_cast<unsigned char>(rest[j])) || rest[j] == '_')) ++j;
      if (j == i + 1) throw InvalidInputError("range key '" + key + "' has an empty field name");
      i = j;
    } else if (rest[i] == '[') {
      std::size_t j = i + 1;
      while (j < rest.size() && std::isdigit(static_cast<unsigned char>(rest[j]))) ++j;
      if (j == i + 1 || j >= rest.size() || rest[j] != ']') throw InvalidInputError("range key '" + key + "' has a bad index");
      i = j + 1;
    } else {
      throw InvalidInputError("range key '" + key + "' may contain only letters, digits, '_', '.' and [n]");
    }
  }
  return {column, "$" + rest};
}

struct Job {
  std::function<void(Conn&)> fn;
  bool durable = true;
  std::exception_ptr error;
  std::promise<void> done;
};

class ReadTxn {
 public:
  explicit ReadTxn(Conn& c) : c_(c) { c_.exec("BEGIN"); }
  ~ReadTxn() {
    try {
      c_.exec("COMMIT");
    } catch (...) {
    }
  }
  ReadTxn(const ReadTxn&) = delete;
  ReadTxn& operator=(const ReadTxn&) = delete;

 private:
  Conn& c_;
};

constexpr const char* kRunColumns =
    "id, coalesce(scenario, ''), status, coalesce(grain_model, ''), params, progress, summary, "
    "failure_reason, param_hash, version, last_seq, created_ms, updated_ms, cancel_requested";

RunRow read_run(const Query& q) {
  RunRow r;
  r.id = q.text(0);
  r.scenario = q.text(1);
  r.status = q.text(2);
  r.grain_model = q.text(3);
  r.params = q.text(4);
  r.progress = q.text(5);
  r.summary = q.text(6);
  r.failure_reason = q.text(7);
  r.param_hash = q.text(8);
  r.version = q.int64(9);
  r.last_seq = q.int64(10);
  r.created_ms = q.int64(11);
  r.updated_ms = q.int64(12);
  r.cancel_requested = q.int64(13) != 0;
  return r;
}

class SqliteStore final : public Store {
 public:
  SqliteStore(const std::string& path, const StoreOptions& options)
      : path_(path), options_(options) {
    if (path.empty() || path == ":memory:" || path.rfind("file:", 0) == 0)
      throw StoreError("store needs a database file path (WAL readers share it), got '" + path + "'");
    writer_ = std::make_unique<Conn>(path, SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE,
                                     options.busy_timeout_ms);
    detail::refuse_newer(*writer_, path_);  // before anything changes the file
    {
      auto q = writer_->query("PRAGMA journal_mode = WAL");
      const std::string mode = q.step() ? q.text(0) : "";
      if (mode != "wal") throw StoreError("cannot put '" + path + "' in WAL mode (got '" + mode + "')");
    }
    set_sync(true);
    if (detail::migrate(*writer_, path_)) {
      writer_->exec("BEGIN IMMEDIATE");
      try {
        detail::rebuild_projections(*writer_);
        writer_->exec("COMMIT");
      } catch (...) {
        writer_->exec("ROLLBACK");
        throw;
      }
    }
    thread_ = std::thread([this] { writer_loop(); });
  }

  ~SqliteStore() override {
    {
      std::lock_guard lock(mu_);
      stopping_ = true;
    }
    cv_.notify_all();
    thread_.join();
    readers_.clear();
    writer_.reset();  // closed last, so the final WAL checkpoint happens on the writer
  }

  // ---------------------------------------------------------------- writes
  EventRecord append(const std::string& run_id, std::int64_t expected_version,
                     const std::string& type, const std::string& payload) override {
    if (!detail::known_event_type(type)) throw InvalidInputError("unknown event type '" + type + "'");
    if (type == "samples") throw InvalidInputError("append 'samples' events with append_samples()");
    if (type == "checkpoint") throw InvalidInputError("append 'checkpoint' events with put_checkpoint()");
    EventRecord out;
    // Progress, avalanches and warnings are frequent and recomputable: not fsynced.
    const bool durable = !(type == "progress" || type == "avalanche" || type == "warning");
    submit(durable, [&](Conn& c) {
      check_payload(c, type, payload);
      out = insert_event(c, run_id, expected_version, type, payload);
    });
    return out;
  }

  EventRecord append_samples(const std::string& run_id, std::int64_t expected_version,
                             const std::vector<SampleRow>& samples) override {
    if (samples.empty()) throw InvalidInputError("append_samples: empty batch");
    // Group by name (first appearance order) keeping each name's t order.
    std::vector<std::string> names;
    std::map<std::string, std::vector<std::pair<double, double>>> by_name;
    for (const auto& s : samples) {
      if (s.name.empty()) throw InvalidInputError("append_samples: empty observable name");
      if (!std::isfinite(s.t) || !std::isfinite(s.value))
        throw InvalidInputError("append_samples: non-finite t or value for '" + s.name + "'");
      auto [it, inserted] = by_name.try_emplace(s.name);
      if (inserted) names.push_back(s.name);
      if (!it->second.empty() && !(s.t > it->second.back().first))
        throw InvalidInputError("append_samples: t must increase strictly within '" + s.name + "'");
      it->second.emplace_back(s.t, s.value);
    }
    std::string payload;
    payload.reserve(samples.size() * 40 + 32);
    payload += "{\"series\":{";
    for (std::size_t i = 0; i < names.size(); ++i) {
      if (i) payload += ',';
      append_json_string(payload, names[i]);
      payload += ":[";
      bool first = true;
      for (const auto& [t, v] : by_name[names[i]]) {
        if (!first) payload += ',';
        first = false;
        payload += '[';
        append_double(payload, t);
        payload += ',';
        append_double(payload, v);
        payload += ']';
      }
      payload += ']';
    }
    payload += "}}";
    EventRecord out;
    // Samples are recomputable from the last checkpoint, so not fsynced on their own:
    // in WAL, synchronous=NORMAL cannot corrupt and survives any process crash, and
    // the next durable commit syncs the WAL prefix that holds them.
    submit(false, [&](Conn& c) {
      for (const auto& name : names) {
        auto q = c.query("SELECT t_last FROM series WHERE run_id = ?1 AND name = ?2");
        q.bind(1, run_id).bind(2, name);
        if (q.step() && !q.is_null(0) && !(by_name[name].front().first > q.real(0)))
          throw ConflictError("append_samples: '" + name + "' of run '" + run_id + "' already has samples up to t = " +
                              std::to_string(q.real(0)) + "; t must increase");
      }
      out = insert_event(c, run_id, expected_version, "samples", payload);
    });
    return out;
  }

  EventRecord put_checkpoint(const std::string& run_id, std::int64_t expected_version,
                             const Checkpoint& cp) override {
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

  void put_idempotency(const std::string& key, const std::string& body_hash,
                       const std::string& run_id) override {
    submit(true, [&](Conn& c) {
      c.query("INSERT INTO idempotency_keys (key, body_hash, run_id, created_ms) VALUES (?1, ?2, ?3, ?4) "
              "ON CONFLICT (key) DO NOTHING")
          .bind(1, key).bind(2, body_hash).bind(3, run_id).bind(4, now_ms()).run();
      auto q = c.query("SELECT body_hash, run_id FROM idempotency_keys WHERE key = ?1");
      q.bind(1, key);
      if (!q.step() || q.text(0) != body_hash || q.text(1) != run_id)
        throw ConflictError("idempotency key '" + key + "' is already bound to another request");
    });
  }

  void rebuild_projections() override {
    submit(true, [](Conn& c) { detail::rebuild_projections(c); });
  }

  // ---------------------------------------------------------------- reads
  std::optional<RunRow> run(const std::string& run_id) override {
    auto lease = reader();
    auto q = lease->query(std::string("SELECT ") + kRunColumns + " FROM runs WHERE id = ?1");
    q.bind(1, run_id);
    if (!q.step()) return std::nullopt;
    return read_run(q);
  }

  RunPage list_runs(const RunFilter& f) override {
    const int page_size = std::clamp(f.page_size, 1, 1000);
    std::string sql = std::string("SELECT ") + kRunColumns + " FROM runs WHERE 1";
    std::vector<std::function<void(Query&, int)>> binds;
    auto add = [&](const std::string& clause, auto value) {
      sql += " AND " + clause;
      binds.push_back([value](Query& q, int i) { q.bind(i, value); });
    };
    auto param = [&] {
      std::string p(1, '?');  // not "?" + ...: GCC 12 raises a false -Wrestrict on that
      p += std::to_string(binds.size() + 1);
      return p;
    };
    if (f.scenario) add("scenario = " + param(), *f.scenario);
    if (f.status) add("status = " + param(), *f.status);
    if (f.grain_model) add("grain_model = " + param(), *f.grain_model);
    for (const auto& r : f.ranges) {
      const auto [column, path] = parse_range_key(r.key);
      const std::string p = param();
      add("typeof(json_extract(" + column + ", " + p + ")) IN ('integer', 'real')", path);
      if (r.min) add("json_extract(" + column + ", " + p + ") >= " + param(), *r.min);
      if (r.max) add("json_extract(" + column + ", " + p + ") <= " + param(), *r.max);
    }
    if (!f.page_token.empty()) {
      const auto [created, id] = decode_token(f.page_token);
      const std::string pc = param();
      const std::string pi = "?" + std::to_string(binds.size() + 2);
      add("(created_ms < " + pc + " OR (created_ms = " + pc + " AND id < " + pi + "))", created);
      binds.push_back([id = id](Query& q, int i) { q.bind(i, id); });
    }
    sql += " ORDER BY created_ms DESC, id DESC LIMIT " + std::to_string(page_size + 1);

    auto lease = reader();
    auto q = lease->query_once(sql);
    for (std::size_t i = 0; i < binds.size(); ++i) binds[i](q, static_cast<int>(i + 1));
    RunPage page;
    while (q.step()) page.runs.push_back(read_run(q));
    if (page.runs.size() > static_cast<std::size_t>(page_size)) {
      page.runs.pop_back();
      page.next_page_token = encode_token(page.runs.back().created_ms, page.runs.back().id);
    }
    return page;
  }

  std::vector<EventRecord> events(const std::string& run_id, std::int64_t after_seq,
                                  int limit) override {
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

  std::vector<std::string> observable_names(const std::string& run_id) override {
    auto lease = reader();
    auto q = lease->query("SELECT name FROM series WHERE run_id = ?1 ORDER BY id");
    q.bind(1, run_id);
    std::vector<std::string> out;
    while (q.step()) out.push_back(q.text(0));
    return out;
  }

  std::vector<SamplePoint> series(const std::string& run_id, const std::string& name,
                                  std::optional<double> from, std::optional<double> to) override {
    auto lease = reader();
    auto q = lease->query(
        "SELECT x.t, x.value FROM series s JOIN samples x ON x.series_id = s.id "
        "WHERE s.run_id = ?1 AND s.name = ?2 AND x.t >= ?3 AND x.t <= ?4 ORDER BY x.t");
    q.bind(1, run_id).bind(2, name).bind(3, from.value_or(-HUGE_VAL)).bind(4, to.value_or(HUGE_VAL));
    std::vector<SamplePoint> out;
    while (q.step()) out.push_back({q.real(0), q.real(1)});
    return out;
  }

  std::vector<Bucket> series_buckets(const std::string& run_id, const std::string& name,
                                     std::optional<double> from, std::optional<double> to,
                                     int buckets) override {
    if (buckets < 1) throw InvalidInputError("series_buckets: buckets must be >= 1");
    auto lease = reader();
    Conn& c = *lease;
    ReadTxn txn(c);  // one snapshot for the ~3 queries per bucket
    std::int64_t sid = 0;
    double lo = 0, hi = 0;
    {
      auto q = c.query(
          "SELECT s.id, (SELECT min(t) FROM samples WHERE series_id = s.id), s.t_last "
          "FROM series s WHERE s.run_id = ?1 AND s.name = ?2");
      q.bind(1, run_id).bind(2, name);
      if (!q.step() || q.is_null(1)) return {};
      sid = q.int64(0);
      lo = from.value_or(q.real(1));
      hi = to.value_or(q.real(2));
    }
    if (!(lo <= hi)) return {};
    std::vector<Bucket> out;
    const double width = hi - lo;
    for (int i = 0; i < buckets; ++i) {
      // Bucket i is [b0, b1); the last one is closed at hi.
      const double b0 = lo + width * i / buckets;
      const double b1 = i + 1 == buckets ? std::nextafter(hi, HUGE_VAL) : lo + width * (i + 1) / buckets;
      if (!(b1 > b0) && i + 1 != buckets) continue;
      Bucket b{b0, i + 1 == buckets ? hi : b1, 0, 0, 0, 0, 0};
      double sum = 0, mn = HUGE_VAL, mx = -HUGE_VAL;
      std::int64_t n = 0;
      double inner_first = b1, inner_last = b1;  // span covered by whole blocks
      {
        auto q = c.query(
            "SELECT min(vmin), max(vmax), sum(vsum), sum(n), min(t_first), max(t_last) FROM sample_blocks "
            "WHERE series_id = ?1 AND t_first >= ?2 AND t_first < ?3 AND t_last < ?3");
        q.bind(1, sid).bind(2, b0).bind(3, b1);
        if (q.step() && !q.is_null(3)) {
          mn = q.real(0), mx = q.real(1), sum = q.real(2), n = q.int64(3);
          inner_first = q.real(4), inner_last = q.real(5);
        }
      }
      {
        // Samples of the blocks cut by the bucket edges.
        auto q = c.query(
            "SELECT min(value), max(value), sum(value), count(*) FROM ("
            " SELECT value FROM samples WHERE series_id = ?1 AND t >= ?2 AND t < ?3"
            " UNION ALL"
            " SELECT value FROM samples WHERE series_id = ?1 AND t > ?4 AND t < ?5)");
        q.bind(1, sid).bind(2, b0).bind(3, inner_first).bind(4, inner_last).bind(5, b1);
        if (q.step() && q.int64(3) > 0) {
          mn = std::min(mn, q.real(0)), mx = std::max(mx, q.real(1));
          sum += q.real(2), n += q.int64(3);
        }
      }
      if (n == 0) continue;
      {
        auto q = c.query("SELECT value FROM samples WHERE series_id = ?1 AND t >= ?2 AND t < ?3 ORDER BY t DESC LIMIT 1");
        q.bind(1, sid).bind(2, b0).bind(3, b1);
        if (q.step()) b.last = q.real(0);
      }
      b.min = mn, b.max = mx, b.mean = sum / static_cast<double>(n), b.count = n;
      out.push_back(b);
    }
    return out;
  }

  std::optional<Checkpoint> latest_checkpoint(const std::string& run_id) override {
    return read_checkpoint(
        "SELECT c.run_id, c.step, c.sim_time, c.blob, e.payload ->> '$.fnv1a64' FROM checkpoints c "
        "JOIN events e ON e.seq = c.seq WHERE c.run_id = ?1 ORDER BY c.seq DESC LIMIT 1",
        run_id, 0.0);
  }

  std::optional<Checkpoint> checkpoint_nearest(const std::string& run_id, double sim_time) override {
    return read_checkpoint(
        "SELECT c.run_id, c.step, c.sim_time, c.blob, e.payload ->> '$.fnv1a64' FROM checkpoints c "
        "JOIN events e ON e.seq = c.seq WHERE c.run_id = ?1 ORDER BY abs(c.sim_time - ?2), c.seq DESC LIMIT 1",
        run_id, sim_time);
  }

  std::optional<std::string> find_by_hash(const std::string& param_hash) override {
    if (param_hash.empty()) return std::nullopt;
    auto lease = reader();
    // A finished success first, then one still in progress; failures never match.
    auto q = lease->query(
        "SELECT id FROM runs WHERE param_hash = ?1 AND status NOT IN ('failed', 'cancelled') "
        "ORDER BY status = 'succeeded' DESC, created_ms DESC, id DESC LIMIT 1");
    q.bind(1, param_hash);
    if (!q.step()) return std::nullopt;
    return q.text(0);
  }

  std::vector<std::string> runs_with_status(const std::string& status) override {
    auto lease = reader();
    auto q = lease->query("SELECT id FROM runs WHERE status = ?1 ORDER BY created_ms, id");
    q.bind(1, status);
    std::vector<std::string> out;
    while (q.step()) out.push_back(q.text(0));
    return out;
  }

  std::optional<std::pair<std::string, std::string>> idempotency(const std::string& key) override {
    auto lease = reader();
    auto q = lease->query("SELECT run_id, body_hash FROM idempotency_keys WHERE key = ?1");
    q.bind(1, key);
    if (!q.step()) return std::nullopt;
    return std::make_pair(q.text(0), q.text(1));
  }

  int schema_version() override {
    auto lease = reader();
    auto q = lease->query("PRAGMA user_version");
    return q.step() ? static_cast<int>(q.int64(0)) : 0;
  }

 private:
  // ---------------------------------------------------------------- reader pool
  class Lease {
   public:
    Lease(SqliteStore& s, std::unique_ptr<Conn> c) : s_(s), c_(std::move(c)) {}
    ~Lease() { s_.release(std::move(c_)); }
    Lease(const Lease&) = delete;
    Lease& operator=(const Lease&) = delete;
    Conn* operator->() { return c_.get(); }
    Conn& operator*() { return *c_; }

   private:
    SqliteStore& s_;
    std::unique_ptr<Conn> c_;
  };

  Lease reader() {
    {
      std::lock_guard lock(pool_mu_);
      if (!readers_.empty()) {
        auto c = std::move(readers_.back());
        readers_.pop_back();
        return Lease(*this, std::move(c));
      }
    }
    auto c = std::make_unique<Conn>(path_, SQLITE_OPEN_READWRITE, options_.busy_timeout_ms);
    // Only the writer checkpoints the WAL (one checkpointing connection).
    sqlite3_db_config(c->handle(), SQLITE_DBCONFIG_NO_CKPT_ON_CLOSE, 1, nullptr);
    c->exec("PRAGMA query_only = ON");
    return Lease(*this, std::move(c));
  }

  void release(std::unique_ptr<Conn> c) {
    if (!c) return;
    if (c->in_transaction()) return;  // a failed read left state behind: drop it
    std::lock_guard lock(pool_mu_);
    if (readers_.size() < 16) readers_.push_back(std::move(c));
  }

  std::optional<Checkpoint> read_checkpoint(const char* sql, const std::string& run_id, double t) {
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
      throw StoreError("checkpoint of run '" + run_id + "' at step " + std::to_string(cp.step) +
                       " does not match the checksum in its event");
    return cp;
  }

  // ---------------------------------------------------------------- writer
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

  EventRecord insert_event(Conn& c, const std::string& run_id, std::int64_t expected_version,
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
      throw ConflictError("run '" + run_id + "' is at version " + std::to_string(version) +
                          ", not the expected " + std::to_string(expected_version));
    detail::next_status(run_id, status, type);
    EventRecord e{0, run_id, version + 1, type, payload, now_ms()};
    c.query("INSERT INTO events (run_id, version, type, payload, timestamp_ms) VALUES (?1, ?2, ?3, ?4, ?5)")
        .bind(1, run_id).bind(2, e.version).bind(3, type).bind(4, payload).bind(5, e.timestamp_ms).run();
    e.seq = c.last_insert_rowid();
    detail::apply_event(c, e);
    return e;
  }

  void set_sync(bool durable) {
    const int want = durable ? 2 : 1;
    if (sync_ == want) return;
    writer_->exec(durable ? "PRAGMA synchronous = FULL" : "PRAGMA synchronous = NORMAL");
    sync_ = want;
  }

  // Blocks the caller until its job has committed (or failed).
  void submit(bool durable, std::function<void(Conn&)> fn) {
    Job job;
    job.fn = std::move(fn);
    job.durable = durable;
    auto done = job.done.get_future();
    {
      std::lock_guard lock(mu_);
      if (stopping_) throw StoreError("store is closing");
      queue_.push_back(&job);
    }
    cv_.notify_one();
    done.get();
    if (job.error) std::rethrow_exception(job.error);
  }

  void writer_loop() {
    std::vector<Job*> group;
    for (;;) {
      {
        std::unique_lock lock(mu_);
        cv_.wait(lock, [&] { return stopping_ || !queue_.empty(); });
        if (queue_.empty()) return;  // stopping and drained
        // Group commit: whatever queued up meanwhile shares one transaction.
        while (!queue_.empty() && group.size() < 256) {
          group.push_back(queue_.front());
          queue_.pop_front();
        }
      }
      run_group(group);
      group.clear();
    }
  }

  void run_group(std::vector<Job*>& group) {
    Conn& c = *writer_;
    bool durable = false;
    for (auto* j : group) durable = durable || j->durable;
    std::exception_ptr fatal;
    try {
      set_sync(durable);
      c.exec("BEGIN IMMEDIATE");
      for (auto* j : group) {
        c.exec("SAVEPOINT job");
        try {
          j->fn(c);
          c.exec("RELEASE job");
        } catch (...) {
          j->error = std::current_exception();
          if (!c.in_transaction()) throw StoreError("write transaction aborted by SQLite");
          c.exec("ROLLBACK TO job");
          c.exec("RELEASE job");
        }
      }
      c.exec("COMMIT");
    } catch (...) {
      fatal = std::current_exception();
      if (c.in_transaction()) {
        try {
          c.exec("ROLLBACK");
        } catch (...) {
        }
      }
    }
    for (auto* j : group) {
      if (fatal && !j->error) j->error = fatal;
      j->done.set_value();
    }
  }

  std::string path_;
  StoreOptions options_;
  std::unique_ptr<Conn> writer_;
  int sync_ = -1;
  std::thread thread_;
  std::mutex mu_;
  std::condition_variable cv_;
  std::deque<Job*> queue_;
  bool stopping_ = false;
  std::mutex pool_mu_;
  std::vector<std::unique_ptr<Conn>> readers_;
};

}  // namespace

std::unique_ptr<Store> Store::open(const std::string& path, const StoreOptions& options) {
  return std::make_unique<SqliteStore>(path, options);
}

}  // namespace granular::storage
