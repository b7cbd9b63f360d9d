// ToF frames on disk (ARCHITECTURE.md "File formats"): organized binary PCD (x y z intensity, NaN
// invalid, optical sensor frame), 16-bit range PNG (mm, radial), 16-bit amplitude PNG (counts,
// clamped), an optional preview PNG; every file written atomically (core/atomic_file.h).
#pragma once

#include <cstddef>
#include <string>

#include "bimloc/survey/tof/range_image.h"

namespace bimloc::survey {

void write_organized_pcd(const std::string& path, const RangeImage& image);
// Reads an organized PCD with float x y z (and optionally intensity) fields, any DATA; ranges
// are |xyz|, the intrinsics are left 0 (set them, e.g. from sensor.json, before update_points).
RangeImage read_organized_pcd(const std::string& path);

void write_range_png(const std::string& path, const RangeImage& image);      // mm, 0 = invalid
void write_amplitude_png(const std::string& path, const RangeImage& image);  // counts, clamped to 65535
// Range (0…max_range m → grey) and amplitude side by side, 8-bit; invalid pixels red.
void write_preview_png(const std::string& path, const RangeImage& image, double max_range_m);

// Paths of frame i in a run directory: DIR/000042.pcd, DIR/000042_range.png, ...
std::string frame_stem(const std::string& dir, std::size_t index);

// All outputs of one frame (pcd, range png, amplitude png, preview if asked).
void write_frame(const std::string& dir, std::size_t index, const RangeImage& image, bool preview, double max_range_m);

}  // namespace bimloc::survey
