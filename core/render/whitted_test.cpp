#include "core/render/whitted.h"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "core/render/render.h"
#include "tests/support/test_scenes.h"

namespace dtracer {
namespace {

constexpr float kPi = std::numbers::pi_v<float>;

// A camera straight above the origin looking down; pixel (W/2, H/2) sees (0,0,0).
RenderParams looking_down(float height, uint32_t depth) {
  RenderParams p;
  p.width = p.height = 64;
  p.block_width = p.block_height = 64;
  p.depth = depth;
  p.camera.position = {0.0f, 0.0f, height};
  p.camera.target = {0.0f, 0.0f, 0.0f};
  p.camera.up = {0.0f, 1.0f, 0.0f};
  p.camera.vertical_fov_degrees = 0.01f;  // narrow: every pixel sees nearly the origin
  return p;
}

glm::vec3 centre_pixel(const Scene& scene, const RenderParams& params) {
  EmbreeDevice device;
  TraceScene trace(device, scene);
  const Block block = block_grid(params).block(0);
  const BlockRadiance out = render_block(scene, trace, block, params);
  const size_t i = (params.height / 2) * params.width + params.width / 2;
  return {out.rgb[3 * i], out.rgb[3 * i + 1], out.rgb[3 * i + 2]};
}

Scene lit_floor(const Material& floor_material) {
  Scene scene;
  const uint32_t m = test::add_material(scene, floor_material);
  test::add_floor(scene, 0.0f, 0.0f, 10.0f, 0.0f, m);
  scene.lights.push_back({"lamp", {3.0f, 0.0f, 4.0f}, {50.0f, 40.0f, 30.0f}});
  return scene;
}

TEST(Whitted, DiffuseFloorMatchesPointLightFormula) {
  const Scene scene = lit_floor(test::diffuse_material({0.5f, 0.6f, 0.7f}));
  const glm::vec3 got = centre_pixel(scene, looking_down(5.0f, 0));
  // L = kd/pi * I * cos(theta) / d^2 with d = 5, cos = 4/5.
  const glm::vec3 want = glm::vec3(0.5f, 0.6f, 0.7f) / kPi * glm::vec3(50, 40, 30) * (0.8f / 25.0f);
  for (int c = 0; c < 3; ++c) EXPECT_NEAR(got[c], want[c], 2e-3f * want[c]) << c;
}

TEST(Whitted, GlossyLobeFollowsModifiedPhong) {
  Material m = test::diffuse_material({0.1f, 0.1f, 0.1f});
  m.specular = glm::vec3(0.5f);
  m.exponent = 20.0f;
  const Scene scene = lit_floor(m);
  const glm::vec3 got = centre_pixel(scene, looking_down(5.0f, 0));
  // wo = +Z, mirror of wo = +Z, wi = (3,0,4)/5: cos(alpha) = 0.8.
  const float brdf = 0.1f / kPi + 0.5f * (22.0f / (2.0f * kPi)) * std::pow(0.8f, 20.0f);
  EXPECT_NEAR(got.x, brdf * 50.0f * 0.8f / 25.0f, 2e-3f * got.x);
}

TEST(Whitted, OccluderCastsAShadow) {
  Scene scene = lit_floor(test::diffuse_material(glm::vec3(0.5f)));
  test::add_floor(scene, 1.5f, 0.0f, 0.5f, 2.0f, 0);  // halfway to the lamp
  const glm::vec3 got = centre_pixel(scene, looking_down(5.0f, 0));
  EXPECT_EQ(got, glm::vec3(0.0f));
}

TEST(Whitted, MirrorShowsWhatItReflectsDownToTheDepthLimit) {
  // A mirror floor at z = 0 and, above the camera, a diffuse ceiling facing
  // down, lit by a lamp between them. The camera looks down at the mirror.
  Scene scene;
  Material mirror;
  mirror.reflection = 1.0f;
  const uint32_t mirror_id = test::add_material(scene, mirror);
  const uint32_t ceiling_id = test::add_material(scene, test::diffuse_material(glm::vec3(0.5f)));
  test::add_floor(scene, 0.0f, 0.0f, 20.0f, 0.0f, mirror_id);
  const glm::vec3 a{-20, -20, 10}, b{20, -20, 10}, c{20, 20, 10}, d{-20, 20, 10};
  test::add_triangle(scene, a, c, b, ceiling_id);  // wound to face -Z
  test::add_triangle(scene, a, d, c, ceiling_id);
  scene.lights.push_back({"lamp", {0.0f, 0.0f, 6.0f}, {100.0f, 100.0f, 100.0f}});
  const RenderParams params = looking_down(5.0f, 1);
  const glm::vec3 reflected = centre_pixel(scene, params);
  // The mirror ray hits the ceiling at (0,0,10); the lamp is 4 below it.
  const float want = 0.5f / kPi * 100.0f * 1.0f / 16.0f;
  EXPECT_NEAR(reflected.x, want, 2e-3f * want);
  EXPECT_EQ(centre_pixel(scene, looking_down(5.0f, 0)), glm::vec3(0.0f));  // D = 0: no branch
}

TEST(Whitted, GlassOfIorOneIsInvisible) {
  // A refractive pane with ior = 1 between camera and floor changes nothing.
  Scene scene = lit_floor(test::diffuse_material(glm::vec3(0.5f)));
  const glm::vec3 open = centre_pixel(scene, looking_down(5.0f, 2));
  Material glass;
  glass.refraction = 1.0f;
  glass.ior = 1.0f;
  const uint32_t glass_id = test::add_material(scene, glass);
  test::add_floor(scene, 0.0f, 0.0f, 1.0f, 4.5f, glass_id);  // just below the camera
  const glm::vec3 through = centre_pixel(scene, looking_down(5.0f, 2));
  for (int c = 0; c < 3; ++c) EXPECT_NEAR(through[c], open[c], 1e-5f * open[c]);
}

TEST(Whitted, ScaleOfTheSceneDoesNotChangeTheImage) {
  // Scaling geometry, camera and light by s and intensity by s^2 keeps every
  // radiance; the ray offsets are relative, so no epsilon breaks at 1e-6 or 1e6.
  for (const float s : {1e-6f, 1e6f}) {
    const Scene base = lit_floor(test::diffuse_material(glm::vec3(0.5f)));
    Scene scaled = base;
    for (auto& v : scaled.vertices) v *= s;
    scaled.lights[0].position *= s;
    scaled.lights[0].intensity *= s * s;
    RenderParams p = looking_down(5.0f, 0);
    const glm::vec3 want = centre_pixel(base, p);
    p.camera.position *= s;
    const glm::vec3 got = centre_pixel(scaled, p);
    for (int c = 0; c < 3; ++c) EXPECT_NEAR(got[c], want[c], 1e-3f * want[c]) << "scale " << s;
  }
}

}  // namespace
}  // namespace dtracer
