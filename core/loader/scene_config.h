// The thesis config grammar (SCENE-CONVENTIONS.md, "Inputs"):
//
//   CREATE|MODIFY <ws> CAMERA|LIGHT|MATERIAL|AREALIGHT
//   name=<string>
//   <attribute>=<value>
//   ...
//   <a blank line, the next CREATE/MODIFY or the end of the text ends the object>
//
// Details this implementation decides:
// - Lines may end in LF or CR LF. Leading and trailing whitespace of a line is
//   ignored, and so is whitespace around '=' and a UTF-8 byte order mark.
// - A line whose first non-blank character is '#' is a comment. It does not end
//   an object (only a blank line does). There are no comments after a value.
// - Keywords are upper case, attribute names lower case, as in the grammar.
// - name= appears exactly once per object, anywhere in it; every attribute at
//   most once. Numbers are decimal floats separated by whitespace.
// - Attributes (value ranges in brackets):
//     CAMERA    position=x y z, target=x y z, fov=deg (vertical, (0, 180)),
//               up=x y z (not zero, not along the view direction)
//     LIGHT     position=x y z, color=r g b (W/sr, >= 0)
//     MATERIAL  diffuse=r g b (>= 0), specular=r g b (>= 0), exponent=n (>= 0),
//               reflection=r ([0, 1]), refraction=t ([0, 1], r + t <= 1),
//               ior=eta (> 0)
//     AREALIGHT intensity=P (total power, >= 0); name= names an object, and
//               every object of that name emits.
// - CREATE needs a name no element of that kind has yet; CREATE CAMERA needs
//   position and target, CREATE LIGHT position and color, CREATE AREALIGHT
//   intensity. A new camera starts with up +Z and fov 45, a new material with
//   the defaults of Material.
// - MODIFY changes every element of that kind and name (3DS names can repeat).
// - The active camera is the last one the config names (by CREATE or MODIFY).
// - An object is checked as a whole when it ends; nothing is changed by an
//   object that has an error.
// Every error throws InputError("<file>:<line>: <problem>").
#pragma once

#include <filesystem>
#include <string>
#include <string_view>

#include "core/scene/scene.h"

namespace dtracer {

// Applies config text to a loaded scene. file_name is used in error messages.
void apply_config(Scene& scene, std::string_view text, const std::string& file_name);

// Reads the file and applies it; InputError("<file>: ...") if it cannot be read.
void apply_config_file(Scene& scene, const std::filesystem::path& config);

}  // namespace dtracer
