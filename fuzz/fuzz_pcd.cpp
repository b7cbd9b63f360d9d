// libFuzzer entry for the PCD reader: any byte string must read or fail with std::runtime_error naming
// the file, never crash, hang, leak or commit memory its bytes do not justify.
#include <cstddef>
#include <cstdint>
#include <stdexcept>
#include <string_view>

#include "bimloc/core/pcd.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  bimloc::core::PcdLimits limits;
  limits.max_points = 1 << 20;  // the fuzzer's memory limit; the reader's own checks are what is tested
  try {
    const auto cloud =
        bimloc::core::parse_pcd(std::string_view(reinterpret_cast<const char*>(data), size), "fuzz.pcd", limits);
    double sum = 0;
    for (std::size_t i = 0; i < cloud.size(); ++i)
      for (const auto& f : cloud.header.fields) sum += cloud.value(i, f, f.count - 1);
    (void)sum;
  } catch (const std::runtime_error&) {
  }
  return 0;
}
