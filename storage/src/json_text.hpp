// JSON text written by the store itself (sample batches, checkpoint events): escaped
// strings and doubles as their shortest round-trip decimal.
#pragma once

#include <charconv>
#include <cstdio>
#include <string>
#include <string_view>

namespace granular::storage::detail {

inline void append_json_string(std::string& out, std::string_view s) {
  out += '"';
  for (const char ch : s) {
    const auto u = static_cast<unsigned char>(ch);
    if (ch == '"' || ch == '\\') {
      out += '\\';
      out += ch;
    } else if (u < 0x20) {
      char buf[8];
      std::snprintf(buf, sizeof buf, "\\u%04x", u);
      out += buf;
    } else {
      out += ch;
    }
  }
  out += '"';
}

// Shortest decimal that parses back to the same double (SQLite 3.40's parser on x86-64
// round-trips these; a unit test checks hard cases).
inline void append_double(std::string& out, double v) {
  char buf[32];
  const auto r = std::to_chars(buf, buf + sizeof buf, v);
  out.append(buf, r.ptr);
}

}  // namespace granular::storage::detail
