// Files that appear whole or not at all: a reader (the display, a resumed
// animation, a plot script) never sees half a file.
#pragma once

#include <filesystem>
#include <functional>

namespace dtracer {

// Calls write(temporary) with a hidden name beside `path` that keeps its
// extension (image libraries pick the format from it), then renames the
// temporary to `path`. If write throws, the temporary is removed and the
// exception goes on; `path` is untouched.
void write_file_atomically(const std::filesystem::path& path,
                           const std::function<void(const std::filesystem::path&)>& write);

}  // namespace dtracer
