// Where things go in the window: the panel docks on the right, the image is
// letterboxed into what is left. Pure arithmetic, so tests can check it
// without a display.
#pragma once

#include <cstdint>

namespace dtracer {

// Framebuffer pixels, origin at the top-left (as the image's own pixels).
struct PixelRect {
  int x = 0, y = 0, width = 0, height = 0;
  bool operator==(const PixelRect&) const = default;
};

enum class Zoom : uint8_t {
  kFit,     // as large as fits, aspect kept, bars on two sides
  kActual,  // one image pixel per framebuffer pixel, centred (clipped if larger)
};

// The image's rectangle inside `area`.
PixelRect letterbox(const PixelRect& area, uint32_t image_width, uint32_t image_height, Zoom zoom);

// The part of a framebuffer that the image may use when a panel of
// `panel_width` framebuffer pixels sits on the right (0: no panel).
PixelRect image_area(int framebuffer_width, int framebuffer_height, int panel_width);

}  // namespace dtracer
