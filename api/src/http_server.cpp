// The daemon's connection loop on cpp-httplib (see http_server.hpp for why): one buffered
// stream per connection, a deadline per request, incomplete requests counted per address and
// in all.
#include "granular/api/http_server.hpp"

#include <arpa/inet.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <cstring>

#include "granular/api/problem.hpp"

namespace granular::api {
namespace {

using Clock = std::chrono::steady_clock;

// The connection the current worker thread serves: handlers reach it through request_read().
struct ConnState {
  HttpServer* server = nullptr;
  std::string peer;
  bool counted = false;  // in the server's pending count
  std::atomic<bool> evict{false};  // set by the server to close this incomplete request
  bool deadline_on = false;
  Clock::time_point deadline{};
  bool timed_out = false;
  bool evicted = false;  // timed out because a newer request took its place
  bool read_after_evict = false;  // the one read of arrived bytes an evicted request gets
};
thread_local ConnState* t_conn = nullptr;

std::string address_of(const sockaddr_storage& a) {
  char buf[INET6_ADDRSTRLEN] = {};
  if (a.ss_family == AF_INET) {
    inet_ntop(AF_INET, &reinterpret_cast<const sockaddr_in&>(a).sin_addr, buf, sizeof buf);
  } else if (a.ss_family == AF_INET6) {
    inet_ntop(AF_INET6, &reinterpret_cast<const sockaddr_in6&>(a).sin6_addr, buf, sizeof buf);
  }
  return buf;
}

int port_of(const sockaddr_storage& a) {
  if (a.ss_family == AF_INET) return ntohs(reinterpret_cast<const sockaddr_in&>(a).sin_port);
  if (a.ss_family == AF_INET6) return ntohs(reinterpret_cast<const sockaddr_in6&>(a).sin6_port);
  return 0;
}

// A socket stream that keeps its read buffer for the connection's life (so bytes of a
// pipelined request read along with the one before are not lost), waits in slices so a
// stopping server ends it within 100 ms, and applies the request deadline to reads.
class ConnStream final : public httplib::Stream {
 public:
  ConnStream(socket_t sock, const std::atomic<socket_t>& server_sock, std::chrono::microseconds read_timeout,
             std::chrono::microseconds write_timeout)
      : sock_(sock), server_sock_(server_sock), read_timeout_(read_timeout), write_timeout_(write_timeout) {}

  bool is_readable() const override { return pos_ < len_ || wait(POLLIN, read_timeout_, true); }
  bool is_writable() const override { return wait(POLLOUT, write_timeout_, false); }

  // Waits up to `timeout` for the first byte of the next request (keep-alive).
  bool wait_request(std::chrono::microseconds timeout) const { return pos_ < len_ || wait(POLLIN, timeout, false); }

  ssize_t read(char* ptr, std::size_t size) override {
    if (pos_ == len_) {
      if (!wait(POLLIN, read_timeout_, true)) return -1;
      ssize_t n;
      do n = ::recv(sock_, buf_, sizeof buf_, 0);
      while (n < 0 && errno == EINTR);
      if (n <= 0) return n;
      pos_ = 0;
      len_ = static_cast<std::size_t>(n);
    }
    const auto n = std::min(size, len_ - pos_);
    std::memcpy(ptr, buf_ + pos_, n);
    pos_ += n;
    return static_cast<ssize_t>(n);
  }

  ssize_t write(const char* ptr, std::size_t size) override {
    if (!wait(POLLOUT, write_timeout_, false)) return -1;
    ssize_t n;
    do n = ::send(sock_, ptr, size, MSG_NOSIGNAL);
    while (n < 0 && errno == EINTR);
    return n;
  }

  void get_remote_ip_and_port(std::string& ip, int& port) const override { name(::getpeername, ip, port); }
  void get_local_ip_and_port(std::string& ip, int& port) const override { name(::getsockname, ip, port); }
  socket_t socket() const override { return sock_; }

 private:
  template <class F>
  void name(F f, std::string& ip, int& port) const {
    sockaddr_storage a{};
    socklen_t len = sizeof a;
    if (f(sock_, reinterpret_cast<sockaddr*>(&a), &len) != 0) return;
    ip = address_of(a);
    port = port_of(a);
  }

  bool wait(short events, std::chrono::microseconds timeout, bool reading) const {
    const auto end = Clock::now() + timeout;
    ConnState* st = t_conn;
    for (;;) {
      if (server_sock_ == INVALID_SOCKET) return false;  // the server is stopping
      // Closed to make room for a newer request: its reads end (and the keep-alive wait for
      // the next request); the answer that says so is still written. Bytes that have arrived
      // are read once more, so that a request is answered (408, or served if it is whole)
      // even when the eviction came before its thread read anything: on a loaded machine
      // --max-pending newer connections can be counted between this one's count and its
      // first read, and it was closed unanswered. A connection with nothing sent is closed
      // without an answer, as an idle keep-alive connection may be.
      if (st && st->counted && st->evict && (reading || events == POLLIN)) {
        pollfd p{sock_, POLLIN, 0};
        const bool ready = ::poll(&p, 1, 0) > 0;
        if (ready && !reading) return true;
        if (ready && !st->read_after_evict) return st->read_after_evict = true;
        if (reading) st->timed_out = st->evicted = true;
        return false;
      }
      const auto now = Clock::now();
      auto until = end;
      const bool deadline = reading && st && st->deadline_on;
      if (deadline && st->deadline < until) until = st->deadline;
      if (now >= until) {
        if (deadline && now >= st->deadline) st->timed_out = true;
        return false;
      }
      const auto slice = std::min<Clock::duration>(until - now, std::chrono::milliseconds(100));
      pollfd p{sock_, events, 0};
      const int r = ::poll(&p, 1, static_cast<int>(std::chrono::duration_cast<std::chrono::milliseconds>(slice).count()) + 1);
      if (r > 0) return (p.revents & (events | POLLHUP | POLLERR)) != 0;
      if (r < 0 && errno != EINTR) return false;
    }
  }

