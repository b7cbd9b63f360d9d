#include "bimloc/survey/tof/range_image.h"

#include <limits>

namespace bimloc::survey {

RangeImage::RangeImage(int w, int h) : width(w), height(h) {
  const std::size_t n = static_cast<std::size_t>(w) * static_cast<std::size_t>(h);
  const float nan = std::numeric_limits<float>::quiet_NaN();
  range.assign(n, nan);
  amplitude.assign(n, 0.0f);
  confidence.assign(n, 0.0f);
  point_in_sensor.assign(n, Eigen::Vector3f::Constant(nan));
  flags.assign(n, 0);
}

std::size_t RangeImage::valid_count() const {
  std::size_t c = 0;
  for (std::size_t i = 0; i < range.size(); ++i) c += valid(i) ? 1 : 0;
  return c;
}

void RangeImage::invalidate(std::size_t i, std::uint8_t flag) {
  const float nan = std::numeric_limits<float>::quiet_NaN();
  range[i] = nan;
  point_in_sensor[i] = Eigen::Vector3f::Constant(nan);
  confidence[i] = 0.0f;
  flags[i] |= flag;
}

Eigen::Vector3f RangeImage::ray(int u, int v) const {
  return Eigen::Vector3f(static_cast<float>((u - camera.cx) / camera.fx),
                         static_cast<float>((v - camera.cy) / camera.fy), 1.0f)
      .normalized();
}

void RangeImage::set_range(std::size_t i, float r) {
  range[i] = r;
  if (r != r) {
    point_in_sensor[i] = Eigen::Vector3f::Constant(r);
    return;
  }
  const int u = static_cast<int>(i % static_cast<std::size_t>(width));
  const int v = static_cast<int>(i / static_cast<std::size_t>(width));
  point_in_sensor[i] = r * ray(u, v);
}

}  // namespace bimloc::survey
