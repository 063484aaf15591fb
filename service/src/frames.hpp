// Frames the scheduler hands on: the live frame of each running run (what the web page's
// picture shows between checkpoints) and the conversion of trajectory frames for the store.
#pragma once

#include <deque>
#include <memory>
#include <mutex>
#include <string>
#include <unordered_map>

#include "granular/scenes/scenario.hpp"
#include "granular/storage/store.hpp"

namespace granular::service {

/// The scene's frame as the store keeps it (the arrays are moved, not copied).
storage::TrajectoryFrame stored_frame(scenes::Frame&& f);
/// The inverse: a stored (or sent) frame as the scene's, for the live picture of a job's run.
scenes::Frame scene_frame(storage::TrajectoryFrame&& f);

/// The latest frame of each running run: one per run, replaced at the sampling interval. When
/// a run ends its frame is kept among the last kKeptEnded ended runs' (a page that asks just
/// after a cancel still gets a picture), so memory stays one frame per running run plus those.
class LiveFrames {
 public:
  static constexpr std::size_t kKeptEnded = 4;
  void publish(const std::string& run_id, scenes::Frame frame);
  /// The running run's frame (live = true) or an ended one's last (live = false); null if none.
  std::shared_ptr<const scenes::Frame> get(const std::string& run_id, bool& live) const;
  void retire(const std::string& run_id);

 private:
  mutable std::mutex mu_;
  std::unordered_map<std::string, std::shared_ptr<const scenes::Frame>> frames_;
  std::deque<std::pair<std::string, std::shared_ptr<const scenes::Frame>>> ended_;
};

}  // namespace granular::service
