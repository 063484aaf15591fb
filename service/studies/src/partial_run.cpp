// OUT/runs/<key>.partial (partial_run.hpp): one ByteWriter blob, then 64 hex digits of the
// SHA-256 of what precedes them.
#include "partial_run.hpp"

#include <map>

#include "granular/api/request.hpp"
#include "granular/engine/codec.hpp"
#include "granular/engine/simulation.hpp"
#include "run_files.hpp"

namespace granular::studies {

namespace {
constexpr std::uint32_t kMagic = 0x50525247;  // "GRRP"
constexpr std::uint32_t kVersion = 2;  // 2: resumed_from
constexpr std::size_t kDigest = 64;
}  // namespace

bool save_partial(const std::filesystem::path& path, const PartialRun& p) {
  engine::ByteWriter w(kMagic, kVersion);
  w.str(p.identity), w.str(p.engine), w.str(p.build);
  w.put(p.sim_time), w.put(p.step);
  w.put(p.so_far.wall_seconds), w.put(p.so_far.cpu_seconds);
  // Sample names once, then (name index, t, value): a drum at Omega_0 drains ~10^5 samples.
  std::map<std::string, std::uint32_t> index;
  std::vector<std::string> names;
  for (const auto& s : p.so_far.samples)
    if (index.emplace(s.name, static_cast<std::uint32_t>(names.size())).second) names.push_back(s.name);
  w.put<std::uint64_t>(names.size());
  for (const auto& n : names) w.str(n);
  w.put<std::uint64_t>(p.so_far.samples.size());
  for (const auto& s : p.so_far.samples) w.put(index[s.name]), w.put(s.t), w.put(s.value);
  w.put<std::uint64_t>(p.so_far.events.size());
  for (const auto& e : p.so_far.events) {
    w.str(e.type), w.put(e.t);
    w.put<std::uint64_t>(e.fields.size());
    for (const auto& [k, v] : e.fields) w.str(k), w.put(v);
  }
  w.put<std::uint64_t>(p.so_far.resumed_from.size());
  for (const auto& r : p.so_far.resumed_from) w.str(r);
  w.bytes(p.blob);
  const auto body = std::move(w).take();
  const std::string_view view(reinterpret_cast<const char*>(body.data()), body.size());
  const std::string digest = api::sha256_hex(view);
  return replace_file(path, {view, digest});
}

std::optional<PartialRun> load_partial(const std::filesystem::path& path, const std::string& identity, std::string* why) {
  const auto say = [&](std::string s) -> std::optional<PartialRun> {
    if (why) *why = std::move(s);
    return std::nullopt;
  };
  // Its size is checked before it is read (one copy), its counts before anything is allocated.
  const auto read = read_file(path, kMaxStudyFileBytes, why);
  if (!read) return std::nullopt;
  const std::string& all = *read;
  if (all.size() < kDigest || api::sha256_hex(std::string_view(all).substr(0, all.size() - kDigest)) != all.substr(all.size() - kDigest))
    return say("is cut short or corrupt (its checksum does not match)");
  const std::span<const std::uint8_t> body(reinterpret_cast<const std::uint8_t*>(all.data()), all.size() - kDigest);
  try {
    engine::ByteReader r(body, kMagic, kVersion, kVersion, "partial run");
    PartialRun p;
    p.identity = r.str(), p.engine = r.str(), p.build = r.str();
    if (p.identity != identity) return say("holds another run (other experiment or parameters)");
    if (p.engine != engine::engine_version()) return say("was written by another engine (" + p.engine + ")");
    p.sim_time = r.get<double>(), p.step = r.get<std::uint64_t>();
    p.so_far.wall_seconds = r.get<double>(), p.so_far.cpu_seconds = r.get<double>();
    // Counts are checked against the bytes left before anything is allocated.
    const auto count = [&](std::size_t least) {
      const auto n = r.get<std::uint64_t>();
      if (n > r.remaining() / least) r.fail("truncated");
      return static_cast<std::size_t>(n);
    };
    std::vector<std::string> names(count(8));
    for (auto& n : names) n = r.str();
    p.so_far.samples.resize(count(20));
    for (auto& s : p.so_far.samples) {
      const auto i = r.get<std::uint32_t>();
      if (i >= names.size()) r.fail("sample name out of range");
      s.name = names[i], s.t = r.get<double>(), s.value = r.get<double>();
    }
    p.so_far.events.resize(count(24));
    for (auto& e : p.so_far.events) {
      e.type = r.str(), e.t = r.get<double>();
      e.fields.resize(count(16));
      for (auto& [k, v] : e.fields) k = r.str(), v = r.get<double>();
    }
    p.so_far.resumed_from.resize(count(8));
    for (auto& f : p.so_far.resumed_from) f = r.str();
    const auto blob = r.bytes();
    p.blob.assign(blob.begin(), blob.end());
    if (r.remaining() != 0) r.fail("trailing bytes");
    return p;
  } catch (const std::exception& e) {
    return say(std::string("does not read: ") + e.what());
  }
}

}  // namespace granular::studies
