// Resumable reproduce (issue 15's standard study runs over several sessions): the smoke plan
// (6 runs of a fraction of a second) run, rerun, damaged, and cut by a budget. The runner
// wraps run_pool to count the runs each reproduce starts.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <sys/file.h>
#include <unistd.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <tuple>
#include <vector>

#include <nlohmann/json.hpp>

#include "granular/studies/pool.hpp"
#include "granular/studies/reproduce.hpp"

using namespace granular::studies;
namespace fs = std::filesystem;

namespace {

struct Counted {
  int started = 0;
  int status = -1;
  std::string log;
};

Counted run_smoke(const fs::path& out, std::vector<std::string> only = {}, double budget_minutes = 0, bool report_only = false,
                  int seeds = 2) {
  ReproduceOptions o;
  o.preset = "smoke";
  o.seeds = seeds;  // 2: 4 drums (2 Omega x 2 seeds), 2 heaps
  o.workers = 1;
  o.out_dir = out.string();
  o.only = std::move(only);
  o.budget_minutes = budget_minutes;
  o.report_only = report_only;
  Counted c;
  if (budget_minutes == 0 && !report_only)  // a budget is the pool's own (not a runner's); report_only runs nothing
    o.runner = [&](const std::vector<Job>& jobs, const std::function<void(std::size_t, const RunOutput&)>& on_done) {
      c.started += static_cast<int>(jobs.size());
      return run_pool(jobs, 1, on_done);
    };
  std::ostringstream log;
  c.status = reproduce(o, log);
  c.log = log.str();
  return c;
}

std::string slurp(const fs::path& p) {
  std::ifstream f(p, std::ios::binary);
  std::stringstream s;
  s << f.rdbuf();
  return s.str();
}

std::vector<fs::path> run_files(const fs::path& out) {
  std::vector<fs::path> v;
  for (const auto& e : fs::directory_iterator(out / "runs")) v.push_back(e.path());
  std::sort(v.begin(), v.end());
  return v;
}

fs::path fresh_dir(const std::string& name) {
  const auto d = fs::temp_directory_path() / ("granular-resume-" + name + "-" + std::to_string(::getpid()));
  fs::remove_all(d);
  return d;
}

}  // namespace

TEST(Resume, ASecondReproduceStartsNoRunAndWritesTheSameReport) {
  const auto a = fresh_dir("a");
  const auto first = run_smoke(a);
  ASSERT_EQ(first.status, 0) << first.log;
  EXPECT_EQ(first.started, 6);
  EXPECT_NE(first.log.find("preset smoke, 2 seed(s), 6 runs"), std::string::npos) << first.log;  // it said 0 seed(s)
  ASSERT_EQ(run_files(a).size(), 6u) << "one file per run";
  // The report as the first reproduce wrote it, then again from the files alone.
  std::map<std::string, std::string> before;
  for (const char* f : {"drum_runs.csv", "theta_omega.csv", "avalanches.csv", "heap_mass.csv", "fig2_theta_t.svg", "results.md"})
    before[f] = slurp(a / f);
  const auto again = run_smoke(a);
  ASSERT_EQ(again.status, 0) << again.log;
  EXPECT_EQ(again.started, 0) << again.log;
  EXPECT_NE(again.log.find("reused 6 of 6 runs"), std::string::npos) << again.log;
  for (const auto& [f, text] : before) {
    std::string now = slurp(a / f);
    if (std::string(f) == "results.md") {  // differs only in the reused count and this reproduce's wall time
      EXPECT_NE(now.find("reused from runs/: 6"), std::string::npos);
      continue;
    }
    EXPECT_EQ(now, text) << f << " differs when read back from runs/";
  }
  fs::remove_all(a);
}

