#include "server/display/layout.h"

#include <algorithm>
#include <cmath>

namespace dtracer {

PixelRect letterbox(const PixelRect& area, uint32_t image_width, uint32_t image_height, Zoom zoom) {
  if (image_width == 0 || image_height == 0 || area.width <= 0 || area.height <= 0) {
    return {area.x, area.y, 0, 0};
  }
  double scale = 1.0;
  if (zoom == Zoom::kFit) {
    scale = std::min(double(area.width) / image_width, double(area.height) / image_height);
  }
  PixelRect rect;
  rect.width = std::max(1, int(std::lround(image_width * scale)));
  rect.height = std::max(1, int(std::lround(image_height * scale)));
  // Integer offsets keep a 1:1 image on exact pixel centres (no resampling).
  rect.x = area.x + (area.width - rect.width) / 2;
  rect.y = area.y + (area.height - rect.height) / 2;
  return rect;
}

PixelRect image_area(int framebuffer_width, int framebuffer_height, int panel_width) {
  return {0, 0, std::max(0, framebuffer_width - std::max(0, panel_width)),
          std::max(0, framebuffer_height)};
}

}  // namespace dtracer
