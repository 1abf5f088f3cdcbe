#include "server/display/export.h"

#include <OpenImageIO/imageio.h>

#include <algorithm>
#include <stdexcept>
#include <vector>

#include "core/util/atomic_file.h"
#include "server/display/gl.h"

namespace dtracer {

std::filesystem::path export_path(const ExportSettings& settings) {
  std::filesystem::path path(settings.name.empty() ? "dtracer" : settings.name);
  switch (settings.format) {
    case ImageFormat::kBmp:
      return path.replace_extension(".bmp");
    case ImageFormat::kExr:
      return path.replace_extension(".exr");
    case ImageFormat::kPng:
      break;
  }
  return path.replace_extension(".png");
}

void export_frame(const std::filesystem::path& path, const FrameImage& frame, float range) {
  if (path.has_parent_path()) std::filesystem::create_directories(path.parent_path());
  write_image(path, frame, range);
}

std::vector<uint8_t> read_window_pixels(int width, int height) {
  std::vector<uint8_t> pixels(size_t(width) * height * 3);
  glPixelStorei(GL_PACK_ALIGNMENT, 1);
  glReadBuffer(GL_BACK);
  glReadPixels(0, 0, width, height, GL_RGB, GL_UNSIGNED_BYTE, pixels.data());
  // OpenGL's rows start at the bottom; images start at the top.
  const size_t row = size_t(width) * 3;
  std::vector<uint8_t> flipped(pixels.size());
  for (int y = 0; y < height; ++y) {
    std::copy_n(pixels.begin() + (height - 1 - y) * row, row, flipped.begin() + y * row);
  }
  return flipped;
}

void write_png(const std::filesystem::path& path, int width, int height,
               const std::vector<uint8_t>& rgb) {
  if (path.has_parent_path()) std::filesystem::create_directories(path.parent_path());
  write_file_atomically(path, [&](const std::filesystem::path& temporary) {
    auto out = OIIO::ImageOutput::create("png");
    const OIIO::ImageSpec spec(width, height, 3, OIIO::TypeDesc::UINT8);
    if (!out || !out->open(temporary.string(), spec) ||
        !out->write_image(OIIO::TypeDesc::UINT8, rgb.data()) || !out->close()) {
      throw std::runtime_error(path.string() + ": " + (out ? out->geterror() : OIIO::geterror()));
    }
  });
}

}  // namespace dtracer
