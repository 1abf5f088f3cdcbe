// The scene's materials as one table of floats, for gathering a hit's
// material for the lanes of a packet at once by material index
// (path_tracer.cpp). Built once per scene with the TraceScene.
#pragma once

#include <cstdint>
#include <vector>

#include "core/scene/scene.h"

namespace dtracer {

class MaterialTable {
 public:
  // Each material is one row of kRowFloats floats at these offsets.
  static constexpr int32_t kRowFloats = 12;
  static constexpr int32_t kDiffuse = 0;   // kd: three floats
  static constexpr int32_t kSpecular = 3;  // ks: three floats
  static constexpr int32_t kExponent = 6;
  static constexpr int32_t kReflection = 7;
  static constexpr int32_t kRefraction = 8;
  static constexpr int32_t kIor = 9;
  static constexpr int32_t kTexture = 10;  // the texture index as a float, -1 if none

  explicit MaterialTable(const Scene& scene);

  const float* rows() const { return rows_.data(); }
  // What a scene uses: a feature none of its materials has costs no gather.
  bool any_textured() const { return any_textured_; }
  bool any_refractive() const { return any_refractive_; }

 private:
  std::vector<float> rows_;
  bool any_textured_ = false;
  bool any_refractive_ = false;
};

}  // namespace dtracer