  socket_t sock_;
  const std::atomic<socket_t>& server_sock_;
  std::chrono::microseconds read_timeout_, write_timeout_;
  char buf_[4096];
  std::size_t pos_ = 0, len_ = 0;
};

}  // namespace

bool HttpServer::listen_after_bind_backlog() {
  // Linux takes a second listen() on a listening socket as a new backlog.
  if (svr_sock_ != INVALID_SOCKET) ::listen(svr_sock_, limits_.listen_backlog);
  return listen_after_bind();
}

bool HttpServer::acquire(const std::string& peer, std::atomic<bool>* evict) {
  std::lock_guard lock(mutex_);
  int& n = pending_[peer];
  if (n >= limits_.max_pending_per_client) {
    if (n == 0) pending_.erase(peer);
    return false;
  }
  ++n;
  // Over the bound of all addresses: the oldest gives way (it stops within 100 ms, its wait's
  // slice, and releases its count then).
  if (static_cast<int>(oldest_first_.size()) >= limits_.max_pending) {
    *oldest_first_.front() = true;
    oldest_first_.pop_front();
    ++evicted_;
  }
  *evict = false;
  oldest_first_.push_back(evict);
  return true;
}

void HttpServer::release(const std::string& peer, std::atomic<bool>* evict) {
  std::lock_guard lock(mutex_);
  oldest_first_.remove(evict);
  const auto it = pending_.find(peer);
  if (it != pending_.end() && --it->second <= 0) pending_.erase(it);
}

int HttpServer::pending(const std::string& peer) const {
  std::lock_guard lock(mutex_);
  const auto it = pending_.find(peer);
  return it == pending_.end() ? 0 : it->second;
}

void HttpServer::request_read() {
  ConnState* st = t_conn;
  if (!st) return;
  st->deadline_on = false;
  if (st->counted) {
    st->counted = false;
    st->server->release(st->peer, &st->evict);
  }
}

bool HttpServer::request_timed_out() { return t_conn && t_conn->timed_out; }

bool HttpServer::request_evicted() { return t_conn && t_conn->evicted; }

void HttpServer::serve_stream(httplib::Stream& strm, const std::string& peer) {
  ConnState st;
  st.server = this;
  st.peer = peer;
  ConnState* const outer = t_conn;
  t_conn = &st;
  auto* conn = dynamic_cast<ConnStream*>(&strm);
  const auto keep_alive = std::chrono::microseconds(std::chrono::seconds(keep_alive_timeout_sec_));
  for (std::size_t count = keep_alive_max_count_; count > 0 && svr_sock_ != INVALID_SOCKET; --count) {
    st.counted = acquire(peer, &st.evict);
    if (!st.counted) {
      // Only the first request of a connection is answered; a keep-alive connection over
      // the bound is closed (its client opens a new one).
      if (count == keep_alive_max_count_) {
        Problem p = problem(429, "Too Many Requests",
                            "this client address has " + std::to_string(limits_.max_pending_per_client) +
                                " incomplete requests open already (--max-pending-per-client); finish or close them");
        const auto body = p.to_json().dump();
        strm.write("HTTP/1.1 429 Too Many Requests\r\nContent-Type: application/problem+json\r\nRetry-After: 1\r\n"
                   "Connection: close\r\nContent-Length: " + std::to_string(body.size()) + "\r\n\r\n" + body);
      }
      break;
    }
    const bool next = conn ? conn->wait_request(keep_alive) : strm.is_readable();
    if (!next) {
      request_read();
      break;
    }
    st.deadline_on = true;
    st.deadline = Clock::now() + limits_.request_deadline;
    st.timed_out = st.evicted = false;
    bool closed = false;
    const bool ok = process_request(strm, count == 1, closed, nullptr);
    request_read();  // a request refused before its handler (400, 414) stops counting too
    if (!ok || closed || st.timed_out) break;
  }
  t_conn = outer;
}

bool HttpServer::process_and_close_socket(socket_t sock) {
  sockaddr_storage a{};
  socklen_t len = sizeof a;
  const std::string peer = ::getpeername(sock, reinterpret_cast<sockaddr*>(&a), &len) == 0 ? address_of(a) : "";
  {
    ConnStream strm(sock, svr_sock_, std::chrono::seconds(read_timeout_sec_) + std::chrono::microseconds(read_timeout_usec_),
                    std::chrono::seconds(write_timeout_sec_) + std::chrono::microseconds(write_timeout_usec_));
    serve_stream(strm, peer);
  }
  // Unread bytes (a refused request's headers) would make close() send a reset, and the
  // client could lose the answer: drop what has arrived, then close.
  char sink[4096];
  for (int i = 0; i < 16 && ::recv(sock, sink, sizeof sink, MSG_DONTWAIT) > 0; ++i) {
  }
  ::shutdown(sock, SHUT_RDWR);
  ::close(sock);
  return true;
}

}  // namespace granular::api
