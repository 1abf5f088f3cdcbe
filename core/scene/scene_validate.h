// Checks of scene elements, shared by the config parser (which reports them at
// a file:line) and finalize_scene (which reports them by element name). Each
// returns an empty string if the element is fine, else the problem.
#pragma once

#include <string>

#include "core/scene/load_report.h"
#include "core/scene/scene.h"

namespace dtracer {

std::string material_problem(const Material& material);
std::string camera_problem(const Camera& camera);
std::string point_light_problem(const PointLight& light);
std::string area_light_power_problem(float power);

// Why `light` cannot be sampled ("" if it can): no faces, or a total area
// that is zero or not finite in float, as AreaLights sums it. Loader and
// decoder both refuse such a light, so no client meets it.
std::string area_light_problem(const Scene& scene, const AreaLight& light);

// After the config: scales kd and ks of every material whose max over channels
// of kd + ks exceeds 1 so that it is 1 (with a warning), fills AreaLight::faces
// with the faces of every object of that name, and validates everything
// (indices in range, array sizes, finite values, value ranges). Throws
// InputError naming the element and the problem.
void finalize_scene(Scene& scene, LoadReport& report);

// Every check finalize_scene makes, on a finished scene; throws InputError.
void validate_scene(const Scene& scene);

}  // namespace dtracer
