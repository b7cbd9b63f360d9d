// ToF frames on disk (ARCHITECTURE.md "File formats"): organized binary PCD (x y z intensity, NaN
// invalid, optical sensor frame), 16-bit range PNG (mm, radial), 16-bit amplitude PNG (counts,
// clamped), an optional preview PNG; every file written to a temporary name and renamed.
// OpenCV stays inside frame_io.cpp.
#pragma once

#include <cstdint>
#include <istream>
#include <string>
#include <string_view>
#include <vector>

#include "bimloc/survey/range_image.h"

namespace bimloc::survey {

// Writes `content` to PATH through PATH.tmp-XXXXXX + rename. Throws std::runtime_error("PATH: why").
void write_file_atomic(const std::string& path, std::string_view content);

// The whole of `s` as a number (std::stod, nothing left over); false if it is not one. Infinity and
// NaN parse: callers that need finite values check them (and say so in their message).
bool parse_number(const std::string& s, double* value);

// The header of a PCD file (v0.7), read up to and including its DATA line; the stream is left at the
// first data byte. COUNT defaults to 1 per field, HEIGHT to 1, POINTS to WIDTH*HEIGHT. Throws
// std::runtime_error("PATH: why") when there is no DATA line, DATA is neither ascii nor binary, or
// FIELDS/SIZE/TYPE/COUNT disagree. One parser for every PCD reader of the project's frames.
struct PcdHeader {
  std::vector<std::string> fields;
  std::vector<int> sizes, counts;
  std::vector<char> types;
  int width = 0, height = 1;
  std::size_t points = 0;
  std::string data;  // "ascii" or "binary"
};
PcdHeader read_pcd_header(std::istream& in, const std::string& path);

void write_organized_pcd(const std::string& path, const RangeImage& image);
// Reads an organized PCD with x y z (and optionally intensity) fields, DATA binary or ascii; ranges
// are |xyz|, the intrinsics are left 0 (set them, e.g. from sensor.json, before update_points).
RangeImage read_organized_pcd(const std::string& path);

void write_range_png(const std::string& path, const RangeImage& image);      // mm, 0 = invalid
void write_amplitude_png(const std::string& path, const RangeImage& image);  // counts, clamped to 65535
// Range (0…max_range m → grey) and amplitude side by side, 8-bit; invalid pixels red.
void write_preview_png(const std::string& path, const RangeImage& image, double max_range_m);

// A 16-bit single-channel PNG (depth images). Throws std::runtime_error when unreadable or not 16-bit.
std::vector<std::uint16_t> read_png16(const std::string& path, int& width, int& height);

// Paths of frame i in a run directory: DIR/000042.pcd, DIR/000042_range.png, ...
std::string frame_stem(const std::string& dir, std::size_t index);

// All outputs of one frame (pcd, range png, amplitude png, preview if asked).
void write_frame(const std::string& dir, std::size_t index, const RangeImage& image, bool preview, double max_range_m);

}  // namespace bimloc::survey
