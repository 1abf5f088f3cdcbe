#include "core/render/render.h"

#include <algorithm>
#include <bit>

#include "core/adaptive/adaptive.h"
#include "core/frame/error_estimate.h"
#include "core/render/camera_packets.h"
#include "core/render/path_tracer.h"
#include "core/render/whitted.h"

namespace dtracer {

SampleSequence sample_sequence(const RenderParams& params) {
  // The error estimate reads the nets at P, P/2 and P/4: runs of P/4. And
  // runs divide spp: a part of a run would be a random part of its net.
  const uint32_t spp = std::max(params.spp, 1u);
  const int run_bits = std::min(static_cast<int>(std::bit_width(spp)) - 1 - 2,
                                static_cast<int>(std::countr_zero(spp)));
  return {params.seed,
          every_pixel_takes_spp(params) ? static_cast<uint32_t>(std::max(run_bits, 0)) : 0u};
}

void render_samples(const Scene& scene, const TraceScene& trace, const Block& block,
                    const RenderParams& params, std::span<const PixelSamples> work,
                    TraceStats& stats, const PacketVisitor& visit,
                    const std::function<bool()>& stop) {
  ScopedFlushDenormals flush_denormals;
  const CameraRays camera(params.camera, params.width, params.height);
  const SampleSequence sequence = sample_sequence(params);
  auto run = [&](auto&& integrator) {
    bool stopped = false;
    for_each_camera_packet(block, work, sequence, camera, [&](const CameraPacket& packet) {
      if (stopped || (stop && (stopped = stop()))) return;
      PacketRadiance radiance;
      radiance.fill(glm::vec3(0.0f));
      integrator.trace(packet, radiance);
      visit(packet, radiance);
    });
  };
  switch (params.algorithm) {
    case Algorithm::kRayTracing:
      run(WhittedIntegrator(scene, trace, params.depth, stats));
      break;
    case Algorithm::kPathTracing:
      run(PathTracer(scene, trace, params.bounces, params.roulette, stats));
      break;
  }
}

BlockRadiance render_block(const Scene& scene, const TraceScene& trace, const Block& block,
                           const RenderParams& params, TraceStats* stats,
                           const std::function<void()>& between_packets) {
  TraceStats local_stats;
  std::vector<PixelSamples> work(block.pixel_count());
  for (uint32_t i = 0; i < block.pixel_count(); ++i) work[i] = {i, 0, params.spp};
  std::vector<glm::vec3> sum(block.pixel_count(), glm::vec3(0.0f));
  // For the error estimate alone, which one sample a pixel (the Whitted
  // preview's frames) does not have.
  const bool estimates = params.spp >= 2;
  std::vector<PixelMoments> moments(estimates ? block.pixel_count() : 0);
  render_samples(
      scene, trace, block, params, work, stats != nullptr ? *stats : local_stats,
      [&](const CameraPacket& packet, const PacketRadiance& radiance) {
        for (int lane = 0; lane < packet.count; ++lane) {
          const uint32_t pixel = packet.pixel[lane];
          sum[pixel] += radiance[lane];
          if (estimates) moments[pixel].add(radiance[lane]);
        }
      },
      [&] {
        if (between_packets) between_packets();
        return false;
      });
  BlockRadiance out;
  out.rgb.resize(size_t{block.pixel_count()} * 3);
  out.samples.assign(block.pixel_count(), params.spp);
  const float inverse_spp = 1.0f / static_cast<float>(params.spp);
  for (uint32_t i = 0; i < block.pixel_count(); ++i) {
    out.rgb[3 * i + 0] = sum[i].x * inverse_spp;
    out.rgb[3 * i + 1] = sum[i].y * inverse_spp;
    out.rgb[3 * i + 2] = sum[i].z * inverse_spp;
  }
  out.variance = estimates ? variance_of_means(moments, block.width)
                           : std::vector<float>(block.pixel_count(), 0.0f);
  return out;
}

}  // namespace dtracer
