// Diffuse maps named by 3DS materials, read with OpenImageIO from beside the
// model. Real 3DS files name maps in another case than the file on disk
// (KAMEN.JPG for KAMEN.jpg) and sometimes with a DOS path: both are handled.
#pragma once

#include <filesystem>
#include <optional>
#include <string>

#include "core/scene/load_report.h"
#include "core/scene/scene.h"

namespace dtracer {

// `name` (its last path component, either slash) in `directory`, matched
// exactly first and then ignoring ASCII case.
std::optional<std::filesystem::path> find_file_ignoring_case(const std::filesystem::path& directory,
                                                             const std::string& name);

// Loads each distinct map once into scene.textures and points materials at
// it. A missing or unreadable map is a warning; that material keeps its kd.
// 8-bit maps keep their sRGB-encoded bytes (Texture::srgb8, decoded at lookup);
// maps of more bits per channel become linear floats (Texture::rgb).
void load_textures(Scene& scene, const std::filesystem::path& model_directory, LoadReport& report);

}  // namespace dtracer
