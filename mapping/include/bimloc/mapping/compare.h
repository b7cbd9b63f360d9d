// The as-built check: how far a scan registered in the building frame lies from the model's surfaces,
// per surface (mean signed deviation, RMS, 95th percentile, coverage), and per scan point.
//
// Each scan point is assigned to the model surface nearest to it within max_distance_m (exact
// point-to-polygon distance; sample points of the surfaces find the candidates); its deviation is
// that distance, signed by the side it lies on (positive in front: into the room for a room's
// surfaces, outwards for furniture). Coverage is
// the fraction of a surface's sample points (sample_density per m²) that have a scan point within
// coverage_distance_m: a wall the scan never saw has coverage 0 whatever its deviation. Where two
// surfaces share a plane (walls of zero thickness) a point goes to the one it lies in front of.
#pragma once

#include <Eigen/Core>

#include <cstddef>
#include <string>
#include <vector>

#include "bimloc/model/building.h"

namespace bimloc::mapping {

struct CompareOptions {
  double max_distance_m = 0.3;        // farther scan points are not explained by any surface
  double coverage_distance_m = 0.05;  // a surface sample point with a scan point this close is covered
  double sample_density = 100;        // model sample points per m²
  // A scan from inside: where an interior surface and the building's shell share a plane (walls of
  // zero thickness), points go to the interior one. Off for a scan of the façade.
  bool indoor = true;
  void check() const;  // throws std::invalid_argument
};

struct SurfaceDeviation {
  model::ObjectId object;
  std::string id;    // gml:id, or "Class#index"
  std::string room;  // gml:id of its room (empty when none)
  model::ObjectClass cls = model::ObjectClass::InteriorWallSurface;
  double area_m2 = 0;
  std::size_t points = 0;  // scan points assigned to it
  double mean_m = 0;       // signed, along its normal
  double rms_m = 0;
  double p95_abs_m = 0;  // 95th percentile of |deviation|
  double coverage = 0;   // fraction of its sample points with a scan point within coverage_distance_m
};

struct CompareResult {
  std::vector<SurfaceDeviation> surfaces;  // every sampled surface, in object order
  std::size_t scan_points = 0, matched_points = 0;
  std::vector<float> deviation_m;        // per scan point: signed deviation, NaN when no surface explains it
  std::vector<int> surface;              // per scan point: index into surfaces, -1 when none
  double mean_abs_m = 0, p95_abs_m = 0;  // over the matched points
};

// Scan points in the building frame (m). Never throws on data (empty scans give an empty result);
// std::invalid_argument on bad options.
CompareResult compare_to_model(const model::Building& building, const std::vector<Eigen::Vector3f>& scan_in_building,
                               const CompareOptions& options = {});

}  // namespace bimloc::mapping
