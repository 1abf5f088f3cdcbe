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

// The sequence a frame's samples take. A frame whose pixels all take exactly
// spp samples (no adaptive stop, no time limit) shuffles its samples within
// runs of a quarter of spp (rounded down to a power of two, and to one that
// divides spp): its first spp/4 and spp/2 samples stay nets, as the error
// estimate's doublings need (core/frame/error_estimate.h), and no pair of
// samples is partnered in every dimension pair. Any other frame keeps
// Burley's shuffle, whose every prefix of 2^k samples is a net.
SampleSequence sample_sequence(const RenderParams& params);

// Renders the given camera samples of `block` and hands each packet's
// radiance to `visit(packet, radiance)` (lane i of [0, packet.count): the
// sample packet.sample[i] of block pixel packet.pixel[i]), in a fixed order:
// every pixel's samples arrive in increasing sample index. One call per
// packet, not per sample: per sample it was 1.6 % of a glossy frame.
using PacketVisitor = std::function<void(const CameraPacket&, const PacketRadiance&)>;
// `stop`, if given, is asked before each packet: true ends the work there
// (a time limit; samples not taken are simply not visited).
void render_samples(const Scene& scene, const TraceScene& trace, const Block& block,
                    const RenderParams& params, std::span<const PixelSamples> work,
                    TraceStats& stats, const PacketVisitor& visit,
                    const std::function<bool()>& stop = {});

// Every pixel's samples [0, spp), averaged. `between_packets`, if given, is
// called before each packet (a client's heartbeat during a long block). `stats`, if given, receives ray counts (and the rays, if it asks to record).
BlockRadiance render_block(const Scene& scene, const TraceScene& trace, const Block& block,
                           const RenderParams& params, TraceStats* stats = nullptr,
                           const std::function<void()>& between_packets = {});

}  // namespace dtracer