TEST(Resume, ADamagedFileOrOneOfOtherParametersIsRunAgain) {
  const auto a = fresh_dir("b");
  ASSERT_EQ(run_smoke(a).status, 0);
  std::vector<fs::path> drums, heaps;
  for (const auto& f : run_files(a)) (slurp(f).find("\"tag\":\"theta_omega\"") != std::string::npos ? drums : heaps).push_back(f);
  ASSERT_EQ(drums.size(), 4u);
  ASSERT_EQ(heaps.size(), 2u);
  // A drum's file cut in half (a run killed while its disk filled), one replaced by another
  // drum's file (right format, other parameters), one by a heap's (other experiment), and a
  // heap's that is not JSON at all.
  const std::string half = slurp(drums[0]);
  std::ofstream(drums[0], std::ios::binary | std::ios::trunc) << half.substr(0, half.size() / 2);
  fs::copy_file(drums[2], drums[1], fs::copy_options::overwrite_existing);
  fs::copy_file(heaps[0], drums[3], fs::copy_options::overwrite_existing);
  std::ofstream(heaps[1], std::ios::binary | std::ios::trunc) << "not json";
  const auto again = run_smoke(a);
  ASSERT_EQ(again.status, 0) << again.log;
  EXPECT_EQ(again.started, 4) << again.log;
  EXPECT_NE(again.log.find("reused 2 of 6 runs"), std::string::npos) << again.log;
  EXPECT_NE(again.log.find("does not parse"), std::string::npos) << again.log;
  EXPECT_NE(again.log.find("holds other parameters"), std::string::npos) << again.log;
  EXPECT_NE(again.log.find("belongs to experiment 'heap_platform'"), std::string::npos) << again.log;
  // Rewritten: a third reproduce reuses all six.
  EXPECT_EQ(run_smoke(a).started, 0);
  fs::remove_all(a);
}

TEST(Resume, ABudgetWritesAReportThatSaysWhichPartsArePartial) {
  const auto a = fresh_dir("c");
  // The drums first (4 runs); then the whole plan with a budget that lets no run start.
  ASSERT_EQ(run_smoke(a, {"theta_omega"}).status, 0);
  const auto cut = run_smoke(a, {}, 1e-9);
  EXPECT_EQ(cut.status, 3) << cut.log;  // runs left: neither success nor failure
  EXPECT_NE(cut.log.find("reused 4 of 6 runs"), std::string::npos) << cut.log;
  EXPECT_EQ(run_files(a).size(), 4u);
  const std::string md = slurp(a / "results.md");
  EXPECT_NE(md.find("## Partial report"), std::string::npos) << md;
  EXPECT_NE(md.find("heap_platform: partial: 0 of 2 runs; missing:** composite P 20: seed 1,2"), std::string::npos) << md;
  EXPECT_NE(md.find("theta_omega: complete, 4 of 4 runs"), std::string::npos) << md;
  // The avalanche rows and check of the missing part are not presented as results.
  EXPECT_NE(md.find("| avalanche distribution spans >= 1.5 decades | pooled 0.00 decades (per seed - (not run or no result)) | "
                    "not determined (part heap_platform partial: 0 of 2 runs; not final) |"),
            std::string::npos)
      << md;
  EXPECT_NE(md.find("(partial: 0 of 2 runs; not final)"), std::string::npos);
  // Resumed without a budget: the 2 heaps run, and the report is whole again.
  const auto rest = run_smoke(a);
  EXPECT_EQ(rest.status, 0) << rest.log;
  EXPECT_EQ(rest.started, 2);
  EXPECT_EQ(slurp(a / "results.md").find("Partial report"), std::string::npos);
  fs::remove_all(a);
}

