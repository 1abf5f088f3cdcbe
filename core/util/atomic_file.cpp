#include "core/util/atomic_file.h"

#include <string>
#include <system_error>

namespace dtracer {

void write_file_atomically(const std::filesystem::path& path,
                           const std::function<void(const std::filesystem::path&)>& write) {
  // Appended piece by piece: GCC 12 warns falsely (-Wrestrict) on "." + string.
  std::string name = ".";
  name += path.stem().string();
  name += ".partial";
  name += path.extension().string();
  const std::filesystem::path temporary = path.parent_path() / name;
  try {
    write(temporary);
  } catch (...) {
    std::error_code ignored;
    std::filesystem::remove(temporary, ignored);
    throw;
  }
  std::filesystem::rename(temporary, path);
}

}  // namespace dtracer
