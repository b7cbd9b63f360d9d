// Synthetic walks shared by the dead-reckoning and trajectory-mode tests.
#pragma once

#include <Eigen/Core>

#include <algorithm>
#include <vector>

#include "bimloc/survey/inertial/imu.h"
#include "bimloc/survey/inertial/imu_synth.h"

namespace bimloc::survey {

// The route of the office-floor walk below: corridor, WC, kitchen, open-plan office, Office A and back.
inline const std::vector<Eigen::Vector2d> kOfficeRoute = {{1.25, 5}, {18, 5},   {18, 2.5}, {18, 5},  {15, 5}, {15, 2.5},
                                                          {15, 5},   {9, 5},    {9, 9},    {2, 9},   {9, 9},  {9, 5},
                                                          {3.25, 5}, {3.25, 2}, {3.25, 5}, {1.25, 5}};

struct Dr {
  std::vector<Eigen::Vector2d> positions;  // start + Σ displacements, per frame
  double max_drift = 0;                    // largest error over the distance walked by then (after 5 m)
};

inline Dr dead_reckoned(const SynthWalk& w, const PdrResult& pdr) {
  Dr d;
  Eigen::Vector2d p = w.pose_at(pdr.frames.front().time_s).building_from_camera.translation().head<2>();
  double walked = 0;
  Eigen::Vector2d prev = p;
  for (const PdrFrame& f : pdr.frames) {
    p += f.displacement_in_building;
    d.positions.push_back(p);
    const Eigen::Vector2d truth = w.pose_at(f.time_s).building_from_camera.translation().head<2>();
    walked += (truth - prev).norm();
    prev = truth;
    if (walked > 5) d.max_drift = std::max(d.max_drift, (p - truth).norm() / walked);
  }
  return d;
}

inline std::vector<double> frame_times(const SynthWalk& w, double dt) {
  std::vector<double> t;
  for (double x = 0.25; x < w.duration_s; x += dt) t.push_back(x);
  return t;
}

}  // namespace bimloc::survey
