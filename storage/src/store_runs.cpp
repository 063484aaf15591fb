// The runs projection read back: one run, filtered and paginated listings (range keys on
// parameters, summary and progress; opaque page tokens), lookups by parameter hash and
// status, and the idempotency keys that bind a request to its run.
#include <algorithm>
#include <cctype>
#include <charconv>
#include <functional>

#include "sqlite_store.hpp"

namespace granular::storage::detail {
namespace {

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

constexpr const char* kRunColumns =
    "id, coalesce(scenario, ''), status, coalesce(grain_model, ''), params, progress, summary, "
    "failure_reason, param_hash, version, last_seq, created_ms, updated_ms, cancel_requested";

RunRow read_run(const Query& q) {
  // In kRunColumns' order: nine text columns, four integers, the cancel flag.
  static constexpr std::string RunRow::*kTexts[] = {&RunRow::id,       &RunRow::scenario, &RunRow::status,
                                                    &RunRow::grain_model, &RunRow::params, &RunRow::progress,
                                                    &RunRow::summary,  &RunRow::failure_reason, &RunRow::param_hash};
  static constexpr std::int64_t RunRow::*kInts[] = {&RunRow::version, &RunRow::last_seq, &RunRow::created_ms,
                                                    &RunRow::updated_ms};
  RunRow r;
  int col = 0;
  for (auto field : kTexts) r.*field = q.text(col++);
  for (auto field : kInts) r.*field = q.int64(col++);
  r.cancel_requested = q.int64(col) != 0;
  return r;
}

}  // namespace

std::optional<RunRow> SqliteStore::run(const std::string& run_id) {
  auto lease = reader();
  auto q = lease->query(std::string("SELECT ") + kRunColumns + " FROM runs WHERE id = ?1");
  q.bind(1, run_id);
  if (!q.step()) return std::nullopt;
  return read_run(q);
}

namespace {

// A sorted listing's token: "~" and the offset of its next page, hex like the key tokens.
std::string encode_offset(std::int64_t offset) { return encode_token(offset, "~"); }
std::optional<std::int64_t> decode_offset(const std::string& token) {
  if (token.empty()) return 0;
  const auto [offset, tag] = decode_token(token);
  if (tag != "~" || offset < 0) return std::nullopt;
  return offset;
}

// The ORDER BY expression of a sort key (its JSON path bound as `path` when it has one).
std::string sort_expression(const std::string& key, std::string& path) {
  if (key == "created") return "created_ms";
  if (key == "updated") return "updated_ms";
  if (key == "status" || key == "scenario" || key == "grain_model") return key;
  const auto [column, p] = parse_range_key(key);
  path = p;
  return "json_extract(" + column + ", ?S)";
}

}  // namespace

RunPage SqliteStore::list_runs(const RunFilter& f) {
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
  for (const auto& e : f.equals) {
    const auto [column, path] = parse_range_key(e.key);
    const std::string p = param();
    binds.push_back([path = path](Query& q, int i) { q.bind(i, path); });
    if (e.number) add("json_extract(" + column + ", " + p + ") = " + param(), *e.number);
    else add("json_extract(" + column + ", " + p + ") = " + param(), e.text);
  }
  const bool keyset = f.sort.empty() || (f.sort == "created" && f.descending);
  std::int64_t offset = 0;
  if (keyset && !f.page_token.empty()) {
    const auto [created, id] = decode_token(f.page_token);
    if (id == "~") throw InvalidInputError("invalid page_token");
    const std::string pc = param();
    const std::string pi = "?" + std::to_string(binds.size() + 2);
    add("(created_ms < " + pc + " OR (created_ms = " + pc + " AND id < " + pi + "))", created);
    binds.push_back([id = id](Query& q, int i) { q.bind(i, id); });
  } else if (!keyset) {
    const auto o = decode_offset(f.page_token);
    if (!o) throw InvalidInputError("invalid page_token");
    offset = *o;
  }
  if (keyset) {
    sql += " ORDER BY created_ms DESC, id DESC LIMIT " + std::to_string(page_size + 1);
  } else {
    std::string path;
    std::string expr = sort_expression(f.sort, path);
    if (!path.empty()) {
      const std::string p = param();
      expr.replace(expr.find("?S"), 2, p);
      binds.push_back([path](Query& q, int i) { q.bind(i, path); });
    }
    const char* dir = f.descending ? " DESC" : " ASC";
    sql += " ORDER BY (" + expr + ") IS NULL, " + expr + dir + ", created_ms DESC, id DESC LIMIT " +
           std::to_string(page_size + 1) + " OFFSET " + std::to_string(offset);
  }

  auto lease = reader();
  auto q = lease->query_once(sql);
  for (std::size_t i = 0; i < binds.size(); ++i) binds[i](q, static_cast<int>(i + 1));
  RunPage page;
  while (q.step()) page.runs.push_back(read_run(q));
  if (page.runs.size() > static_cast<std::size_t>(page_size)) {
    page.runs.pop_back();
    page.next_page_token = keyset ? encode_token(page.runs.back().created_ms, page.runs.back().id)
                                  : encode_offset(offset + page_size);
  }
  return page;
}

std::optional<std::string> SqliteStore::find_by_hash(const std::string& param_hash) {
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

std::vector<std::string> SqliteStore::runs_with_status(const std::string& status) {
  auto lease = reader();
  auto q = lease->query("SELECT id FROM runs WHERE status = ?1 ORDER BY created_ms, id");
  q.bind(1, status);
  return q.first_texts();
}

std::optional<std::pair<std::string, std::string>> SqliteStore::idempotency(const std::string& key) {
  auto lease = reader();
  auto q = lease->query("SELECT run_id, body_hash FROM idempotency_keys WHERE key = ?1");
  q.bind(1, key);
  if (!q.step()) return std::nullopt;
  return std::make_pair(q.text(0), q.text(1));
}

void SqliteStore::put_idempotency(const std::string& key, const std::string& body_hash, const std::string& run_id) {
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

}  // namespace granular::storage::detail
