// Time-of-flight sensor models as data: one JSON preset per camera in data/sensors/.
//
// A preset holds what the simulator needs and nothing it invents at run time: image size and pinhole
// intrinsics (optical frame: x right, y down, z forward; pixel centres at integer coordinates),
// modulation frequency, integration time, frame rate, the amplitude / noise parameters of the phasor
// model (simulate.h) and a reflectivity per semantic class (model::ObjectClass names).
#pragma once

#include <Eigen/Core>

#include <array>
#include <stdexcept>
#include <string>

#include "bimloc/core/camera.h"
#include "bimloc/model/building.h"

namespace bimloc::survey {

constexpr double kSpeedOfLight = 299792458.0;  // m/s

// Thrown for a preset that cannot be used; the message names the file and the field
// ("sr4000.json: missing field 'noise.contrast'").
class SensorError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// Phasor noise model (see simulate.h for the equations it feeds).
struct SensorNoise {
  double amplitude_at_1m = 0;      // counts: amplitude of a ρ = 1 surface at 1 m, normal incidence
  double background = 0;           // counts: ambient light + dark signal B
  double contrast = 0;             // k, demodulation contrast (0, 1]
  double electrons_per_count = 0;  // conversion gain; shot noise is computed in electrons
  double wiggling_amplitude = 0;   // m: cyclic error amplitude (4th harmonic of the phase)
  double fixed_pattern_sigma = 0;  // m: per-pixel constant offset (σ over the array)
  double min_amplitude = 0;        // counts: below this a pixel reads invalid
  double confidence_sigma = 0;     // m: predicted σ at which confidence reaches 0
};

struct SensorModel {
  std::string name;                     // "sr4000"
  std::string source;                   // file it was read from ("" for a hand-built model)
  core::PinholeCamera camera;           // image size and pinhole (no distortion: ToF arrays are calibrated)
  double modulation_frequency = 0;      // Hz
  double integration_time = 0;          // s (documentation of the operating point the noise was calibrated at)
  double frame_rate = 0;                // Hz
  double min_range = 0, max_range = 0;  // m: operating range given by the maker (documentation, wrap test)
  SensorNoise noise;
  std::array<double, model::kObjectClassCount> reflectivity{};  // per ObjectClass, [0, 1]

  // c / (2f): ranges beyond this wrap (m).
  double ambiguity_range() const { return kSpeedOfLight / (2.0 * modulation_frequency); }
  // c / (4πf): metres of range per radian of phase.
  double metres_per_radian() const;
  double horizontal_fov_deg() const;
  double vertical_fov_deg() const;
  // Unit ray through pixel coordinates (u, v) in the optical sensor frame.
  Eigen::Vector3d ray(double u, double v) const;
  double reflectivity_of(model::ObjectClass c) const { return reflectivity[static_cast<std::size_t>(c)]; }

  void check() const;  // throws SensorError (naming `source`) on an unusable value

  // Range σ (m) the noise model predicts for a measured amplitude (counts): c/(4πf) · √(A+B)/(k·A)
  // in electrons. Confidence = clamp(1 − σ / noise.confidence_sigma, 0, 1).
  double predicted_sigma(double amplitude_counts) const;
  double confidence(double amplitude_counts) const;
};

// Reads a preset; throws SensorError naming the file and the missing / invalid field.
SensorModel read_sensor(const std::string& path);
// The same from a JSON text; `name` is used in messages.
SensorModel parse_sensor(const std::string& json_text, const std::string& name);
// JSON document of the model (what sensor.json beside a run holds), parseable by parse_sensor.
std::string sensor_to_json(const SensorModel& sensor);

// "sr4000", "camcube", "kinect2" (files in data_dir/sensors/) or a path to a PRESET.json.
SensorModel load_sensor(const std::string& name_or_path, const std::string& data_dir);

// The SR4000 reports points in its own camera frame, turned about the optical axis against the
// optical convention (the thesis notes the turn). Taken here as 180°: native x left, y up, z forward
// (MESA's driver convention as we read it; one place to change if a real frame shows otherwise).
// These convert explicitly at the I/O edge; everything inside bimloc is optical (x right, y down,
// z forward).
Eigen::Vector3d optical_from_sr4000(const Eigen::Vector3d& point_in_sr4000);
Eigen::Vector3d sr4000_from_optical(const Eigen::Vector3d& point_in_optical);

}  // namespace bimloc::survey
