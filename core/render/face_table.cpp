#include "core/render/face_table.h"

#include <algorithm>
#include <bit>

#include "core/render/surface.h"

namespace dtracer {

FaceTable::FaceTable(const Scene& scene, const AreaLights& lights) {
  const size_t count = scene.faces.size();
  rows_.assign(std::max<size_t>(count, 1), Row{});
  const int32_t* light_of_face = lights.tables().light_of_face;
  const bool textured = !scene.texcoords.empty();
  for (size_t f = 0; f < count; ++f) {
    float* row = rows_[f].floats;
    const glm::uvec3 corners = scene.faces[f];
    const glm::vec3 abc[3] = {scene.vertices[corners.x], scene.vertices[corners.y],
                              scene.vertices[corners.z]};
    for (int c = 0; c < 3; ++c) {
      row[kCorners + 3 * c] = abc[c].x;
      row[kCorners + 3 * c + 1] = abc[c].y;
      row[kCorners + 3 * c + 2] = abc[c].z;
    }
    const glm::vec3 n = scene.face_normals[f];
    row[kNormal] = n.x;
    row[kNormal + 1] = n.y;
    row[kNormal + 2] = n.z;
    row[kOffset] = kRelativeOffset * std::max({max_abs_component(abc[0]), max_abs_component(abc[1]),
                                               max_abs_component(abc[2])});
    const bool smooth = !scene.face_smooth.empty() && scene.face_smooth[f] != 0;
    any_smooth_ |= smooth;
    row[kSmooth] = smooth ? 1.0f : 0.0f;
    row[kMaterial] = std::bit_cast<float>(static_cast<int32_t>(scene.face_materials[f]));
    row[kLight] = std::bit_cast<float>(light_of_face != nullptr ? light_of_face[f] : -1);
  }
  if (!any_smooth_ && !textured) return;
  corner_rows_.assign(rows_.size(), Row{});
  for (size_t f = 0; f < count; ++f) {
    float* row = corner_rows_[f].floats;
    const glm::uvec3 corners = scene.faces[f];
    const uint32_t index[3] = {corners.x, corners.y, corners.z};
    for (int c = 0; c < 3; ++c) {
      if (!scene.face_smooth.empty() && scene.face_smooth[f] != 0) {
        const glm::vec3 n = scene.vertex_normals[index[c]];
        row[kCornerNormals + 3 * c] = n.x;
        row[kCornerNormals + 3 * c + 1] = n.y;
        row[kCornerNormals + 3 * c + 2] = n.z;
      }
      if (textured) {
        const glm::vec2 st = scene.texcoords[index[c]];
        row[kTexcoords + 2 * c] = st.x;
        row[kTexcoords + 2 * c + 1] = st.y;
      }
    }
  }
}

}  // namespace dtracer
