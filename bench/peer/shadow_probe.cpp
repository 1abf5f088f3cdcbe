// Diagnostic for docs/mitsuba-comparison.md (a tool, not part of dtracer's programs):
// shadow rays exactly as PathTracer::add_area_lights builds them (origin offset off the
// surface, direction = light point - origin, tfar = kShadowRayEnd = 1 - 2^-20), from
// points on the Cornell back wall to uniform points on the light. Counts how many are
// blocked, and by what (closest hit on [0, tfar)). Built with the project:
//   build/dtracer_shadow_probe scenes/cornell/cornell.3ds scenes/cornell/cornell.cfg
#include <cstdio>
#include <random>

#include "core/loader/scene_loader.h"
#include "core/render/area_lights.h"
#include "core/render/ray_packet.h"
#include "core/render/surface.h"
#include "core/render/trace_scene.h"
using namespace dtracer;
int main(int argc, char** argv) {
  if (argc != 3) {
    std::fprintf(stderr, "usage: dtracer_shadow_probe SCENE.3ds CONFIG\n");
    return 2;
  }
  const std::filesystem::path cfg = argv[2];
  LoadReport report;
  Scene scene = load_scene(argv[1], &cfg, report);
  EmbreeDevice device;
  TraceScene trace(device, scene);
  AreaLights lights(scene);
  TraceStats stats;
  std::mt19937 rng(1);
  std::uniform_real_distribution<float> U(0.0f, 1.0f);
  const glm::vec3 eye(278, 800, 273);
  const float end = 1.0f - 0x1p-20f;  // kShadowRayEnd of core/render/path_tracer.cpp
  for (float z = 125; z < 560; z += 50) {
    long total = 0, blocked = 0, by_light = 0, by_other = 0, unblocked_fixed = 0;
    for (int i = 0; i < 2000; ++i) {
      // a camera ray to a random back-wall point at height z..z+50
      glm::vec3 target(420 + 100 * U(rng), -560, z - 25 + 50 * U(rng));
      RayPacket cam;
      cam.set(0, eye, target - eye);
      cam.intersect(trace.handle(), false, stats);
      if (!cam.hit(0)) continue;
      SurfaceHit hit =
          make_surface_hit(trace.faces(), cam.face(0), cam.u(0), cam.v(0), target - eye);
      if (!(hit.geometric_normal.y > 0.9f)) continue;  // back wall only
      for (int k = 0; k < 64; ++k) {
        LightPoint p = lights.sample(0, {U(rng), U(rng)});
        glm::vec3 origin = offset_origin(hit, hit.side);
        glm::vec3 to_light = p.point - origin;
        glm::vec3 wi = glm::normalize(to_light);
        if (glm::dot(wi, hit.normal) <= 0 || -glm::dot(wi, p.normal) <= 0) continue;
        ++total;
        RayPacket s;
        s.set(0, origin, to_light, end);
        s.occluded(trace.handle(), false, stats);
        if (!s.blocked(0)) continue;
        ++blocked;
        RayPacket c;
        c.set(0, origin, to_light, end);
        c.intersect(trace.handle(), false, stats);
        if (c.hit(0) && lights.emits(c.face(0)))
          ++by_light;
        else
          ++by_other;
        // the same ray ended short of the light by the point's own rounding scale p.offset
        // measured along the light's normal (a scale-aware end)
        const float cos_l = -glm::dot(wi, p.normal);
        const float len = glm::length(to_light);
        RayPacket f;
        f.set(0, origin, to_light, 1.0f - 4.0f * p.offset / (len * cos_l));
        f.occluded(trace.handle(), false, stats);
        if (!f.blocked(0)) ++unblocked_fixed;
      }
    }
    std::printf(
        "back wall z %3.0f..%3.0f: %6ld shadow rays, %5.2f%% blocked (%5.2f%% by the light's own "
        "triangles, %5.2f%% by other faces); with an end 4*offset/cos short of the light: "
        "%5.2f%% of those unblocked\n",
        z - 25, z + 25, total, 100.0 * blocked / total, 100.0 * by_light / total,
        100.0 * by_other / total, blocked ? 100.0 * unblocked_fixed / blocked : 0.0);
  }
}
