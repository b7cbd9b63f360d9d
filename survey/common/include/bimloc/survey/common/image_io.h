// Image files through OpenCV's codecs, behind bimloc's own image types. Writers are atomic.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "bimloc/core/image.h"

namespace bimloc::survey {

// Any image OpenCV reads, EXIF orientation applied, converted to grey. Throws std::runtime_error
// naming the file.
core::GrayImage read_gray_image(const std::string& path);
// A 16-bit single-channel PNG (depth and range images). Throws std::runtime_error when unreadable or
// not 16-bit.
std::vector<std::uint16_t> read_png16(const std::string& path, int& width, int& height);

// PNG bytes of packed rows: 8-bit with 1 channel (grey) or 3 channels in B, G, R order (OpenCV's);
// 16-bit grey. Throws std::runtime_error naming `path` (for the message) when encoding fails.
std::string encode_png(const std::uint8_t* pixels, int width, int height, int channels, const std::string& path);
std::string encode_png16(const std::uint16_t* pixels, int width, int height, const std::string& path);

void write_png(const std::string& path, const core::GrayImage& image);  // atomic

}  // namespace bimloc::survey
