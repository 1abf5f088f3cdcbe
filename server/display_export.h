// Saving what the display shows: the frame (through write_image, so the
// files are the headless farm's) and the whole window (glReadPixels -> PNG).
#pragma once

#include <filesystem>
#include <string>

#include "core/frame_image.h"
#include "core/image_io.h"

namespace dtracer {

struct ExportSettings {
  std::string name = "dtracer";  // the extension follows `format`
  ImageFormat format = ImageFormat::kPng;
};

// `name` with the extension of `format` (replacing any it had).
std::filesystem::path export_path(const ExportSettings& settings);

// write_image, after creating the file's directory.
void export_frame(const std::filesystem::path& path, const FrameImage& frame, float range);

// Reads the current framebuffer (call after drawing, before swapping) and
// writes it as an 8-bit RGB PNG, atomically (a reader never sees half a
// file). Needs a current OpenGL context.
void save_window_png(const std::filesystem::path& path, int framebuffer_width,
                     int framebuffer_height);

}  // namespace dtracer
