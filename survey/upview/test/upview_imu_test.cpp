// The full trajectory mode on synthetic walks: IMU → pedestrian dead reckoning → up-view Kalman
// filter, beside the paper's nearest-light rule, against analytic ground truth (imu_synth.h).
#include <Eigen/Geometry>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <sstream>

#include "bimloc/core/camera.h"
#include "bimloc/model/citygml_reader.h"
#include "bimloc/survey/inertial/imu.h"
#include "bimloc/survey/inertial/imu_synth.h"
#include "bimloc/survey/lights/lights.h"
#include "bimloc/survey/upview/upview.h"
#include "bimloc/survey/upview/upview_synth.h"
#include "bimloc/survey/upview/upview_track.h"

#include "walk_fixtures.h"

namespace bimloc::survey {
namespace {

using Eigen::Vector2d;
using Eigen::Vector3d;

// The whole trajectory mode on the sample floor's lights: IMU → PDR → detections → Kalman filter,
// beside the paper's nearest-light rule on the same dead reckoning. Three walkers: the vertical gyro
// bias and the step-length calibration error set the dead-reckoning drift (2 … 5 % of the distance).
struct DriftCase {
  const char* name;
  double gyro_bias_z_dps;
  double k_factor;  // the PDR's Weinberg k over the walker's
};
const DriftCase kDriftCases[] = {{"Low", 0.10, 1.02}, {"Mid", 0.20, 1.03}, {"High", 0.24, 0.98}};

class UpviewTrackImu : public ::testing::TestWithParam<int> {};

TEST_P(UpviewTrackImu, OfficeFloorWalkKeepsIdentitiesRight) {
  const DriftCase& dc = kDriftCases[GetParam()];
  const model::Building b = model::read_citygml(std::string(BIMLOC_DATA_DIR) + "/office_floor.gml");
  const LightsResult lr = extract_lights(b);
  ASSERT_EQ(lr.lights.size(), 26u);
  const std::vector<Light>& lights = lr.lights;
  const LightIndex index(lights);
  core::PinholeCamera cam;
  cam.width = 640, cam.height = 480;
  cam.fx = cam.fy = 420;
  cam.cx = 319.5, cam.cy = 239.5;

  SynthWalkOptions so;
  so.seed = 21;
  so.gyro_bias_dps.z() = dc.gyro_bias_z_dps;
  so.floor_z = lights.front().floor_z;
  const SynthWalk w = synthesize_walk(kOfficeRoute, so);
  PdrOptions po;
  po.initial_heading_deg = w.initial_heading_deg;
  po.weinberg_k = dc.k_factor * so.weinberg_k;
  const std::vector<double> times = frame_times(w, 0.5);
  const PdrResult pdr = dead_reckon(w.samples, times, po);
  ASSERT_EQ(pdr.status, core::Status::ok) << pdr.reason;

  std::vector<TrackFrame> frames(times.size());
  std::vector<std::vector<int>> visible(times.size());
  std::vector<Vector2d> truth(times.size());
  for (std::size_t k = 0; k < times.size(); ++k) {
    const SynthWalkPose p = w.pose_at(times[k]);
    SynthOptions ro;
    ro.seed = 100 + static_cast<unsigned>(k);
    ro.exposure = k % 4 == 0 ? 1.5 : 1.0;
    const SynthUpview v = render_upview(lights, cam, p.building_from_camera, ro);
    frames[k].detections = detect_lights(v.image);
    for (const SynthLight& t : v.truth) visible[k].push_back(t.light);
    truth[k] = p.building_from_camera.translation().head<2>();
  }
  apply_pdr(pdr, frames);
  const Dr dr = dead_reckoned(w, pdr);

  const TrackResult ours = track_upview(frames, cam, index, truth[0], 0.3);
  const TrackResult paper = track_nearest_light_baseline(frames, cam, index, truth[0]);
  auto wrong = [&](const TrackResult& r, int& right) {
    int bad = 0;
    right = 0;
    for (std::size_t k = 0; k < r.points.size(); ++k)
      for (int id : r.points[k].lights)
        (std::find(visible[k].begin(), visible[k].end(), id) != visible[k].end() ? right : bad)++;
    return bad;
  };
  int our_right = 0, paper_right = 0;
  const int our_wrong = wrong(ours, our_right), paper_wrong = wrong(paper, paper_right);
  double sum = 0, worst = 0;
  for (std::size_t k = 0; k < ours.points.size(); ++k) {
    const double e = (ours.points[k].position_in_building - truth[k]).norm();
    sum += e;
    worst = std::max(worst, e);
  }
  const double mean = sum / static_cast<double>(ours.points.size());
  const double closed_loop = (ours.points.back().position_in_building - truth.back()).norm();
  double dr_worst = 0;  // largest dead-reckoning error along the walk (m)
  for (std::size_t k = 0; k < truth.size(); ++k) dr_worst = std::max(dr_worst, (dr.positions[k] - truth[k]).norm());
  std::printf(
      "%s drift: office walk %.1f m, %zu frames, PDR max drift %.1f %% (%.2f m)\n"
      "  ours: %d fixes (%d rejected), identities %d right / %d wrong, trajectory mean %.3f m max %.3f m, closed loop "
      "%.3f m\n"
      "  paper nearest-light rule: identities %d right / %d wrong\n",
      dc.name, w.distance_m, frames.size(), 100 * dr.max_drift, dr_worst, ours.fixes, ours.rejected, our_right,
      our_wrong, mean, worst, closed_loop, paper_right, paper_wrong);
  EXPECT_GT(dr.max_drift, 0.02);
  EXPECT_LT(dr.max_drift, 0.05);
  EXPECT_GT(ours.fixes, static_cast<int>(frames.size()) / 4);
  EXPECT_EQ(our_wrong, 0);
  EXPECT_LE(closed_loop, 0.2);
  EXPECT_LE(mean, 0.2);
  // The nearest-light rule goes wrong once the dead reckoning is off by half the light spacing
  // (corridor: 2.5 m) where a light is in view.
  if (dr_worst > 1.25) {
    EXPECT_GT(paper_wrong, 0);
  }
}

INSTANTIATE_TEST_SUITE_P(Drift, UpviewTrackImu, ::testing::Values(0, 1, 2),
                         [](const auto& info) { return std::string(kDriftCases[info.param].name); });

}  // namespace
}  // namespace bimloc::survey
