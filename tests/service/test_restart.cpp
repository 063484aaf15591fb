// SIGTERM on the real granulard binary: running runs checkpoint, are recorded as
// interrupted, the process exits 0; the next start resumes them, and the resumed run's
// observables, summary and final state are bit-identical to an uninterrupted run's.
#include <fcntl.h>
#include <signal.h>
#include <sys/wait.h>

#include <fstream>
#include <regex>
#include <vector>

#include "harness.hpp"

#ifndef GRANULARD_BIN
#error "GRANULARD_BIN must point at the granulard executable"
#endif

namespace granular::testing {
namespace {

/// granulard serve as a child process on a free port.
class Child {
 public:
  explicit Child(const std::string& db, std::vector<std::string> extra = {}) {
    std::vector<std::string> args = {GRANULARD_BIN, "serve", "--port", "0", "--db", db, "--workers", "1",
                                     "--checkpoint-seconds", "0.2", "--heartbeat-ms", "100"};
    args.insert(args.end(), extra.begin(), extra.end());
    std::vector<char*> argv;
    for (auto& a : args) argv.push_back(a.data());
    argv.push_back(nullptr);
    int out[2];
    if (pipe(out) != 0) throw std::runtime_error("pipe");
    pid_ = fork();
    if (pid_ == 0) {
      dup2(out[1], STDOUT_FILENO);
      close(out[0]);
      close(out[1]);
      execv(GRANULARD_BIN, argv.data());
      _exit(127);
    }
    close(out[1]);
    // First line on stdout: "granulard: listening on http://127.0.0.1:PORT (...)".
    std::string line;
    char ch;
    while (read(out[0], &ch, 1) == 1 && ch != '\n') line.push_back(ch);
    close(out[0]);
    std::smatch m;
    if (std::regex_search(line, m, std::regex(R"(127\.0\.0\.1:(\d+))"))) port_ = std::stoi(m[1]);
  }
  ~Child() {
    if (pid_ > 0 && !reaped_) {
      kill(pid_, SIGKILL);
      waitpid(pid_, nullptr, 0);
    }
  }
  int port() const { return port_; }
  /// Sends `sig` and returns the exit status (-1 if it did not exit normally).
  int signal_and_wait(int sig) {
    kill(pid_, sig);
    int status = 0;
    waitpid(pid_, &status, 0);
    reaped_ = true;
    return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  }
  httplib::Client client() const {
    httplib::Client c("127.0.0.1", port_);
    c.set_read_timeout(20, 0);
    return c;
  }

