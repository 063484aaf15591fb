// libFuzzer target for the HTTP layer (issue 18): arbitrary bytes as one connection's input
// to the daemon's connection loop (HttpServer::serve_stream: the library's request-line,
// header, Content-Length and chunked parsing, pipelined requests on one buffered stream),
// through the request gate, the counted body reader, the token check and the router into
// the handlers. The backend has no store (its calls throw, answered 500 like any handler
// error) and accepts no run, so an input costs microseconds and touches no file.
// Built and run by scripts/fuzz; crashing inputs go to tests/api/fuzz_regressions_http/.
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <stdexcept>
#include <string>

#include "granular/api/api.hpp"
#include "granular/api/http_server.hpp"

namespace {

using namespace granular;

class NoStoreBackend final : public api::Backend {
 public:
  storage::Store& store() override { throw std::runtime_error("no store in the fuzz target"); }
  std::optional<std::string> submit(const api::ParsedRequest&) override { return std::nullopt; }
  api::CancelOutcome cancel(const std::string&) override { return api::CancelOutcome::not_found; }
  std::int64_t wait_for_event(const std::string&, std::int64_t, std::chrono::milliseconds) override { return -1; }
  bool stopping() const override { return false; }
  nlohmann::json stats() override { return nlohmann::json::object(); }
  // No scene is built: the estimate answers "busy" (503) after the request is parsed.
  std::optional<std::variant<scenes::Estimate, scenes::BuildError>> estimate(const scenes::ScenarioParams&) override {
    return std::nullopt;
  }
};

// One connection: reads come from the input, in pieces of a length taken from the input's
// first byte (so requests split across reads are covered too); writes are counted.
class InputStream final : public httplib::Stream {
 public:
  InputStream(const std::uint8_t* data, std::size_t size) : data_(data), size_(size) {
    if (size_ > 0) piece_ = 1 + data_[pos_++] % 64;
  }
  bool is_readable() const override { return pos_ < size_; }
  bool is_writable() const override { return true; }
  ssize_t read(char* ptr, std::size_t size) override {
    if (pos_ >= size_) return 0;
    const std::size_t n = std::min({size, piece_, size_ - pos_});
    std::memcpy(ptr, data_ + pos_, n);
    pos_ += n;
    return static_cast<ssize_t>(n);
  }
  ssize_t write(const char*, std::size_t size) override {
    written_ += size;
    return static_cast<ssize_t>(size);
  }
  void get_remote_ip_and_port(std::string& ip, int& port) const override {
    ip = "127.0.0.1";
    port = 40000;
  }
  void get_local_ip_and_port(std::string& ip, int& port) const override {
    ip = "127.0.0.1";
    port = 8080;
  }
  socket_t socket() const override { return 0; }

 private:
  const std::uint8_t* data_;
  std::size_t size_, pos_ = 0, piece_ = 4096, written_ = 0;
};

struct Target {
  NoStoreBackend backend;
  api::ApiConfig config;
  std::unique_ptr<api::Api> api;
  api::HttpServer server;
  Target() {
    config.max_body_bytes = 4096;
    config.port = 8080;
    api = std::make_unique<api::Api>(backend, config);
    api->install(server);
    api->set_address("127.0.0.1", 8080);
    // serve_stream() stops when the server socket is invalid; a bound (never listening)
    // server has a valid one.
    server.bind_to_any_port("127.0.0.1");
  }
};

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static Target* target = new Target();  // one daemon front for the whole run
  InputStream strm(data, size);
  target->server.serve_stream(strm, "127.0.0.1");
  return 0;
}
