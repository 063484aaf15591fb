// Trajectory frames: one row per frame, its arrays packed column by column (x, y, vx, vy, wz,
// radius as little-endian doubles, grain as int32, kind as a byte: 53 bytes per sphere), so
// a reader unpacks a frame with six copies and a long trajectory is read a page at a time.
#include <algorithm>
#include <bit>
#include <cmath>
#include <cstring>
#include <limits>

#include "sqlite_store.hpp"

namespace granular::storage::detail {
namespace {

static_assert(std::endian::native == std::endian::little, "frames are stored little-endian");
static_assert(8 * 6 + 4 + 1 == kTrajectoryBytesPerSphere);

std::vector<std::uint8_t> pack(const TrajectoryFrame& f) {
  const std::size_t n = f.x.size();
  for (const auto* v : {&f.y, &f.vx, &f.vy, &f.wz, &f.radius})
    if (v->size() != n) throw InvalidInputError("put_frames: arrays of different lengths");
  if (f.grain.size() != n || f.kind.size() != n) throw InvalidInputError("put_frames: arrays of different lengths");
  std::vector<std::uint8_t> out(n * kTrajectoryBytesPerSphere);
  std::uint8_t* p = out.data();
  for (const auto* v : {&f.x, &f.y, &f.vx, &f.vy, &f.wz, &f.radius}) {
    if (n) std::memcpy(p, v->data(), n * sizeof(double));
    p += n * sizeof(double);
  }
  for (const auto g : f.grain) {
    if (g < -1 || g > std::numeric_limits<std::int32_t>::max()) throw InvalidInputError("put_frames: grain id out of range");
    const auto g32 = static_cast<std::int32_t>(g);
    std::memcpy(p, &g32, 4);
    p += 4;
  }
  if (n) std::memcpy(p, f.kind.data(), n);
  return out;
}

TrajectoryFrame unpack(std::int64_t step, double t, std::int64_t n, std::span<const std::uint8_t> data) {
  if (n < 0 || data.size() != static_cast<std::size_t>(n) * kTrajectoryBytesPerSphere)
    throw StoreError("trajectory frame at step " + std::to_string(step) + " has " + std::to_string(data.size()) +
                     " bytes, not " + std::to_string(n) + " spheres' worth");
  TrajectoryFrame f;
  f.step = step;
  f.t = t;
  const auto count = static_cast<std::size_t>(n);
  const std::uint8_t* p = data.data();
  for (auto* v : {&f.x, &f.y, &f.vx, &f.vy, &f.wz, &f.radius}) {
    v->resize(count);
    if (count) std::memcpy(v->data(), p, count * sizeof(double));
    p += count * sizeof(double);
  }
  f.grain.resize(count);
  for (auto& g : f.grain) {
    std::int32_t g32 = 0;
    std::memcpy(&g32, p, 4);
    g = g32;
    p += 4;
  }
  f.kind.assign(p, p + count);
  return f;
}

}  // namespace

void SqliteStore::put_frames(const std::string& run_id, const std::vector<TrajectoryFrame>& frames) {
  if (frames.empty()) return;
  std::vector<std::vector<std::uint8_t>> packed;
  packed.reserve(frames.size());
  for (const auto& f : frames) {
    if (!std::isfinite(f.t)) throw InvalidInputError("put_frames: non-finite t");
    packed.push_back(pack(f));  // outside the writer thread: it serialises every store write
  }
  submit(false, [&](Conn& c) {
    for (std::size_t i = 0; i < frames.size(); ++i)
      c.query("INSERT OR REPLACE INTO trajectory_frames (run_id, step, t, spheres, data) VALUES (?1, ?2, ?3, ?4, ?5)")
          .bind(1, run_id).bind(2, frames[i].step).bind(3, frames[i].t)
          .bind(4, static_cast<std::int64_t>(frames[i].x.size())).bind_blob(5, packed[i]).run();
  });
}

void SqliteStore::discard_frames_after(const std::string& run_id, std::int64_t step) {
  submit(true, [&](Conn& c) {
    c.query("DELETE FROM trajectory_frames WHERE run_id = ?1 AND step > ?2").bind(1, run_id).bind(2, step).run();
  });
}

std::vector<TrajectoryFrame> SqliteStore::frames(const std::string& run_id, std::int64_t after_step, int limit,
                                                 double t_from, double t_to) {
  auto lease = reader();
  auto q = lease->query("SELECT step, t, spheres, data FROM trajectory_frames WHERE run_id = ?1 AND step > ?2 "
                        "AND t >= ?4 AND t <= ?5 ORDER BY step LIMIT ?3");
  q.bind(1, run_id).bind(2, after_step).bind(3, std::max(1, limit));
  q.bind(4, std::isfinite(t_from) ? t_from : -1e308).bind(5, std::isfinite(t_to) ? t_to : 1e308);
  std::vector<TrajectoryFrame> out;
  while (q.step()) out.push_back(unpack(q.int64(0), q.real(1), q.int64(2), q.blob(3)));
  return out;
}

std::optional<TrajectoryFrame> SqliteStore::frame_at(const std::string& run_id, std::int64_t index) {
  auto lease = reader();
  auto q = lease->query("SELECT step, t, spheres, data FROM trajectory_frames WHERE run_id = ?1 "
                        "ORDER BY step LIMIT 1 OFFSET ?2");
  q.bind(1, run_id).bind(2, std::max<std::int64_t>(0, index));
  if (!q.step()) return std::nullopt;
  return unpack(q.int64(0), q.real(1), q.int64(2), q.blob(3));
}

TrajectoryInfo SqliteStore::trajectory_info(const std::string& run_id) {
  auto lease = reader();
  auto q = lease->query("SELECT count(*), coalesce(sum(length(data)), 0), coalesce(max(spheres), 0) "
                        "FROM trajectory_frames WHERE run_id = ?1");
  q.bind(1, run_id);
  TrajectoryInfo info;
  if (q.step()) info = {q.int64(0), q.int64(1), q.int64(2)};
  return info;
}

}  // namespace granular::storage::detail
