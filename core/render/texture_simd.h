// sample_texture for the lanes of a packet, each lane in its own map:
// the one implementation (sample_texture runs it on one lane). Only for
// translation units built for the kernel's target.
#pragma once

#include "core/render/texture.h"
#include "core/sampling/simd.h"
#include "core/util/srgb.h"

namespace dtracer {

// Lane i looks up *maps[i] at (s[i], t[i]) where `lanes` has it; the other
// lanes get white. The texels are mostly cache misses (a scene's maps are
// megabytes, hit incoherently), so every lane's footprint is found and its
// rows prefetched first, then all lanes' texels are read back to back and the
// misses overlap; the bilinear blend runs on all lanes at once, in the
// scalar look-up's order of operations.
inline simd::V3 sample_textures(const Texture* const* maps, simd::Floats s, simd::Floats t,
                                simd::Mask lanes) {
  using namespace simd;
  bool looks_up[kLanes];
  store_mask(lanes, looks_up);
  alignas(simd::kVectorBytes) float sl[kLanes], tl[kLanes];
  hn::Store(s, DF(), sl);
  hn::Store(t, DF(), tl);
  TexelFootprint at[kLanes];
  bool reads[kLanes] = {};
  alignas(simd::kVectorBytes) float tx[kLanes] = {}, ty[kLanes] = {};
  for (int lane = 0; lane < kLanes; ++lane) {
    if (!looks_up[lane]) continue;
    const Texture& map = *maps[lane];
    at[lane] = texel_footprint(map, {sl[lane], tl[lane]});
    reads[lane] = at[lane].finite;
    tx[lane] = at[lane].tx;
    ty[lane] = at[lane].ty;
    if (!reads[lane]) continue;
    if (map.is_8bit()) {
      __builtin_prefetch(map.srgb8.data() + at[lane].texel[0]);
      __builtin_prefetch(map.srgb8.data() + at[lane].texel[2]);
    } else {
      __builtin_prefetch(map.rgb.data() + at[lane].texel[0]);
      __builtin_prefetch(map.rgb.data() + at[lane].texel[2]);
    }
  }
  // [corner][channel][lane], corners as in TexelFootprint.
  alignas(simd::kVectorBytes) float texel[4][3][kLanes] = {};
  for (int lane = 0; lane < kLanes; ++lane) {
    if (!reads[lane]) continue;
    const Texture& map = *maps[lane];
    for (int corner = 0; corner < 4; ++corner) {
      const size_t i = at[lane].texel[corner];
      for (int channel = 0; channel < 3; ++channel) {
        texel[corner][channel][lane] =
            map.is_8bit() ? kSrgb8ToLinear[map.srgb8[i + channel]] : map.rgb[i + channel];
      }
    }
  }
  const auto corner = [&](int c) {
    return V3{hn::Load(DF(), texel[c][0]), hn::Load(DF(), texel[c][1]),
              hn::Load(DF(), texel[c][2])};
  };
  const Floats right = hn::Load(DF(), tx), bottom = hn::Load(DF(), ty);
  const Floats left = splat(1.0f) - right, top = splat(1.0f) - bottom;
  const V3 upper = corner(0) * left + corner(1) * right;
  const V3 lower = corner(2) * left + corner(3) * right;
  return select(load_mask(reads), upper * top + lower * bottom, splat(glm::vec3(1.0f)));
}

}  // namespace dtracer
