#include "bimloc/survey/tof/sensor.h"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <sstream>

#include "bimloc/core/angles.h"
#include "bimloc/core/atomic_file.h"
#include "bimloc/core/limits.h"
#include "bimloc/core/text.h"

namespace bimloc::survey {
namespace {

using nlohmann::json;

// Field access that names the file and the dotted field path on every failure.
class Reader {
 public:
  explicit Reader(std::string name) : name_(std::move(name)) {}

  [[noreturn]] void fail(const std::string& field, const std::string& what) const {
    throw SensorError(name_ + ": " + what + " '" + field + "'");
  }
  const json& at(const json& j, const std::string& key, const std::string& path) const {
    if (!j.is_object()) fail(path, "not an object:");
    auto it = j.find(key);
    if (it == j.end()) fail(path.empty() ? key : path + "." + key, "missing field");
    return *it;
  }
  double number(const json& j, const std::string& key, const std::string& path = "") const {
    const json& v = at(j, key, path);
    if (!v.is_number()) fail(path.empty() ? key : path + "." + key, "not a number:");
    return v.get<double>();
  }
  std::pair<double, double> pair(const json& j, const std::string& key) const {
    const json& v = at(j, key, "");
    if (!v.is_array() || v.size() != 2 || !v[0].is_number() || !v[1].is_number()) fail(key, "expected [a, b] in");
    return {v[0].get<double>(), v[1].get<double>()};
  }

