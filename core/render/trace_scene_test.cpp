#include "core/render/trace_scene.h"

#include <gtest/gtest.h>

#include <glm/geometric.hpp>
#include <random>

#include "core/render/ray_packet.h"
#include "tests/support/test_scenes.h"

namespace dtracer {
namespace {

// Directions from `origin` at the places a closed mesh's triangles meet:
// every vertex, points along every edge (its middle and near its ends), and
// each face's centre.
std::vector<glm::vec3> aims_at_seams(const Scene& scene, const glm::vec3& origin) {
  std::vector<glm::vec3> aims;
  for (const glm::vec3& v : scene.vertices) aims.push_back(v - origin);
  for (const glm::uvec3& f : scene.faces) {
    const glm::vec3 corners[3] = {scene.vertices[f.x], scene.vertices[f.y], scene.vertices[f.z]};
    aims.push_back((corners[0] + corners[1] + corners[2]) / 3.0f - origin);
    for (int e = 0; e < 3; ++e) {
      const glm::vec3 a = corners[e], b = corners[(e + 1) % 3];
      for (float t : {0.5f, 1e-3f, 1.0f - 1e-3f, 1e-6f}) aims.push_back(a + t * (b - a) - origin);
    }
  }
  return aims;
}

// How many rays from `origin` along `aims` find no triangle (escape a mesh
// that encloses `origin`), traced in packets of eight as the kernels trace.
uint64_t escapes(const TraceScene& trace, const glm::vec3& origin,
                 const std::vector<glm::vec3>& aims) {
  uint64_t missed = 0;
  TraceStats stats;
  for (size_t first = 0; first < aims.size(); first += kPacketWidth) {
    RayPacket packet;
    for (size_t i = first; i < std::min(aims.size(), first + kPacketWidth); ++i)
      packet.set(static_cast<int>(i - first), origin, aims[i]);
    packet.intersect(trace.handle(), false, stats);
    for (size_t i = first; i < std::min(aims.size(), first + kPacketWidth); ++i)
      missed += !packet.hit(static_cast<int>(i - first));
  }
  return missed;
}

// Rays aimed exactly at the seams between a closed mesh's triangles stay in:
// a ray through a crack sees the background, and a shadow ray through one
// sees a light behind a wall (a bright speck along the model's edges). The
// scene's robust traversal is what holds them (TraceScene): without it 4 %
// of these rays escaped, 1 in 8 million random ones. Embree's triangle test
// is not exactly watertight even so (6-12 of an icosphere's 20480 seam rays
// at 3 subdivisions), hence a bound rather than none.
TEST(TraceScene, RaysAtTheSeamsOfAClosedMeshStayIn) {
  EmbreeDevice device;
  std::mt19937 rng(7);
  std::uniform_real_distribution<float> offset(-0.3f, 0.3f);
  uint64_t rays = 0, escaped = 0;
  for (int subdivisions = 0; subdivisions <= 3; ++subdivisions) {
    for (float radius : {1e-3f, 1.0f, 1e3f}) {
      const glm::vec3 centre{0.25f * radius, -2.0f * radius, 0.5f * radius};
      Scene scene;
      const uint32_t m = test::add_material(scene, test::diffuse_material(glm::vec3(0.5f)));
      test::add_icosphere(scene, centre, radius, subdivisions, true, m);
      const TraceScene trace(device, scene);
      for (int k = 0; k < 8; ++k) {
        const glm::vec3 origin =
            k == 0 ? centre : centre + radius * glm::vec3(offset(rng), offset(rng), offset(rng));
        const std::vector<glm::vec3> aims = aims_at_seams(scene, origin);
        const uint64_t out = escapes(trace, origin, aims);
        // The coarse meshes' seams are few and long: none may leak there.
        if (subdivisions <= 1) {
          EXPECT_EQ(out, 0u) << "subdivisions " << subdivisions << ", radius " << radius
                             << ", origin " << k;
        }
        rays += aims.size();
        escaped += out;
      }
    }
  }
  EXPECT_LE(escaped * 1000, rays) << escaped << " of " << rays << " rays escaped";
}

// The same for a box's corners and edges, where walls meet at right angles
// (cornell's walls), from points near the walls as well as inside.
TEST(TraceScene, RaysIntoTheCornersOfAClosedBoxNeverEscape) {
  EmbreeDevice device;
  Scene scene;
  const uint32_t m = test::add_material(scene, test::diffuse_material(glm::vec3(0.5f)));
  const glm::vec3 lo{-1.0f, -2.0f, 0.0f}, hi{3.0f, 2.0f, 2.5f};
  const auto corner = [&](int i) {
    return glm::vec3(i & 1 ? hi.x : lo.x, i & 2 ? hi.y : lo.y, i & 4 ? hi.z : lo.z);
  };
  // Six faces of two triangles each, split along differing diagonals.
  const int quads[6][4] = {{0, 2, 3, 1}, {4, 5, 7, 6}, {0, 1, 5, 4},
                           {2, 6, 7, 3}, {0, 4, 6, 2}, {1, 3, 7, 5}};
  for (const auto& q : quads) {
    test::add_triangle(scene, corner(q[0]), corner(q[1]), corner(q[2]), m);
    test::add_triangle(scene, corner(q[0]), corner(q[2]), corner(q[3]), m);
  }
  const TraceScene trace(device, scene);
  std::mt19937 rng(11);
  std::uniform_real_distribution<float> unit(0.0f, 1.0f);
  for (int k = 0; k < 64; ++k) {
    // Inside, some within a hair of a wall.
    glm::vec3 origin = lo + glm::vec3(unit(rng), unit(rng), unit(rng)) * (hi - lo);
    if (k % 4 == 1) origin.x = lo.x + 1e-4f;
    if (k % 4 == 2) origin.z = hi.z - 1e-4f;
    const std::vector<glm::vec3> aims = aims_at_seams(scene, origin);
    EXPECT_EQ(escapes(trace, origin, aims), 0u) << "origin " << k;
  }
}

}  // namespace
}  // namespace dtracer
