// Where the sensor presets (data/sensors/*.json) are found at run time.
#pragma once

#include <cstdlib>
#include <filesystem>
#include <string>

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

}  // namespace bimloc::apps