TEST(Resume, ReportOnlyWritesTheReportFromTheRunFilesAndStartsNone) {
  const auto a = fresh_dir("d");
  ASSERT_EQ(run_smoke(a, {"theta_omega"}).status, 0);
  ASSERT_EQ(run_files(a).size(), 4u);
  // The whole plan, report only: the 4 drums read back, the 2 heaps listed as missing, none
  // started (the pool would have written their files), exit 3 as for a budget.
  const auto cut = run_smoke(a, {}, 0, true);
  EXPECT_EQ(cut.status, 3) << cut.log;
  EXPECT_NE(cut.log.find("reused 4 of 6 runs"), std::string::npos) << cut.log;
  EXPECT_NE(cut.log.find("2 not run (--report-only: none started)"), std::string::npos) << cut.log;
  EXPECT_EQ(cut.log.find("  [1/"), std::string::npos) << "a progress line means a run ended: " << cut.log;
  EXPECT_EQ(run_files(a).size(), 4u);
  const std::string md = slurp(a / "results.md");
  EXPECT_NE(md.find("heap_platform: partial: 0 of 2 runs; missing:** composite P 20: seed 1,2"), std::string::npos) << md;
  // The report of the whole plan, then again report only: the same report.
  ASSERT_EQ(run_smoke(a).status, 0);
  const std::string csv = slurp(a / "theta_omega.csv"), fig = slurp(a / "fig2_theta_t.svg");
  const auto whole = run_smoke(a, {}, 0, true);
  EXPECT_EQ(whole.status, 0) << whole.log;
  EXPECT_NE(whole.log.find("reused 6 of 6 runs"), std::string::npos) << whole.log;
  EXPECT_EQ(slurp(a / "theta_omega.csv"), csv);
  EXPECT_EQ(slurp(a / "fig2_theta_t.svg"), fig);
  fs::remove_all(a);
}

TEST(Resume, ReportOnlyTakesNoOptionThatRuns) {
  ReproduceOptions o;
  o.preset = "smoke";
  o.out_dir = "unused";
  o.report_only = true;
  o.budget_minutes = 1;
  std::ostringstream log;
  EXPECT_EQ(reproduce(o, log), 2);
  EXPECT_NE(log.str().find("--report-only starts no run"), std::string::npos) << log.str();
  EXPECT_FALSE(fs::exists("unused"));
}

TEST(Resume, OneSeedIsReportedAsNEqualsOneWithoutAnError) {
  // One seed per point: every mean over seeds has n = 1, whose sd and sem of 0 are no error.
  const auto a = fresh_dir("e");
  const auto one = run_smoke(a, {}, 0, false, 1);
  ASSERT_EQ(one.status, 0) << one.log;
  const std::string md = slurp(a / "results.md");
  const auto row = [&](const std::string& start) {
    const auto i = md.find(start);
    return i == std::string::npos ? std::string{} : md.substr(i, md.find('\n', i) - i);
  };
  for (const char* start : {"| mean drum slope, composite grains", "| ratio composite / spheres (Haff-Werner)"}) {
    const std::string r = row(start);
    ASSERT_FALSE(r.empty()) << start << " in\n" << md;
    EXPECT_EQ(r.find("±"), std::string::npos) << r;
  }
  EXPECT_NE(row("| mean drum slope, composite grains").find("(n = 1)"), std::string::npos) << md;
  // No sphere drum in the smoke plan: the ratio is not measured, not a number with an error.
  EXPECT_NE(row("| ratio composite / spheres (Haff-Werner)").find("- (a model not measured)"), std::string::npos) << md;
  // theta_omega.csv: model,omega,mean,sd,sem,n; sd and sem empty for n = 1.
  std::istringstream csv(slurp(a / "theta_omega.csv"));
  std::string line;
  std::getline(csv, line);
  int rows = 0;
  while (std::getline(csv, line)) {
    ++rows;
    EXPECT_EQ(line.substr(line.size() - 4), ",,,1") << line;
  }
  EXPECT_EQ(rows, 2);  // the smoke plan's two Omega
  fs::remove_all(a);
}

