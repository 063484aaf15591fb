// Byte writer and bounds-checked reader of the scenes' checkpoints (plain values, vectors
// of them, strings). Stand-in with the engine codec's layout until granular/engine/codec.hpp.
#pragma once

#include <cstdint>
#include <cstring>
#include <span>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <vector>

namespace granular::scenes {

struct CheckpointWriter {
  std::vector<std::uint8_t> out;
  template <class T>
  void put(const T& v) {
    static_assert(std::is_trivially_copyable_v<T>);
    // resize + memcpy: GCC 12 warns falsely (-Wstringop-overflow) on insert into an empty vector.
    const auto n = out.size();
    out.resize(n + sizeof(T));
    std::memcpy(out.data() + n, &v, sizeof(T));
  }
  void str(const std::string& s) {
    put<std::uint64_t>(s.size());
    out.insert(out.end(), s.begin(), s.end());
  }
  template <class T>
  void vec(const std::vector<T>& v) {
    put<std::uint64_t>(v.size());
    for (const auto& x : v) put(x);
  }
};

struct CheckpointReader {
  std::span<const std::uint8_t> in;
  std::size_t pos = 0;
  template <class T>
  T get() {
    static_assert(std::is_trivially_copyable_v<T>);
    if (pos + sizeof(T) > in.size()) throw std::runtime_error("scenes checkpoint: truncated");
    T v;
    std::memcpy(&v, in.data() + pos, sizeof(T));
    pos += sizeof(T);
    return v;
  }
  std::string str() {
    const auto n = get<std::uint64_t>();
    if (n > in.size() - pos) throw std::runtime_error("scenes checkpoint: truncated");
    std::string s(reinterpret_cast<const char*>(in.data() + pos), n);
    pos += n;
    return s;
  }
  template <class T>
  std::vector<T> vec() {
    const auto n = get<std::uint64_t>();
    if (n > (in.size() - pos) / sizeof(T)) throw std::runtime_error("scenes checkpoint: bad length");
    std::vector<T> v(n);
    for (auto& x : v) x = get<T>();
    return v;
  }
};

}  // namespace granular::scenes
