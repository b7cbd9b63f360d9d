// Landmark labelling: merge a surveyed list into the model's lights, and order lights along a route.
#include "bimloc/survey/lights/lights_merge.h"

#include <algorithm>
#include <cmath>
#include <iomanip>
#include <map>
#include <sstream>
#include <stdexcept>

namespace bimloc::survey {

const char* to_string(ConflictKind k) {
  switch (k) {
    case ConflictKind::Missing: return "missing";
    case ConflictKind::Extra: return "extra";
    case ConflictKind::Moved: return "moved";
    case ConflictKind::Resized: return "resized";
    case ConflictKind::Renamed: return "renamed";
  }
  return "?";
}

void MergeOptions::check() const {
  if (!(match_radius_m > 0)) throw std::invalid_argument("MergeOptions: match_radius_m must be > 0");
  if (!(moved_tolerance_m > 0 && moved_tolerance_m < match_radius_m))
    throw std::invalid_argument("MergeOptions: need 0 < moved_tolerance_m < match_radius_m");
  if (!(size_tolerance_m > 0)) throw std::invalid_argument("MergeOptions: size_tolerance_m must be > 0");
}

void RouteOptions::check() const {
  if (!(max_offset_m > 0)) throw std::invalid_argument("RouteOptions: max_offset_m must be > 0");
}

namespace {
double horizontal(const Light& a, const Light& b) {
  return (a.center_in_building.head<2>() - b.center_in_building.head<2>()).norm();
}
std::string fmt(double v) {
  std::ostringstream o;
  o << std::fixed << std::setprecision(3) << v;
  return o.str();
}
}  // namespace

MergeResult merge_lights(const std::vector<Light>& model_lights, const std::vector<Light>& survey_lights,
                         const MergeOptions& options) {
  options.check();
  MergeResult r;
  std::vector<int> model_to_survey(model_lights.size(), -1), survey_to_model(survey_lights.size(), -1);
  auto same_storey = [](const Light& a, const Light& b) {
    return a.storey < 0 || b.storey < 0 || a.storey == b.storey;
  };

  // 1. Same id within the radius: the surveyor confirmed the model's label.
  std::map<std::string, int> model_by_id;
  for (std::size_t i = 0; i < model_lights.size(); ++i) model_by_id[model_lights[i].id.value] = static_cast<int>(i);
  for (std::size_t s = 0; s < survey_lights.size(); ++s) {
    auto it = model_by_id.find(survey_lights[s].id.value);
    if (it == model_by_id.end()) continue;
    if (horizontal(model_lights[static_cast<std::size_t>(it->second)], survey_lights[s]) > options.match_radius_m)
      continue;
    model_to_survey[static_cast<std::size_t>(it->second)] = static_cast<int>(s);
    survey_to_model[s] = it->second;
  }
  // 2. The rest by increasing distance (greedy; each pair is the closest still available to both).
  struct Pair {
    double d;
    int m, s;
  };
  std::vector<Pair> pairs;
  for (std::size_t m = 0; m < model_lights.size(); ++m) {
    if (model_to_survey[m] >= 0) continue;
    for (std::size_t s = 0; s < survey_lights.size(); ++s) {
      if (survey_to_model[s] >= 0 || !same_storey(model_lights[m], survey_lights[s])) continue;
      const double d = horizontal(model_lights[m], survey_lights[s]);
      if (d <= options.match_radius_m) pairs.push_back({d, static_cast<int>(m), static_cast<int>(s)});
    }
  }
  std::sort(pairs.begin(), pairs.end(), [](const Pair& a, const Pair& b) { return a.d < b.d; });
  for (const Pair& p : pairs) {
    if (model_to_survey[static_cast<std::size_t>(p.m)] >= 0 || survey_to_model[static_cast<std::size_t>(p.s)] >= 0)
      continue;
    model_to_survey[static_cast<std::size_t>(p.m)] = p.s;
    survey_to_model[static_cast<std::size_t>(p.s)] = p.m;
  }

  // 3. Merged list and conflicts, in model order, then extras in survey order.
  for (std::size_t m = 0; m < model_lights.size(); ++m) {
    const Light& ml = model_lights[m];
    Light out = ml;
    const int s = model_to_survey[m];
    if (s < 0) {
      r.conflicts.push_back({ConflictKind::Missing,
                             ml.id,
                             {},
                             0,
                             ml.id.value + " (model line " + std::to_string(ml.line) +
                                 ") has no surveyed light within " + fmt(options.match_radius_m) + " m"});
      r.merged.push_back(out);
      continue;
    }
    const Light& sl = survey_lights[static_cast<std::size_t>(s)];
    const double d = horizontal(ml, sl);
    r.matches.push_back({static_cast<int>(m), s, d});
    const std::string survey_at = " (survey line " + std::to_string(sl.line) + ")";
    if (sl.id != ml.id)
      r.conflicts.push_back({ConflictKind::Renamed, ml.id, sl.id, d,
                             ml.id.value + " is '" + sl.id.value + "' in the survey" + survey_at});
    if (d > options.moved_tolerance_m)
      r.conflicts.push_back(
          {ConflictKind::Moved, ml.id, sl.id, d,
           ml.id.value + " moved " + fmt(d) + " m > " + fmt(options.moved_tolerance_m) + " m" + survey_at});
    if (sl.size_m > 0 && (std::abs(sl.size_m - ml.size_m) > options.size_tolerance_m || sl.shape != ml.shape))
      r.conflicts.push_back({ConflictKind::Resized, ml.id, sl.id, d,
                             ml.id.value + ": model " + to_string(ml.shape) + " " + fmt(ml.size_m) + " m, survey " +
                                 to_string(sl.shape) + " " + fmt(sl.size_m) + " m" + survey_at});
    // The surveyor measured the position (x, y; z when given) and size: those win.
    out.center_in_building.head<2>() = sl.center_in_building.head<2>();
    if (sl.center_in_building.z() != 0) out.center_in_building.z() = sl.center_in_building.z();
    out.center_in_crs = sl.center_in_crs;
    out.center_wgs84 = sl.center_wgs84;
    if (sl.size_m > 0) {
      out.shape = sl.shape;
      out.size_m = sl.size_m;
      out.length_m = sl.length_m;
      out.width_m = sl.width_m;
      out.yaw_deg = sl.yaw_deg;
    }
    out.evidence = LightEvidence::Survey;
    r.merged.push_back(out);
  }
  for (std::size_t s = 0; s < survey_lights.size(); ++s) {
    if (survey_to_model[s] >= 0) continue;
    const Light& sl = survey_lights[s];
    r.conflicts.push_back({ConflictKind::Extra,
                           {},
                           sl.id,
                           0,
                           sl.id.value + " (survey line " + std::to_string(sl.line) +
                               ") matches no model light within " + fmt(options.match_radius_m) + " m"});
    r.merged.push_back(sl);
  }
  return r;
}

std::vector<RouteStop> order_along_route(const std::vector<Light>& lights, const std::vector<Eigen::Vector2d>& route,
                                         const RouteOptions& options) {
  options.check();
  if (route.size() < 2) throw std::invalid_argument("order_along_route: a route needs at least two points");
  std::vector<RouteStop> stops;
  for (std::size_t i = 0; i < lights.size(); ++i) {
    const Eigen::Vector2d q = lights[i].center_in_building.head<2>();
    double best = 1e300, along = 0, offset = 0, start = 0;
    for (std::size_t k = 0; k + 1 < route.size(); ++k) {
      const Eigen::Vector2d a = route[k], ab = route[k + 1] - route[k];
      const double len = ab.norm();
      if (len <= 0) continue;
      const double t = std::clamp((q - a).dot(ab) / (len * len), 0.0, 1.0);
      const Eigen::Vector2d foot = a + t * ab;
      const double d = (q - foot).norm();
      if (d < best - 1e-12) {
        best = d;
        along = start + t * len;
        const double side = ab.x() * (q - a).y() - ab.y() * (q - a).x();  // > 0: left of the direction
        offset = side >= 0 ? d : -d;
      }
      start += len;
    }
    if (best <= options.max_offset_m) stops.push_back({static_cast<int>(i), along, offset});
  }
  std::stable_sort(stops.begin(), stops.end(),
                   [](const RouteStop& a, const RouteStop& b) { return a.along_m < b.along_m; });
  return stops;
}

}  // namespace bimloc::survey
