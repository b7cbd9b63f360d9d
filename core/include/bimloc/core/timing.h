// Elapsed time for the timings that results and benchmarks report.
#pragma once

#include <chrono>

namespace bimloc::core {

using Clock = std::chrono::steady_clock;

inline double ms_since(Clock::time_point start) {
  return std::chrono::duration<double, std::milli>(Clock::now() - start).count();
}

}  // namespace bimloc::core
