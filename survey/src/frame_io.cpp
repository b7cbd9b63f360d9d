// Frame files. PNG through OpenCV's codecs (encoded to memory, then written atomically by us).
#include "bimloc/survey/frame_io.h"

#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <random>
#include <sstream>
#include <stdexcept>

namespace bimloc::survey {
namespace {

std::string png_bytes(const cv::Mat& m, const std::string& path) {
  std::vector<uchar> buf;
  if (!cv::imencode(".png", m, buf)) throw std::runtime_error(path + ": PNG encoding failed");
  return std::string(buf.begin(), buf.end());
}

}  // namespace

bool parse_number(const std::string& s, double* value) {
  try {
    std::size_t used = 0;
    *value = std::stod(s, &used);
    return used > 0 && used == s.size();
  } catch (const std::exception&) {
    return false;
  }
}

void write_file_atomic(const std::string& path, std::string_view content) {
  namespace fs = std::filesystem;
  static std::mt19937_64 salt(static_cast<std::uint64_t>(::getpid()) * 0x9E3779B97F4A7C15ull);
  char suffix[24];
  std::snprintf(suffix, sizeof suffix, ".tmp-%08llx", static_cast<unsigned long long>(salt() & 0xFFFFFFFFull));
  const std::string tmp = path + suffix;
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out) throw std::runtime_error(path + ": cannot write (" + std::strerror(errno) + ")");
    out.write(content.data(), static_cast<std::streamsize>(content.size()));
    out.flush();
    if (!out) {
      std::error_code ec;
      fs::remove(tmp, ec);
      throw std::runtime_error(path + ": write failed (disk full?)");
    }
  }
  std::error_code ec;
  fs::rename(tmp, path, ec);
  if (ec) {
    fs::remove(tmp, ec);
    throw std::runtime_error(path + ": cannot rename the temporary file into place");
  }
}

void write_organized_pcd(const std::string& path, const RangeImage& img) {
  std::ostringstream os;
  os << "# .PCD v0.7 - Point Cloud Data file format\n"
     << "VERSION 0.7\nFIELDS x y z intensity\nSIZE 4 4 4 4\nTYPE F F F F\nCOUNT 1 1 1 1\n"
     << "WIDTH " << img.width << "\nHEIGHT " << img.height << "\nVIEWPOINT 0 0 0 1 0 0 0\n"
     << "POINTS " << img.size() << "\nDATA binary\n";
  std::string s = os.str();
  const std::size_t header = s.size();
  s.resize(header + img.size() * 16);
  char* p = s.data() + header;
  for (std::size_t i = 0; i < img.size(); ++i) {
    const float v[4] = {img.point_in_sensor[i].x(), img.point_in_sensor[i].y(), img.point_in_sensor[i].z(),
                        img.amplitude[i]};
    std::memcpy(p + 16 * i, v, 16);  // little endian hosts only (x86-64, aarch64)
  }
  write_file_atomic(path, s);
}

PcdHeader read_pcd_header(std::istream& in, const std::string& path) {
  PcdHeader h;
  std::string line;
  while (std::getline(in, line)) {
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.empty() || line[0] == '#') continue;
    std::istringstream ls(line);
    std::string key;
    ls >> key;
    if (key == "FIELDS") {
      for (std::string f; ls >> f;) h.fields.push_back(f);
    } else if (key == "SIZE") {
      for (int v; ls >> v;) h.sizes.push_back(v);
    } else if (key == "TYPE") {
      for (char v; ls >> v;) h.types.push_back(v);
    } else if (key == "COUNT") {
      for (int v; ls >> v;) h.counts.push_back(v);
    } else if (key == "WIDTH") {
      ls >> h.width;
    } else if (key == "HEIGHT") {
      ls >> h.height;
    } else if (key == "POINTS") {
      ls >> h.points;
    } else if (key == "DATA") {
      ls >> h.data;
      break;
    }
  }
  if (h.data.empty()) throw std::runtime_error(path + ": not a PCD file (no DATA line)");
  if (h.data != "ascii" && h.data != "binary")
    throw std::runtime_error(path + ": DATA " + h.data + " is not supported (ascii or binary)");
  if (h.counts.empty()) h.counts.assign(h.fields.size(), 1);
  if (h.fields.empty() || h.sizes.size() != h.fields.size() || h.types.size() != h.fields.size() ||
      h.counts.size() != h.fields.size())
    throw std::runtime_error(path + ": FIELDS, SIZE, TYPE and COUNT disagree");
  if (h.points == 0) h.points = static_cast<std::size_t>(std::max(h.width, 0)) * static_cast<std::size_t>(std::max(h.height, 1));
  return h;
}

