#include "core/render/light_selection.h"

#include <gtest/gtest.h>

#include <cmath>
#include <numeric>

#include "tests/support/test_scenes.h"

namespace dtracer {
namespace {

Scene scene_with_point_lights(int count) {
  Scene scene;
  test::add_floor(scene, 0.0f, 0.0f, 10.0f, 0.0f,
                  test::add_material(scene, test::diffuse_material(glm::vec3(0.5f))));
  for (int i = 0; i < count; ++i) {
    scene.lights.push_back(
        {std::to_string(i), glm::vec3(2.0f * i, 0.0f, 1.0f + i), glm::vec3(1.0f + i, 2.0f, 0.5f)});
  }
  return scene;
}

TEST(LightSelection, AFewLightsEachGetAShadowRay) {
  const Scene scene = scene_with_point_lights(int(LightSelection::kSampleEveryLightUpTo));
  const AreaLights area(scene);
  const LightSelection selection(scene, area);
  EXPECT_TRUE(selection.samples_every_light());
  EXPECT_EQ(selection.probability({0, 0, 0}, {0, 0, 1}, 2), 1.0f);
}

// Over a fine sweep of u every light is picked as often as probability()
// says, the probabilities sum to 1, and the remapped u is uniform again.
TEST(LightSelection, PicksEachLightWithTheProbabilityItReports) {
  Scene scene = scene_with_point_lights(9);
  const uint32_t first = static_cast<uint32_t>(scene.faces.size());
  test::add_floor(scene, 3.0f, 3.0f, 0.5f, 4.0f,
                  test::add_material(scene, test::diffuse_material(glm::vec3(1.0f))));
  scene.area_lights.push_back({"panel", 50.0f, {first, first + 1}});
  const AreaLights area(scene);
  const LightSelection selection(scene, area);
  ASSERT_FALSE(selection.samples_every_light());
  for (const glm::vec3 point : {glm::vec3(0.5f, 0.2f, 0.0f), glm::vec3(7.0f, -1.0f, 0.0f)}) {
    const glm::vec3 normal{0.0f, 0.0f, 1.0f};
    const int steps = 1 << 18;
    std::vector<double> picked(10, 0.0), remapped_sum(10, 0.0);
    for (int k = 0; k < steps; ++k) {
      const LightSelection::Pick p = selection.pick(point, normal, (k + 0.5f) / steps);
      ASSERT_LT(p.light, 10u);
      ASSERT_FLOAT_EQ(p.probability, selection.probability(point, normal, p.light));
      picked[p.light] += 1.0;
      remapped_sum[p.light] += p.remapped_u;
    }
    double total = 0.0;
    for (uint32_t light = 0; light < 10; ++light) {
      const double probability = selection.probability(point, normal, light);
      total += probability;
      EXPECT_GT(probability, 0.0);
      EXPECT_NEAR(picked[light] / steps, probability, 1e-4) << light;
      if (picked[light] > 100) {
        EXPECT_NEAR(remapped_sum[light] / picked[light], 0.5, 0.01);
      }
    }
    EXPECT_NEAR(total, 1.0, 1e-5);
  }
}

// Near lights are picked more often than far ones of the same power, a
// point light below the surface only by its power share, and a point on a
// point light (which brings it nothing) still gets finite probabilities.
TEST(LightSelection, FollowsWhatEachLightBringsToThePoint) {
  Scene scene;
  for (int i = 0; i < 6; ++i) {
    scene.lights.push_back({std::to_string(i), glm::vec3(0.0f, 0.0f, 1.0f + i), glm::vec3(1.0f)});
  }
  scene.lights.push_back({"below", glm::vec3(0.0f, 0.0f, -1.0f), glm::vec3(1.0f)});
  const AreaLights area(scene);
  const LightSelection selection(scene, area);
  const glm::vec3 origin{0.0f}, up{0.0f, 0.0f, 1.0f};
  for (uint32_t i = 0; i + 1 < 6; ++i) {
    EXPECT_GT(selection.probability(origin, up, i), selection.probability(origin, up, i + 1));
  }
  EXPECT_FLOAT_EQ(selection.probability(origin, up, 6), LightSelection::kPowerShare / 7.0f);
  float sum = 0.0f;
  for (uint32_t i = 0; i < 7; ++i) {
    const float p = selection.probability({0.0f, 0.0f, 1.0f}, up, i);  // on light 0
    EXPECT_TRUE(std::isfinite(p)) << i;
    sum += p;
  }
  EXPECT_NEAR(sum, 1.0f, 1e-6f);
}

}  // namespace
}  // namespace dtracer
