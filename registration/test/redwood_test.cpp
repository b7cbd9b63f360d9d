// Real-data case for the fine step: the Redwood living-room RGB-D frames (ICL-NUIM
// rendering with simulated Kinect depth noise, tests/data/open3d-redwood-livingroom1-rgbd).
// Frame 0's depth becomes the map; frames 1-4 are aligned to it from the identity. The truth is the
// relative motion of the dataset's own logs, T_0^-1 T_k; both logs (odometry.log and trajectory.log,
// in different world frames) are checked against each other first, so the test does not rest on
// one undocumented file.
#include "redwood.h"

#include <gtest/gtest.h>

#include <cstdio>
#include <fstream>
#include <sstream>

#include "bimloc/model/building.h"
#include "bimloc/registration/fine.h"
#include "bimloc/registration/frame.h"
#include "bimloc/registration/surfel_map.h"
#include "bimloc/survey/common/image_io.h"
#include "bimloc/survey/tof/frame_io.h"

using namespace bimloc;
using namespace bimloc::registration;

namespace {

const std::string kDir = std::string(BIMLOC_PUBLIC_DATA_DIR) + "/open3d-redwood-livingroom1-rgbd";

using test::read_redwood_log;
std::vector<Eigen::Vector3f> depth_points(int k) { return test::redwood_points(k); }
std::vector<Eigen::Isometry3d> read_log(const std::string& path) { return read_redwood_log(path); }

}  // namespace

TEST(Redwood, TheTwoLogsAgreeOnTheRelativeMotion) {
  const auto odo = read_log(kDir + "/odometry.log");
  const auto traj = read_log(kDir + "/trajectory.log");
  ASSERT_EQ(odo.size(), 5u);
  ASSERT_EQ(traj.size(), 5u);
  for (int k = 1; k < 5; ++k) {
    const Eigen::Isometry3d a = odo[0].inverse() * odo[k], b = traj[0].inverse() * traj[k];
    EXPECT_LT(translation_error_m(a, b), 0.005) << "frame " << k;
    EXPECT_LT(rotation_error_deg(a, b), 0.2) << "frame " << k;
  }
}

// Frames 1-4 against frame 0: within 1 cm and 0.5° of the logged relative motion (which is
// 2-10 cm and 0.7-3°, so the identity start is measurably wrong). Measured: 2-5 mm, 0.05-0.12°.
TEST(Redwood, FineStepRecoversTheRelativeMotion) {
  const auto odo = read_log(kDir + "/odometry.log");
  PreprocessOptions po;
  po.voxel_size = 0.02;
  po.max_points = 60000;
  const PreprocessResult map_frame = preprocess(depth_points(0), po);
  ASSERT_TRUE(map_frame.reason.empty()) << map_frame.reason;
  model::LabelledCloud cloud;
  for (std::size_t i = 0; i < map_frame.frame.size(); ++i)
    cloud.points.push_back({map_frame.frame.points[i], map_frame.frame.normals[i],
                            static_cast<std::int32_t>(model::ObjectClass::InteriorWallSurface), 0});
  SurfelMapOptions so;
  so.voxel_sizes = {0.4, 0.2, 0.1, 0.05};
  const SurfelMap map = SurfelMap::build(cloud, so);
  ASSERT_FALSE(map.empty());

  PreprocessOptions fo;  // the defaults a ToF frame gets: 5 cm voxels, 4,000 points
  for (int k = 1; k < 5; ++k) {
    const Eigen::Isometry3d truth = odo[0].inverse() * odo[k];  // camera0_from_camerak
    ASSERT_GT(translation_error_m(truth, Eigen::Isometry3d::Identity()), 0.015) << "frame " << k;
    const PreprocessResult f = preprocess(depth_points(k), fo);
    ASSERT_TRUE(f.reason.empty()) << f.reason;
    FineOptions opt;
    opt.inlier_distance = 0.03;
    const FineResult r = align_fine(map, f.frame, Eigen::Isometry3d::Identity(), opt);
    SCOPED_TRACE("frame " + std::to_string(k) + ": " + r.reason);
    EXPECT_EQ(r.status, Status::ok);
    std::printf("redwood frame %d: motion %.3f m %.2f deg, error %.4f m %.3f deg\n", k,
                translation_error_m(truth, Eigen::Isometry3d::Identity()),
                rotation_error_deg(truth, Eigen::Isometry3d::Identity()),
                translation_error_m(r.building_from_sensor, truth), rotation_error_deg(r.building_from_sensor, truth));
    EXPECT_LT(translation_error_m(r.building_from_sensor, truth), 0.01);
    EXPECT_LT(rotation_error_deg(r.building_from_sensor, truth), 0.5);
  }
}
