#include "bimloc/survey/common/image_io.h"

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include <algorithm>
#include <stdexcept>

#include "bimloc/core/atomic_file.h"

namespace bimloc::survey {
namespace {

std::string encode(const cv::Mat& m, const std::string& path) {
  std::vector<uchar> buf;
  if (!cv::imencode(".png", m, buf)) throw std::runtime_error(path + ": PNG encoding failed");
  return std::string(buf.begin(), buf.end());
}

}  // namespace

core::GrayImage read_gray_image(const std::string& path) {
  // IMREAD_GRAYSCALE applies the EXIF orientation (OpenCV ≥ 3.1) unless IMREAD_IGNORE_ORIENTATION.
  cv::Mat m = cv::imread(path, cv::IMREAD_GRAYSCALE);
  if (m.empty())
    throw std::runtime_error(path + ": cannot read the image (missing, or not an image format OpenCV reads)");
  core::GrayImage g(m.cols, m.rows);
  for (int y = 0; y < m.rows; ++y)
    std::copy(m.ptr(y), m.ptr(y) + m.cols, g.pixels.begin() + static_cast<long>(y) * m.cols);
  return g;
}

std::vector<std::uint16_t> read_png16(const std::string& path, int& width, int& height) {
  const cv::Mat m = cv::imread(path, cv::IMREAD_ANYDEPTH | cv::IMREAD_GRAYSCALE);
  if (m.empty()) throw std::runtime_error(path + ": cannot read the image");
  if (m.depth() != CV_16U || m.channels() != 1) throw std::runtime_error(path + ": not a 16-bit single-channel image");
  width = m.cols;
  height = m.rows;
  std::vector<std::uint16_t> out(static_cast<std::size_t>(width) * static_cast<std::size_t>(height));
  for (int v = 0; v < height; ++v) {
    const auto* row = m.ptr<std::uint16_t>(v);
    std::copy(row, row + width, out.begin() + static_cast<long>(v) * width);
  }
  return out;
}

std::string encode_png(const std::uint8_t* pixels, int width, int height, int channels, const std::string& path) {
  if (channels != 1 && channels != 3) throw std::invalid_argument("encode_png: 1 or 3 channels");
  const cv::Mat m(height, width, channels == 1 ? CV_8UC1 : CV_8UC3, const_cast<std::uint8_t*>(pixels));
  return encode(m, path);
}

std::string encode_png16(const std::uint16_t* pixels, int width, int height, const std::string& path) {
  const cv::Mat m(height, width, CV_16UC1, const_cast<std::uint16_t*>(pixels));
  return encode(m, path);
}

void write_png(const std::string& path, const core::GrayImage& image) {
  core::write_file_atomic(path, encode_png(image.pixels.data(), image.width, image.height, 1, path));
}

}  // namespace bimloc::survey
