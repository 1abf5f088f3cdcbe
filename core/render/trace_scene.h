// Embree in one RAII place: a single-threaded device and the scene's
// triangles committed to it. Clients build one per INIT; kernels only read it.
#pragma once

#include <embree3/rtcore.h>

#include <memory>
#include <string>

#include "core/render/area_lights.h"
#include "core/render/face_table.h"
#include "core/render/light_selection.h"
#include "core/render/material_table.h"
#include "core/scene/scene.h"

namespace dtracer {

// One device per process is plenty; `threads=1` because a client is
// single-threaded by design (the farm scales by clients, not threads).
// Embree traces with the best kernels the CPU has (its AVX-512 ones where
// there are, whose hits differ from the AVX2 ones' in the last bits: float
// noise, measured in docs/performance.md); `isa` ("avx2", "avx512") names
// others, for comparing them.
class EmbreeDevice {
 public:
  EmbreeDevice() : EmbreeDevice(std::string{}) {}
  explicit EmbreeDevice(const std::string& isa);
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

// Everything a client derives from a scene before rendering: the Embree BVH
// of its triangles, the area lights' sampling tables, the light selection and
// the material table.
class TraceScene {
 public:
  TraceScene(const EmbreeDevice& device, const Scene& scene);
  ~TraceScene();
  TraceScene(const TraceScene&) = delete;
  TraceScene& operator=(const TraceScene&) = delete;

  RTCScene handle() const { return scene_; }
  const AreaLights& area_lights() const { return area_lights_; }
  const LightSelection& light_selection() const { return light_selection_; }
  const MaterialTable& materials() const { return materials_; }
  const FaceTable& faces() const { return faces_; }

 private:
  RTCScene scene_ = nullptr;
  AreaLights area_lights_;
  LightSelection light_selection_;
  MaterialTable materials_;
  FaceTable faces_;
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
