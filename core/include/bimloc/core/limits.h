// Input limits: the largest sizes a file or an option may declare. Readers check a declared size
// against these (and against the bytes actually there) before committing memory for it, so that a
// header that lies costs an error message, not gigabytes. Each limit is overridable through an
// environment variable, read once.
#pragma once

#include <cstdint>

namespace bimloc::core {

struct InputLimits {
  // Images: photos, rendered up-views, camera models (BIMLOC_MAX_IMAGE_PIXELS). 100 MP holds every
  // phone and DSLR photo; a side longer than max_image_side_px is refused too.
  std::uint64_t max_image_pixels = 100'000'000;
  int max_image_side_px = 65'535;
  // ToF sensor models: pixels per frame (BIMLOC_MAX_SENSOR_PIXELS). Time-of-flight cameras have at most
  // about 1 MP (the Kinect v2 512×424, the Helios2 640×480); 4 MP leaves room for binned stereo depth.
  std::uint64_t max_sensor_pixels = 4'194'304;
  // Point clouds: points per file (BIMLOC_MAX_POINTS), 268 M points (several GB in memory).
  std::uint64_t max_points = std::uint64_t{1} << 28;
};

// The defaults, overridden by the environment variables above where they hold a positive whole number.
const InputLimits& input_limits();

// Whether width × height is a size the limits accept (both sides positive).
bool image_size_allowed(std::int64_t width, std::int64_t height, std::uint64_t max_pixels);

}  // namespace bimloc::core
