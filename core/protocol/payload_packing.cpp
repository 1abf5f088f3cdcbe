#include "core/protocol/payload_packing.h"

#include <zstd.h>
#include <zstd_errors.h>

#include <memory>

#include "core/protocol/protocol.h"

namespace dtracer::protocol {

std::string_view packing_word(Packing packing) {
  return packing == Packing::kZstd ? "zstd" : "raw";
}

std::optional<Packing> packing_from_word(std::string_view word) {
  if (word == "raw") return Packing::kRaw;
  if (word == "zstd") return Packing::kZstd;
  return std::nullopt;
}

std::optional<std::string> zstd_pack(std::string_view raw) {
  std::string packed(ZSTD_compressBound(raw.size()), '\0');
  const size_t size =
      ZSTD_compress(packed.data(), packed.size(), raw.data(), raw.size(), kZstdLevel);
  if (ZSTD_isError(size)) return std::nullopt;
  if (size > raw.size() - raw.size() / 8) return std::nullopt;
  packed.resize(size);
  return packed;
}

std::string zstd_unpack(std::string_view packed, size_t raw_size, std::string_view what) {
  const std::unique_ptr<ZSTD_DCtx, size_t (*)(ZSTD_DCtx*)> context(ZSTD_createDCtx(),
                                                                   ZSTD_freeDCtx);
  if (!context) throw std::bad_alloc();
  std::string raw(raw_size, '\0');
  // The capacity is the declared size: a stream that holds more fails here
  // instead of writing past it.
  const size_t size =
      ZSTD_decompressDCtx(context.get(), raw.data(), raw.size(), packed.data(), packed.size());
  const std::string where(what);
  if (ZSTD_isError(size)) {
    const bool too_long = ZSTD_getErrorCode(size) == ZSTD_error_dstSize_tooSmall;
    throw ProtocolError(
        Code::kBadPayload,
        too_long ? where + ": zstd payload unpacks to more than the declared " +
                       std::to_string(raw_size) + " bytes"
                 : where + ": zstd payload is corrupt (" + ZSTD_getErrorName(size) + ")");
  }
  if (size != raw_size)
    throw ProtocolError(Code::kBadPayload, where + ": zstd payload unpacks to " +
                                               std::to_string(size) + " bytes, not the declared " +
                                               std::to_string(raw_size));
  return raw;
}

}  // namespace dtracer::protocol