namespace {

/// A run file without what differs between any two runs of it: its wall and CPU times (the
/// file's and the summary's, and the rate derived from them), and the resumes it records.
/// Everything else must be equal.
nlohmann::json without_times(const fs::path& file) {
  auto doc = nlohmann::json::parse(slurp(file));
  doc.erase("wall_seconds"), doc.erase("cpu_seconds"), doc.erase("resumed_from");
  auto& summary = doc.at("summary");
  for (auto it = summary.begin(); it != summary.end();) {
    const auto k = it->at(0).get<std::string>();
    it = (k == "wall_seconds" || k == "sphere_steps_per_second") ? summary.erase(it) : it + 1;
  }
  return doc;
}

int count_of(const std::string& text, const std::string& what) {
  int n = 0;
  for (auto i = text.find(what); i != std::string::npos; i = text.find(what, i + 1)) ++n;
  return n;
}

}  // namespace

TEST(Resume, ARunInterruptedAndResumedFromItsCheckpointWritesTheSameRunFile) {
  // The smoke plan with one seed (2 drums, 1 heap) run through, then again in another folder
  // with every run stopped after kInterrupt steps of each reproduce (the test hook writes the
  // checkpoint there, as a kill just after it leaves the run): reproduce is called until it
  // finishes, each call resuming the runs from their partials. A run restarted from scratch
  // would never finish (the loop is bounded); a sample or event lost or doubled, or a resume
  // that is not bit-identical, changes the run file.
  constexpr std::uint64_t kInterrupt = 7919;
  const auto whole = fresh_dir("whole"), cut = fresh_dir("cut");
  ReproduceOptions o;
  o.preset = "smoke";
  o.seeds = 1;
  o.workers = 1;
  o.out_dir = whole.string();
  std::ostringstream first;
  ASSERT_EQ(reproduce(o, first), 0) << first.str();
  const auto files = run_files(whole);
  ASSERT_EQ(files.size(), 3u);
  for (const auto& f : files) {  // every run is interrupted at least twice
    const auto doc = nlohmann::json::parse(slurp(f));
    double steps = 0;
    for (const auto& kv : doc.at("summary"))
      if (kv.at(0) == "steps") steps = kv.at(1).get<double>();
    EXPECT_GT(steps, 2.0 * kInterrupt) << f;
  }
  o.out_dir = cut.string();
  o.interrupt_after_steps = kInterrupt;
  std::string logs;
  int calls = 0, status = -1;
  while (status != 0 && calls < 60) {
    std::ostringstream log;
    status = reproduce(o, log);
    logs += log.str();
    ++calls;
    if (calls == 1) {
      // Every run left its partial; one is damaged (a byte flipped) and one replaced by
      // another run's: both are reported and run from the start, never resumed.
      ASSERT_EQ(status, 3) << log.str();
      std::vector<fs::path> partials;
      for (const auto& e : fs::directory_iterator(cut / "runs"))
        if (e.path().extension() == ".partial") partials.push_back(e.path());
      std::sort(partials.begin(), partials.end());
      ASSERT_EQ(partials.size(), 3u) << log.str();
      EXPECT_EQ(count_of(log.str(), "  interrupted "), 3) << log.str();
      std::string bytes = slurp(partials[0]);
      bytes[bytes.size() / 2] ^= 0x20;
      std::ofstream(partials[0], std::ios::binary | std::ios::trunc) << bytes;
      fs::copy_file(partials[2], partials[1], fs::copy_options::overwrite_existing);
    }
    if (calls == 2) {
      EXPECT_NE(log.str().find("it is cut short or corrupt (its checksum does not match); run from the start"), std::string::npos)
          << log.str();
      EXPECT_NE(log.str().find("it holds another run (other experiment or parameters); run from the start"), std::string::npos)
          << log.str();
      EXPECT_EQ(count_of(log.str(), "  resumed "), 1) << log.str();
    }
  }
  ASSERT_EQ(status, 0) << logs;
  EXPECT_GT(calls, 3);
  EXPECT_GE(count_of(logs, "  resumed "), 3) << logs;
  // The finished runs' partials are gone; their files are the uninterrupted ones.
  const auto resumed = run_files(cut);
  ASSERT_EQ(resumed.size(), files.size()) << logs;
  for (std::size_t i = 0; i < files.size(); ++i) {
    EXPECT_EQ(resumed[i].filename(), files[i].filename());
    EXPECT_EQ(without_times(resumed[i]), without_times(files[i])) << files[i].filename();
    // Each run records the sessions it was resumed in: "<build> at t = ... T", at least one.
    const auto doc = nlohmann::json::parse(slurp(resumed[i]));
    ASSERT_TRUE(doc.contains("resumed_from")) << resumed[i];
    EXPECT_GE(doc["resumed_from"].size(), 1u);
    EXPECT_NE(doc["resumed_from"][0].get<std::string>().find(" at t = "), std::string::npos);
    EXPECT_FALSE(nlohmann::json::parse(slurp(files[i])).contains("resumed_from"));
    // The times are carried from session to session. The engine's own stepping time (the
    // summary's wall_seconds) is in the checkpoint blob and sums every session; the file's
    // wall time adds the runner's around it, so it is never below. Each session here ran at
    // most 1/16 of a run's steps (the drums are interrupted ~16 times, the heap ~36), so a
    // file that kept the last session's time alone would be far below it. CPU: at least a
    // quarter of that wall time, unless this thread got under a quarter of a core all along
    // (the dropped carry-over gives at most ~1/16).
    double engine_wall = -1;
    for (const auto& kv : doc.at("summary"))
      if (kv.at(0) == "wall_seconds") engine_wall = kv.at(1).get<double>();
    ASSERT_GT(engine_wall, 0.0) << resumed[i];
    EXPECT_GE(doc.at("wall_seconds").get<double>(), engine_wall) << resumed[i];
    EXPECT_GE(doc.at("cpu_seconds").get<double>(), 0.25 * engine_wall) << resumed[i];
  }
  fs::remove_all(whole);
  fs::remove_all(cut);
}

