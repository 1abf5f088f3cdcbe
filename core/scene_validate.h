// Checks of scene elements, shared by the config parser (which reports them at
// a file:line) and finalize_scene (which reports them by element name). Each
// returns an empty string if the element is fine, else the problem.
#pragma once

#include <string>

#include "core/scene.h"

namespace dtracer {

std::string material_problem(const Material& material);
std::string camera_problem(const Camera& camera);
std::string point_light_problem(const PointLight& light);
std::string area_light_power_problem(float power);

// Every check finalize_scene makes, on a finished scene; throws InputError.
void validate_scene(const Scene& scene);

}  // namespace dtracer
