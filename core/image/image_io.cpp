#include "core/image/image_io.h"

#include <OpenImageIO/imageio.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <stdexcept>

#include "core/util/atomic_file.h"
#include "core/util/error.h"
#include "core/util/srgb.h"

namespace dtracer {

ImageFormat image_format_for(const std::filesystem::path& path) {
  std::string extension = path.extension().string();
  std::transform(extension.begin(), extension.end(), extension.begin(),
                 [](unsigned char c) { return std::tolower(c); });
  if (extension == ".exr") return ImageFormat::kExr;
  if (extension == ".png") return ImageFormat::kPng;
  if (extension == ".bmp") return ImageFormat::kBmp;
  throw InputError(path.string() + ": unknown image format '" + extension +
                   "' (use .exr, .png or .bmp)");
}

uint8_t display_value(float radiance, float range) {
  return srgb8_code(display_fraction(radiance, range));
}

std::vector<uint8_t> display_rgb8(const FrameImage& frame, float range) {
  std::vector<uint8_t> out(frame.rgb().size());
  srgb8_table().display_codes(frame.rgb().data(), out.size(), range, out.data());
  return out;
}

namespace {

void write_with_oiio(const std::filesystem::path& path, const OIIO::ImageSpec& spec,
                     const void* pixels) {
  write_file_atomically(path, [&](const std::filesystem::path& temporary) {
    auto out = OIIO::ImageOutput::create(path.string());
    if (!out) throw std::runtime_error(path.string() + ": " + OIIO::geterror());
    if (!out->open(temporary.string(), spec) || !out->write_image(spec.format, pixels) ||
        !out->close()) {
      throw std::runtime_error(path.string() + ": " + out->geterror());
    }
  });
}

void write_exr(const std::filesystem::path& path, const FrameImage& frame) {
  OIIO::ImageSpec spec(static_cast<int>(frame.width()), static_cast<int>(frame.height()), 5,
                       OIIO::TypeDesc::FLOAT);
  spec.channelnames = {"R", "G", "B", "spp", "variance"};
  spec.attribute("compression", "zip");
  // What the variance channel holds, for whoever opens the file (exrheader, oiiotool --info -v).
  spec.attribute("dtracer:variance",
                 "estimated variance of the pixel's mean, summed over R, G, B "
                 "(E|pixel - truth|^2; mean over pixels = MSE); 0 where spp < 2");
  if (const double rmse = frame.estimated_rmse(); std::isfinite(rmse))
    spec.attribute("dtracer:estimatedRMSE", static_cast<float>(rmse));
  std::vector<float> pixels(size_t{frame.width()} * frame.height() * 5);
  for (size_t i = 0; i < frame.samples().size(); ++i) {
    std::copy_n(frame.rgb().begin() + 3 * i, 3, pixels.begin() + 5 * i);
    pixels[5 * i + 3] = static_cast<float>(frame.samples()[i]);
    pixels[5 * i + 4] = frame.variance()[i];
  }
  write_with_oiio(path, spec, pixels.data());
}

}  // namespace

void write_image(const std::filesystem::path& path, const FrameImage& frame, float range) {
  if (image_format_for(path) == ImageFormat::kExr) return write_exr(path, frame);
  OIIO::ImageSpec spec(static_cast<int>(frame.width()), static_cast<int>(frame.height()), 3,
                       OIIO::TypeDesc::UINT8);
  const std::vector<uint8_t> pixels = display_rgb8(frame, range);
  write_with_oiio(path, spec, pixels.data());
}

FrameImage read_linear_image(const std::filesystem::path& path) {
  auto in = OIIO::ImageInput::open(path.string());
  if (!in) throw InputError(path.string() + ": " + OIIO::geterror());
  const OIIO::ImageSpec& spec = in->spec();
  if (spec.nchannels < 3) throw InputError(path.string() + ": needs at least 3 channels");
  std::vector<float> pixels(size_t(spec.width) * spec.height * spec.nchannels);
  if (!in->read_image(0, 0, 0, spec.nchannels, OIIO::TypeDesc::FLOAT, pixels.data())) {
    throw InputError(path.string() + ": " + in->geterror());
  }
  FrameImage frame(spec.width, spec.height);
  BlockRadiance all;
  all.rgb.resize(size_t(spec.width) * spec.height * 3);
  all.samples.assign(size_t(spec.width) * spec.height, 0);
  const int spp_channel = spec.channelindex("spp");
  const int variance_channel = spec.channelindex("variance");
  if (variance_channel >= 0) all.variance.assign(all.samples.size(), 0.0f);
  for (size_t i = 0; i < all.samples.size(); ++i) {
    std::copy_n(pixels.begin() + i * spec.nchannels, 3, all.rgb.begin() + 3 * i);
    if (spp_channel >= 0)
      all.samples[i] = static_cast<uint32_t>(pixels[i * spec.nchannels + spp_channel]);
    if (variance_channel >= 0) all.variance[i] = pixels[i * spec.nchannels + variance_channel];
  }
  Block whole{0, 0, 0, static_cast<uint32_t>(spec.width), static_cast<uint32_t>(spec.height)};
  frame.set_block(whole, all);
  return frame;
}

}  // namespace dtracer
