// Landmark labelling: a surveyed light list merged with the model's, conflicts
// reported, and lights ordered into the sequence a walk along a route meets them.
#pragma once

#include <Eigen/Core>

#include <string>
#include <vector>

#include "bimloc/survey/lights/lights.h"

namespace bimloc::survey {

struct MergeOptions {
  double match_radius_m = 0.75;     // m: a survey light farther than this from every model light is extra
  double moved_tolerance_m = 0.05;  // m: matched but farther apart than this (horizontally) = moved
  double size_tolerance_m = 0.02;   // m: matched with sizes differing by more = resized (when both have one)
  void check() const;               // throws std::invalid_argument
};

enum class ConflictKind {
  Missing,  // in the model, not in the survey (removed, broken, or not surveyed)
  Extra,    // in the survey, not in the model
  Moved,    // matched, more than moved_tolerance_m apart
  Resized,  // matched, sizes or shapes differ
  Renamed,  // matched by proximity, the survey gives another id
};
const char* to_string(ConflictKind k);

struct LightConflict {
  ConflictKind kind = ConflictKind::Missing;
  LightId model_id, survey_id;  // empty where that side has none
  double distance_m = 0;        // horizontal distance for Moved / Renamed
  std::string message;          // "Light_OfficeA_1 moved 0.120 m (survey line 4)"
};

struct MergeMatch {
  int model_index = -1, survey_index = -1;
  double distance_m = 0;
};

struct MergeResult {
  // Survey positions and sizes win where matched (the surveyor measured them); model ids, rooms
  // and ceiling heights are kept; extras are appended with evidence Survey; missing model lights stay.
  std::vector<Light> merged;
  std::vector<MergeMatch> matches;
  std::vector<LightConflict> conflicts;
};

// Matches by id first (same id within match_radius_m), then the remaining pairs by increasing
// horizontal distance (greedy, mutual), restricted to one storey when both sides know it.
MergeResult merge_lights(const std::vector<Light>& model_lights, const std::vector<Light>& survey_lights,
                         const MergeOptions& options = {});

struct RouteOptions {
  double max_offset_m = 1.5;  // m: lights farther from the route (horizontally) are not on it
  void check() const;
};

struct RouteStop {
  int light_index = -1;  // into the list given
  double along_m = 0;    // arc length of the closest route point from the start
  double offset_m = 0;   // signed horizontal distance, left of the walking direction positive
};

// Lights in the order a walk along the polyline (building frame xy) passes them.
std::vector<RouteStop> order_along_route(const std::vector<Light>& lights,
                                         const std::vector<Eigen::Vector2d>& route_in_building,
                                         const RouteOptions& options = {});

}  // namespace bimloc::survey
