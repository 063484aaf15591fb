// Live Server-Sent Events: resume across a disconnect (Last-Event-ID and ?after=) with no
// gap and no duplicate; 32 concurrent streams while ordinary requests keep being answered;
// the stream cap answers 503 with Retry-After.
#include <atomic>
#include <mutex>

#include "harness.hpp"

namespace granular::testing {
namespace {

struct SseEvent {
  std::int64_t id = -1;
  std::string type;
  std::string data;
};

/// Incremental text/event-stream parser.
class SseParser {
 public:
  std::vector<SseEvent> feed(const char* data, std::size_t n) {
    buf_.append(data, n);
    std::vector<SseEvent> out;
    for (std::size_t end; (end = buf_.find("\n\n")) != std::string::npos;) {
      const std::string block = buf_.substr(0, end);
      buf_.erase(0, end + 2);
      SseEvent e;
      std::size_t pos = 0;
      while (pos <= block.size()) {
        auto nl = block.find('\n', pos);
        if (nl == std::string::npos) nl = block.size();
        const std::string line = block.substr(pos, nl - pos);
        pos = nl + 1;
        if (line.rfind("id: ", 0) == 0) e.id = std::stoll(line.substr(4));
        else if (line.rfind("event: ", 0) == 0) e.type = line.substr(7);
        else if (line.rfind("data: ", 0) == 0) e.data += line.substr(6);
      }
      if (e.id >= 0) out.push_back(std::move(e));
      else if (block.find(": heartbeat") != std::string::npos) ++heartbeats;
    }
    return out;
  }
  int heartbeats = 0;