 private:
  std::string name_;
};

}  // namespace

double SensorModel::metres_per_radian() const { return kSpeedOfLight / (4.0 * M_PI * modulation_frequency); }

double SensorModel::horizontal_fov_deg() const {
  return core::deg_from_rad(2.0 * std::atan(0.5 * camera.width / camera.fx));
}
double SensorModel::vertical_fov_deg() const {
  return core::deg_from_rad(2.0 * std::atan(0.5 * camera.height / camera.fy));
}

Eigen::Vector3d SensorModel::ray(double u, double v) const { return camera.ray(Eigen::Vector2d(u, v)).normalized(); }

double SensorModel::predicted_sigma(double amplitude) const {
  if (!(amplitude > 0)) return std::numeric_limits<double>::infinity();
  const double g = noise.electrons_per_count;
  return std::sqrt((amplitude + noise.background) * g) / (noise.contrast * g * amplitude) * metres_per_radian();
}

double SensorModel::confidence(double amplitude) const {
  return std::clamp(1.0 - predicted_sigma(amplitude) / noise.confidence_sigma, 0.0, 1.0);
}

void SensorModel::check() const {
  const std::string where = (source.empty() ? name : source) + ": ";
  auto require = [&](bool ok, const std::string& what) {
    if (!ok) throw SensorError(where + what);
  };
  const std::uint64_t max_pixels = core::input_limits().max_sensor_pixels;
  require(core::image_size_allowed(camera.width, camera.height, max_pixels),
          "resolution " + std::to_string(camera.width) + " × " + std::to_string(camera.height) +
              " px: both positive and at most " + std::to_string(max_pixels) +
              " pixels (a ToF sensor; BIMLOC_MAX_SENSOR_PIXELS raises the limit)");
  require(camera.fx > 0 && camera.fy > 0 && std::isfinite(camera.fx) && std::isfinite(camera.fy) &&
              std::isfinite(camera.cx) && std::isfinite(camera.cy),
          "intrinsics.fx and fy must be > 0, all intrinsics finite");
  require(modulation_frequency > 0, "modulation_frequency_hz must be > 0");
  require(frame_rate > 0, "frame_rate_hz must be > 0");
  require(integration_time > 0, "integration_time_s must be > 0");
  require(min_range >= 0 && max_range > min_range, "operating_range_m must be [min, max] with 0 <= min < max");
  require(noise.amplitude_at_1m > 0, "noise.amplitude_at_1m must be > 0");
  require(noise.background >= 0, "noise.background must be >= 0");
  require(noise.contrast > 0 && noise.contrast <= 1, "noise.contrast must be in (0, 1]");
  require(noise.electrons_per_count > 0, "noise.electrons_per_count must be > 0");
  require(noise.wiggling_amplitude >= 0 && noise.fixed_pattern_sigma >= 0,
          "noise: wiggling / fixed-pattern must be >= 0");
  require(noise.min_amplitude >= 0, "noise.min_amplitude must be >= 0");
  require(noise.confidence_sigma > 0, "noise.confidence_sigma_m must be > 0");
  for (int c = 0; c < model::kObjectClassCount; ++c) {
    const double r = reflectivity[static_cast<std::size_t>(c)];
    require(r >= 0 && r <= 1,
            "reflectivity." + std::string(model::to_string(static_cast<model::ObjectClass>(c))) + " must be in [0, 1]");
  }
}

SensorModel parse_sensor(const std::string& json_text, const std::string& name) {
  json j;
  try {
    j = json::parse(json_text);
  } catch (const json::exception& e) {
    throw SensorError(name + ": not valid JSON (" + core::json_error_text(e.what()) + ")");
  }
  const Reader r(name);
  SensorModel s;
  s.source = name;
  const json& n = r.at(j, "name", "");
  if (!n.is_string()) r.fail("name", "not a string:");
  s.name = n.get<std::string>();
  const auto [w, h] = r.pair(j, "resolution");
  // Cast only what fits an int; check() then refuses sizes beyond the sensor limit.
  auto side = [](double v) { return v >= 0 && v <= 1e9 && v == std::floor(v) ? static_cast<int>(v) : -1; };
  s.camera.width = side(w);
  s.camera.height = side(h);
  const json& in = r.at(j, "intrinsics", "");
  s.camera.fx = r.number(in, "fx", "intrinsics");
  s.camera.fy = r.number(in, "fy", "intrinsics");
  s.camera.cx = r.number(in, "cx", "intrinsics");
  s.camera.cy = r.number(in, "cy", "intrinsics");
  s.modulation_frequency = r.number(j, "modulation_frequency_hz");
  s.integration_time = r.number(j, "integration_time_s");
  s.frame_rate = r.number(j, "frame_rate_hz");
  std::tie(s.min_range, s.max_range) = r.pair(j, "operating_range_m");
  const json& no = r.at(j, "noise", "");
  s.noise.amplitude_at_1m = r.number(no, "amplitude_at_1m", "noise");
  s.noise.background = r.number(no, "background", "noise");
  s.noise.contrast = r.number(no, "contrast", "noise");
  s.noise.electrons_per_count = r.number(no, "electrons_per_count", "noise");
  s.noise.wiggling_amplitude = r.number(no, "wiggling_amplitude_m", "noise");
  s.noise.fixed_pattern_sigma = r.number(no, "fixed_pattern_sigma_m", "noise");
  s.noise.min_amplitude = r.number(no, "min_amplitude", "noise");
  s.noise.confidence_sigma = r.number(no, "confidence_sigma_m", "noise");
  const json& re = r.at(j, "reflectivity", "");
  // Every class must be listed: a forgotten class silently rendering black is worse than an error.
  for (int c = 0; c < model::kObjectClassCount; ++c) {
    const std::string cls(model::to_string(static_cast<model::ObjectClass>(c)));
    s.reflectivity[static_cast<std::size_t>(c)] = r.number(re, cls, "reflectivity");
  }
  for (auto it = re.begin(); it != re.end(); ++it) {
    if (!model::object_class_from_string(it.key())) r.fail("reflectivity." + it.key(), "unknown class in");
  }
  // The field of view is stated for people; it must agree with the intrinsics (catches typos).
  if (j.contains("fov_deg")) {
    const auto [hf, vf] = r.pair(j, "fov_deg");
    if (std::abs(hf - s.horizontal_fov_deg()) > 0.5 || std::abs(vf - s.vertical_fov_deg()) > 0.5) {
      std::ostringstream os;
      os << name << ": fov_deg [" << hf << ", " << vf << "] disagrees with the intrinsics (" << s.horizontal_fov_deg()
         << ", " << s.vertical_fov_deg() << " deg)";
      throw SensorError(os.str());
    }
  }
  s.check();
  return s;
}

SensorModel read_sensor(const std::string& path) {
  std::string text;
  try {
    text = core::read_file(path);
  } catch (const std::runtime_error& e) {
    throw SensorError(std::string(e.what()) + " (a sensor preset)");
  }
  return parse_sensor(text, path);
}

std::string sensor_to_json(const SensorModel& s) {
  json j;
  j["name"] = s.name;
  j["resolution"] = {s.camera.width, s.camera.height};
  j["fov_deg"] = {s.horizontal_fov_deg(), s.vertical_fov_deg()};
  j["intrinsics"] = {{"fx", s.camera.fx}, {"fy", s.camera.fy}, {"cx", s.camera.cx}, {"cy", s.camera.cy}};
  j["modulation_frequency_hz"] = s.modulation_frequency;
  j["ambiguity_range_m"] = s.ambiguity_range();
  j["integration_time_s"] = s.integration_time;
  j["frame_rate_hz"] = s.frame_rate;
  j["operating_range_m"] = {s.min_range, s.max_range};
  j["noise"] = {{"amplitude_at_1m", s.noise.amplitude_at_1m},
                {"background", s.noise.background},
                {"contrast", s.noise.contrast},
                {"electrons_per_count", s.noise.electrons_per_count},
                {"wiggling_amplitude_m", s.noise.wiggling_amplitude},
                {"fixed_pattern_sigma_m", s.noise.fixed_pattern_sigma},
                {"min_amplitude", s.noise.min_amplitude},
                {"confidence_sigma_m", s.noise.confidence_sigma}};
  json re = json::object();
  for (int c = 0; c < model::kObjectClassCount; ++c) {
    re[std::string(model::to_string(static_cast<model::ObjectClass>(c)))] = s.reflectivity[static_cast<std::size_t>(c)];
  }
  j["reflectivity"] = re;
  return j.dump(2);
}

SensorModel load_sensor(const std::string& name_or_path, const std::string& data_dir) {
  namespace fs = std::filesystem;
  const bool looks_like_path = name_or_path.find('/') != std::string::npos ||
                               (name_or_path.size() > 5 && name_or_path.substr(name_or_path.size() - 5) == ".json");
  if (looks_like_path) return read_sensor(name_or_path);
  const fs::path preset = fs::path(data_dir) / "sensors" / (name_or_path + ".json");
  if (!fs::exists(preset)) {
    throw SensorError("unknown sensor '" + name_or_path + "' (no " + preset.string() +
                      "; presets: sr4000, sr4000_15mhz, camcube, kinect2, or a path to PRESET.json)");
  }
  return read_sensor(preset.string());
}

Eigen::Vector3d optical_from_sr4000(const Eigen::Vector3d& p) { return {-p.x(), -p.y(), p.z()}; }
Eigen::Vector3d sr4000_from_optical(const Eigen::Vector3d& p) { return {-p.x(), -p.y(), p.z()}; }

}  // namespace bimloc::survey
