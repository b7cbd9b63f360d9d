// One ToF frame as an organized image: range, amplitude, confidence and XYZ per pixel, optical
// sensor frame (x right, y down, z forward). Row-major, index v * width + u.
#pragma once

#include <Eigen/Core>

#include <cstdint>
#include <vector>

#include "bimloc/core/camera.h"

namespace bimloc::survey {

// Per-pixel flags. Simulator truth (kWrapped, kMixed, kMultipath) lets tests and users see why a
// pixel is wrong; filters set kRemoved* when they invalidate a pixel.
enum PixelFlag : std::uint8_t {
  kWrapped = 1,           // simulator: the true range exceeded c/(2f), the reading is wrapped
  kMixed = 2,             // simulator: the sub-samples' ranges spread over more than 5 cm
  kMultipath = 4,         // simulator: a secondary reflection added to the phasor
  kRemovedAmplitude = 8,  // filter: amplitude / confidence threshold
  kRemovedJumpEdge = 16,  // filter: jump-edge (mixed pixel) filter
  kRemovedWrap = 32,      // filter: phase unwrapping could not decide the wrap count
  kUnwrapped = 64,        // filter: the range was shifted by a multiple of c/(2f)
};

struct RangeImage {
  int width = 0, height = 0;
  core::PinholeCamera camera;                    // the pixel rays (fx = 0: unknown, e.g. a frame read from a PCD)
  std::vector<float> range;                      // m, radial distance along the pixel ray; NaN = invalid
  std::vector<float> amplitude;                  // counts (sensor units); 0 where invalid
  std::vector<float> confidence;                 // [0, 1]
  std::vector<Eigen::Vector3f> point_in_sensor;  // m; NaN where invalid
  std::vector<std::uint8_t> flags;               // PixelFlag bits

  RangeImage() = default;
  RangeImage(int w, int h);  // all invalid
  std::size_t size() const { return range.size(); }
  std::size_t index(int u, int v) const {
    return static_cast<std::size_t>(v) * static_cast<std::size_t>(width) + static_cast<std::size_t>(u);
  }
  bool valid(std::size_t i) const { return range[i] == range[i]; }
  std::size_t valid_count() const;
  void invalidate(std::size_t i, std::uint8_t flag);
  // Unit ray of pixel (u, v), optical frame.
  Eigen::Vector3f ray(int u, int v) const;
  // Sets range (m; NaN = invalid) and the point along the pixel ray.
  void set_range(std::size_t i, float range_m);
};

}  // namespace bimloc::survey
