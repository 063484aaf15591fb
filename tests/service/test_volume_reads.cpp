// Volume and reads (issue 18.4): samples per series, bytes and wall time estimated and
// refused at submission; a run that records more anyway fails with the reason; a full series
// is streamed from the store in pages with the same bytes as the answer built in memory;
// concurrent large reads are bounded (429 + Retry-After).
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>

#include "granular/api/api.hpp"
#include "granular/scenes/scenario.hpp"
#include "harness.hpp"

namespace granular::testing {
namespace {

std::string fmt17(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.17g", v);
  return buf;
}

// A drum of 20 spheres sampled every step (1e-4 T is below dt): 51,720 samples of theta per
// T of sim_time, thirteen pages of the streamed read, in about a second of wall time.
json dense_drum(double sim_time = 1.0) {
  return {{"scenario", "drum"},
          {"preset", "quick"},
          {"seed", 5},
          // The sizes and friction this test was measured with (the sphere model's defaults
          // before they became the paper's spheres: the paper's R ~ N(1, 1) with friction
          // takes 122,750 steps per T here, 2.4x the samples).
          {"grains", {{"model", "sphere"}, {"count", 20}, {"size_mean", 3.0}, {"size_sd", 1.0}, {"size_min", 1.0},
                      {"size_max", 5.0}, {"friction", "none"}}},
          {"drum", {{"diameter", 50}, {"settle_max_time", 0.5}}},
          {"sampling", {{"interval", 1e-4}}},
          {"duration", {{"sim_time", sim_time}}}};
}

constexpr double kSharedSimTime = 2.0;

// One daemon and one dense run for the tests of this file (made by the first that asks). Its
// 2 T make a JSON series of ~5 MB: more than the socket buffers of both ends of a loopback
// connection hold (up to tcp_wmem's 4 MB), so a read its client does not take stays open.
struct Shared {
  TempDir dir;
  std::unique_ptr<TestDaemon> d;
  std::string run;
  Shared() {
    auto o = test_options(dir.file("volume.db"));
    o.api.max_large_reads = 1;
    o.api.run_limits.max_wall_seconds = 100;
    d = std::make_unique<TestDaemon>(o);
    auto c = d->client();
    run = submit(c, dense_drum(kSharedSimTime));
    EXPECT_EQ(wait_terminal(c, run).value("status", ""), "succeeded");
  }
};

class Volume : public ::testing::Test {
 protected:
  void SetUp() override {
    static Shared shared;
    d_ = shared.d.get();
    run_ = shared.run;
  }
  TestDaemon* d_ = nullptr;
  std::string run_;
};

TEST_F(Volume, DryRunShowsTheVolumeAndRefusesTooMuch) {
  auto c = d_->client();
  auto r = post_json(c, "/runs?dry_run=true", dense_drum(kSharedSimTime));
  ASSERT_TRUE(r);
  ASSERT_EQ(r->status, 200) << r->body;
  const auto e = body_json(r)["estimate"];
  // The estimate counts the samples of the steps it estimates. Those come from the
  // parameters alone (the drum's pour rows at the mean grain size, no scene built), which
  // Estimate.GivesTimeStepAndSteps holds to real/estimated steps in [0.75, 1.5]: the same
  // bound here (1 T: 51,720 recorded against 40,295 estimated). A run that records more
  // than its bound fails at run time (ARunThatRecordsMoreThanItsBoundFailsWithTheReason).
  const auto stored = d_->daemon().store().series_extent(run_, "theta", std::nullopt, std::nullopt).count;
  const double recorded_over_estimated = static_cast<double>(stored) / e["samples_per_series"].get<double>();
  EXPECT_GE(recorded_over_estimated, 0.75);
  EXPECT_LE(recorded_over_estimated, 1.5);
  EXPECT_EQ(e["series"], 4);
  EXPECT_GT(e["disk_bytes"].get<double>(), 4.0 * static_cast<double>(stored) * 60.0);
  // The case: a sample every step of a long run (2.4e6 steps here, under --max-steps).
  auto every_step = dense_drum();
  every_step["sampling"]["interval"] = 1e-6;
  every_step["duration"]["sim_time"] = 600.0;
  r = post_json(c, "/runs?dry_run=true", every_step);
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 422) << r->body;
  auto j = body_json(r);
  EXPECT_EQ(j["pointer"], "/sampling/interval");
  EXPECT_NE(j["detail"].get<std::string>().find("--max-samples-per-series"), std::string::npos) << j.dump();
  // Wall time: a run far over the 100 s this daemon allows (about 2400 s).
  auto long_run = dense_drum();
  long_run["sampling"]["interval"] = 1.0;
  long_run["grains"]["count"] = 2000;
  long_run["drum"]["diameter"] = 400;
  long_run["duration"]["sim_time"] = 2000.0;
  r = post_json(c, "/runs", long_run);
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 422) << r->body;
  j = body_json(r);
  bool named = false;
  for (const auto& e2 : j["errors"]) named = named || e2["detail"].get<std::string>().find("--max-wall-seconds") != std::string::npos;
  EXPECT_TRUE(named) << j.dump();
  // GET /limits lists the three.
  const auto limits = body_json(c.Get("/limits"));
  EXPECT_EQ(limits["max_samples_per_series"]["flag"], "--max-samples-per-series");
  EXPECT_EQ(limits["max_run_bytes"]["flag"], "--max-run-bytes");
  EXPECT_EQ(limits["max_wall_seconds"]["value"], 100.0);
}

