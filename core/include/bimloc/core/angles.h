// Angle units in names: every conversion between degrees and radians goes through these.
#pragma once

namespace bimloc::core {

inline constexpr double kPi = 3.14159265358979323846;

constexpr double rad_from_deg(double angle_deg) { return angle_deg * (kPi / 180.0); }
constexpr double deg_from_rad(double angle_rad) { return angle_rad * (180.0 / kPi); }

}  // namespace bimloc::core
