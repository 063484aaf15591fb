// One JSON file per finished run (OUT/runs/<key>.json), so that `reproduce` resumes: a later
// reproduce with the same plan reads back every run whose file matches and runs the rest.
#pragma once

#include <cstdint>
#include <filesystem>
#include <initializer_list>
#include <optional>
#include <string>
#include <string_view>

#include "granular/studies/pool.hpp"

namespace granular::studies {

/// The commit this library was built from ("-dirty" when the tree had changes; "unknown"
/// outside git). Generated at build time (cmake/build_id.cmake).
std::string_view build_id();
/// "<build_id>, <engine version>": what RunOutput::built_by says of a run made here.
std::string built_here();

/// 16 hex digits of the SHA-256 of the run's tag and canonical parameters (api's
/// params_to_json: preset, seed and every scene parameter): the run file's name.
std::string run_key(const Job& job);

/// The run's tag and canonical parameters, what its key hashes (a partial's identity).
std::string run_identity(const Job& job);

/// Keeps of `r` what the report reads: the summary, the series of the report when
/// `keep_series` (every k-th sample, at most 2000 a series), the avalanche events, and the
/// final frame's t, x, y, radius and grain when `keep_frame` (the snapshots). Every value
/// rounded to 9 significant digits. Applied to fresh runs as to reused ones, so that a
/// resumed report is the one an uninterrupted run writes.
void trim_for_report(RunOutput& r, bool keep_series, bool keep_frame);

/// Writes `parts` one after the other to `path` through `path`.tmp, flushed to the disk
/// (fsync), and a rename: a kill while writing leaves the previous file whole. False when
/// the disk refused; the temp file is then removed.
bool replace_file(const std::filesystem::path& path, std::initializer_list<std::string_view> parts);

/// What a run file or a partial may weigh: far above any (a trimmed run file is a few MB, a
/// partial holds ~20 bytes a sample), so a junk file of that name is refused before it is read.
inline constexpr std::uintmax_t kMaxStudyFileBytes = std::uintmax_t{1} << 30;

/// The whole file, or nothing: no file (`why` empty), or over `max_bytes` or unreadable
/// (`why` says which, "is too large (N bytes, at most M)").
std::optional<std::string> read_file(const std::filesystem::path& path, std::uintmax_t max_bytes, std::string* why);

/// An exclusive advisory lock (flock) on OUT/runs itself, held while the object lives: two
/// reproduce processes on one --out would run every run twice and write the same temp files.
class RunsLock {
 public:
  explicit RunsLock(const std::filesystem::path& dir);
  ~RunsLock();
  RunsLock(const RunsLock&) = delete;
  RunsLock& operator=(const RunsLock&) = delete;
  bool held() const { return fd_ >= 0; }

 private:
  int fd_ = -1;
};

/// Writes OUT/runs/<key>.json (replace_file: a run killed while writing leaves no half file
/// under the key's name). False when it could not be written.
bool save_run(const std::filesystem::path& runs_dir, const Job& job, const RunOutput& r);

/// The run of `job` read back from its file, or nothing: no file, or a file that does not
/// parse, is of another format, or whose tag or parameters are not the job's (then `why`
/// says which, so the caller can log it; the run is run again).
std::optional<RunOutput> load_run(const std::filesystem::path& runs_dir, const Job& job, std::string* why);

}  // namespace granular::studies
