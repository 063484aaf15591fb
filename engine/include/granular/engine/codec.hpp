// The one binary codec of checkpoints: a byte writer and a bounds-checked reader for blobs
// that open with a 4-byte magic and a 4-byte version (the engine's and the scenes' checkpoints).
//
// Values are written in the machine's byte order as their object bytes (a checkpoint is
// resumed by the same build family on the same kind of machine, not exchanged). A count
// or length is a std::uint64_t before its elements. Every read checks the bytes left and
// throws std::runtime_error("<what>: truncated") instead of reading past the end.
#pragma once

#include <cstddef>
#include <cstdint>
#include <cstring>
#include <span>
#include <stdexcept>
#include <string>
#include <string_view>
#include <type_traits>
#include <vector>

namespace granular::engine {

class ByteWriter {
 public:
  ByteWriter(std::uint32_t magic, std::uint32_t version) {
    put(magic);
    put(version);
  }

  template <class T>
  void put(const T& v) {
    static_assert(std::is_trivially_copyable_v<T>);
    raw(&v, sizeof(T));
  }
  /// Object bytes as they are (for a padded struct, the caller zeroes the padding first).
  void raw(const void* p, std::size_t n);
  void str(std::string_view s) {
    put<std::uint64_t>(s.size());
    raw(s.data(), s.size());
  }
  template <class T>
  void vec(std::span<const T> v) {
    static_assert(std::is_trivially_copyable_v<T>);
    put<std::uint64_t>(v.size());
    if (!v.empty()) raw(v.data(), v.size_bytes());
  }
  template <class T>
  void vec(const std::vector<T>& v) {
    vec(std::span<const T>(v));
  }
  /// A nested blob (e.g. the engine's checkpoint inside a scene's).
  void bytes(std::span<const std::uint8_t> b) { vec(b); }

  std::vector<std::uint8_t> take() && { return std::move(buf_); }

 private:
  std::vector<std::uint8_t> buf_;
};

class ByteReader {
 public:
  /// Checks the magic and that the version lies in [min_version, max_version]; `what`
  /// names the blob in every error ("checkpoint", "scenes checkpoint").
  ByteReader(std::span<const std::uint8_t> blob, std::uint32_t magic, std::uint32_t min_version,
             std::uint32_t max_version, std::string_view what)
      : b_(blob), what_(what) {
    if (get<std::uint32_t>() != magic) fail("wrong magic");
    version_ = get<std::uint32_t>();
    if (version_ < min_version || version_ > max_version) fail("unknown version " + std::to_string(version_));
  }

  std::uint32_t version() const { return version_; }
  std::size_t remaining() const { return b_.size() - pos_; }

  template <class T>
  T get() {
    static_assert(std::is_trivially_copyable_v<T>);
    T v;
    raw(&v, sizeof(T));
    return v;
  }
  void raw(void* p, std::size_t n) {
    if (n > remaining()) fail("truncated");
    if (n > 0) std::memcpy(p, b_.data() + pos_, n);
    pos_ += n;
  }
  std::string str() {
    const auto n = count(1);
    std::string s(reinterpret_cast<const char*>(b_.data() + pos_), n);
    pos_ += n;
    return s;
  }
  template <class T>
  void vec(std::vector<T>& v) {
    static_assert(std::is_trivially_copyable_v<T>);
    const auto n = count(sizeof(T));
    v.resize(n);
    raw(v.data(), n * sizeof(T));
  }
  template <class T>
  std::vector<T> vec() {
    std::vector<T> v;
    vec(v);
    return v;
  }
  /// A nested blob written by ByteWriter::bytes; a view into this reader's bytes.
  std::span<const std::uint8_t> bytes() {
    const auto n = count(1);
    const auto out = b_.subspan(pos_, n);
    pos_ += n;
    return out;
  }

  [[noreturn]] void fail(const std::string& why) const { throw std::runtime_error(what_ + ": " + why); }

 private:
  // A count of elements of `size` bytes each, checked against the bytes left before any
  // allocation (a corrupt count must not allocate terabytes).
  std::size_t count(std::size_t size) {
    const auto n = get<std::uint64_t>();
    if (n > remaining() / size) fail("truncated");
    return static_cast<std::size_t>(n);
  }

  std::span<const std::uint8_t> b_;
  std::size_t pos_ = 0;
  std::uint32_t version_ = 0;
  std::string what_;
};

}  // namespace granular::engine
