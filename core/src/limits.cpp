#include "bimloc/core/limits.h"

#include <cstdlib>
#include <string>

#include "bimloc/core/text.h"

namespace bimloc::core {
namespace {

void override_from(const char* variable, std::uint64_t& limit) {
  const char* text = std::getenv(variable);
  std::uint64_t v = 0;
  if (text && parse_number(trim(text), v) && v > 0) limit = v;
}

}  // namespace

const InputLimits& input_limits() {
  static const InputLimits limits = [] {
    InputLimits l;
    override_from("BIMLOC_MAX_IMAGE_PIXELS", l.max_image_pixels);
    override_from("BIMLOC_MAX_SENSOR_PIXELS", l.max_sensor_pixels);
    override_from("BIMLOC_MAX_POINTS", l.max_points);
    return l;
  }();
  return limits;
}

bool image_size_allowed(std::int64_t width, std::int64_t height, std::uint64_t max_pixels) {
  const std::int64_t side = input_limits().max_image_side_px;
  if (width <= 0 || height <= 0 || width > side || height > side) return false;
  return static_cast<std::uint64_t>(width) * static_cast<std::uint64_t>(height) <= max_pixels;
}

}  // namespace bimloc::core
