// Where the sensor presets (data/sensors/*.json) are found at run time, and a command's sensor.
#pragma once

#include <cstdlib>
#include <filesystem>
#include <optional>
#include <string>

#include "bimloc/survey/tof/sensor.h"

namespace bimloc::apps {

// $BIMLOC_DATA_DIR, else the source tree's data/ (a build run in place), else the installed share dir.
inline std::string sensor_data_dir() {
  if (const char* env = std::getenv("BIMLOC_DATA_DIR"); env && *env) return env;
#ifdef BIMLOC_SOURCE_DATA_DIR
  if (std::filesystem::exists(std::string(BIMLOC_SOURCE_DATA_DIR) + "/sensors")) return BIMLOC_SOURCE_DATA_DIR;
#endif
#ifdef BIMLOC_INSTALL_DATA_DIR
  return BIMLOC_INSTALL_DATA_DIR;
#else
  return "data";
#endif
}

// The sensor a command's frames came from: --sensor NAME|PRESET.json when given, else the
// sensor.json a `bimloc simulate` run wrote into the frames' directory, else none.
inline std::optional<survey::SensorModel> frames_sensor(const std::string& sensor_name,
                                                        const std::filesystem::path& frames_dir) {
  if (!sensor_name.empty()) return survey::load_sensor(sensor_name, sensor_data_dir());
  if (std::filesystem::is_regular_file(frames_dir / "sensor.json"))
    return survey::read_sensor((frames_dir / "sensor.json").string());
  return std::nullopt;
}

}  // namespace bimloc::apps
