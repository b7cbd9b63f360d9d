// Pictures of the as-built check (mapping/compare.h): scan points coloured by their signed deviation
// from the model, as a floor plan (PNG) and as a coloured cloud (PLY) for a 3D viewer.
//
// Colours: blue at -scale_m and below, white at 0, red at +scale_m and above; grey where no surface
// explains the point (deviation NaN).
#pragma once

#include <Eigen/Core>

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "bimloc/model/building.h"
#include "bimloc/viewer/floor_plan.h"

namespace bimloc::viewer {

std::array<std::uint8_t, 3> deviation_colour(float deviation_m, double scale_m);

// The floor plan with the points on top (larger deviations drawn last). Throws as render_floor_plan,
// and std::invalid_argument when the sizes differ or scale_m is not positive.
FloorPlan render_deviation_plan(const model::Building& building, const std::vector<Eigen::Vector3f>& points_in_building,
                                const std::vector<float>& deviation_m, double scale_m,
                                const FloorPlanOptions& options = {});

// Binary little-endian PLY: x y z (float, building frame), red green blue (uchar), deviation (float,
// m; NaN where unexplained).
std::string deviation_cloud_ply(const std::vector<Eigen::Vector3f>& points_in_building,
                                const std::vector<float>& deviation_m, double scale_m);

}  // namespace bimloc::viewer
