// Floor plan (the viewer's first picture): rooms, walls, doors and windows of one storey seen from
// above, with the light database and positions on top, for a person to check at a glance that the
// lights sit where the ceiling has them and a pose or a track lies where it should.
//
// Colours: room floors pastel (one per room) with their names, walls dark grey, doors and windows
// blue, furniture and installations light grey outlines; lights yellow footprints (round, square,
// rectangle, tube at their size and yaw) with a dark outline; poses red arrows along the viewing
// direction; a track magenta. North is up (building +y), a scale bar sits in the lower margin.
#pragma once

#include <Eigen/Core>

#include <string>
#include <vector>

#include "bimloc/model/building.h"
#include "bimloc/survey/lights/lights.h"
#include "bimloc/viewer/overlay.h"

namespace bimloc::viewer {

struct PlanPose {
  Eigen::Vector3d position_in_building = Eigen::Vector3d::Zero();
  Eigen::Vector3d view_in_building = Eigen::Vector3d::UnitX();  // viewing direction (projected on the plan)
  std::string label;                                            // drawn beside the arrow (may be empty)
};

struct FloorPlanOptions {
  double metres_per_px = 0.02;  // 2 cm a pixel: a 20 m floor is 1,000 px wide
  double margin_m = 1.0;        // m: around the storey's extent
  int storey = -1;              // index into Building::storeys; -1 = every storey drawn over each other
  bool room_names = true;
  int max_side_px = 8000;  // larger plans are refused (choose a coarser metres_per_px)
  void check() const;      // throws std::invalid_argument
};

struct FloorPlan {
  RgbImage image;
  PanelTransform transform;  // building (x, y) to image pixels
};

// Throws std::invalid_argument on bad options, std::runtime_error for a model with nothing to draw.
FloorPlan render_floor_plan(const model::Building& building, const std::vector<survey::Light>& lights,
                            const std::vector<PlanPose>& poses, const std::vector<Eigen::Vector3d>& track_in_building,
                            const FloorPlanOptions& options = {});

}  // namespace bimloc::viewer
