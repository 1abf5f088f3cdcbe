// SHA-256 (FIPS 180-4) through OpenSSL's libcrypto, which uses the CPU's SHA
// instructions where there are any. It names a scene by its content: the
// server announces the hash of what it is about to send, and a client that
// already holds a scene with that hash (in memory, or in its cache directory)
// need not receive it again (docs/protocol.md, 212 SCENE).
#pragma once

#include <memory>
#include <string>
#include <string_view>

namespace dtracer {

class Sha256 {
 public:
  Sha256();
  ~Sha256();
  Sha256(Sha256&&) noexcept;
  Sha256& operator=(Sha256&&) noexcept;

  void update(std::string_view bytes);
  // The digest of everything updated so far as 64 lowercase hex digits; the
  // hasher starts over afterwards.
  std::string hex_digest();

 private:
  struct Context;
  std::unique_ptr<Context> context_;
};

// True for 64 lowercase hex digits: the form hex_digest() gives.
bool is_sha256_hex(std::string_view text);

}  // namespace dtracer
