#include "bimloc/core/camera.h"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <stdexcept>

#include "bimloc/core/atomic_file.h"
#include "bimloc/core/limits.h"
#include "bimloc/core/text.h"

namespace bimloc::core {

using Eigen::Vector2d;
using Eigen::Vector3d;

void PinholeCamera::check() const {
  if (width <= 0 || height <= 0) throw std::invalid_argument("PinholeCamera: width and height must be > 0");
  if (!(fx > 0 && fy > 0 && std::isfinite(fx) && std::isfinite(fy)))
    throw std::invalid_argument("PinholeCamera: fx and fy must be finite and > 0");
  for (const double k : {k1, k2, p1, p2, k3})
    if (!std::isfinite(k)) throw std::invalid_argument("PinholeCamera: the distortion coefficients must be finite");
  if (!std::isfinite(cx) || !std::isfinite(cy)) throw std::invalid_argument("PinholeCamera: cx, cy must be finite");
}

Vector2d PinholeCamera::project(const Vector3d& p) const {
  const double x = p.x() / p.z(), y = p.y() / p.z();
  const double r2 = x * x + y * y;
  const double radial = 1 + r2 * (k1 + r2 * (k2 + r2 * k3));
  const double xd = x * radial + 2 * p1 * x * y + p2 * (r2 + 2 * x * x);
  const double yd = y * radial + p1 * (r2 + 2 * y * y) + 2 * p2 * x * y;
  return {fx * xd + cx, fy * yd + cy};
}

Vector3d PinholeCamera::ray(const Vector2d& pixel) const {
  const double xd = (pixel.x() - cx) / fx, yd = (pixel.y() - cy) / fy;
  double x = xd, y = yd;
  if (has_distortion()) {
    for (int i = 0; i < 20; ++i) {  // fixed-point inverse of the Brown-Conrady model
      const double r2 = x * x + y * y;
      const double radial = 1 + r2 * (k1 + r2 * (k2 + r2 * k3));
      const double dx = 2 * p1 * x * y + p2 * (r2 + 2 * x * x), dy = p1 * (r2 + 2 * y * y) + 2 * p2 * x * y;
      x = (xd - dx) / radial;
      y = (yd - dy) / radial;
    }
  }
  return {x, y, 1.0};
}

PinholeCamera PinholeCamera::scaled(double s) const {
  PinholeCamera c = *this;
  c.width = static_cast<int>(std::lround(width * s));
  c.height = static_cast<int>(std::lround(height * s));
  c.fx *= s, c.fy *= s;
  c.cx = (cx + 0.5) * s - 0.5;  // pixel centres at integers
  c.cy = (cy + 0.5) * s - 0.5;
  return c;
}

PinholeCamera parse_camera_json(const std::string& text, const std::string& name) {
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(text);
  } catch (const nlohmann::json::exception& e) {
    throw std::runtime_error(name + ": not JSON: " + core::json_error_text(e.what()));
  }
  PinholeCamera c;
  auto num = [&](const char* k, double& out, bool required) {
    if (!j.contains(k)) {
      if (required) throw std::runtime_error(name + ": missing field '" + k + "'");
      return;
    }
    if (!j[k].is_number()) throw std::runtime_error(name + ": field '" + k + "' must be a number");
    out = j[k].get<double>();
  };
  double w = 0, h = 0;
  num("width", w, true);
  num("height", h, true);
  if (w != std::floor(w) || h != std::floor(h) ||
      !image_size_allowed(static_cast<std::int64_t>(std::min(w, 1e12)), static_cast<std::int64_t>(std::min(h, 1e12)),
                          input_limits().max_image_pixels)) {
    throw std::runtime_error(name + ": width × height " + std::to_string(w) + " × " + std::to_string(h) +
                             " is not an image size (whole numbers, at most " +
                             std::to_string(input_limits().max_image_pixels) +
                             " pixels; BIMLOC_MAX_IMAGE_PIXELS raises the limit)");
  }
  c.width = static_cast<int>(w), c.height = static_cast<int>(h);
  num("fx", c.fx, true);
  num("fy", c.fy, true);
  num("cx", c.cx, true);
  num("cy", c.cy, true);
  num("k1", c.k1, false);
  num("k2", c.k2, false);
  num("p1", c.p1, false);
  num("p2", c.p2, false);
  num("k3", c.k3, false);
  try {
    c.check();
  } catch (const std::invalid_argument& e) {
    throw std::runtime_error(name + ": " + e.what());
  }
  return c;
}

PinholeCamera read_camera_json(const std::string& path) { return parse_camera_json(read_file(path), path); }

}  // namespace bimloc::core