namespace {

/// The smoke plan's heap_platform run alone (seed 1, one run) in `out`.
ReproduceOptions one_heap(const fs::path& out) {
  ReproduceOptions o;
  o.preset = "smoke";
  o.seeds = 1;
  o.workers = 1;
  o.only = {"heap_platform"};
  o.out_dir = out.string();
  return o;
}

/// Runs `o` and returns its status with the log.
std::pair<int, std::string> run(const ReproduceOptions& o) {
  std::ostringstream log;
  const int status = reproduce(o, log);
  return {status, log.str()};
}

/// The heap run stopped once by the test hook: its partial is left in out/runs.
fs::path interrupted_heap(const fs::path& out) {
  auto o = one_heap(out);
  o.interrupt_after_steps = 7919;
  const auto [status, log] = run(o);
  EXPECT_EQ(status, 3) << log;
  fs::path partial;
  for (const auto& e : fs::directory_iterator(out / "runs"))
    if (e.path().extension() == ".partial") partial = e.path();
  EXPECT_FALSE(partial.empty()) << log;
  return partial;
}

}  // namespace

TEST(Resume, APartialIsRemovedOnlyOnceItsRunFileIsWritten) {
  const auto a = fresh_dir("kept");
  const auto partial = interrupted_heap(a);
  ASSERT_FALSE(partial.empty());
  // The run file's temp name taken by a folder that is not empty: the run ends, its file
  // cannot be written (as on a full disk), and its partial must stay.
  auto json_tmp = partial;
  json_tmp.replace_extension(".json.tmp");
  fs::create_directories(json_tmp / "x");
  auto [status, log] = run(one_heap(a));
  EXPECT_NE(log.find("could not write runs/" + partial.stem().string() + ".json"), std::string::npos) << log;
  EXPECT_TRUE(fs::exists(partial)) << log;
  fs::remove_all(json_tmp);
  std::tie(status, log) = run(one_heap(a));
  EXPECT_EQ(status, 0) << log;
  EXPECT_EQ(count_of(log, "  resumed "), 1) << log;
  EXPECT_FALSE(fs::exists(partial)) << log;
  EXPECT_EQ(run_files(a).size(), 1u) << log;  // the run file alone
  fs::remove_all(a);
}

