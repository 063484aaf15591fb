// The checkpoint codec: round trip, and every cut of a blob refused with a runtime_error.
#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "granular/engine/codec.hpp"

using granular::engine::ByteReader;
using granular::engine::ByteWriter;

namespace {

constexpr std::uint32_t kMagic = 0x54534554;  // "TEST"

std::vector<std::uint8_t> sample_blob() {
  ByteWriter w(kMagic, 3);
  w.put<double>(-0.5);
  w.put<std::int32_t>(-7);
  w.str("drum");
  w.vec(std::vector<double>{1.0, 2.5, -3.0});
  w.vec(std::vector<std::uint32_t>{});
  ByteWriter inner(kMagic + 1, 1);
  inner.put<std::uint8_t>(42);
  w.bytes(std::move(inner).take());
  w.put<std::uint64_t>(99);
  return std::move(w).take();
}

TEST(Codec, RoundTripsEveryKindOfField) {
  const auto blob = sample_blob();
  ByteReader r(blob, kMagic, 1, 3, "test blob");
  EXPECT_EQ(r.version(), 3u);
  EXPECT_EQ(r.get<double>(), -0.5);
  EXPECT_EQ(r.get<std::int32_t>(), -7);
  EXPECT_EQ(r.str(), "drum");
  EXPECT_EQ(r.vec<double>(), (std::vector<double>{1.0, 2.5, -3.0}));
  EXPECT_TRUE(r.vec<std::uint32_t>().empty());
  ByteReader inner(r.bytes(), kMagic + 1, 1, 1, "inner");
  EXPECT_EQ(inner.get<std::uint8_t>(), 42);
  EXPECT_EQ(inner.remaining(), 0u);
  EXPECT_EQ(r.get<std::uint64_t>(), 99u);
  EXPECT_EQ(r.remaining(), 0u);
  // Layout: magic, version, then the fields' bytes with u64 counts.
  EXPECT_EQ(blob.size(), 4u + 4 + 8 + 4 + (8 + 4) + (8 + 24) + 8 + (8 + 9) + 8);
}

TEST(Codec, EveryTruncationThrowsNamingTheBlob) {
  const auto blob = sample_blob();
  for (std::size_t n = 0; n < blob.size(); ++n) {
    const std::vector<std::uint8_t> cut(blob.begin(), blob.begin() + static_cast<std::ptrdiff_t>(n));
    try {
      ByteReader r(cut, kMagic, 1, 3, "test blob");
      (void)r.get<double>(), (void)r.get<std::int32_t>(), (void)r.str(), (void)r.vec<double>();
      (void)r.vec<std::uint32_t>(), (void)r.bytes(), (void)r.get<std::uint64_t>();
      ADD_FAILURE() << "a blob cut at " << n << " bytes was read";
    } catch (const std::runtime_error& e) {
      EXPECT_EQ(std::string(e.what()).rfind("test blob: ", 0), 0u) << e.what();
    }
  }
}

TEST(Codec, RefusesWrongMagicVersionAndHugeCounts) {
  auto blob = sample_blob();
  EXPECT_THROW(ByteReader(blob, kMagic + 1, 1, 3, "b"), std::runtime_error);
  EXPECT_THROW(ByteReader(blob, kMagic, 4, 9, "b"), std::runtime_error);
  EXPECT_THROW(ByteReader(blob, kMagic, 1, 2, "b"), std::runtime_error);
  // A count far beyond the bytes left is refused before anything is allocated.
  ByteWriter w(kMagic, 1);
  w.put<std::uint64_t>(std::uint64_t{1} << 60);
  const auto huge = std::move(w).take();
  ByteReader r(huge, kMagic, 1, 1, "b");
  EXPECT_THROW(r.vec<double>(), std::runtime_error);
}

}  // namespace
