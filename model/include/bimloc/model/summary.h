// The numbers `bimloc info` reports: counts and areas by class, extent, per-room summary.
#pragma once

#include <Eigen/Geometry>

#include <array>

#include "bimloc/model/building.h"

namespace bimloc::model {

struct BuildingSummary {
  std::array<int, kObjectClassCount> counts{};      // unique objects by class
  int implicit_instances = 0;                       // placed ImplicitGeometry instances
  std::array<double, kObjectClassCount> area_m2{};  // own geometry, holes subtracted (m²)
  Eigen::AlignedBox3d bbox_local;                   // every polygon, building frame
  std::size_t polygons = 0;
};

// Area by class counts each polygon once per class: a polygon that two objects of one class share
// (a door modelled on both sides through xlink) is one surface, while the same polygon used by a
// Room's solid and by its wall surface counts for both classes. An object's own geometry only.
BuildingSummary summarize(const Building& building);

}  // namespace bimloc::model
