#include "core/render/path_tracer.h"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "core/frame/frame_image.h"
#include "core/render/phong.h"
#include "core/render/render.h"
#include "tests/support/test_scenes.h"

namespace dtracer {
namespace {

constexpr float kPi = std::numbers::pi_v<float>;

struct Rendered {
  std::vector<float> rgb;
  size_t non_finite = 0;
  double mean = 0.0;  // over all channels and pixels
};

// The kernel over every block. Core does not depend on the client, so this
// is not the client session's frame loop (client/session); the image is the
// same (tests/support/test_render.h renders through the session).
Rendered render(const Scene& scene, const RenderParams& p) {
  EmbreeDevice device;
  TraceScene trace(device, scene);
  const BlockGrid grid = block_grid(p);
  FrameImage image(p.width, p.height);
  for (uint32_t b = 0; b < grid.block_count(); ++b) {
    image.set_block(grid.block(b), render_block(scene, trace, grid.block(b), p));
  }
  Rendered out;
  out.rgb = image.rgb();
  for (float v : out.rgb) {
    if (!std::isfinite(v))
      ++out.non_finite;
    else
      out.mean += v;
  }
  out.mean /= static_cast<double>(out.rgb.size());
  return out;
}

RenderParams params(Algorithm algorithm, uint32_t size, uint32_t spp) {
  RenderParams p;
  p.width = p.height = size;
  p.block_width = p.block_height = 16;
  p.algorithm = algorithm;
  p.spp = spp;
  p.seed = 7;
  return p;
}

// Diffuse and glossy floor, a glossy box on it, two point lights.
Scene point_lit_room() {
  Scene scene;
  Material floor = test::diffuse_material({0.4f, 0.5f, 0.3f});
  floor.specular = glm::vec3(0.3f);
  floor.exponent = 30.0f;
  Material box = test::diffuse_material({0.2f, 0.2f, 0.6f});
  box.specular = glm::vec3(0.4f);
  box.exponent = 300.0f;
  const uint32_t f = test::add_material(scene, floor), b = test::add_material(scene, box);
  test::add_floor(scene, 0.0f, 0.0f, 5.0f, 0.0f, f);
  test::add_icosphere(scene, {0.5f, 0.3f, 0.8f}, 0.7f, 2, false, b);
  scene.lights.push_back({"a", {-2.0f, -2.0f, 4.0f}, {40.0f, 40.0f, 40.0f}});
  scene.lights.push_back({"b", {3.0f, -1.0f, 2.0f}, {10.0f, 5.0f, 2.0f}});
  return scene;
}

TEST(PathTracer, OneBounceEqualsWhittedAtDepthZero) {
  const Scene scene = point_lit_room();
  RenderParams rt = params(Algorithm::kRayTracing, 48, 2);
  rt.depth = 0;
  rt.camera = {{0.0f, -6.0f, 3.0f}, {0.0f, 0.0f, 0.5f}, {0.0f, 0.0f, 1.0f}, 40.0f};
  RenderParams pt = rt;
  pt.algorithm = Algorithm::kPathTracing;
  pt.bounces = 1;
  const Rendered a = render(scene, rt), b = render(scene, pt);
  ASSERT_GT(a.mean, 0.01);
  for (size_t i = 0; i < a.rgb.size(); ++i) {
    ASSERT_NEAR(a.rgb[i], b.rgb[i], 1e-5f + 1e-5f * a.rgb[i]) << i;
  }
}

// Inside a closed diffuse sphere (albedo rho, radius R) with a point light at
// its centre every wall point gets irradiance I/R^2 directly, and each bounce
// spreads it uniformly again (a sphere's form factor is uniform), so
//   L_B = rho/pi * I/R^2 * sum_{k<B} rho^k.
TEST(PathTracer, ClosedSphereWithCentralPointLightMatchesClosedForm) {
  Scene scene;
  const float rho = 0.5f, radius = 2.0f, intensity = 10.0f;
  test::add_icosphere(scene, glm::vec3(0.0f), radius, 4, true,
                      test::add_material(scene, test::diffuse_material(glm::vec3(rho))));
  scene.lights.push_back({"centre", glm::vec3(0.0f), glm::vec3(intensity)});
  for (const auto& [roulette_name, roulette] : kRouletteNames) {
    for (const uint32_t bounces : {1u, 5u}) {
      RenderParams p = params(Algorithm::kPathTracing, 48, 32);
      p.bounces = bounces;
      p.roulette = roulette;
      p.camera = {{0.3f, 0.2f, 0.1f}, {1.0f, 0.4f, 0.6f}, {0.0f, 0.0f, 1.0f}, 60.0f};
      double series = 0.0;
      for (uint32_t k = 0; k < bounces; ++k) series += std::pow(rho, k);
      const double want = rho / kPi * intensity / (radius * radius) * series;
      const Rendered r = render(scene, p);
      EXPECT_EQ(r.non_finite, 0u);
      // Facets sit up to 0.06% inside the sphere; the estimate's noise ~0.2%.
      EXPECT_NEAR(r.mean, want, 0.01 * want) << "B = " << bounces << ", " << roulette_name;
    }
  }
}

// The same sphere lit by twelve point lights at its centre whose intensities
// add up to the one light's: past LightSelection::kSampleEveryLightUpTo one
// of them is picked per hit, by power, and divided by its probability, so
// the image must still match the closed form.
TEST(PathTracer, OneLightPickedPerHitAmongManyMatchesClosedForm) {
  Scene scene;
  const float rho = 0.5f, radius = 2.0f, intensity = 10.0f;
  test::add_icosphere(scene, glm::vec3(0.0f), radius, 4, true,
                      test::add_material(scene, test::diffuse_material(glm::vec3(rho))));
  const int count = 12;
  float total = 0.0f;
  for (int i = 0; i < count; ++i) total += 1.0f + i * i;
  for (int i = 0; i < count; ++i) {
    // Coloured too: the selection must not assume grey lights.
    const glm::vec3 colour{1.0f, i % 2 ? 0.5f : 1.5f, i % 3 ? 1.2f : 0.6f};
    scene.lights.push_back(
        {std::to_string(i), glm::vec3(0.0f), colour * (intensity * (1.0f + i * i) / total)});
  }
  glm::dvec3 summed{0.0};
  for (const PointLight& light : scene.lights) summed += glm::dvec3(light.intensity);
  RenderParams p = params(Algorithm::kPathTracing, 48, 32);
  p.bounces = 3;
  p.camera = {{0.3f, 0.2f, 0.1f}, {1.0f, 0.4f, 0.6f}, {0.0f, 0.0f, 1.0f}, 60.0f};
  const Rendered r = render(scene, p);
  EXPECT_EQ(r.non_finite, 0u);
  const double want = rho / kPi * (summed.x + summed.y + summed.z) / 3.0 / (radius * radius) *
                      (1.0 + rho + rho * rho);
  // Picking one light adds the spread of the lights' colours to the noise.
  EXPECT_NEAR(r.mean, want, 0.015 * want);
}

// Same closed sphere lit by an emitting cap instead: with B = 0 the camera
// sees only the cap; the wall sees the cap's L_e times rho per bounce.
TEST(PathTracer, SeesEmittersDirectlyOnlyFromTheFront) {
  Scene scene;
  const uint32_t white = test::add_material(scene, test::diffuse_material(glm::vec3(1.0f)));
  test::add_floor(scene, 0.0f, 0.0f, 1.0f, 0.0f, white);       // faces +Z
  scene.area_lights.push_back({"floor", kPi * 8.0f, {0, 1}});  // A = 4: L_e = P/(pi A) = 2
  RenderParams p = params(Algorithm::kPathTracing, 16, 4);
  p.bounces = 0;
  p.camera = {{0.0f, 0.0f, 3.0f}, glm::vec3(0.0f), {0.0f, 1.0f, 0.0f}, 10.0f};
  const Rendered front = render(scene, p);
  for (float v : front.rgb) EXPECT_FLOAT_EQ(v, 2.0f);
  p.camera.position.z = -3.0f;
  const Rendered back = render(scene, p);
  for (float v : back.rgb) EXPECT_EQ(v, 0.0f);
}

// Zero NaN/Inf at the extremes, and scale invariance.
TEST(PathTracer, ExtremesGiveNoNanAndScaledScenesAgree) {
  Scene scene;
  Material shiny = test::diffuse_material(glm::vec3(0.3f));
  shiny.specular = glm::vec3(0.6f);
  shiny.exponent = 1e6f;
  Material rough = test::diffuse_material(glm::vec3(0.2f));
  rough.specular = glm::vec3(0.7f);
  rough.exponent = 0.0f;
  Material glass;
  glass.refraction = 0.9f;
  glass.ior = 1.0f;
  Material mirror;
  mirror.reflection = 1.0f;
  const uint32_t s = test::add_material(scene, shiny), r = test::add_material(scene, rough),
                 g = test::add_material(scene, glass), m = test::add_material(scene, mirror);
  const uint32_t light_material = test::add_material(scene, test::diffuse_material(glm::vec3(1)));
  test::add_floor(scene, 0.0f, 0.0f, 4.0f, 0.0f, s);
  test::add_icosphere(scene, {-1.0f, 0.0f, 0.6f}, 0.6f, 1, false, r);  // coarse: many edges
  test::add_icosphere(scene, {1.0f, 0.0f, 0.6f}, 0.6f, 2, false, g);
  test::add_icosphere(scene, {0.0f, 1.5f, 0.6f}, 0.6f, 2, false, m);
  // Zero-area triangles: a point and a segment.
  test::add_triangle(scene, {0, 0, 1}, {0, 0, 1}, {0, 0, 1}, s);
  scene.face_normals.back() = glm::vec3(0.0f, 0.0f, 1.0f);
  test::add_triangle(scene, {0, 0, 1}, {1, 0, 1}, {2, 0, 1}, s);
  scene.face_normals.back() = glm::vec3(0.0f, 0.0f, 1.0f);
  const uint32_t first_light_face = static_cast<uint32_t>(scene.faces.size());
  const glm::vec3 a{-0.5f, -0.5f, 3}, b{0.5f, -0.5f, 3}, c{0.5f, 0.5f, 3}, d{-0.5f, 0.5f, 3};
  test::add_triangle(scene, a, c, b, light_material);
  test::add_triangle(scene, a, d, c, light_material);
  scene.area_lights.push_back({"light", 20.0f, {first_light_face, first_light_face + 1}});
  scene.lights.push_back({"lamp", {2.0f, -2.0f, 2.0f}, {5.0f, 5.0f, 5.0f}});

  RenderParams p = params(Algorithm::kPathTracing, 32, 8);
  // Grazing: the camera sits 1e-3 above the floor looking along it.
  p.camera = {{0.0f, -3.9f, 0.02f}, {0.0f, 4.0f, 0.0f}, {0.0f, 0.0f, 1.0f}, 50.0f};
  const Rendered base = render(scene, p);
  EXPECT_EQ(base.non_finite, 0u);
  EXPECT_GT(base.mean, 0.0);

  for (const float k : {1e-6f, 1e6f}) {
    Scene scaled = scene;
    for (auto& v : scaled.vertices) v *= k;
    scaled.lights[0].position *= k;
    scaled.lights[0].intensity *= k * k;   // I/d^2 unchanged
    scaled.area_lights[0].power *= k * k;  // P/A unchanged
    RenderParams q = p;
    q.camera.position *= k;
    q.camera.target *= k;
    const Rendered r = render(scaled, q);
    EXPECT_EQ(r.non_finite, 0u) << "scale " << k;
    EXPECT_NEAR(r.mean, base.mean, 0.02 * base.mean) << "scale " << k;
  }
}

}  // namespace
}  // namespace dtracer

