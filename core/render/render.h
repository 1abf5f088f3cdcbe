// The render kernel's one entry point: a pure function of
// (scene, camera, block, parameters, seed) -> the block's linear radiance.
// No globals, clocks or I/O: any client renders any block to the same bits.
#pragma once

#include <cstdint>
#include <functional>
#include <span>
#include <vector>

#include "core/frame/block_grid.h"
#include "core/frame/block_radiance.h"
#include "core/frame/render_params.h"
#include "core/render/camera_packets.h"
#include "core/render/ray_packet.h"
#include "core/render/trace_scene.h"
#include "core/scene/scene.h"

namespace dtracer {

// Renders the given camera samples of `block` and hands each sample's
// radiance to `visit(pixel, sample, radiance)`, in a fixed order: every
// pixel's samples arrive in increasing sample index.
using SampleVisitor = std::function<void(uint32_t pixel, uint32_t sample, const glm::vec3&)>;
// `stop`, if given, is asked before each packet: true ends the work there
// (a time limit; samples not taken are simply not visited).
void render_samples(const Scene& scene, const TraceScene& trace, const Block& block,
                    const RenderParams& params, std::span<const PixelSamples> work,
                    TraceStats& stats, const SampleVisitor& visit,
                    const std::function<bool()>& stop = {});

// Every pixel's samples [0, spp), averaged. `between_packets`, if given, is
// called before each packet (a client's heartbeat during a long block). `stats`, if given, receives ray counts (and the rays, if it asks to record).
BlockRadiance render_block(const Scene& scene, const TraceScene& trace, const Block& block,
                           const RenderParams& params, TraceStats* stats = nullptr,
                           const std::function<void()>& between_packets = {});

}  // namespace dtracer
