// Frame files: PCD through core/pcd.h, PNG through survey/common/image_io.h, all written atomically.
#include "bimloc/survey/tof/frame_io.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <limits>
#include <stdexcept>
#include <vector>

#include "bimloc/core/atomic_file.h"
#include "bimloc/core/pcd.h"
#include "bimloc/survey/common/image_io.h"

namespace bimloc::survey {
void write_organized_pcd(const std::string& path, const RangeImage& img) {
  std::vector<core::PcdField> fields;
  for (const char* name : {"x", "y", "z", "intensity"}) fields.push_back({name, 4, 'F', 1});
  const core::PcdHeader header =
      core::make_pcd_header(fields, static_cast<std::uint64_t>(img.width), static_cast<std::uint64_t>(img.height));
  std::string records(img.size() * 16, '\0');
  for (std::size_t i = 0; i < img.size(); ++i) {
    const float v[4] = {img.point_in_sensor[i].x(), img.point_in_sensor[i].y(), img.point_in_sensor[i].z(),
                        img.amplitude[i]};
    std::memcpy(records.data() + 16 * i, v, 16);  // little endian hosts only (x86-64, aarch64)
  }
  core::write_pcd(path, header, records);
}

RangeImage read_organized_pcd(const std::string& path) {
  const core::PcdCloud pcd = core::read_pcd(path);
  const core::PcdHeader& h = pcd.header;
  if (h.height <= 1 || h.width == 0)
    throw std::runtime_error(path + ": not an organized cloud (HEIGHT must be > 1 and POINTS = WIDTH·HEIGHT)");
  if (h.width > 1 << 16 || h.height > 1 << 16)
    throw std::runtime_error(path + ": " + std::to_string(h.width) + " x " + std::to_string(h.height) +
                             " is larger than a range image can be (65536 a side)");
  auto float_field = [&](const char* name) -> const core::PcdField* {
    const int i = h.find(name);
    if (i < 0) return nullptr;
    const core::PcdField& f = h.fields[static_cast<std::size_t>(i)];
    return f.type == 'F' && f.size == 4 && f.count == 1 ? &f : nullptr;
  };
  const core::PcdField *fx = float_field("x"), *fy = float_field("y"), *fz = float_field("z");
  const core::PcdField* fi = float_field("intensity");
  if (!fx || !fy || !fz) throw std::runtime_error(path + ": needs float fields x y z");
  RangeImage img(static_cast<int>(h.width), static_cast<int>(h.height));
  for (std::size_t i = 0; i < pcd.size(); ++i) {
    img.point_in_sensor[i] = {static_cast<float>(pcd.value(i, *fx)), static_cast<float>(pcd.value(i, *fy)),
                              static_cast<float>(pcd.value(i, *fz))};
    img.amplitude[i] = fi ? static_cast<float>(pcd.value(i, *fi)) : 0.0f;
    const float r = img.point_in_sensor[i].norm();
    img.range[i] = (std::isfinite(r) && r > 0) ? r : std::numeric_limits<float>::quiet_NaN();
    if (img.valid(i)) img.confidence[i] = 1.0f;
  }
  return img;
}

void write_range_png(const std::string& path, const RangeImage& img) {
  std::vector<std::uint16_t> mm(img.size());
  for (std::size_t i = 0; i < img.size(); ++i) {
    const float r = img.range[i];
    mm[i] = (r == r && r > 0) ? static_cast<std::uint16_t>(std::min(65535.0f, std::round(r * 1000.0f))) : 0;
  }
  core::write_file_atomic(path, encode_png16(mm.data(), img.width, img.height, path));
}

void write_amplitude_png(const std::string& path, const RangeImage& img) {
  std::vector<std::uint16_t> counts(img.size());
  for (std::size_t i = 0; i < img.size(); ++i)
    counts[i] = static_cast<std::uint16_t>(std::clamp(std::round(img.amplitude[i]), 0.0f, 65535.0f));
  core::write_file_atomic(path, encode_png16(counts.data(), img.width, img.height, path));
}

void write_preview_png(const std::string& path, const RangeImage& img, double max_range_m) {
  // B, G, R rows: range on the left, amplitude on the right.
  const int w2 = 2 * img.width;
  std::vector<std::uint8_t> bgr(static_cast<std::size_t>(w2) * static_cast<std::size_t>(img.height) * 3, 0);
  auto put = [&](int u, int v, std::uint8_t b, std::uint8_t g, std::uint8_t r) {
    std::uint8_t* p =
        bgr.data() + (static_cast<std::size_t>(v) * static_cast<std::size_t>(w2) + static_cast<std::size_t>(u)) * 3;
    p[0] = b, p[1] = g, p[2] = r;
  };
  // Amplitude on a log scale: ToF amplitudes span decades between near and far surfaces.
  float amax = 0;
  for (float a : img.amplitude) amax = std::max(amax, a);
  const double la = std::log1p(std::max(1.0f, amax));
  for (int v = 0; v < img.height; ++v) {
    for (int u = 0; u < img.width; ++u) {
      const std::size_t i = img.index(u, v);
      const float r = img.range[i];
      if (r == r) {
        const auto g = static_cast<std::uint8_t>(std::clamp(255.0 * (1.0 - r / max_range_m), 0.0, 255.0));
        put(u, v, g, g, g);
      } else {
        put(u, v, 0, 0, 200);  // red: invalid
      }
      const auto a =
          static_cast<std::uint8_t>(std::clamp(255.0 * std::log1p(std::max(0.0f, img.amplitude[i])) / la, 0.0, 255.0));
      put(img.width + u, v, a, a, a);
    }
  }
  core::write_file_atomic(path, encode_png(bgr.data(), w2, img.height, 3, path));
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
