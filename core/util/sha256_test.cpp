#include "core/util/sha256.h"

#include <gtest/gtest.h>

#include <string>

namespace dtracer {
namespace {

// FIPS 180-4 example values (NIST CSRC, SHA256.pdf).
TEST(Sha256, KnownDigests) {
  Sha256 hash;
  EXPECT_EQ(hash.hex_digest(), "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855");
  hash.update("abc");
  EXPECT_EQ(hash.hex_digest(), "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
  // Split updates give the digest of the concatenation; the hasher started over.
  hash.update("abcdbcdecdefdefgefghfghighij");
  hash.update("hijkijkljklmklmnlmnomnopnopq");
  EXPECT_EQ(hash.hex_digest(), "248d6a61d20638b8e5c026930c3e6039a33ce45964ff2167f6ecedd419db06c1");
}

TEST(Sha256, HexForm) {
  Sha256 hash;
  EXPECT_TRUE(is_sha256_hex(hash.hex_digest()));
  EXPECT_FALSE(is_sha256_hex(std::string(63, 'a')));
  EXPECT_FALSE(is_sha256_hex(std::string(64, 'A')));  // lowercase only: one spelling per id
  EXPECT_FALSE(is_sha256_hex(std::string(63, 'a') + "g"));
}

}  // namespace
}  // namespace dtracer
