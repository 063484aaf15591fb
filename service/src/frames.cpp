#include "frames.hpp"

namespace granular::service {

namespace {
/// A frame moved into the other type (scene <-> store): the same arrays, the kind recoded.
template <class To, class From, class Kind>
To moved_frame(From&& f, Kind kind_of) {
  To out;
  out.step = static_cast<decltype(out.step)>(f.step);
  out.t = f.t;
  out.x = std::move(f.x), out.y = std::move(f.y), out.vx = std::move(f.vx), out.vy = std::move(f.vy);
  out.wz = std::move(f.wz), out.radius = std::move(f.radius), out.grain = std::move(f.grain);
  out.kind.reserve(f.kind.size());
  for (const auto k : f.kind) out.kind.push_back(kind_of(k));
  return out;
}
}  // namespace

storage::TrajectoryFrame stored_frame(scenes::Frame&& f) {
  return moved_frame<storage::TrajectoryFrame>(std::move(f), [](scenes::SphereKind k) { return static_cast<std::uint8_t>(k); });
}

scenes::Frame scene_frame(storage::TrajectoryFrame&& f) {
  return moved_frame<scenes::Frame>(std::move(f), [](std::uint8_t k) {
    return k == 0 ? scenes::SphereKind::grain : scenes::SphereKind::wall;
  });
}

void LiveFrames::publish(const std::string& run_id, scenes::Frame frame) {
  auto p = std::make_shared<const scenes::Frame>(std::move(frame));
  std::lock_guard lock(mu_);
  frames_[run_id] = std::move(p);  // the old frame is freed by its last reader
}

std::shared_ptr<const scenes::Frame> LiveFrames::get(const std::string& run_id, bool& live) const {
  std::lock_guard lock(mu_);
  live = true;
  if (const auto it = frames_.find(run_id); it != frames_.end()) return it->second;
  live = false;
  for (const auto& [id, f] : ended_)
    if (id == run_id) return f;
  return nullptr;
}

void LiveFrames::retire(const std::string& run_id) {
  std::lock_guard lock(mu_);
  const auto it = frames_.find(run_id);
  if (it == frames_.end()) return;
  ended_.emplace_back(run_id, std::move(it->second));
  frames_.erase(it);
  while (ended_.size() > kKeptEnded) ended_.pop_front();
}

}  // namespace granular::service
