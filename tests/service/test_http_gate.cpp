// The HTTP gate (issue 18.2, 18.6, 18.8): bodies counted as they arrive (chunked too),
// compressed bodies refused, a body must be JSON, Host and Origin must be the daemon's own,
// unreadable Content-Length answered; each against a real daemon, some over a raw socket.
#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <sys/time.h>

#include "harness.hpp"

namespace granular::testing {
namespace {

/// Sends `request` as is on a fresh connection and returns everything the daemon answers
/// until it closes or stays silent for 3 s.
std::string raw_exchange(int port, const std::string& request) {
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  if (fd < 0) return "";
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_port = htons(static_cast<std::uint16_t>(port));
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  timeval tv{3, 0};
  setsockopt(fd, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof tv);
  std::string out;
  if (::connect(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) == 0) {
    std::size_t sent = 0;
    while (sent < request.size()) {
      const auto n = ::send(fd, request.data() + sent, request.size() - sent, MSG_NOSIGNAL);
      if (n <= 0) break;
      sent += static_cast<std::size_t>(n);
    }
    char buf[4096];
    for (;;) {
      const auto n = ::recv(fd, buf, sizeof buf, 0);
      if (n <= 0) break;
      out.append(buf, static_cast<std::size_t>(n));
    }
  }
  ::close(fd);
  return out;
}

class Gate : public ::testing::Test {
 protected:
  void SetUp() override {
    auto o = test_options(dir_.file("gate.db"));
    o.api.max_body_bytes = 4000;
    o.api.allowed_hosts = {"granulard.lan"};
    d_ = std::make_unique<TestDaemon>(o);
    host_ = "127.0.0.1:" + std::to_string(d_->port());
  }
  std::string post_head(const std::string& path, const std::string& extra) const {
    return "POST " + path + " HTTP/1.1\r\nHost: " + host_ + "\r\n" + extra + "\r\n";
  }
  TempDir dir_;
  std::unique_ptr<TestDaemon> d_;
  std::string host_;
};

TEST_F(Gate, ChunkedBodyIsCountedAgainstMaxBody) {
  // 40 chunks of 1000 bytes: 10 times --max-body. The starting build read them all and made
  // a run of them.
  json j = tiny_drum();
  j["sampling"]["interval"] = 0.05;
  std::string body = j.dump();
  body.insert(body.size() - 1, std::string(",\"pad\":\"") + std::string(40000, 'x') + "\"");
  std::string req = post_head("/runs?dry_run=true", "Content-Type: application/json\r\nTransfer-Encoding: chunked\r\n");
  for (std::size_t i = 0; i < body.size(); i += 1000) {
    const auto part = body.substr(i, 1000);
    char len[16];
    std::snprintf(len, sizeof len, "%zx\r\n", part.size());
    req += len + part + "\r\n";
  }
  req += "0\r\n\r\n";
  const auto answer = raw_exchange(d_->port(), req);
  EXPECT_EQ(status_of(answer), 413) << answer.substr(0, 300);
  EXPECT_NE(answer.find("--max-body"), std::string::npos);
  // Within the limit a chunked body is read as any other.
  const auto small = tiny_drum().dump();
  char len[16];
  std::snprintf(len, sizeof len, "%zx\r\n", small.size());
  const auto ok = raw_exchange(d_->port(), post_head("/runs?dry_run=true", "Content-Type: application/json\r\nTransfer-Encoding: "
                                                                            "chunked\r\nConnection: close\r\n") +
                                               len + small + "\r\n0\r\n\r\n");
  EXPECT_EQ(status_of(ok), 200) << ok.substr(0, 300);
}

TEST_F(Gate, CompressedBodiesAreRefused) {
  auto c = d_->client();
  for (const char* enc : {"gzip", "deflate", "br"}) {
    auto r = c.Post("/runs?dry_run=true", {{"Content-Encoding", enc}}, std::string("\x1f\x8b garbage", 10), "application/json");
    ASSERT_TRUE(r) << enc;
    EXPECT_EQ(r->status, 415) << enc;
    EXPECT_EQ(body_json(r).value("parameter", ""), "Content-Encoding") << enc;
  }
}

TEST_F(Gate, ABodyMustBeJson) {
  auto c = d_->client();
  const auto body = tiny_drum().dump();
  for (const char* type : {"application/x-www-form-urlencoded", "text/plain", "multipart/form-data; boundary=x"}) {
    auto r = c.Post("/runs", body, type);
    ASSERT_TRUE(r) << type;
    EXPECT_EQ(r->status, 415) << type;
    EXPECT_EQ(body_json(r).value("parameter", ""), "Content-Type") << type;
  }
  // No Content-Type at all with a body (raw: the client library always sends one).
  EXPECT_EQ(status_of(raw_exchange(d_->port(), post_head("/runs", "Content-Length: " + std::to_string(body.size()) +
                                                                      "\r\nConnection: close\r\n") +
                                                   body)),
            415);
  EXPECT_EQ(c.Post("/runs?dry_run=true", body, "application/json; charset=utf-8")->status, 200);
  EXPECT_EQ(c.Post("/runs?dry_run=true", body, "application/merge-patch+json")->status, 200);
  // A bodiless POST (curl -X POST, the cancel client) needs no Content-Type.
  const auto cancel = raw_exchange(d_->port(), "POST /runs/r0000000000000000/cancel HTTP/1.1\r\nHost: " + host_ +
                                                   "\r\nConnection: close\r\n\r\n");
  EXPECT_EQ(status_of(cancel), 404) << cancel.substr(0, 300);
}

TEST_F(Gate, OriginAndHostMustBeTheDaemonsOwn) {
  auto c = d_->client();
  const auto port = std::to_string(d_->port());
  const auto body = tiny_drum().dump();
  // A page elsewhere can neither submit nor cancel (the starting build answered 202).
  auto r = c.Post("/runs", {{"Origin", "http://evil.example"}}, body, "application/json");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 403);
  EXPECT_EQ(body_json(r).value("parameter", ""), "Origin");
  r = c.Post("/runs/r0000000000000000/cancel", {{"Origin", "http://127.0.0.1:1"}}, "", "application/json");
  EXPECT_EQ(r->status, 403);
  r = c.Get("/runs", {{"Origin", "null"}});
  EXPECT_EQ(r->status, 403);
  // DNS rebinding: a foreign name resolving to 127.0.0.1.
  const auto rebound = raw_exchange(d_->port(), "GET /runs HTTP/1.1\r\nHost: evil.example:" + port + "\r\nConnection: close\r\n\r\n");
  EXPECT_EQ(status_of(rebound), 403) << rebound.substr(0, 300);
  EXPECT_NE(rebound.find("\"parameter\":\"Host\""), std::string::npos);
  // The daemon's own names, the port included, and the --allow-host one.
  for (const std::string& origin : {"http://127.0.0.1:" + port, "http://localhost:" + port, "http://[::1]:" + port,
                                   "http://granulard.lan:" + port}) {
    r = c.Post("/runs?dry_run=true", {{"Origin", origin}}, body, "application/json");
    ASSERT_TRUE(r);
    EXPECT_EQ(r->status, 200) << origin;
  }
  for (const std::string& host : {"localhost:" + port, "LOCALHOST:" + port, "[::1]:" + port, "granulard.lan:" + port}) {
    const auto a = raw_exchange(d_->port(), "GET /health HTTP/1.1\r\nHost: " + host + "\r\nConnection: close\r\n\r\n");
    EXPECT_EQ(status_of(a), 200) << host;
  }
  EXPECT_EQ(status_of(raw_exchange(d_->port(), "GET /health HTTP/1.1\r\nHost: localhost:1\r\nConnection: close\r\n\r\n")), 403);
  // HTTP/1.1 requires a Host; HTTP/1.0 does not.
  const auto no_host = raw_exchange(d_->port(), "GET /health HTTP/1.1\r\nConnection: close\r\n\r\n");
  EXPECT_EQ(status_of(no_host), 400) << no_host.substr(0, 300);
  EXPECT_NE(no_host.find("\"parameter\":\"Host\""), std::string::npos);
  EXPECT_EQ(status_of(raw_exchange(d_->port(), "GET /health HTTP/1.0\r\n\r\n")), 200);
}

TEST_F(Gate, UnreadableContentLengthIsAnswered) {
  // The starting build closed the connection without a word for both.
  for (const char* cl : {"-1", "1e20", "12abc"}) {
    const auto a = raw_exchange(d_->port(), post_head("/runs", std::string("Content-Type: application/json\r\nContent-Length: ") + cl +
                                                                   "\r\nConnection: close\r\n") +
                                                "{}");
    EXPECT_EQ(status_of(a), 400) << cl << ": " << a.substr(0, 300);
    EXPECT_NE(a.find("\"parameter\":\"Content-Length\""), std::string::npos) << cl;
  }
  const auto huge = raw_exchange(d_->port(), post_head("/runs", "Content-Type: application/json\r\nContent-Length: 99999999999\r\n"
                                                                "Connection: close\r\n") +
                                                 "{}");
  EXPECT_EQ(status_of(huge), 413) << huge.substr(0, 300);
}

TEST_F(Gate, LongRequestLineSaysSo) {
  auto c = d_->client();
  auto r = c.Get(("/runs?x=" + std::string(10000, 'a')).c_str());
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 414);
  EXPECT_NE(body_json(r).value("detail", ""), "Error");
  EXPECT_NE(r->body.find("longer than"), std::string::npos) << r->body;
}

TEST(GateAuth, BearerSchemeIsCaseInsensitive) {
  TempDir dir;
  auto o = test_options(dir.file("auth.db"));
  o.api.token = "s3cret";
  TestDaemon d(o);
  auto c = d.client();
  for (const char* scheme : {"Bearer", "bearer", "BEARER"}) {
    auto r = c.Get("/runs", {{"Authorization", std::string(scheme) + " s3cret"}});
    ASSERT_TRUE(r);
    EXPECT_EQ(r->status, 200) << scheme;
  }
  EXPECT_EQ(c.Get("/runs", {{"Authorization", "bearer nope"}})->status, 401);
  EXPECT_EQ(c.Get("/runs", {{"Authorization", "Basic s3cret"}})->status, 401);
}

}  // namespace
}  // namespace granular::testing
