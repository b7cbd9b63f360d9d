// libFuzzer entry for the line-based readers: the first byte picks one (light list CSV, IMU CSV, TUM
// pose list), the rest is the file. Each must read or fail with std::runtime_error.
#include <cstddef>
#include <cstdint>
#include <sstream>
#include <stdexcept>
#include <string>

#include "bimloc/model/local_frame.h"
#include "bimloc/survey/inertial/imu.h"
#include "bimloc/survey/lights/lights_io.h"
#include "bimloc/survey/tof/poses.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size == 0) return 0;
  const std::string text(reinterpret_cast<const char*>(data) + 1, size - 1);
  try {
    switch (data[0] % 3) {
      case 0: {
        bimloc::survey::LightListOptions options;
        options.require_size = (data[0] & 0x80) != 0;
        (void)bimloc::survey::parse_lights_csv(text, "fuzz.csv", bimloc::model::LocalFrame{}, options);
        break;
      }
      case 1: {
        std::istringstream in(text);
        (void)bimloc::survey::parse_imu_csv(in, "fuzz_imu.csv");
        break;
      }
      default: {
        std::istringstream in(text);
        (void)bimloc::survey::parse_tum(in, "fuzz.txt");
        break;
      }
    }
  } catch (const std::runtime_error&) {
  }
  return 0;
}
