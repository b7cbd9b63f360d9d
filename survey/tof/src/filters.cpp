#include "bimloc/survey/tof/filters.h"

#include <Eigen/Geometry>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <limits>
#include <queue>
#include <stdexcept>

#include "bimloc/core/angles.h"
#include "bimloc/core/atomic_file.h"
#include "bimloc/core/limits.h"
#include "bimloc/core/text.h"

namespace bimloc::survey {
namespace {

constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();

void require_rays(const RangeImage& img, const char* what) {
  if (!(img.camera.fx > 0 && img.camera.fy > 0)) {
    throw std::invalid_argument(std::string(what) +
                                ": the image has no intrinsics (fx, fy); set them from sensor.json");
  }
}

}  // namespace

void update_points(RangeImage& img) {
  require_rays(img, "update_points");
  for (std::size_t i = 0; i < img.size(); ++i) img.set_range(i, img.range[i]);
}

RangeImage median_filter(const RangeImage& in, int k) {
  if (k < 3 || k % 2 == 0 || k > kMaxMedianWindow)
    throw std::invalid_argument("median_filter: the window must be odd, from 3 to " + std::to_string(kMaxMedianWindow));
  require_rays(in, "median_filter");
  RangeImage out = in;
  const int h = k / 2;
  std::vector<float> win;
  win.reserve(static_cast<std::size_t>(k) * k);
  for (int v = 0; v < in.height; ++v) {
    for (int u = 0; u < in.width; ++u) {
      const std::size_t i = in.index(u, v);
      if (!in.valid(i)) continue;  // holes stay holes: the median does not invent returns
      win.clear();
      for (int dv = -h; dv <= h; ++dv) {
        for (int du = -h; du <= h; ++du) {
          const int uu = u + du, vv = v + dv;
          if (uu < 0 || vv < 0 || uu >= in.width || vv >= in.height) continue;
          const float r = in.range[in.index(uu, vv)];
          if (r == r) win.push_back(r);
        }
      }
      auto mid = win.begin() + static_cast<std::ptrdiff_t>(win.size() / 2);
      std::nth_element(win.begin(), mid, win.end());
      out.set_range(i, *mid);
    }
  }
  return out;
}

RangeImage amplitude_filter(const RangeImage& in, double min_amplitude, double min_confidence) {
  RangeImage out = in;
  for (std::size_t i = 0; i < in.size(); ++i) {
    if (in.valid(i) && (in.amplitude[i] < min_amplitude || in.confidence[i] < min_confidence)) {
      out.invalidate(i, kRemovedAmplitude);
    }
  }
  return out;
}

RangeImage jump_edge_filter(const RangeImage& in, double threshold_deg) {
  if (!(threshold_deg > 0 && threshold_deg < 90))
    throw std::invalid_argument("jump_edge_filter: threshold must be in (0, 90) deg");
  const double thr = core::rad_from_deg(threshold_deg);
  RangeImage out = in;
  // ξ: angle at p between the line of sight and the step to neighbour n (0 … 90°). The law of sines
  // form asin(|n| sin φ / |p − n|) folds obtuse angles onto acute ones; atan2 gives the same value
  // without the domain trouble of asin near 1.
  auto xi_small = [&](const Eigen::Vector3f& p, int u, int v) {
    if (u < 0 || v < 0 || u >= in.width || v >= in.height) return false;
    const std::size_t j = in.index(u, v);
    if (!in.valid(j)) return false;
    const Eigen::Vector3f to_origin = -p;
    const Eigen::Vector3f step = in.point_in_sensor[j] - p;
    const double a = std::atan2(to_origin.cross(step).norm(), to_origin.dot(step));  // 0 … π
    return std::min(a, M_PI - a) < thr;
  };
  const int axes[4][2] = {{1, 0}, {0, 1}, {1, 1}, {1, -1}};
  for (int v = 0; v < in.height; ++v) {
    for (int u = 0; u < in.width; ++u) {
      const std::size_t i = in.index(u, v);
      if (!in.valid(i)) continue;
      const Eigen::Vector3f& p = in.point_in_sensor[i];
      for (const auto& ax : axes) {
        if (xi_small(p, u + ax[0], v + ax[1]) && xi_small(p, u - ax[0], v - ax[1])) {
          out.invalidate(i, kRemovedJumpEdge);
          break;
        }
      }
    }
  }
  return out;
}

void UnwrapOptions::check() const {
  if (!(ambiguity_range > 0)) throw std::invalid_argument("UnwrapOptions: ambiguity_range must be > 0 (m)");
  if (!(amplitude_at_1m > 0))
    throw std::invalid_argument("UnwrapOptions: amplitude_at_1m must be > 0 (from the sensor preset)");
  if (!(min_reflectivity >= 0) || !(max_reflectivity > min_reflectivity) ||
      !(min_plausible_fraction > 0 && min_plausible_fraction <= 1)) {
    throw std::invalid_argument(
        "UnwrapOptions: need 0 <= min_reflectivity < max_reflectivity and a fraction in (0, 1]");
  }
  if (!(smooth_step > 0) || smooth_step >= ambiguity_range / 2)
    throw std::invalid_argument("UnwrapOptions: smooth_step must be in (0, ambiguity/2)");
  if (max_wraps < 0 || max_wraps > 20) throw std::invalid_argument("UnwrapOptions: max_wraps must be 0..20");
}

RangeImage unwrap_phase(const RangeImage& in, const UnwrapOptions& opt) {
  opt.check();
  require_rays(in, "unwrap_phase");
  const double R = opt.ambiguity_range;
  RangeImage out = in;
  const std::size_t N = in.size();
  std::vector<int> region(N, -1), rel(N, 0);
  std::vector<std::size_t> members;
  auto implied = [&](std::size_t i, double range) {  // ρ·cosθ a surface at `range` would need
    return static_cast<double>(in.amplitude[i]) * range * range / opt.amplitude_at_1m;
  };
  // A path through pixels whose noise approaches smooth_step would pick wrap edges out of noise.
  std::vector<bool> usable(N, false);
  for (std::size_t i = 0; i < N; ++i) {
    usable[i] = in.valid(i) && in.confidence[i] > opt.min_confidence;
    if (in.valid(i) && !usable[i]) out.invalidate(i, kRemovedWrap);
  }
  int next_region = 0;
  for (std::size_t seed = 0; seed < N; ++seed) {
    if (!usable[seed] || region[seed] >= 0) continue;
    // Path following (Itoh 1982) over 4-neighbours: a step of about ±R is a wrap edge.
    members.clear();
    std::queue<std::size_t> q;
    region[seed] = next_region;
    q.push(seed);
    while (!q.empty()) {
      const std::size_t p = q.front();
      q.pop();
      members.push_back(p);
      const int u = static_cast<int>(p % in.width), v = static_cast<int>(p / in.width);
      const int nb[4][2] = {{u + 1, v}, {u - 1, v}, {u, v + 1}, {u, v - 1}};
      for (const auto& c : nb) {
        if (c[0] < 0 || c[1] < 0 || c[0] >= in.width || c[1] >= in.height) continue;
        const std::size_t n = in.index(c[0], c[1]);
        if (!usable[n] || region[n] >= 0) continue;
        const double d = static_cast<double>(in.range[n]) - in.range[p];
        const double w = std::round(d / R);
        if (std::abs(d - w * R) >= opt.smooth_step) continue;
        // A depth edge of about R looks like a wrap edge in range, not in amplitude (∝ 1/d²): one
        // surface's neighbouring pixels have similar amplitudes.
        const double ratio = static_cast<double>(in.amplitude[n]) / std::max(1e-6f, in.amplitude[p]);
        if (!(ratio < opt.max_amplitude_ratio && ratio > 1.0 / opt.max_amplitude_ratio)) continue;
        region[n] = next_region;
        rel[n] = rel[p] - static_cast<int>(w);
        q.push(n);
      }
    }
    ++next_region;
    int kmin = 0, kmax = 0;
    for (std::size_t p : members) {
      kmin = std::min(kmin, rel[p]);
      kmax = std::max(kmax, rel[p]);
    }
    // The region's common offset K. Amplitude bounds it from both sides: a larger offset makes every
    // pixel's implied ρ·cosθ larger. Brighter than white (with margin for multipath) is impossible,
    // so a few such pixels give a hard upper bound K_hi; too dark gives a soft lower bound K_lo when
    // most pixels agree. The nearest consistent offset is taken, K = min(K_lo, K_hi), unless the
    // region would then be suspiciously dark while a larger offset is still possible: a wrapped
    // surface reads at most (r / (r + R))² < ¼ of its true ρ·cosθ, so a dim region that could be
    // farther is flagged rather than guessed (with one frequency a dim far region and a dark near
    // one look alike).
    // A mislinked pixel (a mixed pixel across a wrap edge) shifts its relative count, so offsets
    // that leave a few pixels at a negative count are allowed; those pixels are removed below.
    const double n = static_cast<double>(members.size());
    const double tolerance = std::max(2.0, opt.max_bright_fraction * n);
    int k_hi = std::numeric_limits<int>::min(), k_lo = std::numeric_limits<int>::min();
    for (int K = -kmax; K + kmin <= opt.max_wraps; ++K) {
      std::size_t bright = 0, dark = 0, negative = 0;
      for (std::size_t p : members) {
        const int k = rel[p] + K;
        if (k < 0) {
          ++negative;
          continue;
        }
        const double rho = implied(p, in.range[p] + k * R);
        bright += rho > opt.max_reflectivity;
        dark += rho < opt.min_reflectivity;
      }
      if (static_cast<double>(bright) > tolerance) break;  // brightness only grows with K
      if (static_cast<double>(negative) > tolerance) continue;
      k_hi = K;
      if (k_lo == std::numeric_limits<int>::min() &&
          static_cast<double>(dark) <= (1.0 - opt.min_plausible_fraction) * n)
        k_lo = K;
    }
    const int kNone = std::numeric_limits<int>::min();
    int K = k_lo != kNone ? std::min(k_lo, k_hi) : k_hi;
    bool decided = k_hi != kNone;
    if (decided && K < k_hi) {
      std::vector<double> rho;
      rho.reserve(members.size());
      for (std::size_t p : members) rho.push_back(implied(p, in.range[p] + std::max(0, rel[p] + K) * R));
      std::nth_element(rho.begin(), rho.begin() + static_cast<std::ptrdiff_t>(rho.size() / 2), rho.end());
      decided = rho[rho.size() / 2] >= opt.suspicious_reflectivity;
    }
    if (!decided) K = 0;
    for (std::size_t p : members) {
      const int k = rel[p] + K;
      if (!decided || k < 0) {
        out.invalidate(p, kRemovedWrap);
        continue;
      }
      const double r = in.range[p] + k * R;
      const double rho = implied(p, r);
      if (rho < opt.min_reflectivity || rho > opt.max_reflectivity) {
        out.invalidate(p, kRemovedWrap);
        continue;
      }
      if (k != 0) {
        out.set_range(p, static_cast<float>(r));
        out.flags[p] |= kUnwrapped;
      }
    }
  }
  return out;
}

RangeImage temporal_average(const std::vector<RangeImage>& frames) {
  if (frames.empty()) throw std::invalid_argument("temporal_average: no frames");
  RangeImage out = frames.front();
  for (const RangeImage& f : frames) {
    if (f.width != out.width || f.height != out.height)
      throw std::invalid_argument("temporal_average: frames differ in size");
  }
  for (std::size_t i = 0; i < out.size(); ++i) {
    double sr = 0, sa = 0, sc = 0;
    int n = 0;
    std::uint8_t flags = 0;
    for (const RangeImage& f : frames) {
      flags |= f.flags[i];
      if (!f.valid(i)) continue;
      sr += f.range[i];
      sa += f.amplitude[i];
      sc += f.confidence[i];
      ++n;
    }
    out.flags[i] = flags;
    if (2 * n < static_cast<int>(frames.size()) || n == 0) {
      out.invalidate(i, 0);
      continue;
    }
    out.amplitude[i] = static_cast<float>(sa / n);
    out.confidence[i] = static_cast<float>(sc / n);
    if (out.camera.fx > 0) {
      out.set_range(i, static_cast<float>(sr / n));
    } else {
      // No intrinsics (e.g. read from a PCD): average the points, the range follows.
      Eigen::Vector3f s = Eigen::Vector3f::Zero();
      for (const RangeImage& f : frames)
        if (f.valid(i)) s += f.point_in_sensor[i];
      out.point_in_sensor[i] = s / static_cast<float>(n);
      out.range[i] = static_cast<float>(sr / n);
    }
  }
  return out;
}

RangeImage range_image_from_depth(const std::vector<std::uint16_t>& depth, const core::PinholeCamera& K,
                                  double depth_scale) {
  if (!(depth_scale > 0)) throw std::invalid_argument("range_image_from_depth: depth_scale must be > 0");
  if (depth.size() != static_cast<std::size_t>(K.width) * K.height) {
    throw std::invalid_argument("range_image_from_depth: image size does not match the intrinsics");
  }
  RangeImage img(K.width, K.height);
  img.camera = K;
  for (int v = 0; v < K.height; ++v) {
    for (int u = 0; u < K.width; ++u) {
      const std::size_t i = img.index(u, v);
      if (depth[i] == 0) continue;
      const double z = depth[i] / depth_scale;
      const Eigen::Vector3f p(static_cast<float>(z * (u - K.cx) / K.fx), static_cast<float>(z * (v - K.cy) / K.fy),
                              static_cast<float>(z));
      img.point_in_sensor[i] = p;
      img.range[i] = p.norm();
      img.amplitude[i] = 1.0f;
      img.confidence[i] = 1.0f;
    }
  }
  return img;
}

core::PinholeCamera read_open3d_intrinsics(const std::string& path) {
  const std::string text = core::read_file(path);
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(text);
  } catch (const nlohmann::json::exception& e) {
    throw std::runtime_error(path + ": not valid JSON (" + core::json_error_text(e.what()) + ")");
  }
  for (const char* k : {"width", "height", "intrinsic_matrix"}) {
    if (!j.contains(k)) throw std::runtime_error(path + ": missing field '" + std::string(k) + "'");
  }
  const auto& m = j["intrinsic_matrix"];
  if (!m.is_array() || m.size() != 9) throw std::runtime_error(path + ": 'intrinsic_matrix' must hold 9 numbers");
  core::PinholeCamera K;
  if (!j["width"].is_number_integer() || !j["height"].is_number_integer())
    throw std::runtime_error(path + ": 'width' and 'height' must be whole numbers of pixels");
  try {
    K.width = j["width"].get<int>();
    K.height = j["height"].get<int>();
    // Open3D writes the 3 × 3 matrix column-major: fx 0 0 | 0 fy 0 | cx cy 1.
    K.fx = m[0].get<double>();
    K.fy = m[4].get<double>();
    K.cx = m[6].get<double>();
    K.cy = m[7].get<double>();
  } catch (const nlohmann::json::exception&) {
    throw std::runtime_error(path + ": 'width' and 'height' must be whole numbers and 'intrinsic_matrix' numbers");
  }
  // Focal lengths of a depth camera: a pixel to a million pixels; the principal point near the image.
  if (!(K.fx >= 1 && K.fy >= 1 && K.fx <= 1e6 && K.fy <= 1e6 && std::abs(K.cx) <= 2.0 * K.width &&
        std::abs(K.cy) <= 2.0 * K.height) ||
      !core::image_size_allowed(K.width, K.height, core::input_limits().max_image_pixels))
    throw std::runtime_error(path + ": invalid intrinsics (finite positive focal lengths; width × height at most " +
                             std::to_string(core::input_limits().max_image_pixels) + " pixels)");
  return K;
}

}  // namespace bimloc::survey