 private:
  pid_t pid_ = -1;
  int port_ = 0;
  bool reaped_ = false;
};

json observables_of(httplib::Client& c, const std::string& id) {
  json out = json::object();
  const json observables_doc = body_json(c.Get(("/runs/" + id + "/observables").c_str()));
  for (const auto& o : observables_doc["observables"]) {
    const std::string name = o["name"];
    out[name] = body_json(c.Get(("/runs/" + id + "/observables/" + name).c_str()))["points"];
  }
  return out;
}

json physics_summary(const json& run) {
  json s = json::object();
  for (auto& [k, v] : run["summary"].items())
    if (k.find("wall") == std::string::npos && k.find("per_second") == std::string::npos) s[k] = v;
  return s;
}

std::string frame_of(httplib::Client& c, const std::string& id) {
  auto r = c.Get(("/runs/" + id + "/snapshot.xyz").c_str());
  if (!r || r->status != 200) return "";
  std::string body = r->body;
  // The comment line names the run; everything else must match.
  return std::regex_replace(body, std::regex("run_id=\\S+"), "run_id=X");
}

TEST(Restart, SigtermCheckpointsAndTheNextStartResumesBitIdentically) {
  TempDir dir;
  const json scene = tiny_drum(15.0, 31);

  // Reference: the same run, uninterrupted, in this process.
  TestDaemon ref(test_options(dir.file("reference.db")));
  auto rc = ref.client();
  const auto ref_id = submit(rc, scene);

  const std::string db = dir.file("restart.db");
  std::string id;
  {
    Child first(db);
    ASSERT_GT(first.port(), 0);
    auto c = first.client();
    id = submit(c, scene);
    ASSERT_TRUE(eventually([&] {
      const auto j = body_json(c.Get(("/runs/" + id).c_str()));
      return j["status"] == "running" && j["progress"].value("fraction", 0.0) > 0.15 &&
             j["progress"].value("phase", "") == "rotating";
    }, 60));
    EXPECT_EQ(first.signal_and_wait(SIGTERM), 0);  // clean exit
  }
  {
    // Offline look at the file: interrupted, with a checkpoint.
    auto store = storage::Store::open(db);
    const auto row = store->run(id);
    ASSERT_TRUE(row);
    EXPECT_EQ(row->status, "interrupted");
    EXPECT_TRUE(store->latest_checkpoint(id).has_value());
  }
  Child second(db);
  ASSERT_GT(second.port(), 0);
  auto c = second.client();
  const auto fin = wait_terminal(c, id, 120);
  ASSERT_EQ(fin["status"], "succeeded") << fin.dump();
  const auto ref_fin = wait_terminal(rc, ref_id, 120);
  ASSERT_EQ(ref_fin["status"], "succeeded");

  // The log shows the interruption and the resume.
  std::vector<std::string> types;
  const json events_doc = body_json(c.Get(("/runs/" + id + "/events?limit=1000&types=started,interrupted,resumed,completed").c_str()));
  for (const auto& e : events_doc["events"])
    types.push_back(e["type"]);
  EXPECT_EQ(types, (std::vector<std::string>{"started", "interrupted", "resumed", "completed"}));

  EXPECT_EQ(fin["param_hash"], ref_fin["param_hash"]);
  EXPECT_EQ(physics_summary(fin), physics_summary(ref_fin));
  const auto obs = observables_of(c, id), ref_obs = observables_of(rc, ref_id);
  ASSERT_FALSE(ref_obs.empty());
  for (auto& [name, points] : ref_obs.items()) {
    ASSERT_TRUE(obs.contains(name)) << name;
    EXPECT_EQ(obs[name].size(), points.size()) << name;
    EXPECT_EQ(obs[name], points) << name << " differs after resume";
  }
  const auto frame = frame_of(c, id);
  ASSERT_FALSE(frame.empty());
  EXPECT_EQ(frame, frame_of(rc, ref_id));
  EXPECT_EQ(second.signal_and_wait(SIGINT), 0);
}

TEST(Restart, RunLeftRunningByACrashIsInterruptedThenResumed) {
  TempDir dir;
  const std::string db = dir.file("crash.db");
  std::string id;
  {
    Child first(db);
    ASSERT_GT(first.port(), 0);
    auto c = first.client();
    id = submit(c, tiny_drum(15.0, 8));
    ASSERT_TRUE(eventually([&] {
      auto ev = body_json(c.Get(("/runs/" + id + "/events?types=checkpoint").c_str()));
      return !ev["events"].empty();
    }, 60));
    first.signal_and_wait(SIGKILL);  // no chance to checkpoint or record anything
  }
  Child second(db);
  auto c = second.client();
  const auto fin = wait_terminal(c, id, 120);
  EXPECT_EQ(fin["status"], "succeeded");
  std::vector<std::string> types;
  const json events_doc = body_json(c.Get(("/runs/" + id + "/events?limit=1000&types=interrupted,resumed,completed").c_str()));
  for (const auto& e : events_doc["events"])
    types.push_back(e["type"]);
  EXPECT_EQ(types, (std::vector<std::string>{"interrupted", "resumed", "completed"}));
  EXPECT_EQ(second.signal_and_wait(SIGTERM), 0);
}

TEST(Restart, SigtermDuringALongSceneBuildEndsTheDaemonInSeconds) {
  // A drum of 3.9e4 wall spheres (--max-wall-spheres raised to let it through): ring building
  // was quadratic (2.65 s at 3.1e4) and the stop waited for it; now about 0.6 s of building
  // and stepping, and the stop cuts it.
  TempDir dir;
  Child d(dir.file("build.db"), {"--max-wall-spheres", "45000"});
  ASSERT_GT(d.port(), 0);
  const json body = {{"scenario", "drum"},
                     {"preset", "quick"},
                     {"grains", {{"model", "sphere"}, {"count", 10}, {"size_mean", 0.01}, {"size_min", 0.01},
                                 {"size_max", 0.01}, {"size_sd", 0}}},
                     {"drum", {{"diameter", 250}}},
                     {"duration", {{"sim_time", 0.001}}}};
  std::thread submitter([&] {
    auto c = d.client();
    post_json(c, "/runs", body);  // answered or cut by the stop: either is fine
  });
  std::this_thread::sleep_for(std::chrono::milliseconds(100));
  const auto t0 = std::chrono::steady_clock::now();
  EXPECT_EQ(d.signal_and_wait(SIGTERM), 0);
  const double took = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  submitter.join();
  EXPECT_LT(took, 3.0);
}

// `granulard run FILE ARGS` of a tiny drum asking for two threads: its exit status and output.
struct OfflineRun {
  int exit_status = -1;
  std::string out;
};
OfflineRun run_two_thread_drum(const TempDir& dir, const std::string& args) {
  auto body = tiny_drum(0.05);
  body["threads"] = 2;
  const auto file = dir.file("two.json");
  { std::ofstream(file) << body.dump(); }
  OfflineRun r;
  FILE* p = popen((std::string(GRANULARD_BIN) + " run " + file + args + " 2>&1").c_str(), "r");
  if (!p) return r;
  char buf[4096];
  while (const auto n = fread(buf, 1, sizeof buf, p)) r.out.append(buf, n);
  r.exit_status = WEXITSTATUS(pclose(p));
  return r;
}

TEST(Offline, RunAcceptsTwoThreadsOnTwoCores) {
  // Issue 18.9: granulard run refused "threads": 2 naming the daemon's --threads-per-run,
  // a flag run does not take; its bound is this machine's cores.
  if (std::thread::hardware_concurrency() < 2) GTEST_SKIP() << "needs two cores";
  TempDir dir;
  const auto [status, out] = run_two_thread_drum(dir, "");
  EXPECT_EQ(status, 0) << out;
  const auto j = json::parse(out, nullptr, false);
  EXPECT_EQ(j.value("status", ""), "succeeded") << out;
  EXPECT_EQ(j["params"].value("threads", 0), 2) << out;
}

TEST(Offline, RunWithADatabaseRunsOnTheThreadsItAsked) {
  // granulard run --db drives the run through a scheduler, whose grant was the daemon's
  // default of one thread: a request for two ran on one while its stored params said two.
  if (std::thread::hardware_concurrency() < 2) GTEST_SKIP() << "needs two cores";
  TempDir dir;
  const auto db = dir.file("two.db");
  const auto [status, out] = run_two_thread_drum(dir, " --db " + db);
  ASSERT_EQ(status, 0) << out;
  const auto j = json::parse(out, nullptr, false);
  ASSERT_EQ(j.value("status", ""), "succeeded") << out;
  auto store = storage::Store::open(db);
  int started = 0;
  for (const auto& e : store->events(j.value("id", ""), 0, 0))
    if (e.type == "started") {
      ++started;
      EXPECT_EQ(json::parse(e.payload).value("threads", 0), 2) << e.payload;
    }
  EXPECT_EQ(started, 1);
}

}  // namespace
}  // namespace granular::testing
