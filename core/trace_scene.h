// Embree in one RAII place: a single-threaded device and the scene's
// triangles committed to it. Clients build one per INIT; kernels only read it.
#pragma once

#include <memory>
#include <string>

#include <embree3/rtcore.h>

#include "core/scene.h"

namespace dtracer {

// One device per process is plenty; `threads=1` because a client is
// single-threaded by design (the farm scales by clients, not threads).
class EmbreeDevice {
 public:
  EmbreeDevice();
  ~EmbreeDevice();
  EmbreeDevice(const EmbreeDevice&) = delete;
  EmbreeDevice& operator=(const EmbreeDevice&) = delete;

  RTCDevice handle() const { return device_; }
  // Throws std::runtime_error with Embree's message if an error was reported.
  void throw_if_failed(const char* what) const;

 private:
  static void on_error(void* self, RTCError code, const char* message);
  RTCDevice device_ = nullptr;
  mutable std::string last_error_;
};

class TraceScene {
 public:
  TraceScene(const EmbreeDevice& device, const Scene& scene);
  ~TraceScene();
  TraceScene(const TraceScene&) = delete;
  TraceScene& operator=(const TraceScene&) = delete;

  RTCScene handle() const { return scene_; }

 private:
  RTCScene scene_ = nullptr;
};

// Flushes denormals to zero for the current thread while alive (Embree's
// recommendation: denormal arithmetic is slow and never needed here).
class ScopedFlushDenormals {
 public:
  ScopedFlushDenormals();
  ~ScopedFlushDenormals();

 private:
  unsigned int saved_csr_;
};

}  // namespace dtracer
