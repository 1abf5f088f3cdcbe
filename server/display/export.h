// Saving what the display shows: the frame (through write_image, so the
// files are the headless farm's) and the whole window (glReadPixels -> PNG).
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "core/frame/frame_image.h"
#include "core/image/image_io.h"

namespace dtracer {

struct ExportSettings {
  std::string name = "dtracer";  // the extension follows `format`
  ImageFormat format = ImageFormat::kPng;
};

// `name` with the extension of `format` (replacing any it had).
std::filesystem::path export_path(const ExportSettings& settings);

// write_image, after creating the file's directory.
void export_frame(const std::filesystem::path& path, const FrameImage& frame, float range);

// The current framebuffer as 8-bit RGB rows from the top (call after drawing,
// before swapping). Needs a current OpenGL context.
std::vector<uint8_t> read_window_pixels(int framebuffer_width, int framebuffer_height);

// Writes RGB rows as a PNG, atomically (a reader never sees half a file).
void write_png(const std::filesystem::path& path, int width, int height,
               const std::vector<uint8_t>& rgb);

}  // namespace dtracer
