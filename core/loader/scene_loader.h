// Loading a scene: a 3DS file (through assimp), an optional config file in the
// thesis grammar (scene_config.h), then finalize_scene (scene_validate.h). SCENE-CONVENTIONS.md is
// the contract; what it leaves to the project is decided and documented here.
//
// What a 3DS file becomes:
// - Space: the file's own world coordinates (+Z up). assimp's 3DS importer puts
//   its Z-up -> Y-up rotation (and 1 / master scale) on the root node; node
//   transforms are taken below the root, so that geometry, cameras and lights
//   agree.
// - Placement: a mesh no keyframer track animates keeps the world-space
//   vertices the file stores (assimp's keyframer reading moves some: pivots,
//   zero-axis rotation keys); further keyframer instances of it are placed by
//   assimp's node transforms relative to the first copy. An animated object is
//   shown as assimp places it at frame 0, with a warning if that is not where
//   the file stores it.
// - Objects: one Object per placed copy of a 3DS mesh (keyframer instances give
//   several objects of the same name), its faces contiguous. Every placed copy
//   gets its own vertices; vertices are shared only within one object.
// - Names of objects, materials, cameras and lights are the file's, with
//   trailing spaces removed (3DS exporters pad names, e.g. "LEMCHROME " in
//   celestia/apollo, and a config line cannot carry trailing spaces). Duplicate
//   names are kept; the config addresses all elements of a name at once.
// - Materials: kd = 3DS diffuse colour; ks = 3DS specular colour x shininess
//   strength (0xA041 percentage / 100); n = 1.28 x glossiness percentage
//   (0xA040, 0..100 -> 0..128, the OpenGL GL_SHININESS scale; the shared scenes
//   were written with it: n = 10, 60, 100 are stored as 8, 47, 78). A material
//   without a glossiness chunk keeps n = 1. Faces without a material get
//   assimp's default material "%%%DEFAULT" (kd = 0.3 grey). Diffuse map names
//   are kept in Material::texture_file; load_scene then loads the images
//   (texture_loader.h).
// - Shading: faces in smoothing group 0 are flat (geometric normal); faces with
//   a group share area-weighted vertex normals with the faces of the same
//   object that touch the same position and share a group bit.
//   vertex_normals / face_smooth stay empty when no face is smooth, texcoords
//   stay empty unless some material has a texture (UVs as stored, without the
//   3DS map scale/offset/rotation).
// - Point lights: 3DS omni lights. Intensity I (W/sr) = the light's colour x
//   its multiplier, channel by channel (3DS colours carry no unit: a file that
//   wants physical values stores them directly, as the shared scenes do, or the
//   config sets them with MODIFY LIGHT color=). Spot lights are left out with a
//   warning.
// - Cameras: 3DS cameras, position and target as stored, up +Z, horizontal FOV
//   2 atan(18 / lens mm). Roll is not supported (warning if non-zero). The
//   first 3DS camera is active until the config names one.
// - Degenerate faces (zero area or non-finite normal) are dropped with one
//   warning giving their count.
//
// Not thread-safe: assimp's DefaultLogger, which load_3ds listens to during the
// import, is process-wide.
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

#include "core/scene/camera_ray.h"
#include "core/scene/load_report.h"
#include "core/scene/scene.h"

namespace dtracer {

// Reads a 3DS file: geometry, materials, point lights, cameras, objects.
// assimp's own warnings and errors end up in report.warnings, prefixed with the
// file name. Throws InputError("<file>: <problem>") if the file cannot be used.
Scene load_3ds(const std::filesystem::path& model, LoadReport& report);

// load_3ds, then apply_config_file if config is not null, then finalize_scene,
// then load_textures (the diffuse maps found beside the model).
Scene load_scene(const std::filesystem::path& model, const std::filesystem::path* config,
                 LoadReport& report);

// The camera a frame starts from: the active camera (a horizontal FOV becomes
// vertical with aspect width / height), or without one a camera that frames the
// bounding box of the vertices: looking at its centre from the -Y side, 30
// degrees above the horizon, up +Z, vertical FOV 45 degrees, at the distance
// where the bounding sphere fits both the vertical and the horizontal FOV.
CameraView initial_camera(const Scene& scene, uint32_t width, uint32_t height);

}  // namespace dtracer