namespace dtracer {
namespace {

// A wall point just under a ceiling light sees it edge-on; its shadow rays
// must not end on the far side of the light's own plane (which would make
// the light shadow itself: Mitsuba showed cornell's walls up to 9 % dark
// there before shadow_ray_end).
TEST(PathTracer, ShadowRaysToALightSeenEdgeOnAreNotBlockedByTheLight) {
  Scene scene;
  const uint32_t white = test::add_material(scene, test::diffuse_material(glm::vec3(0.7f)));
  const float h = 548.7f;  // cornell's scale, where a float ulp is 6e-5
  const glm::vec3 a{213, -332, h}, b{343, -332, h}, c{343, -227, h}, d{213, -227, h};
  test::add_triangle(scene, a, c, b, white);  // faces down
  test::add_triangle(scene, a, d, c, white);
  scene.area_lights.push_back({"light", 1000.0f, {0, 1}});
  EmbreeDevice device;
  const TraceScene trace(device, scene);
  TraceStats stats;
  SampleRng rng(3, 0, 0, 0);
  int tested = 0, blocked = 0;
  for (float below : {40.0f, 10.0f, 1.0f, 0.1f}) {
    for (int i = 0; i < 400; ++i) {
      RayPacket shadow;
      for (int lane = 0; lane < kPacketWidth; ++lane) {
        const glm::vec3 origin{0.0f, -280.0f, h - below};  // a back-wall point, in front of it
        const LightPoint point = trace.area_lights().sample(0, rng.uniform2());
        const glm::vec3 to_light = point.point - origin;
        const float cos_light = -glm::dot(glm::normalize(to_light), point.normal);
        ASSERT_GT(cos_light, 0.0f);
        shadow.set(lane, origin, to_light, shadow_ray_end(to_light, point, cos_light));
      }
      shadow.occluded(trace.handle(), false, stats);
      for (int lane = 0; lane < kPacketWidth; ++lane) blocked += shadow.blocked(lane) ? 1 : 0;
      tested += kPacketWidth;
    }
  }
  EXPECT_EQ(blocked, 0) << "of " << tested;
}

}  // namespace
}  // namespace dtracer

