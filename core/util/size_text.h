// "WxH" as the command lines write an image or block size, parsed once for
// every tool that takes one.
#pragma once

#include <charconv>
#include <cstdint>
#include <string_view>

namespace dtracer {

// Two positive numbers that fit in 32 bits, "x" between them; nothing else
// (no sign, no spaces). False leaves width and height unspecified.
inline bool parse_size(std::string_view text, uint32_t& width, uint32_t& height) {
  const auto whole = [](std::string_view digits, uint32_t& value) {
    const auto [end, error] = std::from_chars(digits.data(), digits.data() + digits.size(), value);
    return error == std::errc() && end == digits.data() + digits.size() && !digits.empty();
  };
  const size_t x = text.find('x');
  return x != std::string_view::npos && whole(text.substr(0, x), width) &&
         whole(text.substr(x + 1), height) && width > 0 && height > 0;
}

}  // namespace dtracer
