#include "bimloc/viewer/deviation.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <numeric>
#include <stdexcept>

namespace bimloc::viewer {

std::array<std::uint8_t, 3> deviation_colour(float d, double scale_m) {
  if (!std::isfinite(d)) return {150, 150, 150};
  const double t = std::clamp(static_cast<double>(d) / scale_m, -1.0, 1.0);
  const auto fade = static_cast<std::uint8_t>(std::lround(255.0 * (1.0 - std::abs(t))));
  if (t >= 0) return {255, fade, fade};  // white -> red
  return {fade, fade, 255};              // white -> blue
}

FloorPlan render_deviation_plan(const model::Building& b, const std::vector<Eigen::Vector3f>& points,
                                const std::vector<float>& deviation, double scale_m, const FloorPlanOptions& o) {
  if (points.size() != deviation.size())
    throw std::invalid_argument("deviation plan: " + std::to_string(points.size()) + " points but " +
                                std::to_string(deviation.size()) + " deviations");
  if (!(scale_m > 0 && std::isfinite(scale_m))) throw std::invalid_argument("deviation plan: scale_m must be positive");
  FloorPlan plan = render_floor_plan(b, {}, {}, {}, o);
  std::vector<std::size_t> order(points.size());
  std::iota(order.begin(), order.end(), 0);
  auto magnitude = [&](std::size_t i) { return std::isfinite(deviation[i]) ? std::abs(deviation[i]) : -1.0f; };
  std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t c) { return magnitude(a) < magnitude(c); });
  RgbImage& img = plan.image;
  for (std::size_t i : order) {
    if (!points[i].allFinite()) continue;
    const Eigen::Vector2d px = plan.transform.pixel(points[i].head<2>().cast<double>());
    const long x = std::lround(px.x()), y = std::lround(px.y());
    if (x < 0 || y < 0 || x >= img.width || y >= img.height) continue;
    const auto c = deviation_colour(deviation[i], scale_m);
    std::uint8_t* p =
        &img.rgb[(static_cast<std::size_t>(y) * static_cast<std::size_t>(img.width) + static_cast<std::size_t>(x)) * 3];
    p[0] = c[0], p[1] = c[1], p[2] = c[2];
  }
  return plan;
}

std::string deviation_cloud_ply(const std::vector<Eigen::Vector3f>& points, const std::vector<float>& deviation,
                                double scale_m) {
  if (points.size() != deviation.size())
    throw std::invalid_argument("deviation cloud: " + std::to_string(points.size()) + " points but " +
                                std::to_string(deviation.size()) + " deviations");
  std::string out =
      "ply\nformat binary_little_endian 1.0\ncomment bimloc map compare: deviation from the model (m), building "
      "frame\nelement vertex " +
      std::to_string(points.size()) +
      "\nproperty float x\nproperty float y\nproperty float z\nproperty uchar red\nproperty uchar green\nproperty "
      "uchar blue\nproperty float deviation\nend_header\n";
  static_assert(sizeof(float) == 4);
  const std::uint16_t probe = 1;
  unsigned char little = 0;
  std::memcpy(&little, &probe, 1);
  if (!little) throw std::runtime_error("deviation cloud: big-endian machines are not supported");
  out.reserve(out.size() + points.size() * 19);
  for (std::size_t i = 0; i < points.size(); ++i) {
    const float xyz[3] = {points[i].x(), points[i].y(), points[i].z()};
    out.append(reinterpret_cast<const char*>(xyz), sizeof xyz);
    const auto c = deviation_colour(deviation[i], scale_m);
    out.append(reinterpret_cast<const char*>(c.data()), 3);
    out.append(reinterpret_cast<const char*>(&deviation[i]), sizeof(float));
  }
  return out;
}

}  // namespace bimloc::viewer
