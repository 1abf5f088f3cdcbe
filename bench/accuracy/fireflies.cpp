// dtracer_fireflies: counts fireflies, the isolated over-bright pixels a rare
// high-weight path leaves, in linear images (EXR from `-o frame.exr`):
//
//   dtracer_fireflies IMAGE.exr [IMAGE.exr ...] [--factor 10] [--floor 0.01]
//
// A firefly is a pixel whose value (the mean of R, G, B) exceeds --factor
// times the median of its 3x3 neighbourhood (itself included), that median
// taken as at least --floor times the image's mean value (so that noise in
// a black region, whose median is 0, does not count). Border pixels use the
// neighbours they have. Prints one line per image:
//   IMAGE: N fireflies (of W x H), brightest ratio R at (x, y); values up to
//   V x the image's mean, their medians A..B x it
// (the last part says whether they are bright specks or noise in dark
// regions: a pixel below the image's mean is no speck).
#include <CLI/CLI.hpp>
#include <algorithm>
#include <iostream>
#include <vector>

#include "core/image/image_io.h"

namespace {

struct Count {
  size_t fireflies = 0;
  double worst_ratio = 0.0;
  uint32_t worst_x = 0, worst_y = 0;
  // Over the fireflies, relative to the image's mean value.
  double top_value = 0.0, least_median = 1e300, top_median = 0.0;
};

Count count_fireflies(const dtracer::FrameImage& image, double factor, double floor) {
  const uint32_t w = image.width(), h = image.height();
  const std::vector<float>& rgb = image.rgb();
  auto value = [&](uint32_t x, uint32_t y) {
    const size_t i = 3 * (size_t{y} * w + x);
    return (double(rgb[i]) + rgb[i + 1] + rgb[i + 2]) / 3.0;
  };
  double mean = 0.0;
  for (uint32_t y = 0; y < h; ++y) {
    for (uint32_t x = 0; x < w; ++x) mean += value(x, y);
  }
  mean /= double(w) * h;
  Count c;
  std::vector<double> window;
  for (uint32_t y = 0; y < h; ++y) {
    for (uint32_t x = 0; x < w; ++x) {
      window.clear();
      for (uint32_t yy = y > 0 ? y - 1 : 0; yy <= std::min(y + 1, h - 1); ++yy) {
        for (uint32_t xx = x > 0 ? x - 1 : 0; xx <= std::min(x + 1, w - 1); ++xx) {
          window.push_back(value(xx, yy));
        }
      }
      std::nth_element(window.begin(), window.begin() + window.size() / 2, window.end());
      const double median = std::max(window[window.size() / 2], floor * mean);
      const double v = value(x, y);
      if (!(v > factor * median)) continue;
      ++c.fireflies;
      const double ratio = median > 0.0 ? v / median : 1e30;
      if (ratio > c.worst_ratio) {
        c.worst_ratio = ratio;
        c.worst_x = x;
        c.worst_y = y;
      }
      c.top_value = std::max(c.top_value, v / mean);
      c.least_median = std::min(c.least_median, median / mean);
      c.top_median = std::max(c.top_median, median / mean);
    }
  }
  return c;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"Counts pixels brighter than FACTOR x their 3x3 median"};
  std::vector<std::string> images;
  double factor = 10.0, floor = 0.01;
  app.add_option("images", images, "linear images (EXR)")->required();
  app.add_option("--factor", factor, "how many times its neighbourhood's median (default 10)");
  app.add_option("--floor", floor,
                 "the median is taken as at least FLOOR x the image's mean (default 0.01)");
  CLI11_PARSE(app, argc, argv);
  try {
    for (const std::string& path : images) {
      const dtracer::FrameImage image = dtracer::read_linear_image(path);
      const Count c = count_fireflies(image, factor, floor);
      std::cout << path << ": " << c.fireflies << " fireflies (of " << image.width() << " x "
                << image.height() << ")";
      if (c.fireflies > 0) {
        std::cout << ", brightest ratio " << c.worst_ratio << " at (" << c.worst_x << ", "
                  << c.worst_y << "); values up to " << c.top_value
                  << " x the image's mean, their medians " << c.least_median << ".." << c.top_median
                  << " x it";
      }
      std::cout << "\n";
    }
  } catch (const std::exception& e) {
    std::cerr << "dtracer_fireflies: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
