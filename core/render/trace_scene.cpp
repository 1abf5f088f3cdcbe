#include "core/render/trace_scene.h"

#include <xmmintrin.h>

#include <cstring>
#include <stdexcept>

namespace dtracer {

EmbreeDevice::EmbreeDevice(const std::string& isa) {
  const std::string config = "threads=1,set_affinity=0" + (isa.empty() ? "" : ",isa=" + isa);
  device_ = rtcNewDevice(config.c_str());
  if (device_ == nullptr) {
    throw std::runtime_error("Embree: cannot create a device: " +
                             std::to_string(static_cast<int>(rtcGetDeviceError(nullptr))));
  }
  rtcSetDeviceErrorFunction(device_, &EmbreeDevice::on_error, this);
}

EmbreeDevice::~EmbreeDevice() {
  rtcReleaseDevice(device_);
}

void EmbreeDevice::on_error(void* self, RTCError code, const char* message) {
  auto* device = static_cast<EmbreeDevice*>(self);
  device->last_error_ = "Embree error " + std::to_string(static_cast<int>(code)) + ": " +
                        (message != nullptr ? message : "");
}

void EmbreeDevice::throw_if_failed(const char* what) const {
  if (last_error_.empty() && rtcGetDeviceError(device_) == RTC_ERROR_NONE) return;
  std::string message = std::string(what) + ": " + last_error_;
  last_error_.clear();
  throw std::runtime_error(message);
}

TraceScene::TraceScene(const EmbreeDevice& device, const Scene& scene)
    : area_lights_(scene),
      light_selection_(scene, area_lights_),
      materials_(scene),
      faces_(scene, area_lights_) {
  scene_ = rtcNewScene(device.handle());
  // Robust traversal: rays through shared edges and vertices must not leak
  // (trace_scene_test.cpp shoots rays exactly there; without it 4 % of them
  // escape). The Plucker intersector it selects is what holds them and what
  // costs: 17-27 % of Embree's time on the path tracer's rays
  // (docs/performance.md).
  rtcSetSceneFlags(scene_, RTC_SCENE_FLAG_ROBUST);
  rtcSetSceneBuildQuality(scene_, RTC_BUILD_QUALITY_HIGH);

  RTCGeometry mesh = rtcNewGeometry(device.handle(), RTC_GEOMETRY_TYPE_TRIANGLE);
  // Embree-allocated buffers are padded for its 16-byte loads; a shared
  // buffer of packed vec3 would be read 4 bytes past its end.
  auto* vertices = static_cast<float*>(rtcSetNewGeometryBuffer(mesh, RTC_BUFFER_TYPE_VERTEX, 0,
                                                               RTC_FORMAT_FLOAT3, 3 * sizeof(float),
                                                               scene.vertices.size()));
  auto* indices = static_cast<unsigned*>(rtcSetNewGeometryBuffer(
      mesh, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3, 3 * sizeof(unsigned), scene.faces.size()));
  device.throw_if_failed("allocating the triangle buffers");
  // An empty scene has no arrays to copy (memcpy from their null data is undefined).
  if (!scene.faces.empty()) {
    std::memcpy(vertices, scene.vertices.data(), scene.vertices.size() * 3 * sizeof(float));
    std::memcpy(indices, scene.faces.data(), scene.faces.size() * 3 * sizeof(unsigned));
  }
  rtcCommitGeometry(mesh);
  rtcAttachGeometry(scene_, mesh);
  rtcReleaseGeometry(mesh);
  rtcCommitScene(scene_);
  device.throw_if_failed("building the acceleration structure");
}

TraceScene::~TraceScene() {
  rtcReleaseScene(scene_);
}

ScopedFlushDenormals::ScopedFlushDenormals() : saved_csr_(_mm_getcsr()) {
  constexpr unsigned kFlushToZero = 0x8000, kDenormalsAreZero = 0x0040;
  _mm_setcsr(saved_csr_ | kFlushToZero | kDenormalsAreZero);
}

ScopedFlushDenormals::~ScopedFlushDenormals() {
  _mm_setcsr(saved_csr_);
}

}  // namespace dtracer
