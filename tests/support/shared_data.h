// The project's shared data (the scene contract, real-world 3DS files): one
// setting, CMake's DTRACER_SHARED_DIR (default: ../shared beside the
// repository), read here only. A fresh clone has none: callers skip.
#pragma once

#include <filesystem>
#include <optional>

namespace dtracer {

// `relative` inside the shared data, if it is there.
inline std::optional<std::filesystem::path> shared_data(const std::filesystem::path& relative) {
  const std::filesystem::path path = std::filesystem::path(DTRACER_SHARED_DIR) / relative;
  if (!std::filesystem::exists(path)) return std::nullopt;
  return path;
}

}  // namespace dtracer
