// What one frame is rendered with: everything the 300 RENDER line carries.
#pragma once

#include <cstdint>

#include "camera_ray.h"

namespace dtracer {

enum class Algorithm : uint8_t { kRayTracing, kPathTracing };

// Pilot sampling method (thesis "PSM"); only kOff (fixed spp) exists so far.
enum class PilotMethod : uint8_t { kOff };

struct RenderParams {
  uint32_t width = 320;
  uint32_t height = 240;
  uint32_t block_width = 32;
  uint32_t block_height = 32;
  Algorithm algorithm = Algorithm::kRayTracing;
  uint32_t depth = 5;     // Whitted branching depth D
  uint32_t spp = 1;       // samples per pixel (the maximum once adaptive)
  uint32_t bounces = 5;   // path tracing scattering events B
  PilotMethod pilot = PilotMethod::kOff;
  double confidence = 0.9999;  // CI level for adaptive stopping
  double time_limit = 0.0;     // seconds per frame, 0 = none
  uint64_t seed = 0;           // frame seed: same seed, same image
  CameraFrame camera;
};

}  // namespace dtracer
