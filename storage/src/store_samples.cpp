// Observable samples: batches appended as one "samples" event (t strictly increasing per
// name), raw reads by time range, and bucketed reads through the sample_blocks projection.
#include <algorithm>
#include <cmath>
#include <map>

#include "json_text.hpp"
#include "sqlite_store.hpp"

namespace granular::storage::detail {
namespace {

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

}  // namespace

EventRecord SqliteStore::append_samples(const std::string& run_id, std::int64_t expected_version,
                                        const std::vector<SampleRow>& samples) {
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

std::vector<std::string> SqliteStore::observable_names(const std::string& run_id) {
  auto lease = reader();
  auto q = lease->query("SELECT name FROM series WHERE run_id = ?1 ORDER BY id");
  q.bind(1, run_id);
  return q.first_texts();
}

std::vector<SamplePoint> SqliteStore::series(const std::string& run_id, const std::string& name,
                                             std::optional<double> from, std::optional<double> to) {
  auto lease = reader();
  auto q = lease->query(
      "SELECT x.t, x.value FROM series s JOIN samples x ON x.series_id = s.id "
      "WHERE s.run_id = ?1 AND s.name = ?2 AND x.t >= ?3 AND x.t <= ?4 ORDER BY x.t");
  q.bind(1, run_id).bind(2, name).bind(3, from.value_or(-HUGE_VAL)).bind(4, to.value_or(HUGE_VAL));
  std::vector<SamplePoint> out;
  while (q.step()) out.push_back({q.real(0), q.real(1)});
  return out;
}

SeriesExtent SqliteStore::series_extent(const std::string& run_id, const std::string& name, std::optional<double> from,
                                        std::optional<double> to, std::int64_t cap) {
  auto lease = reader();
  auto q = lease->query(
      "SELECT count(*), max(t) FROM (SELECT x.t AS t FROM series s JOIN samples x ON x.series_id = s.id "
      "WHERE s.run_id = ?1 AND s.name = ?2 AND x.t >= ?3 AND x.t <= ?4 LIMIT ?5)");
  q.bind(1, run_id).bind(2, name).bind(3, from.value_or(-HUGE_VAL)).bind(4, to.value_or(HUGE_VAL));
  q.bind(5, cap > 0 ? cap : std::int64_t{-1});  // a negative LIMIT is none
  SeriesExtent out;
  if (q.step() && !q.is_null(1)) out = {q.int64(0), q.real(1)};
  return out;
}

std::vector<SamplePoint> SqliteStore::series_page(const std::string& run_id, const std::string& name, double after,
                                                  double to, int limit) {
  auto lease = reader();
  auto q = lease->query(
      "SELECT x.t, x.value FROM series s JOIN samples x ON x.series_id = s.id "
      "WHERE s.run_id = ?1 AND s.name = ?2 AND x.t > ?3 AND x.t <= ?4 ORDER BY x.t LIMIT ?5");
  q.bind(1, run_id).bind(2, name).bind(3, after).bind(4, to).bind(5, static_cast<std::int64_t>(limit));
  std::vector<SamplePoint> out;
  out.reserve(static_cast<std::size_t>(std::max(limit, 0)));
  while (q.step()) out.push_back({q.real(0), q.real(1)});
  return out;
}

std::vector<Bucket> SqliteStore::series_buckets(const std::string& run_id, const std::string& name,
                                                std::optional<double> from, std::optional<double> to, int buckets) {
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

}  // namespace granular::storage::detail
