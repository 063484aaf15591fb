// libFuzzer target (clang only, see scripts/fuzz): arbitrary bytes through the request
// parsing and validation path of POST /runs, the canonical body used for Idempotency-Key,
// the resolved-parameter round trip, and the router's path matching.
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "granular/api/request.hpp"
#include "granular/api/router.hpp"

namespace {

const granular::api::Router& router() {
  static const granular::api::Router r = [] {
    granular::api::Router x;
    auto noop = [](const httplib::Request&, httplib::Response&, const granular::api::PathParams&) {};
    for (const char* p : {"/runs", "/runs/{id}", "/runs/{id}/events", "/runs/{id}/observables/{name}",
                          "/runs/{id}/plots/{name}.svg", "/runs/{id}/snapshot.svg", "/scenarios/{name}"})
      x.add("GET", p, noop);
    return x;
  }();
  return r;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view input(reinterpret_cast<const char*>(data), size);
  granular::api::RunLimits limits;
  limits.max_grains = 5000;
  const auto result = granular::api::parse_run_request(input, limits);
  if (const auto* parsed = std::get_if<granular::api::ParsedRequest>(&result)) {
    // Accepted input must survive the trip through the store's representation.
    const auto back = granular::api::params_from_json(parsed->resolved);
    if (granular::api::params_to_json(back) != parsed->resolved) __builtin_trap();
    if (granular::api::canonical_body(input).empty()) __builtin_trap();  // it parsed, so it has a canonical form
  } else {
    const auto& problem = std::get<granular::api::Problem>(result);
    if (problem.status < 400 || problem.status >= 500) __builtin_trap();
    (void)problem.to_json().dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
  }
  if (size < 512) (void)router().match("GET", std::string(input));
  return 0;
}
