// Image types shared by the modalities: 8-bit grey (up-view photos, reference images, pictures) and
// 32-bit float (range, depth and amplitude planes). Row-major, index y * width + x. File I/O lives
// in survey/common (OpenCV codecs); these types depend on nothing.
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

namespace bimloc::core {

template <typename T>
struct Image {
  int width = 0, height = 0;
  std::vector<T> pixels;

  Image() = default;
  Image(int w, int h, T fill = T{})
      : width(w), height(h), pixels(static_cast<std::size_t>(w) * static_cast<std::size_t>(h), fill) {}
  std::size_t index(int x, int y) const {
    return static_cast<std::size_t>(y) * static_cast<std::size_t>(width) + static_cast<std::size_t>(x);
  }
  T at(int x, int y) const { return pixels[index(x, y)]; }
  T& at(int x, int y) { return pixels[index(x, y)]; }
  bool empty() const { return pixels.empty(); }
};

using GrayImage = Image<std::uint8_t>;
using FloatImage = Image<float>;

}  // namespace bimloc::core