RangeImage read_organized_pcd(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::runtime_error(path + ": cannot open");
  const PcdHeader h = read_pcd_header(in, path);
  const auto& fields = h.fields;
  const auto& sizes = h.sizes;
  const auto& types = h.types;
  const int width = h.width, height = h.height;
  const std::size_t points = h.points;
  const std::string& data = h.data;
  if (height <= 1 || width <= 0 || points != static_cast<std::size_t>(width) * height) {
    throw std::runtime_error(path + ": not an organized cloud (HEIGHT must be > 1 and POINTS = WIDTH·HEIGHT)");
  }
  int ix = -1, iy = -1, iz = -1, ii = -1;
  std::vector<int> offset(fields.size());
  int stride = 0;
  for (std::size_t f = 0; f < fields.size(); ++f) {
    offset[f] = stride;
    stride += sizes[f] * h.counts[f];
    const bool float4 = types[f] == 'F' && sizes[f] == 4 && h.counts[f] == 1;
    if (fields[f] == "x" && float4) ix = static_cast<int>(f);
    if (fields[f] == "y" && float4) iy = static_cast<int>(f);
    if (fields[f] == "z" && float4) iz = static_cast<int>(f);
    if (fields[f] == "intensity" && float4) ii = static_cast<int>(f);
  }
  if (ix < 0 || iy < 0 || iz < 0) throw std::runtime_error(path + ": needs float fields x y z");
  RangeImage img(width, height);
  std::vector<double> row(fields.size());
  std::vector<char> rec(static_cast<std::size_t>(stride));
  for (std::size_t i = 0; i < points; ++i) {
    float x, y, z, a = 0;
    if (data == "binary") {
      if (!in.read(rec.data(), stride)) throw std::runtime_error(path + ": truncated binary data at point " + std::to_string(i));
      std::memcpy(&x, rec.data() + offset[ix], 4);
      std::memcpy(&y, rec.data() + offset[iy], 4);
      std::memcpy(&z, rec.data() + offset[iz], 4);
      if (ii >= 0) std::memcpy(&a, rec.data() + offset[ii], 4);
    } else {
      for (auto& v : row) {
        std::string tok;
        if (!(in >> tok)) throw std::runtime_error(path + ": truncated ascii data at point " + std::to_string(i));
        v = (tok == "nan" || tok == "NaN") ? std::numeric_limits<double>::quiet_NaN() : std::stod(tok);
      }
      x = static_cast<float>(row[ix]);
      y = static_cast<float>(row[iy]);
      z = static_cast<float>(row[iz]);
      if (ii >= 0) a = static_cast<float>(row[ii]);
    }
    img.point_in_sensor[i] = {x, y, z};
    img.amplitude[i] = a;
    const float r = img.point_in_sensor[i].norm();
    img.range[i] = (std::isfinite(r) && r > 0) ? r : std::numeric_limits<float>::quiet_NaN();
    if (img.valid(i)) img.confidence[i] = 1.0f;
  }
  return img;
}

void write_range_png(const std::string& path, const RangeImage& img) {
  cv::Mat m(img.height, img.width, CV_16UC1);
  for (int v = 0; v < img.height; ++v) {
    for (int u = 0; u < img.width; ++u) {
      const float r = img.range[img.index(u, v)];
      m.at<std::uint16_t>(v, u) = (r == r && r > 0) ? static_cast<std::uint16_t>(std::min(65535.0f, std::round(r * 1000.0f))) : 0;
    }
  }
  write_file_atomic(path, png_bytes(m, path));
}

void write_amplitude_png(const std::string& path, const RangeImage& img) {
  cv::Mat m(img.height, img.width, CV_16UC1);
  for (int v = 0; v < img.height; ++v) {
    for (int u = 0; u < img.width; ++u) {
      const float a = img.amplitude[img.index(u, v)];
      m.at<std::uint16_t>(v, u) = static_cast<std::uint16_t>(std::clamp(std::round(a), 0.0f, 65535.0f));
    }
  }
  write_file_atomic(path, png_bytes(m, path));
}

void write_preview_png(const std::string& path, const RangeImage& img, double max_range_m) {
  cv::Mat m(img.height, 2 * img.width, CV_8UC3, cv::Scalar(0, 0, 0));
  // Amplitude on a log scale: ToF amplitudes span decades between near and far surfaces.
  float amax = 0;
  for (float a : img.amplitude) amax = std::max(amax, a);
  const double la = std::log1p(std::max(1.0f, amax));
  for (int v = 0; v < img.height; ++v) {
    for (int u = 0; u < img.width; ++u) {
      const std::size_t i = img.index(u, v);
      const float r = img.range[i];
      if (r == r) {
        const auto g = static_cast<uchar>(std::clamp(255.0 * (1.0 - r / max_range_m), 0.0, 255.0));
        m.at<cv::Vec3b>(v, u) = {g, g, g};
      } else {
        m.at<cv::Vec3b>(v, u) = {0, 0, 200};  // BGR red: invalid
      }
      const auto a = static_cast<uchar>(std::clamp(255.0 * std::log1p(std::max(0.0f, img.amplitude[i])) / la, 0.0, 255.0));
      m.at<cv::Vec3b>(v, img.width + u) = {a, a, a};
    }
  }
  write_file_atomic(path, png_bytes(m, path));
}

std::vector<std::uint16_t> read_png16(const std::string& path, int& width, int& height) {
  const cv::Mat m = cv::imread(path, cv::IMREAD_ANYDEPTH | cv::IMREAD_GRAYSCALE);
  if (m.empty()) throw std::runtime_error(path + ": cannot read the image");
  if (m.depth() != CV_16U || m.channels() != 1) throw std::runtime_error(path + ": not a 16-bit single-channel image");
  width = m.cols;
  height = m.rows;
  std::vector<std::uint16_t> out(static_cast<std::size_t>(width) * height);
  for (int v = 0; v < height; ++v) {
    for (int u = 0; u < width; ++u) out[static_cast<std::size_t>(v) * width + u] = m.at<std::uint16_t>(v, u);
  }
  return out;
}

std::string frame_stem(const std::string& dir, std::size_t index) {
  char name[32];
  std::snprintf(name, sizeof name, "%06zu", index);
  return (std::filesystem::path(dir) / name).string();
}

void write_frame(const std::string& dir, std::size_t index, const RangeImage& image, bool preview, double max_range_m) {
  const std::string stem = frame_stem(dir, index);
  write_organized_pcd(stem + ".pcd", image);
  write_range_png(stem + "_range.png", image);
  write_amplitude_png(stem + "_amplitude.png", image);
  if (preview) write_preview_png(stem + "_preview.png", image, max_range_m);
}

}  // namespace bimloc::survey
