// "WxH" as the command lines write an image or block size, and the whole
// numbers in it, parsed once for every tool that takes one.
#pragma once

#include <charconv>
#include <cstdint>
#include <string_view>

namespace dtracer {

// Digits only, the whole text, that fit in 32 bits (no sign, no spaces).
// False leaves value unspecified.
inline bool parse_uint(std::string_view text, uint32_t& value) {
  const auto [end, error] = std::from_chars(text.data(), text.data() + text.size(), value);
  return error == std::errc() && end == text.data() + text.size() && !text.empty();
}

// Two positive such numbers, "x" between them; nothing else. False leaves
// width and height unspecified.
inline bool parse_size(std::string_view text, uint32_t& width, uint32_t& height) {
  const size_t x = text.find('x');
  return x != std::string_view::npos && parse_uint(text.substr(0, x), width) &&
         parse_uint(text.substr(x + 1), height) && width > 0 && height > 0;
}

}  // namespace dtracer
