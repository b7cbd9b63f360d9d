#include "bimloc/registration/multipath.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "bimloc/survey/common/scene.h"
#include "bimloc/survey/tof/simulate.h"

namespace bimloc::registration {

void MultipathOptions::check() const {
  if (downsample < 1 || downsample > 32) throw std::invalid_argument("MultipathOptions: downsample must be 1..32");
  if (patches < 1 || patches > 4096) throw std::invalid_argument("MultipathOptions: patches must be 1..4096");
  if (!(reflectivity > 0 && reflectivity <= 1))
    throw std::invalid_argument("MultipathOptions: reflectivity must be in (0, 1]");
  if (iterations < 1 || iterations > 10) throw std::invalid_argument("MultipathOptions: iterations must be 1..10");
}

struct MultipathModel::Impl {
  survey::Scene scene;
  core::PinholeCamera camera;  // the frame's
  survey::SensorModel coarse;  // the prediction grid: the same field of view, downsample× fewer pixels a side
  MultipathOptions options;
  Impl(survey::Scene s) : scene(std::move(s)) {}
};

MultipathModel::MultipathModel(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
MultipathModel::~MultipathModel() = default;

std::shared_ptr<const MultipathModel> MultipathModel::build(const model::Building& building,
                                                            const core::PinholeCamera& camera,
                                                            double modulation_frequency_hz,
                                                            const MultipathOptions& options) {
  options.check();
  if (camera.width < 1 || camera.height < 1 || !(camera.fx > 0) || !(camera.fy > 0))
    throw std::invalid_argument("MultipathModel: the camera needs a size and focal lengths");
  if (!(modulation_frequency_hz > 0)) throw std::invalid_argument("MultipathModel: modulation frequency must be > 0");
  auto impl = std::make_unique<Impl>(survey::Scene::build(building));
  impl->camera = camera;
  impl->options = options;
  survey::SensorModel& s = impl->coarse;
  const int f = options.downsample;
  s.name = "multipath-prediction";
  s.camera = camera;
  s.camera.width = (camera.width + f - 1) / f;
  s.camera.height = (camera.height + f - 1) / f;
  s.camera.fx = camera.fx / f;
  s.camera.fy = camera.fy / f;
  // Pixel centres at integers: coarse pixel (U, V) covers fine pixels f·U .. f·U + f − 1.
  s.camera.cx = (camera.cx - 0.5 * (f - 1)) / f;
  s.camera.cy = (camera.cy - 0.5 * (f - 1)) / f;
  s.modulation_frequency = modulation_frequency_hz;
  s.noise.amplitude_at_1m = 1.0;  // only ratios of amplitudes matter here
  s.noise.min_amplitude = 0.0;
  for (double& r : s.reflectivity) r = options.reflectivity;
  s.reflectivity[static_cast<std::size_t>(model::ObjectClass::ClosureSurface)] = 0.0;
  s.reflectivity[static_cast<std::size_t>(model::ObjectClass::Window)] = 0.05;  // glass: little comes back
  return std::shared_ptr<const MultipathModel>(new MultipathModel(std::move(impl)));
}

const core::PinholeCamera& MultipathModel::camera() const { return impl_->camera; }
const MultipathOptions& MultipathModel::options() const { return impl_->options; }

std::string MultipathModel::frame_mismatch(int width, int height) const {
  const core::PinholeCamera& k = impl_->camera;
  if (width == k.width && height == k.height) return {};
  return std::to_string(width) + " x " + std::to_string(height) + " points, not an organized frame of the sensor's " +
         std::to_string(k.width) + " x " + std::to_string(k.height) + " pixels";
}

std::vector<float> MultipathModel::range_bias_m(const Eigen::Isometry3d& building_from_sensor) const {
  const Impl& m = *impl_;
  survey::NoiseOptions bounce = survey::NoiseOptions::none();
  bounce.multipath = true;
  bounce.multipath_samples = m.options.patches;
  // Without noise and supersampling the direct return's range is the centre ray's distance, and
  // every pixel valid with the bounce is valid without it (amplitude > 0 only where a lit surface is).
  const survey::SimulatedFrame b = survey::simulate_frame(m.scene, m.coarse, building_from_sensor, bounce, 0, 0);
  const int cw = m.coarse.camera.width, ch = m.coarse.camera.height, f = m.options.downsample;
  std::vector<float> coarse(static_cast<std::size_t>(cw) * ch, std::numeric_limits<float>::quiet_NaN());
  for (std::size_t i = 0; i < coarse.size(); ++i)
    if (b.image.valid(i) && b.true_range[i] == b.true_range[i]) coarse[i] = b.image.range[i] - b.true_range[i];
  // To the frame's pixels: bilinear between the coarse pixel centres that have a value.
  const int W = m.camera.width, H = m.camera.height;
  std::vector<float> out(static_cast<std::size_t>(W) * H, std::numeric_limits<float>::quiet_NaN());
  for (int v = 0; v < H; ++v) {
    const double y = (v - 0.5 * (f - 1)) / f;
    const int y0 = std::clamp(static_cast<int>(std::floor(y)), 0, ch - 1), y1 = std::min(y0 + 1, ch - 1);
    const double fy = std::clamp(y - y0, 0.0, 1.0);
    for (int u = 0; u < W; ++u) {
      const double x = (u - 0.5 * (f - 1)) / f;
      const int x0 = std::clamp(static_cast<int>(std::floor(x)), 0, cw - 1), x1 = std::min(x0 + 1, cw - 1);
      const double fx = std::clamp(x - x0, 0.0, 1.0);
      double sum = 0, wsum = 0;
      const int xs[2] = {x0, x1}, ys[2] = {y0, y1};
      const double wx[2] = {1 - fx, fx}, wy[2] = {1 - fy, fy};
      for (int j = 0; j < 2; ++j)
        for (int i = 0; i < 2; ++i) {
          const float c = coarse[static_cast<std::size_t>(ys[j]) * cw + xs[i]];
          const double w = wx[i] * wy[j];
          if (c == c && w > 0) sum += w * c, wsum += w;
        }
      if (wsum > 0) out[static_cast<std::size_t>(v) * W + u] = static_cast<float>(sum / wsum);
    }
  }
  return out;
}

std::vector<float> MultipathModel::view(const Eigen::Isometry3d& building_from_sensor) const {
  const Impl& m = *impl_;
  const survey::SimulatedFrame f =
      survey::simulate_frame(m.scene, m.coarse, building_from_sensor, survey::NoiseOptions::none(), 0, 0);
  const std::size_t n = f.true_range.size();
  std::vector<float> out(2 * n, std::numeric_limits<float>::quiet_NaN());
  for (std::size_t i = 0; i < n; ++i)
    if (f.image.valid(i)) out[i] = f.true_range[i], out[n + i] = f.image.amplitude[i];
  return out;
}

bool MultipathModel::views_agree(const std::vector<float>& a, const std::vector<float>& b) {
  if (a.size() != b.size() || a.empty()) return false;
  const std::size_t n = a.size() / 2;
  std::size_t unlike = 0, both = 0;
  double range2 = 0, amplitude2 = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const bool in_a = a[i] == a[i], in_b = b[i] == b[i];
    unlike += in_a != in_b;
    if (in_a && in_b) {
      ++both;
      range2 += double(a[i] - b[i]) * (a[i] - b[i]);
      const double rel = (a[n + i] - b[n + i]) / std::max(1e-12, 0.5 * (double(a[n + i]) + b[n + i]));
      amplitude2 += rel * rel;
    }
  }
  constexpr double kMaxUnlike = 0.01, kMaxRangeRms_m = 0.005, kMaxAmplitudeRms = 0.05;
  return static_cast<double>(unlike) <= kMaxUnlike * static_cast<double>(n) &&
         (both == 0 || (std::sqrt(range2 / static_cast<double>(both)) <= kMaxRangeRms_m &&
                        std::sqrt(amplitude2 / static_cast<double>(both)) <= kMaxAmplitudeRms));
}

std::vector<Eigen::Vector3f> MultipathModel::compensate(const std::vector<Eigen::Vector3f>& points,
                                                        const Eigen::Isometry3d& building_from_sensor) const {
  const core::PinholeCamera& K = impl_->camera;
  if (points.size() != static_cast<std::size_t>(K.width) * K.height) return points;
  return compensate(points, range_bias_m(building_from_sensor));
}

std::vector<Eigen::Vector3f> MultipathModel::compensate(const std::vector<Eigen::Vector3f>& points,
                                                        const std::vector<float>& bias) const {
  if (points.size() != bias.size()) return points;
  std::vector<Eigen::Vector3f> out = points;
  for (std::size_t i = 0; i < out.size(); ++i) {
    const float r = out[i].norm();
    const float d = bias[i];
    if (r > 0 && d == d && d < r) out[i] *= (r - d) / r;
  }
  return out;
}

}  // namespace bimloc::registration
