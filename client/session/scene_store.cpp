#include "client/session/scene_store.h"

#include <unistd.h>

#include <algorithm>
#include <fstream>
#include <sstream>
#include <system_error>
#include <vector>

namespace dtracer {
namespace {

namespace fs = std::filesystem;

constexpr const char* kExtension = ".scene";

std::optional<std::string> read_whole(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return std::nullopt;
  std::ostringstream bytes;
  bytes << in.rdbuf();
  if (in.bad()) return std::nullopt;
  return std::move(bytes).str();
}

}  // namespace

SceneStore::SceneStore(fs::path directory, uint64_t max_bytes, Log log)
    : directory_(std::move(directory)), max_bytes_(max_bytes), log_(std::move(log)) {}

std::shared_ptr<const ReadyScene> SceneStore::in_memory(const std::string& id) const {
  return id == memory_id_ ? memory_ : nullptr;
}

void SceneStore::keep(const std::string& id, std::shared_ptr<const ReadyScene> scene) {
  memory_id_ = id;
  memory_ = std::move(scene);
}

fs::path SceneStore::file_of(const std::string& id) const {
  return directory_ / (id + kExtension);
}

std::optional<Scene> SceneStore::from_disk(const std::string& id, const DecodeLimits& limits) {
  if (!records()) return std::nullopt;
  const fs::path path = file_of(id);
  std::error_code error;
  if (!fs::exists(path, error)) return std::nullopt;
  std::string problem;
  if (std::optional<std::string> bytes = read_whole(path)) {
    try {
      DecodedScene decoded = decode_scene_recording(*bytes, limits);
      if (decoded.id == id) {
        fs::last_write_time(path, fs::file_time_type::clock::now(), error);  // recently used
        return std::move(decoded.scene);
      }
      problem = "its contents have id " + decoded.id;
    } catch (const InputError& e) {
      problem = e.what();
    }
  } else {
    problem = "it cannot be read";
  }
  note("scene cache: " + path.string() + " is not scene " + id + " (" + problem +
       "); removed it, receiving the scene");
  fs::remove(path, error);
  return std::nullopt;
}

void SceneStore::record(const std::string& id, const std::string& recording) {
  if (!records()) return;
  if (recording.size() > max_bytes_) return too_large(id, recording.size());
  const fs::path path = file_of(id);
  // Named by process: the clients of a machine may share the directory.
  const fs::path partial = directory_ / ("." + id + "." + std::to_string(getpid()) + ".partial");
  std::error_code error;
  fs::create_directories(directory_, error);
  {
    std::ofstream out(partial, std::ios::binary | std::ios::trunc);
    out.write(recording.data(), static_cast<std::streamsize>(recording.size()));
    out.close();
    if (!out) {
      note("scene cache: cannot write " + partial.string() + "; scene " + id + " not kept");
      fs::remove(partial, error);
      return;
    }
  }
  fs::rename(partial, path, error);
  if (error) {
    note("scene cache: cannot rename " + partial.string() + ": " + error.message());
    fs::remove(partial, error);
    return;
  }
  evict_beyond_limit(path);
}

void SceneStore::too_large(const std::string& id, uint64_t bytes) const {
  note("scene cache: scene " + id + " (" + std::to_string(bytes) +
       " bytes or more) is larger than the cache (" + std::to_string(max_bytes_) +
       " bytes); not kept");
}

void SceneStore::evict_beyond_limit(const fs::path& keep) {
  struct Entry {
    fs::path path;
    fs::file_time_type used;
    uint64_t bytes;
  };
  std::vector<Entry> entries;
  uint64_t total = 0;
  std::error_code error;
  for (const fs::directory_entry& entry : fs::directory_iterator(directory_, error)) {
    std::error_code ignored;
    if (entry.path().extension() != kExtension || !entry.is_regular_file(ignored)) continue;
    const uint64_t bytes = entry.file_size(ignored);
    entries.push_back({entry.path(), entry.last_write_time(ignored), bytes});
    total += bytes;
  }
  std::sort(entries.begin(), entries.end(),
            [](const Entry& a, const Entry& b) { return a.used < b.used; });
  for (const Entry& entry : entries) {
    if (total <= max_bytes_) break;
    if (entry.path == keep) continue;
    std::error_code ignored;
    fs::remove(entry.path, ignored);  // gone either way: another client may have removed it
    total -= entry.bytes;
  }
}

void SceneStore::note(const std::string& text) const {
  if (log_) log_(text);
}

}  // namespace dtracer
