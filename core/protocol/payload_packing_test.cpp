#include "core/protocol/payload_packing.h"

#include <gtest/gtest.h>

#include <random>
#include <string>

#include "core/protocol/protocol.h"

namespace dtracer::protocol {
namespace {

std::string compressible(size_t size) {
  std::string bytes;
  for (size_t i = 0; i < size; ++i) bytes += static_cast<char>('a' + (i * i / 7) % 5);
  return bytes;
}

std::string noise(size_t size, uint64_t seed) {
  std::mt19937_64 random(seed);
  std::string bytes(size, '\0');
  for (char& c : bytes) c = static_cast<char>(random());
  return bytes;
}

// Unpacking either throws 502 or yields exactly raw_size bytes; never more,
// never a crash (run under scripts/sanitize.sh too).
void expect_bounded(std::string_view packed, size_t raw_size) {
  try {
    EXPECT_EQ(zstd_unpack(packed, raw_size, "VERTICES").size(), raw_size);
  } catch (const ProtocolError& e) {
    EXPECT_EQ(e.reply(), Code::kBadPayload);
    EXPECT_EQ(std::string(e.what()).rfind("VERTICES: zstd payload", 0), 0u) << e.what();
  }
}

TEST(PayloadPacking, Words) {
  EXPECT_EQ(packing_word(Packing::kZstd), "zstd");
  EXPECT_EQ(packing_from_word("raw"), Packing::kRaw);
  EXPECT_EQ(packing_from_word("zstd"), Packing::kZstd);
  EXPECT_EQ(packing_from_word("lz4"), std::nullopt);
  EXPECT_EQ(packing_from_word("ZSTD"), std::nullopt);
}

TEST(PayloadPacking, RoundTripAndOnlyWhereItPays) {
  const std::string raw = compressible(100000);
  const std::optional<std::string> packed = zstd_pack(raw);
  ASSERT_TRUE(packed);
  EXPECT_LT(packed->size(), raw.size() / 8);
  EXPECT_EQ(zstd_unpack(*packed, raw.size(), "VERTICES"), raw);
  EXPECT_EQ(zstd_pack(noise(100000, 1)), std::nullopt) << "noise does not shrink by 1/8";
  EXPECT_EQ(zstd_pack(""), std::nullopt);
  EXPECT_EQ(zstd_pack("abc"), std::nullopt);
}

TEST(PayloadPacking, ALyingRawSizeIsRefused) {
  const std::string raw = compressible(4096);
  const std::string packed = *zstd_pack(raw);
  try {
    zstd_unpack(packed, raw.size() - 1, "VERTICES");
    FAIL() << "a stream longer than declared was accepted";
  } catch (const ProtocolError& e) {
    EXPECT_EQ(e.reply(), Code::kBadPayload);
    EXPECT_STREQ(e.what(), "VERTICES: zstd payload unpacks to more than the declared 4095 bytes");
  }
  try {
    zstd_unpack(packed, raw.size() + 1, "VERTICES");
    FAIL() << "a stream shorter than declared was accepted";
  } catch (const ProtocolError& e) {
    EXPECT_STREQ(e.what(), "VERTICES: zstd payload unpacks to 4096 bytes, not the declared 4097");
  }
  // A bomb: 64 MiB of zeros in a few KiB, declared as 36 bytes, costs 36 bytes.
  const std::string bomb = *zstd_pack(std::string(size_t{64} << 20, '\0'));
  EXPECT_LT(bomb.size(), size_t{1} << 16);
  EXPECT_THROW(zstd_unpack(bomb, 36, "VERTICES"), ProtocolError);
}

TEST(PayloadPacking, CorruptStreamsAreRefusedOrBounded) {
  const std::string raw = compressible(3000);
  const std::string packed = *zstd_pack(raw);
  for (size_t cut = 0; cut < packed.size(); ++cut) {
    try {
      zstd_unpack(packed.substr(0, cut), raw.size(), "VERTICES");
      ADD_FAILURE() << "a stream cut at " << cut << " was accepted";
    } catch (const ProtocolError& e) {
      EXPECT_EQ(e.reply(), Code::kBadPayload);
    }
  }
  for (size_t i = 0; i < packed.size(); ++i) {
    for (const unsigned char flip : {0x01, 0x80, 0xff}) {
      std::string bad = packed;
      bad[i] = static_cast<char>(bad[i] ^ flip);
      expect_bounded(bad, raw.size());
    }
  }
  for (uint64_t seed = 0; seed < 200; ++seed) expect_bounded(noise(seed * 7 % 300, seed), 1000);
  try {
    zstd_unpack("not zstd at all", 10, "FACES");
    FAIL();
  } catch (const ProtocolError& e) {
    EXPECT_EQ(std::string(e.what()).rfind("FACES: zstd payload is corrupt (", 0), 0u) << e.what();
  }
}

}  // namespace
}  // namespace dtracer::protocol
