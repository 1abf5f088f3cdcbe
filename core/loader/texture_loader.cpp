#include "core/loader/texture_loader.h"

#include <OpenImageIO/imageio.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <map>

#include "core/util/srgb.h"

namespace dtracer {
namespace {

// Keeps textures within what the protocol's decoder accepts (its default
// DecodeLimits): larger maps are refused with a warning, not shipped.
constexpr uint32_t kMaxTextureSide = 16384;
constexpr uint64_t kMaxTextureTexels = 1ull << 24;

std::string lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return std::tolower(c); });
  return s;
}

std::string base_name(const std::string& name) {
  const size_t slash = name.find_last_of("/\\");
  return slash == std::string::npos ? name : name.substr(slash + 1);
}

// Texel i's channel c among `channels`: grey (and grey + alpha) maps repeat
// their one channel, alpha is dropped.
size_t channel_at(size_t texel, int c, int channels) {
  return texel * channels + std::min(c, channels < 3 ? 0 : c);
}

// An 8-bit map keeps its bytes: they are sRGB-encoded, and kSrgb8ToLinear
// decodes them exactly as the float path below would.
bool read_8bit(OIIO::ImageInput& in, Texture& texture) {
  const int channels = in.spec().nchannels;
  const size_t texels = size_t(texture.width) * texture.height;
  std::vector<uint8_t> pixels(texels * channels);
  if (!in.read_image(0, 0, 0, channels, OIIO::TypeDesc::UINT8, pixels.data())) return false;
  texture.srgb8.resize(texels * 3);
  for (size_t i = 0; i < texels; ++i)
    for (int c = 0; c < 3; ++c) texture.srgb8[i * 3 + c] = pixels[channel_at(i, c, channels)];
  return true;
}

// Deeper maps (16-bit, half, float; also 8-bit channels of mixed formats)
// become linear floats in [0, 1]; those tagged sRGB, and bytes, are decoded. (Values above 1 are
// clamped: a diffuse map is a reflectance.)
bool read_linear(OIIO::ImageInput& in, Texture& texture) {
  const OIIO::ImageSpec& spec = in.spec();
  const int channels = spec.nchannels;
  const size_t texels = size_t(texture.width) * texture.height;
  std::vector<float> pixels(texels * channels);
  if (!in.read_image(0, 0, 0, channels, OIIO::TypeDesc::FLOAT, pixels.data())) return false;
  const bool encoded = spec.format.basetype == OIIO::TypeDesc::UINT8 ||
                       spec.get_string_attribute("oiio:ColorSpace") == "sRGB";
  texture.rgb.resize(texels * 3);
  for (size_t i = 0; i < texels; ++i) {
    for (int c = 0; c < 3; ++c) {
      const float v = std::clamp(pixels[channel_at(i, c, channels)], 0.0f, 1.0f);
      texture.rgb[i * 3 + c] = encoded ? srgb_decode(v) : v;
    }
  }
  return true;
}

std::optional<Texture> read_texture(const std::filesystem::path& path, std::string& problem) {
  auto in = OIIO::ImageInput::open(path.string());
  if (!in) {
    problem = OIIO::geterror();
    return std::nullopt;
  }
  const OIIO::ImageSpec& spec = in->spec();
  if (spec.width <= 0 || spec.height <= 0 || uint32_t(spec.width) > kMaxTextureSide ||
      uint32_t(spec.height) > kMaxTextureSide ||
      uint64_t(spec.width) * uint64_t(spec.height) > kMaxTextureTexels) {
    problem = "size " + std::to_string(spec.width) + "x" + std::to_string(spec.height) +
              " is beyond the limit";
    return std::nullopt;
  }
  Texture texture;
  texture.file = path.filename().string();
  texture.width = static_cast<uint32_t>(spec.width);
  texture.height = static_cast<uint32_t>(spec.height);
  const bool is_8bit = spec.format == OIIO::TypeDesc::UINT8 && spec.channelformats.empty();
  const bool ok = is_8bit ? read_8bit(*in, texture) : read_linear(*in, texture);
  if (!ok) {
    problem = in->geterror();
    return std::nullopt;
  }
  return texture;
}

}  // namespace

std::optional<std::filesystem::path> find_file_ignoring_case(const std::filesystem::path& directory,
                                                             const std::string& name) {
  const std::string wanted = base_name(name);
  if (wanted.empty()) return std::nullopt;
  std::error_code error;
  if (std::filesystem::is_regular_file(directory / wanted, error)) return directory / wanted;
  const std::string wanted_lower = lower(wanted);
  for (const auto& entry : std::filesystem::directory_iterator(directory, error)) {
    if (entry.is_regular_file(error) && lower(entry.path().filename().string()) == wanted_lower) {
      return entry.path();
    }
  }
  return std::nullopt;
}

void load_textures(Scene& scene, const std::filesystem::path& model_directory, LoadReport& report) {
  std::map<std::string, int32_t> index_of;  // by file name as the 3DS file spells it
  for (Material& material : scene.materials) {
    material.texture = -1;
    if (material.texture_file.empty()) continue;
    auto known = index_of.find(material.texture_file);
    if (known == index_of.end()) {
      int32_t index = -1;
      const auto path = find_file_ignoring_case(model_directory, material.texture_file);
      std::string problem = "not found in " + model_directory.string();
      if (path) {
        if (auto texture = read_texture(*path, problem)) {
          index = static_cast<int32_t>(scene.textures.size());
          scene.textures.push_back(std::move(*texture));
        }
      }
      if (index < 0) {
        report.warnings.push_back("material '" + material.name + "': texture '" +
                                  material.texture_file + "': " + problem +
                                  "; rendering it untextured");
      }
      known = index_of.emplace(material.texture_file, index).first;
    }
    material.texture = known->second;
  }
  if (scene.textures.empty()) scene.texcoords.clear();  // nothing looks them up: ship none
}

}  // namespace dtracer
