#include "core/render.h"

#include "core/camera_packets.h"
#include "core/path_tracer.h"
#include "core/whitted.h"

namespace dtracer {

BlockRadiance render_block(const Scene& scene, const TraceScene& trace, const Block& block,
                           const RenderParams& params, TraceStats* stats) {
  ScopedFlushDenormals flush_denormals;
  TraceStats local_stats;
  TraceStats& counts = stats != nullptr ? *stats : local_stats;
  const CameraRays camera(params.camera, params.width, params.height);
  std::vector<glm::vec3> sum(block.pixel_count(), glm::vec3(0.0f));
  switch (params.algorithm) {
    case Algorithm::kRayTracing: {
      WhittedIntegrator integrator(scene, trace, params.depth, counts);
      for_each_camera_packet(block, params.spp, params.seed, camera,
                             [&](const CameraPacket& packet) { integrator.trace(packet, sum); });
      break;
    }
    case Algorithm::kPathTracing: {
      const AreaLights lights(scene);
      const PathTracer integrator(scene, trace, lights, params.bounces, counts);
      for_each_camera_packet(block, params.spp, params.seed, camera,
                             [&](const CameraPacket& packet) { integrator.trace(packet, sum); });
      break;
    }
  }
  BlockRadiance out;
  out.rgb.resize(size_t{block.pixel_count()} * 3);
  out.samples.assign(block.pixel_count(), params.spp);
  const float inverse_spp = 1.0f / static_cast<float>(params.spp);
  for (uint32_t i = 0; i < block.pixel_count(); ++i) {
    out.rgb[3 * i + 0] = sum[i].x * inverse_spp;
    out.rgb[3 * i + 1] = sum[i].y * inverse_spp;
    out.rgb[3 * i + 2] = sum[i].z * inverse_spp;
  }
  return out;
}

}  // namespace dtracer