TEST_F(Volume, ARunThatRecordsMoreThanItsBoundFailsWithTheReason) {
  // The estimate can be low (a heap waits longer than estimated): the running run counts
  // its samples against the bound, here set below what the run records.
  TempDir dir;
  auto o = test_options(dir.file("meter.db"));
  o.scheduler.max_samples_per_series = 1000;
  TestDaemon d(o);
  auto c = d.client();
  const auto id = submit(c, dense_drum());
  const auto j = wait_terminal(c, id);
  EXPECT_EQ(j["status"], "failed") << j.dump();
  const auto reason = j.value("failure_reason", "");
  EXPECT_NE(reason.find("--max-samples-per-series"), std::string::npos) << reason;
  EXPECT_NE(reason.find("rather than thinned"), std::string::npos) << reason;
  // What was stored is the series as recorded up to the bound, not a thinned one.
  const auto pts = d.daemon().store().series(id, "theta", std::nullopt, std::nullopt);
  EXPECT_LE(pts.size(), 1000u);
  EXPECT_GT(pts.size(), 100u);
}

// The answer built in memory, as the daemon made it before the streamed read.
std::string old_json(const std::string& run, const std::vector<storage::SamplePoint>& points, std::optional<double> from,
                     std::optional<double> to) {
  std::string unit;
  for (const auto& o : scenes::observables("drum"))
    if (o.name == "theta") unit = o.unit;
  json head = {{"run_id", run}, {"name", "theta"}, {"unit", unit}};
  if (from) head["from"] = *from;
  if (to) head["to"] = *to;
  json arr = json::array();
  for (const auto& pt : points) arr.push_back({{"t", pt.t}, {"value", pt.value}});
  head["downsampled"] = false;
  head["count"] = arr.size();
  head["points"] = std::move(arr);
  return head.dump(-1, ' ', false, json::error_handler_t::replace);
}

std::string old_csv(const std::vector<storage::SamplePoint>& points) {
  std::string text = "t,value\n";
  for (const auto& pt : points) text += fmt17(pt.t) + "," + fmt17(pt.value) + "\n";
  return text;
}

TEST_F(Volume, FullSeriesIsStreamedWithTheSameBytes) {
  auto c = d_->client();
  auto& store = d_->daemon().store();
  for (const auto& [from, to] : std::vector<std::pair<std::optional<double>, std::optional<double>>>{
           {std::nullopt, std::nullopt}, {3.3, std::nullopt}, {2.25, 10.1}}) {
    const auto points = store.series(run_, "theta", from, to);
    ASSERT_GT(points.size(), 8192u);  // more than two pages
    std::string q;
    if (from) q += "&from=" + fmt17(*from);
    if (to) q += "&to=" + fmt17(*to);
    auto r = c.Get(("/runs/" + run_ + "/observables/theta?format=json" + q).c_str());
    ASSERT_TRUE(r);
    ASSERT_EQ(r->status, 200);
    EXPECT_EQ(r->get_header_value("Transfer-Encoding"), "chunked");  // streamed, not built
    EXPECT_EQ(r->body, old_json(run_, points, from, to));
    r = c.Get(("/runs/" + run_ + "/observables/theta?format=csv" + q).c_str());
    ASSERT_TRUE(r);
    EXPECT_EQ(r->get_header_value("Transfer-Encoding"), "chunked");
    EXPECT_EQ(r->body, old_csv(points));
  }
}

// Under ASan+UBSan a whole-series read takes ~5 s (Release: ~0.1 s): the waits allow many.
constexpr double kFullReadWait = 60;

// Opens a raw connection with a 4 KB receive buffer, asks for the full series and reads
// only the status line: the daemon has taken the one large-read slot once it answered 200,
// and the client then takes no more, so the slot stays held while the socket is open.
// Returns -1 when the request was refused (a probe of the test held the slot then).
int hold_large_read(int port, const std::string& run) {
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  int small = 4096;
  setsockopt(fd, SOL_SOCKET, SO_RCVBUF, &small, sizeof small);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_port = htons(static_cast<std::uint16_t>(port));
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  const std::string req = "GET /runs/" + run + "/observables/theta?format=json HTTP/1.1\r\nHost: 127.0.0.1:" +
                          std::to_string(port) + "\r\n\r\n";
  std::string head;
  if (::connect(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) == 0 &&
      ::send(fd, req.data(), req.size(), MSG_NOSIGNAL) == static_cast<ssize_t>(req.size())) {
    pollfd p{fd, POLLIN, 0};
    char buf[16];
    while (head.size() < 12 && ::poll(&p, 1, static_cast<int>(kFullReadWait * 1000)) == 1) {
      const ssize_t n = ::recv(fd, buf, 12 - head.size(), 0);
      if (n <= 0) break;
      head.append(buf, static_cast<std::size_t>(n));
    }
  }
  if (head == "HTTP/1.1 200") return fd;
  ::close(fd);
  return -1;
}

TEST_F(Volume, ConcurrentLargeReadsAreBounded) {
  int fd = -1;
  ASSERT_TRUE(eventually([&] { return (fd = hold_large_read(d_->port(), run_)) >= 0; }, kFullReadWait));
  auto c = d_->client();
  auto r = c.Get(("/runs/" + run_ + "/observables/theta").c_str());
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 429);
  EXPECT_EQ(r->get_header_value("Retry-After"), "1");
  EXPECT_NE(body_json(r).value("detail", "").find("--max-large-reads"), std::string::npos) << r->body;
  // Small reads and bucketed ones are not bounded.
  r = c.Get(("/runs/" + run_ + "/observables/theta?max_points=100").c_str());
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 200);
  ::close(fd);
  EXPECT_TRUE(eventually(
      [&] {
        auto r2 = c.Get(("/runs/" + run_ + "/observables/theta").c_str());
        return r2 && r2->status == 200;
      },
      kFullReadWait));
}

}  // namespace
}  // namespace granular::testing
