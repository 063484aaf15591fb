// Connections (issue 18.3, 18.8): slow clients from one address cannot take the workers
// from another (a deadline per request, a bound on incomplete requests per address),
// pipelined requests are all answered in order; slow clients from many addresses are bounded
// in all. Raw sockets against a real daemon; the
// attacker connects from 127.0.0.2, the normal client from 127.0.0.1.
#include <arpa/inet.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>

#include <algorithm>
#include <map>
#include <atomic>
#include <vector>

#include "harness.hpp"

namespace granular::testing {
namespace {

using Clock = std::chrono::steady_clock;

double ms_since(Clock::time_point t0) { return std::chrono::duration<double, std::milli>(Clock::now() - t0).count(); }

/// A TCP connection to the daemon from the loopback address `from`.
int connect_from(int port, const char* from) {
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  if (fd < 0) return -1;
  sockaddr_in src{};
  src.sin_family = AF_INET;
  inet_pton(AF_INET, from, &src.sin_addr);
  sockaddr_in dst{};
  dst.sin_family = AF_INET;
  dst.sin_port = htons(static_cast<std::uint16_t>(port));
  dst.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  if (::bind(fd, reinterpret_cast<sockaddr*>(&src), sizeof src) != 0 ||
      ::connect(fd, reinterpret_cast<sockaddr*>(&dst), sizeof dst) != 0) {
    ::close(fd);
    return -1;
  }
  return fd;
}

bool send_all(int fd, const std::string& s) {
  std::size_t sent = 0;
  while (sent < s.size()) {
    const auto n = ::send(fd, s.data() + sent, s.size() - sent, MSG_NOSIGNAL);
    if (n <= 0) return false;
    sent += static_cast<std::size_t>(n);
  }
  return true;
}

/// What the daemon sends until it closes or stays silent for `wait_ms`.
std::string read_until_closed(int fd, int wait_ms) {
  std::string out;
  char buf[4096];
  for (;;) {
    pollfd p{fd, POLLIN, 0};
    if (::poll(&p, 1, wait_ms) <= 0) break;
    const auto n = ::recv(fd, buf, sizeof buf, 0);
    if (n <= 0) break;
    out.append(buf, static_cast<std::size_t>(n));
  }
  return out;
}

/// Times `n` GET /health of the normal client, `before_each` run before each and `pause`
/// after: the slowest answer in ms into `worst`.
template <class F>
void time_health(httplib::Client& c, int n, std::chrono::milliseconds pause, F before_each, double& worst) {
  worst = 0;
  for (int i = 0; i < n; ++i) {
    before_each();
    const auto t0 = Clock::now();
    auto r = c.Get("/health");
    worst = std::max(worst, ms_since(t0));
    ASSERT_TRUE(r);
    EXPECT_EQ(r->status, 200);
    std::this_thread::sleep_for(pause);
  }
}

class Connections : public ::testing::Test {
 protected:
  void SetUp() override {
    auto o = test_options(dir_.file("conn.db"));
    // Scaled down so the test takes a few seconds: the defaults are 10 s and 16.
    o.api.request_deadline = std::chrono::milliseconds(1500);
    o.api.max_pending_per_client = 8;
    o.api.max_pending = 12;
    d_ = std::make_unique<TestDaemon>(o);
    host_ = "127.0.0.1:" + std::to_string(d_->port());
  }
  TempDir dir_;
  std::unique_ptr<TestDaemon> d_;
  std::string host_;
};

TEST_F(Connections, SlowClientsFromOneAddressDoNotStarveAnother) {
  // 60 slowloris sockets from 127.0.0.2, each sending a header line every 200 ms (well
  // inside the per-recv read timeout of 5 s, so only a whole-request deadline ends them).
  std::vector<int> slow;
  for (int i = 0; i < 60; ++i) {
    const int fd = connect_from(d_->port(), "127.0.0.2");
    ASSERT_GE(fd, 0) << "cannot connect from 127.0.0.2";
    send_all(fd, "GET /health HTTP/1.1\r\nHost: " + host_ + "\r\n");
    slow.push_back(fd);
  }
  // Over the bound: answered 429 at once. Collect those for half a second.
  int refused = 0;
  std::vector<int> held;
  {
    std::vector<std::string> got(slow.size());
    const auto t0 = Clock::now();
    while (ms_since(t0) < 500) {
      for (std::size_t i = 0; i < slow.size(); ++i) {
        pollfd p{slow[i], POLLIN, 0};
        char buf[4096];
        if (::poll(&p, 1, 0) > 0) {
          const auto n = ::recv(slow[i], buf, sizeof buf, MSG_DONTWAIT);
          if (n > 0) got[i].append(buf, static_cast<std::size_t>(n));
        }
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
    for (std::size_t i = 0; i < slow.size(); ++i) {
      if (status_of(got[i]) == 429) {
        ++refused;
        EXPECT_NE(got[i].find("--max-pending-per-client"), std::string::npos) << got[i];
        ::close(slow[i]);
      } else {
        EXPECT_EQ(got[i], "");
        held.push_back(slow[i]);
      }
    }
  }
  EXPECT_EQ(refused, 60 - 8);
  EXPECT_EQ(d_->daemon().server().pending("127.0.0.2"), 8);
  std::atomic<bool> done{false};
  std::thread drip([&] {
    for (int k = 0; !done && k < 40; ++k) {
      for (const int fd : held) send_all(fd, "X-Slow-" + std::to_string(k) + ": 1\r\n");
      std::this_thread::sleep_for(std::chrono::milliseconds(200));
    }
  });
  // Meanwhile the normal client from 127.0.0.1: every /health answered at once. Bound: the
  // elastic pool starts a thread per waiting connection, so an answer takes milliseconds;
  // 500 ms leaves room for a loaded CI machine and is far below the attack's seconds.
  auto c = d_->client();
  double worst = 0;
  time_health(c, 30, std::chrono::milliseconds(50), [] {}, worst);
  EXPECT_LT(worst, 500.0);
  int timed_out = 0;
  const auto t0 = Clock::now();
  for (const int fd : held) {
    const auto answer = read_until_closed(fd, 3000);
    if (status_of(answer) == 408) {
      ++timed_out;
      EXPECT_NE(answer.find("--request-timeout"), std::string::npos) << answer;
    }
  }
  done = true;
  drip.join();
  for (const int fd : held) ::close(fd);
  EXPECT_EQ(timed_out, static_cast<int>(held.size()));
  // Every slow request ended by its deadline (1.5 s), not by the drip running out (8 s).
  EXPECT_LT(ms_since(t0), 4000.0);
  EXPECT_TRUE(eventually([&] { return d_->daemon().server().pending("127.0.0.2") == 0; }, 5));
}

TEST_F(Connections, SlowClientsFromManyAddressesDoNotStarveAnother) {
  // 40 slowloris sockets, 4 from each of 127.0.0.2 ... 127.0.0.11 (under the bound of 8 per
  // address), then one more every 20 ms while the normal client asks: only the newest 12
  // (--max-pending, scaled down) stay open, each older one is closed to make room.
  std::vector<int> slow;
  int next_address = 0;
  const auto open_slow = [&] {
    const std::string from = "127.0.0." + std::to_string(2 + next_address++ % 10);
    const int fd = connect_from(d_->port(), from.c_str());
    if (fd >= 0) send_all(fd, "GET /health HTTP/1.1\r\nHost: " + host_ + "\r\n");
    return fd;
  };
  for (int i = 0; i < 40; ++i) {
    const int fd = open_slow();
    ASSERT_GE(fd, 0) << "cannot connect from 127.0.0." << 2 + (next_address - 1) % 10;
    slow.push_back(fd);
  }
  EXPECT_TRUE(eventually([&] { return d_->daemon().server().evicted() >= 28; }, 5));
  auto c = d_->client();
  double worst = 0;
  time_health(c, 30, std::chrono::milliseconds(20), [&] { slow.push_back(open_slow()); }, worst);
  if (HasFatalFailure()) return;
  // As for one address: milliseconds, 500 ms for a loaded CI machine.
  EXPECT_LT(worst, 500.0);
  // Every socket but the newest 12 was answered 408 naming the bound, at once (not after
  // the 1.5 s deadline of the last ones).
  int closed_for_room = 0;
  for (std::size_t i = 0; i + 12 < slow.size(); ++i) {
    const auto answer = read_until_closed(slow[i], 1000);
    if (status_of(answer) == 408 && answer.find("--max-pending)") != std::string::npos) ++closed_for_room;
  }
  for (const int fd : slow) ::close(fd);
  EXPECT_EQ(closed_for_room, static_cast<int>(slow.size()) - 12);
}

TEST_F(Connections, ABodyThatStopsArrivingIsAnswered408) {
  const int fd = connect_from(d_->port(), "127.0.0.1");
  ASSERT_GE(fd, 0);
  send_all(fd, "POST /runs?dry_run=true HTTP/1.1\r\nHost: " + host_ +
                   "\r\nContent-Type: application/json\r\nContent-Length: 100\r\n\r\n{\"scenario\":");
  const auto t0 = Clock::now();
  const auto answer = read_until_closed(fd, 4000);
  ::close(fd);
  EXPECT_EQ(status_of(answer), 408) << answer;
  EXPECT_LT(ms_since(t0), 3000.0);  // the 1.5 s deadline, not the 5 s read timeout
}

TEST_F(Connections, PipelinedRequestsAreAllAnsweredInOrder) {
  const int fd = connect_from(d_->port(), "127.0.0.1");
  ASSERT_GE(fd, 0);
  // Three requests in one write: the library read the second with the first and lost it.
  const std::string h = "Host: " + host_ + "\r\n";
  send_all(fd, "GET /health HTTP/1.1\r\n" + h + "\r\nGET /nope HTTP/1.1\r\n" + h + "\r\nGET /limits HTTP/1.1\r\n" + h +
                   "Connection: close\r\n\r\n");
  const auto answer = read_until_closed(fd, 3000);
  ::close(fd);
  std::vector<int> statuses;
  for (std::size_t at = answer.find("HTTP/1.1 "); at != std::string::npos; at = answer.find("HTTP/1.1 ", at + 1))
    statuses.push_back(std::atoi(answer.substr(at + 9, 3).c_str()));
  EXPECT_EQ(statuses, (std::vector<int>{200, 404, 200})) << answer;
  EXPECT_NE(answer.find("\"max_pending_per_client\""), std::string::npos);
}

// Every series of a run, as CSV text (shortest round-trip digits: equal text, equal bits).
std::map<std::string, std::string> series_of(httplib::Client& c, const std::string& id) {
  std::map<std::string, std::string> out;
  auto list = c.Get(("/runs/" + id + "/observables").c_str());
  EXPECT_TRUE(list && list->status == 200) << (list ? list->body : httplib::to_string(list.error()));
  const json doc = body_json(list);
  for (const auto& o : doc["observables"]) {
    const std::string name = o["name"];
    auto r = c.Get(("/runs/" + id + "/observables/" + name + "?format=csv").c_str());
    out[name] = r ? r->body : "";
  }
  return out;
}

TEST_F(Connections, ANormalRunDuringSlowClientsIsBitIdentical) {
  auto c = d_->client();
  const auto idle = submit(c, tiny_drum(0.3, 4));
  ASSERT_EQ(wait_terminal(c, idle)["status"], "succeeded");
  // Slow clients from 127.0.0.2 for the whole run: 30 sockets dripping header lines, each
  // replaced when the daemon answers it (429 or 408).
  std::atomic<bool> done{false};
  std::thread attacker([&] {
    std::vector<int> socks;
    for (int k = 0; !done; ++k) {
      while (socks.size() < 30) {
        const int fd = connect_from(d_->port(), "127.0.0.2");
        if (fd < 0) break;
        send_all(fd, "GET /health HTTP/1.1\r\nHost: " + host_ + "\r\n");
        socks.push_back(fd);
      }
      for (auto it = socks.begin(); it != socks.end();) {
        pollfd p{*it, POLLIN, 0};
        if (::poll(&p, 1, 0) > 0) {
          ::close(*it);
          it = socks.erase(it);
        } else {
          send_all(*it, "X-Slow-" + std::to_string(k) + ": 1\r\n");
          ++it;
        }
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
    }
    for (const int fd : socks) ::close(fd);
  });
  const auto busy = submit(c, tiny_drum(0.3, 4));
  const auto j = wait_terminal(c, busy);
  const auto a = series_of(c, idle), b = series_of(c, busy);
  done = true;
  attacker.join();
  ASSERT_EQ(j["status"], "succeeded");
  ASSERT_FALSE(a.empty());
  EXPECT_EQ(a, b);
}

}  // namespace
}  // namespace granular::testing
