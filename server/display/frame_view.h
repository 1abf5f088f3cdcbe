// The frame on screen. Blocks land in a float RGB texture (linear radiance,
// the size of the render); a fragment shader maps it with clamp(L / range)
// and the sRGB curve into an 8-bit texture, which a screen-aligned quad
// shows. Mapping happens only where blocks changed, or everywhere when
// `range` changes: a range change is one GPU pass, never a re-render, and
// an unchanged frame costs no mapping at all (software GL renders this).
#pragma once

#include <cstdint>
#include <vector>

#include "core/frame/block_grid.h"
#include "server/display/layout.h"

namespace dtracer {

class FrameView {
 public:
  // Needs a current OpenGL 3.3 context; throws std::runtime_error if a
  // shader does not compile or the framebuffer is incomplete.
  FrameView(uint32_t width, uint32_t height);
  ~FrameView();
  FrameView(const FrameView&) = delete;
  FrameView& operator=(const FrameView&) = delete;

  // Replaces one block's pixels: `rgb` holds block.width * block.height
  // linear RGB triples, rows from the top.
  void upload(const Block& block, const float* rgb);

  // Something to map since the last draw (new blocks, another range).
  bool changed(float range) const { return !changed_.empty() || range != mapped_range_; }

  // Draws into `rect` (framebuffer pixels, top-left origin), clipped to
  // `clip`, after mapping what changed since the last draw.
  void draw(const PixelRect& rect, const PixelRect& clip, int framebuffer_height, float range);

 private:
  void map_changes(float range);
  // Drivers (software ones most) compile a shader for the state it is used
  // with at its first draw, which takes a UI frame or more: draw each kind
  // once before the first frame. Leaves the image black.
  void prime();

  uint32_t width_, height_;
  unsigned radiance_ = 0, display_ = 0, framebuffer_ = 0, vertex_array_ = 0;
  unsigned map_program_ = 0, show_program_ = 0;
  int range_location_ = -1;
  float mapped_range_ = -1.0f;  // the range `display_` was mapped with
  std::vector<Block> changed_;  // uploaded since the last mapping
};

}  // namespace dtracer
