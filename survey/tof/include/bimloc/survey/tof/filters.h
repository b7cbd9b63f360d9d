// Range-image preprocessing for real and simulated ToF frames (thesis, publication 5: median filter,
// jump-edge filter for mixed pixels, low-amplitude rejection, phase unwrapping, temporal averaging).
// Each filter returns a new image; removed pixels become NaN and carry a kRemoved* flag.
#pragma once

#include <string>
#include <vector>

#include "bimloc/survey/tof/range_image.h"
#include "bimloc/survey/tof/sensor.h"

namespace bimloc::survey {

// The largest median window: k² ranges sorted per pixel; 31 already spans a tenth of an SR4000 frame.
constexpr int kMaxMedianWindow = 31;

// Median of the valid ranges in a k × k window (k odd, 3..kMaxMedianWindow); XYZ recomputed along the
// pixel ray.
RangeImage median_filter(const RangeImage& in, int k);

// Removes pixels with amplitude below min_amplitude (counts) or confidence below min_confidence.
RangeImage amplitude_filter(const RangeImage& in, double min_amplitude, double min_confidence = 0.0);

// Jump-edge filter. For a pixel p and a neighbour n, the angle at p in the triangle (sensor origin,
// p, n) is ξ = asin(|n| · sin φ / |p − n|), φ the angle between the two rays (May et al. 2009, used in
// the thesis): the angle between the line of sight and the step to the neighbour. A mixed pixel sits
// on the line of sight between a foreground and a background surface, so ξ is small towards BOTH
// neighbours along some image axis; a valid edge pixel has a small ξ only towards the far side.
// A pixel is removed when, along one of the four axes (horizontal, vertical, two diagonals), both
// neighbours give ξ < threshold.
RangeImage jump_edge_filter(const RangeImage& in, double threshold_deg);

struct UnwrapOptions {
  double ambiguity_range = 5.0;           // m, c / (2f)
  double amplitude_at_1m = 0;             // counts, sensor preset (ρ = 1, 1 m, normal incidence)
  double min_reflectivity = 0.05;         // plausible band of the amplitude-implied ρ·cosθ = A · d² / A1
  double max_reflectivity = 1.5;          // above white: multipath and noise add light
  double min_plausible_fraction = 0.9;    // of a region's pixels in the band, for an offset to explain it
  double max_bright_fraction = 0.01;      // of a region's pixels brighter than white, to rule an offset out
  double suspicious_reflectivity = 0.25;  // median implied ρ·cosθ below this, with a farther offset possible: flagged
  double smooth_step = 0.15;              // m: neighbours closer than this (modulo the ambiguity) are one surface
  double max_amplitude_ratio = 2.0;       // ... and their amplitudes within this factor
  int max_wraps = 3;
  double min_confidence = 0.5;  // pixels at or below this confidence are too noisy to follow: removed
                                // (presets: confidence 0.5 = predicted σ of 7.5 cm)
  void check() const;
};
// Spatial phase unwrapping: pixels are grouped into regions linked by steps < smooth_step (and similar
// amplitudes), where a
// step of ±ambiguity_range (± smooth_step) counts as a wrap edge and shifts the wrap count (Itoh-style
// path following). A region's common offset is the nearest one whose amplitude-implied ρ·cosθ
// (A · d² / A1) is plausible; a region too bright for any offset, or dim enough to be a wrapped far
// surface while a farther offset is possible, is removed (kRemovedWrap) rather than guessed: with
// one modulation frequency a dim far region and a dark near one look alike.
// Shifted pixels carry kUnwrapped.
RangeImage unwrap_phase(const RangeImage& in, const UnwrapOptions& options);

// Per-pixel mean of the valid ranges (and amplitudes) of frames taken from the same pose; a pixel
// valid in fewer than half the frames is invalid. All frames must have the same size.
RangeImage temporal_average(const std::vector<RangeImage>& frames);

// XYZ from range along the rays of the given intrinsics (after a filter changed ranges).
void update_points(RangeImage& image);

// A depth image (z, not radial range) to a range image: depth = value / depth_scale metres
// (TUM: 5000, Redwood / Open3D: 1000), 0 = invalid. Amplitude is set to 1 where valid.
RangeImage range_image_from_depth(const std::vector<std::uint16_t>& depth, const core::PinholeCamera& camera,
                                  double depth_scale);
// Open3D PinholeCameraIntrinsic JSON (camera_primesense.json: column-major intrinsic_matrix).
core::PinholeCamera read_open3d_intrinsics(const std::string& path);

}  // namespace bimloc::survey