namespace dtracer {
namespace {

// Direct light off a glossy floor from a small area light in its mirror
// direction, where light samples and lobe samples both matter and MIS
// weighs them. With B = 2 the floor's lobe rays reach the light (or miss:
// nothing else is there), so the pixel is exactly
//   L = sum over the light of f_r cos cos' / d^2 L_e dA,
// computed here by midpoint quadrature. Double counting (weights summing
// past 1) or dropping a technique would miss it by far more than 1 %.
TEST(PathTracer, MisDirectLightOffAGlossyFloorMatchesQuadrature) {
  const glm::vec3 centre{4.0f, 0.0f, 2.0f};  // the floor origin's mirror direction from the camera
  const float half = 0.25f, emitted = 10.0f;
  const glm::vec3 camera{-2.0f, 0.0f, 1.0f};
  // With decoys, seven bright lights high above face away from the floor:
  // they add nothing, but make the path tracer pick one light per hit by
  // power (LightSelection), so the light that counts is picked rarely and
  // its MIS weights must carry that probability.
  for (const auto& [exponent, decoys] : {std::pair{10.0f, false}, std::pair{1000.0f, false},
                                         std::pair{10.0f, true}, std::pair{1000.0f, true}}) {
    Scene scene;
    if (decoys) {
      const uint32_t white = test::add_material(scene, test::diffuse_material(glm::vec3(1.0f)));
      for (uint32_t i = 0; i < 7; ++i) {
        const uint32_t first = static_cast<uint32_t>(scene.faces.size());
        test::add_floor(scene, 3.0f * i, 0.0f, 1.0f, 50.0f, white);  // faces +Z, away
        scene.area_lights.push_back({std::to_string(i), 1000.0f, {first, first + 1}});
      }
    }
    Material glossy = test::diffuse_material(glm::vec3(0.1f));
    glossy.specular = glm::vec3(0.8f);
    glossy.exponent = exponent;
    test::add_floor(scene, 0.0f, 0.0f, 1.0f, 0.0f, test::add_material(scene, glossy));
    const uint32_t light_face = static_cast<uint32_t>(scene.faces.size());
    const uint32_t white = test::add_material(scene, test::diffuse_material(glm::vec3(1.0f)));
    const glm::vec3 a = centre + glm::vec3(-half, -half, 0), b = centre + glm::vec3(half, -half, 0),
                    c = centre + glm::vec3(half, half, 0), d = centre + glm::vec3(-half, half, 0);
    test::add_triangle(scene, a, c, b, white);  // faces down
    test::add_triangle(scene, a, d, c, white);
    const float area = 4.0f * half * half;
    scene.area_lights.push_back({"light", emitted * kPi * area, {light_face, light_face + 1}});

    const PhongParams phong{glossy.diffuse, glossy.specular, exponent};
    const glm::vec3 wo = glm::normalize(camera);
    const int cells = 1000;
    const double cell = 2.0 * half / cells;
    double want = 0.0;
    for (int i = 0; i < cells; ++i) {
      for (int j = 0; j < cells; ++j) {
        const glm::vec3 y = centre + glm::vec3(float(-half + (i + 0.5) * cell),
                                               float(-half + (j + 0.5) * cell), 0.0f);
        const glm::vec3 wi = glm::normalize(y);
        const double d2 = glm::dot(y, y), cos_s = wi.z, cos_l = wi.z;
        want += phong_eval(phong, {0, 0, 1}, wi, wo).x * cos_s * cos_l / d2 * emitted * cell * cell;
      }
    }

    RenderParams p = params(Algorithm::kPathTracing, 4, 4096);
    p.bounces = 2;
    p.camera = {camera, glm::vec3(0.0f), {0.0f, 0.0f, 1.0f}, 0.01f};
    const Rendered r = render(scene, p);
    ASSERT_EQ(r.non_finite, 0u);
    // The 16 pixels see the same point: their spread gives the standard error.
    double sum = 0.0, sum_sq = 0.0;
    for (size_t i = 0; i < r.rgb.size(); i += 3) {
      sum += r.rgb[i];
      sum_sq += double(r.rgb[i]) * r.rgb[i];
    }
    const double n = double(r.rgb.size() / 3), mean = sum / n;
    const double standard_error = std::sqrt((sum_sq / n - mean * mean) / (n - 1.0));
    EXPECT_LT(standard_error, 0.003 * want) << "n = " << exponent << ", decoys " << decoys;
    EXPECT_NEAR(mean, want, 0.01 * want) << "n = " << exponent << ", decoys " << decoys;
  }
}

}  // namespace
}  // namespace dtracer
