// Writing frames: EXR holds linear radiance, the per-pixel sample count as
// channel `spp` and the estimated variance of the pixel's mean, summed over
// R, G, B, as channel `variance` (core/frame/error_estimate.h: its mean over
// pixels is the estimated MSE, and the header's dtracer:estimatedRMSE the
// root of that); BMP and PNG hold the display mapping clamp(L / range) with
// the sRGB transfer curve, 8 bits.
#pragma once

#include <cstdint>
#include <filesystem>
#include <vector>

#include "core/frame/frame_image.h"

namespace dtracer {

enum class ImageFormat { kExr, kPng, kBmp };

// From the file extension (case-insensitive); throws InputError otherwise.
ImageFormat image_format_for(const std::filesystem::path& path);

uint8_t display_value(float radiance, float range);  // clamp(L/range) -> sRGB 8 bits
std::vector<uint8_t> display_rgb8(const FrameImage& frame, float range);

// Throws std::runtime_error naming the file and OIIO's message on failure.
void write_image(const std::filesystem::path& path, const FrameImage& frame, float range);

// Linear RGB of an EXR (or any OIIO-readable image), with its spp and
// variance channels where it has them, for tests and references.
FrameImage read_linear_image(const std::filesystem::path& path);

}  // namespace dtracer