TEST(Resume, CheckpointMinutesZeroWritesNoneButResumesAPartial) {
  const auto a = fresh_dir("zero");
  const auto partial = interrupted_heap(a);
  ASSERT_FALSE(partial.empty());
  auto o = one_heap(a);
  o.checkpoint_minutes = 0;
  const auto [status, log] = run(o);
  EXPECT_EQ(status, 0) << log;
  EXPECT_EQ(count_of(log, "  resumed "), 1) << log;
  EXPECT_FALSE(fs::exists(partial)) << log;
  EXPECT_TRUE(nlohmann::json::parse(slurp(fs::path(partial).replace_extension(".json"))).contains("resumed_from"));
  fs::remove_all(a);
}

TEST(Resume, APartialOverTheSizeCapIsRefusedUnread) {
  const auto a = fresh_dir("large");
  const auto partial = interrupted_heap(a);
  ASSERT_FALSE(partial.empty());
  // A sparse file of 1 GiB + 1 byte: refused by its size (reading it would take 1 GiB).
  fs::resize_file(partial, (std::uintmax_t{1} << 30) + 1);
  const auto [status, log] = run(one_heap(a));
  EXPECT_EQ(status, 0) << log;
  EXPECT_NE(log.find("it is too large (1073741825 bytes, at most 1073741824); run from the start"), std::string::npos) << log;
  EXPECT_EQ(count_of(log, "  resumed "), 0) << log;
  EXPECT_FALSE(fs::exists(partial)) << log;
  fs::remove_all(a);
}

TEST(Resume, ASecondReproduceOnOneFolderIsRefused) {
  const auto a = fresh_dir("lock");
  fs::create_directories(a / "runs");
  // Another process's lock, as a second reproduce sees it (flock locks conflict between two
  // opens of the folder, in one process as in two).
  const int fd = ::open((a / "runs").c_str(), O_RDONLY | O_DIRECTORY);
  ASSERT_GE(fd, 0);
  ASSERT_EQ(::flock(fd, LOCK_EX | LOCK_NB), 0);
  auto [status, log] = run(one_heap(a));
  EXPECT_EQ(status, 2) << log;
  EXPECT_NE(log.find("another reproduce is using " + (a / "runs").string()), std::string::npos) << log;
  EXPECT_TRUE(run_files(a).empty()) << log;
  auto only_report = one_heap(a);
  only_report.report_only = true;  // reads only: not refused
  EXPECT_EQ(run(only_report).first, 3);
  ::close(fd);
  std::tie(status, log) = run(one_heap(a));
  EXPECT_EQ(status, 0) << log;
  fs::remove_all(a);
}

TEST(Resume, StaleTempFilesAndAFinishedRunsPartialAreCleaned) {
  const auto a = fresh_dir("stale");
  const auto partial = interrupted_heap(a);
  ASSERT_FALSE(partial.empty());
  const std::string kept = slurp(partial);
  ASSERT_EQ(run(one_heap(a)).first, 0);
  // A kill between the run file's rename and the partial's removal, and two writes cut short.
  std::ofstream(partial, std::ios::binary) << kept;
  std::ofstream(fs::path(partial) += ".tmp") << "cut";
  std::ofstream(a / "runs" / "0123456789abcdef.json.tmp") << "cut";
  const auto [status, log] = run(one_heap(a));
  EXPECT_EQ(status, 0) << log;
  EXPECT_NE(log.find("reused 1 of 1 runs"), std::string::npos) << log;
  EXPECT_EQ(run_files(a).size(), 1u) << log;  // the run file alone
  fs::remove_all(a);
}