 private:
  std::string buf_;
};

/// Reads the stream until `stop_after` events (or its end); returns what arrived.
std::vector<SseEvent> read_stream(int port, const std::string& path, httplib::Headers headers,
                                  std::size_t stop_after, bool* ended = nullptr) {
  httplib::Client c("127.0.0.1", port);
  c.set_read_timeout(20, 0);
  headers.emplace("Accept", "text/event-stream");
  SseParser parser;
  std::vector<SseEvent> got;
  bool stopped_early = false;
  auto r = c.Get(path.c_str(), headers, [&](const char* data, std::size_t n) {
    for (auto& e : parser.feed(data, n)) got.push_back(std::move(e));
    if (got.size() >= stop_after) {
      stopped_early = true;
      return false;  // drop the connection mid-stream
    }
    return true;
  });
  if (ended) *ended = !stopped_early && r && r->status == 200;
  return got;
}

std::vector<std::int64_t> all_seqs(httplib::Client& c, const std::string& id) {
  std::vector<std::int64_t> seqs;
  std::int64_t after = 0;
  for (;;) {
    auto page = body_json(c.Get(("/runs/" + id + "/events?limit=1000&after=" + std::to_string(after)).c_str()));
    if (page["events"].empty()) break;
    for (const auto& e : page["events"]) seqs.push_back(e["seq"].get<std::int64_t>());
    after = page["next_after"].get<std::int64_t>();
  }
  return seqs;
}

TEST(Streams, ResumeAcrossDisconnectWithoutGapOrDuplicate) {
  TempDir dir;
  TestDaemon d(test_options(dir.file("sse.db")));
  auto c = d.client();
  const auto id = submit(c, tiny_drum(6.0, 21));
  const std::string path = "/runs/" + id + "/events";

  // First connection: a few events, then the client vanishes while the run is live.
  auto first = read_stream(d.port(), path, {}, 4);
  ASSERT_EQ(first.size(), 4u);
  EXPECT_EQ(first[0].type, "submitted");
  // Second: resume with Last-Event-ID (as EventSource does), again drop early.
  auto second = read_stream(d.port(), path, {{"Last-Event-ID", std::to_string(first.back().id)}}, 5);
  ASSERT_EQ(second.size(), 5u);
  // Third: resume with ?after= and read to the end of the stream.
  bool ended = false;
  auto third = read_stream(d.port(), path + "?after=" + std::to_string(second.back().id), {}, 1u << 30, &ended);
  EXPECT_TRUE(ended);
  ASSERT_FALSE(third.empty());
  EXPECT_EQ(third.back().type, "completed");

  std::vector<std::int64_t> streamed;
  for (const auto* part : {&first, &second, &third})
    for (const auto& e : *part) streamed.push_back(e.id);
  EXPECT_EQ(streamed, all_seqs(c, id));  // same events, same order: no gap, no duplicate
  // The data line is the event itself.
  const auto last = json::parse(third.back().data);
  EXPECT_EQ(last["seq"], third.back().id);
  EXPECT_TRUE(last["payload"]["summary"].is_object());
}

TEST(Streams, ThirtyTwoLiveStreamsAndStatusStillAnswers) {
  TempDir dir;
  auto o = test_options(dir.file("many.db"));
  o.api.max_streams = 32;
  TestDaemon d(o);
  auto c = d.client();
  const auto id = submit(c, tiny_drum(1000.0, 5));  // long-lived; cancelled at the end
  ASSERT_TRUE(eventually([&] { return body_json(c.Get(("/runs/" + id).c_str()))["status"] == "running"; }));

  std::atomic<bool> stop{false};
  std::atomic<int> connected{0}, ended_with_cancel{0};
  std::vector<std::thread> streams;
  std::mutex m;
  std::vector<std::vector<std::int64_t>> seen(32);
  for (int i = 0; i < 32; ++i) {
    streams.emplace_back([&, i] {
      httplib::Client sc("127.0.0.1", d.port());
      sc.set_read_timeout(30, 0);
      SseParser parser;
      bool counted = false;
      sc.Get(("/runs/" + id + "/events").c_str(), {{"Accept", "text/event-stream"}}, [&](const char* data, std::size_t n) {
        if (!counted) {
          counted = true;
          ++connected;
        }
        for (auto& e : parser.feed(data, n)) {
          std::lock_guard lock(m);
          seen[i].push_back(e.id);
          if (e.type == "cancelled") ++ended_with_cancel;
        }
        return true;  // the server ends the stream after the terminal event
      });
      (void)stop;
    });
  }
  ASSERT_TRUE(eventually([&] { return connected.load() == 32; }, 30)) << connected.load();
  EXPECT_EQ(d.daemon().api().live_streams(), 32);

  // A 33rd stream is refused, politely.
  auto extra = c.Get(("/runs/" + id + "/events").c_str(), {{"Accept", "text/event-stream"}});
  ASSERT_TRUE(extra);
  EXPECT_EQ(extra->status, 503);
  EXPECT_FALSE(extra->get_header_value("Retry-After").empty());
  EXPECT_EQ(extra->get_header_value("Content-Type"), "application/problem+json");

  // Ordinary requests, on fresh connections and a keep-alive one, all get answered.
  for (int i = 0; i < 40; ++i) {
    httplib::Client fresh("127.0.0.1", d.port());
    fresh.set_read_timeout(10, 0);
    auto r = (i % 2 ? c : fresh).Get(("/runs/" + id).c_str());
    ASSERT_TRUE(r) << "status request " << i << " got no answer";
    EXPECT_EQ(r->status, 200);
    EXPECT_EQ(body_json(r)["id"], id);
  }
  auto h = c.Get("/health");
  ASSERT_TRUE(h);
  EXPECT_EQ(body_json(h)["streams"], 32);

  auto cr = c.Post(("/runs/" + id + "/cancel").c_str());
  ASSERT_TRUE(cr);
  EXPECT_EQ(cr->status, 202);
  for (auto& t : streams) t.join();
  EXPECT_EQ(ended_with_cancel.load(), 32);
  const auto reference = all_seqs(c, id);
  for (int i = 0; i < 32; ++i) EXPECT_EQ(seen[i], reference) << "stream " << i;
  EXPECT_TRUE(eventually([&] { return d.daemon().api().live_streams() == 0; }, 5));
}

TEST(Streams, HeartbeatsWhileIdleAndEndOnShutdown) {
  TempDir dir;
  auto o = test_options(dir.file("idle.db"));
  o.scheduler.workers = 1;
  auto d = std::make_unique<TestDaemon>(o);
  auto c = d->client();
  const auto busy = submit(c, tiny_drum(1000.0, 1));
  const auto queued = submit(c, tiny_drum(0.1, 2));  // waits behind `busy`: its stream idles
  std::atomic<int> heartbeats{0};
  std::thread reader([&] {
    httplib::Client sc("127.0.0.1", d->port());
    sc.set_read_timeout(30, 0);
    SseParser parser;
    sc.Get(("/runs/" + queued + "/events").c_str(), {{"Accept", "text/event-stream"}}, [&](const char* data, std::size_t n) {
      parser.feed(data, n);
      heartbeats = parser.heartbeats;
      return true;
    });
  });
  EXPECT_TRUE(eventually([&] { return heartbeats.load() >= 2; }, 10));
  // Stopping the daemon ends the stream (a hang here would be Server::stop() waiting on
  // a blocked provider; the test's timeout catches it).
  d->stop();
  reader.join();
  auto& store = d->daemon().store();
  EXPECT_EQ(store.run(busy)->status, "interrupted");
  EXPECT_EQ(store.run(queued)->status, "queued");
}

}  // namespace
}  // namespace granular::testing
