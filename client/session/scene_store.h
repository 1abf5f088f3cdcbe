// The scenes a client holds, by id (docs/protocol.md, 212 SCENE), so that a
// reconnect or a server restart with the same scene ships nothing but its id:
// - in memory, the scene it built last, with its Embree structures, for as
//   long as the process lives (dtracer_client --retry reconnects to it);
// - optionally on disk (--scene-cache DIR): each scene's messages as they
//   arrived, one file per id, at most max_bytes in all (the least recently
//   used go first). The clients of one machine may share the directory.
// A file is trusted only after it decodes, with every check of the wire, to
// exactly the id it is named by; any other is removed and the scene fetched.
#pragma once

#include <cstdint>
#include <filesystem>
#include <functional>
#include <memory>
#include <optional>
#include <string>

#include "core/protocol/scene_codec.h"
#include "core/render/trace_scene.h"

namespace dtracer {

// A scene and what a client derives from it, ready to render.
struct ReadyScene {
  ReadyScene(const EmbreeDevice& device, Scene s) : scene(std::move(s)), trace(device, scene) {}
  Scene scene;
  TraceScene trace;
};

class SceneStore {
 public:
  static constexpr uint64_t kDefaultMaxBytes = uint64_t{1} << 30;
  using Log = std::function<void(const std::string&)>;

  // No directory: memory only. `log` hears about files refused or not written.
  explicit SceneStore(std::filesystem::path directory = {}, uint64_t max_bytes = kDefaultMaxBytes,
                      Log log = {});

  // The scene kept in memory, if its id is `id`.
  std::shared_ptr<const ReadyScene> in_memory(const std::string& id) const;
  void keep(const std::string& id, std::shared_ptr<const ReadyScene> scene);

  // Disk: whether recordings are kept, and the scene of the file named `id`,
  // decoded under `limits` and verified (a file that fails is removed).
  bool records() const { return !directory_.empty(); }
  uint64_t max_bytes() const { return max_bytes_; }
  std::optional<Scene> from_disk(const std::string& id, const DecodeLimits& limits);
  // Writes the recording of scene `id` (its messages' wire bytes), then
  // removes the least recently used files until all fit in max_bytes.
  void record(const std::string& id, const std::string& recording);
  // Notes that scene `id` of `bytes` is not kept: it is larger than max_bytes.
  void too_large(const std::string& id, uint64_t bytes) const;

  std::filesystem::path file_of(const std::string& id) const;

 private:
  void evict_beyond_limit(const std::filesystem::path& keep);
  void note(const std::string& text) const;

  std::filesystem::path directory_;
  uint64_t max_bytes_;
  Log log_;
  std::string memory_id_;
  std::shared_ptr<const ReadyScene> memory_;
};

}  // namespace dtracer
