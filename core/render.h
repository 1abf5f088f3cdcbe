// The render kernel's one entry point: a pure function of
// (scene, camera, block, parameters, seed) -> the block's linear radiance.
// No globals, clocks or I/O: any client renders any block to the same bits.
#pragma once

#include <cstdint>
#include <vector>

#include "core/block_grid.h"
#include "core/ray_packet.h"
#include "core/render_params.h"
#include "core/scene.h"
#include "core/trace_scene.h"

namespace dtracer {

struct BlockRadiance {
  std::vector<float> rgb;          // block pixels row-major, 3 floats each
  std::vector<uint32_t> samples;   // camera samples taken per pixel
};

// `stats`, if given, receives ray counts (and the rays, if it asks to record).
BlockRadiance render_block(const Scene& scene, const TraceScene& trace, const Block& block,
                           const RenderParams& params, TraceStats* stats = nullptr);

}  // namespace dtracer
