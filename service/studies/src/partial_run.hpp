// A run in progress, kept in OUT/runs/<key>.partial every few minutes of wall time, so that a
// run longer than a session (a stop kills every process) resumes where its last checkpoint
// left it instead of starting again: the scene's checkpoint blob (ScenarioRun::checkpoint,
// whose resume is bit-identical) and what the runner has drained from it so far (samples,
// events, wall and CPU time), everything the final run file is built from.
#pragma once

#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "granular/studies/pool.hpp"

namespace granular::studies {

struct PartialRun {
  std::string identity;  ///< the run's tag and canonical parameters (run_identity)
  std::string engine;    ///< engine_version() of the binary that wrote it
  std::string build;     ///< build_id() of that binary
  double sim_time = 0.0;  ///< of the blob (unit: T)
  std::uint64_t step = 0;
  RunOutput so_far;  ///< samples, events, wall_seconds, cpu_seconds and resumed_from before the blob
  std::vector<std::uint8_t> blob;
};

/// Where the partial of the run of key `key` lives in OUT/runs: `runs_dir`/<key>.partial.
inline std::filesystem::path partial_path(const std::filesystem::path& runs_dir, const std::string& key) {
  return runs_dir / (key + ".partial");
}

/// Writes `p` to `path` by replace_file (temp file, fsync, rename): a kill while writing leaves the
/// previous checkpoint whole. A SHA-256 of the contents closes the file. False when the
/// disk refused (the run goes on without a new checkpoint).
bool save_partial(const std::filesystem::path& path, const PartialRun& p);

/// The partial at `path` if it is one of `identity` written by this engine version: nothing
/// when there is no file (`why` empty) or when it is too large (kMaxStudyFileBytes), cut
/// short, corrupt (checksum), of another run or of another engine (`why` says which; the caller restarts the run).
std::optional<PartialRun> load_partial(const std::filesystem::path& path, const std::string& identity, std::string* why);

}  // namespace granular::studies
