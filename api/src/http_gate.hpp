// The checks every request passes before routing and before its body is read (Host,
// Origin, Content-Type, Content-Encoding, Content-Length); see http_gate.cpp.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include <httplib.h>

#include "granular/api/backend.hpp"
#include "granular/api/problem.hpp"

namespace granular::api::detail {

/// The Host values this daemon answers to: localhost, 127.0.0.1 and [::1] with its port, the
/// address it is bound to, and every --allow-host entry; lower case.
std::vector<std::string> allowed_hosts(const ApiConfig& config, const std::string& bound_host);

/// The problem a request's headers already make (400, 403, 413 or 415), or nullopt.
std::optional<Problem> gate(const httplib::Request& req, const ApiConfig& config, const std::vector<std::string>& hosts);

}  // namespace granular::api::detail
