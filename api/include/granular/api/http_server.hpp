// cpp-httplib's Server with the daemon's own connection loop. The library as Debian 12
// ships it (0.11.4, compiled into libcpp-httplib.so) reads with a timeout per recv only, so
// a client that sends a header line every few seconds holds a worker thread for as long as
// it likes; it makes a new SocketStream per request and so drops a pipelined request that
// arrived with the one before; and it listens with a backlog of 5. This class overrides the
// library's per-connection entry point (process_and_close_socket, virtual) and serves the
// connection through its own stream: one read buffer for the connection's life (pipelined
// requests answered in order), a deadline for a whole request's headers and body, and a
// bound on the connections of one client address that are waiting for or reading a request,
// and one on all of them (the oldest is closed to make room, so clients on many addresses
// cannot take every worker either).
#pragma once

#include <atomic>
#include <chrono>
#include <cstddef>
#include <list>
#include <map>
#include <mutex>
#include <string>

#include <httplib.h>

namespace granular::api {

struct ConnectionLimits {
  /// From the moment a connection waits for a request's first byte (after the keep-alive
  /// wait for later requests) to the end of its body.
  std::chrono::milliseconds request_deadline{10000};
  /// Connections of one client address that are waiting for or reading a request; the next
  /// one is answered 429 and closed without taking a worker for longer than that.
  int max_pending_per_client = 16;
  /// Such connections of all addresses; at the bound a new one closes the oldest (an idle
  /// keep-alive connection or a request that is slowest to arrive), which frees its worker.
  int max_pending = 32;
  int listen_backlog = 1024;
};

class HttpServer : public httplib::Server {
 public:
  explicit HttpServer(ConnectionLimits limits = {}) : limits_(limits) {}
  void set_connection_limits(ConnectionLimits limits) { limits_ = limits; }
  const ConnectionLimits& connection_limits() const { return limits_; }

  /// listen_after_bind() with the backlog of ConnectionLimits (the library's is 5, compiled in).
  bool listen_after_bind_backlog();

  /// Serves the requests of one connection read from and written to `strm` (the socket loop
  /// and the HTTP fuzz target). `peer` is the client address the bound counts against.
  void serve_stream(httplib::Stream& strm, const std::string& peer);

  /// Called by a handler once its request is read in full (headers, and the body when it
  /// has one): the request deadline no longer applies and the request stops counting as
  /// incomplete for its client. Does nothing outside a connection of an HttpServer.
  static void request_read();
  /// True when the current connection's request ran past its deadline (the error handler
  /// answers 408 instead of 400).
  static bool request_timed_out();
  /// True when that was because the bound on all incomplete requests closed it.
  static bool request_evicted();

  /// Incomplete requests (connections waiting for or reading a request) of one address.
  int pending(const std::string& peer) const;
  /// Incomplete requests closed to make room under ConnectionLimits::max_pending.
  std::size_t evicted() const { return evicted_; }

 private:
  bool process_and_close_socket(socket_t sock) override;
  bool acquire(const std::string& peer, std::atomic<bool>* evict);
  void release(const std::string& peer, std::atomic<bool>* evict);

  ConnectionLimits limits_;
  mutable std::mutex mutex_;
  std::map<std::string, int> pending_;
  std::list<std::atomic<bool>*> oldest_first_;  ///< the incomplete requests' eviction flags
  std::atomic<std::size_t> evicted_{0};
};

}  // namespace granular::api
