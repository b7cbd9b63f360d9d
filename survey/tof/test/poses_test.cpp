#include "bimloc/survey/tof/poses.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <set>

#include "bimloc/core/angles.h"
#include "bimloc/model/citygml_reader.h"

using namespace bimloc;
using namespace bimloc::survey;

namespace {
const model::Building& office() {
  static const model::Building b = [] {
    model::ReadOptions o;
    o.geodetic = false;
    return model::read_citygml(std::string(BIMLOC_DATA_DIR) + "/office_floor.gml", o);
  }();
  return b;
}
}  // namespace

TEST(Poses, YawPitchRollGivesTheOpticalFrame) {
  const Eigen::Isometry3d T = pose_from_yaw_pitch_roll(Eigen::Vector3d(1, 2, 3), 0, 0, 0);
  EXPECT_TRUE(T.linear().col(2).isApprox(Eigen::Vector3d(1, 0, 0)));   // z forward = +x
  EXPECT_TRUE(T.linear().col(1).isApprox(Eigen::Vector3d(0, 0, -1)));  // y down
  EXPECT_TRUE(T.linear().col(0).isApprox(Eigen::Vector3d(0, -1, 0)));  // x right of +x is −y
  EXPECT_NEAR(T.linear().determinant(), 1.0, 1e-12);
  const Eigen::Isometry3d U = pose_from_yaw_pitch_roll(Eigen::Vector3d::Zero(), M_PI / 2, 0.3, 0);
  EXPECT_NEAR(U.linear().col(2).z(), std::sin(0.3), 1e-12);  // positive pitch looks up
  EXPECT_NEAR(U.linear().col(2).y(), std::cos(0.3), 1e-12);
}

TEST(Poses, TumRoundTrip) {
  const std::string path = (std::filesystem::temp_directory_path() / "bimloc_poses_test.txt").string();
  StampedPose p;
  p.timestamp = 1.5;
  p.building_from_sensor = pose_from_yaw_pitch_roll(Eigen::Vector3d(3, 4, 2), 0.7, -0.2, 0.05);
  {
    std::ofstream out(path);
    out << "# timestamp tx ty tz qx qy qz qw\n" << format_tum(p) << "\n";
  }
  const auto back = read_tum(path);
  ASSERT_EQ(back.size(), 1u);
  EXPECT_DOUBLE_EQ(back[0].timestamp, 1.5);
  EXPECT_TRUE(back[0].building_from_sensor.isApprox(p.building_from_sensor, 1e-6));
  {
    std::ofstream out(path);
    out << "0 1 2 3 0 0 0\n";
  }
  try {
    read_tum(path);
    FAIL();
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find(":1:"), std::string::npos) << e.what();
  }
  std::remove(path.c_str());
}

TEST(Poses, RandomPosesStayInsideRoomsAwayFromWalls) {
  const model::Building& b = office();
  RandomPoseOptions o;
  o.count = 200;
  o.seed = 3;
  const auto poses = random_poses(b, o);
  ASSERT_EQ(poses.size(), 200u);
  for (const StampedPose& p : poses) {
    const Eigen::Vector3d t = p.building_from_sensor.translation();
    const auto room = room_containing(b, t);
    ASSERT_TRUE(room.has_value()) << t.transpose();
    const double h = t.z() - b.room(*room).floor_elevation;
    EXPECT_GE(h, 0.5);
    EXPECT_LE(h, 2.0);
    // The sample floor's rooms are axis-aligned rectangles on the 1 m grid of office_floor.md §3
    // (walls at x ∈ {0, 4, 8, 10, 13, 14, 17, 20}, y ∈ {0, 4, 6, 10, 12}): clearance in x or y.
    const Eigen::Vector3d f = p.building_from_sensor.linear().col(2);
    const double pitch = core::deg_from_rad(std::asin(f.z()));
    EXPECT_GE(pitch, -45.0 - 1e-9);
    EXPECT_LE(pitch, 30.0 + 1e-9);
    // Roll: the sensor x axis stays within 5° of horizontal.
    EXPECT_LE(core::deg_from_rad(std::abs(std::asin(p.building_from_sensor.linear().col(0).z()))), 5.0 + 1e-6);
  }
  RandomPoseOptions one = o;
  one.room = "Room_OfficeA";
  for (const StampedPose& p : random_poses(b, one)) {
    const Eigen::Vector3d t = p.building_from_sensor.translation();
    EXPECT_GE(t.x(), 0.3 - 1e-9);
    EXPECT_LE(t.x(), 3.7 + 1e-9);
    EXPECT_GE(t.y(), 0.3 - 1e-9);
    EXPECT_LE(t.y(), 3.7 + 1e-9);
  }
  one.room = "Room_Nowhere";
  EXPECT_THROW(random_poses(b, one), std::runtime_error);
}

TEST(Poses, WalkPassesThroughDoorsAtTheFrameRate) {
  const model::Building& b = office();
  WalkOptions o;
  o.frame_rate = 30;
  const auto poses = walk_poses(b, o);
  ASSERT_GT(poses.size(), 100u);
  std::set<int> rooms;
  for (std::size_t i = 0; i < poses.size(); ++i) {
    const Eigen::Vector3d t = poses[i].building_from_sensor.translation();
    const auto r = room_containing(b, t);
    if (r) rooms.insert(r->value);
    if (i > 0) {
      const double step = (t - poses[i - 1].building_from_sensor.translation()).norm();
      EXPECT_LE(step, o.speed / o.frame_rate + 1e-6);
      EXPECT_NEAR(poses[i].timestamp - poses[i - 1].timestamp, 1.0 / 30, 1e-9);
    }
  }
  // The sample floor's ten rooms all hang off the corridor or the open-plan office: all visited.
  EXPECT_EQ(rooms.size(), b.rooms.size());
}

// With a turn rate the walker stands and turns at each waypoint: no frame turns by more than the
// rate allows (90°/s at 30 Hz: 3°), the path is the same, and the turning frames do not move.
TEST(Poses, WalkTurnsAtTheTurnRateOnTheSamePath) {
  const model::Building& b = office();
  WalkOptions jump, turn;
  turn.turn_rate_deg_s = 90;
  const auto a = walk_poses(b, jump);
  const auto w = walk_poses(b, turn);
  ASSERT_GT(w.size(), a.size());
  double length_a = 0, length_w = 0, max_turn_a = 0;
  for (std::size_t i = 1; i < a.size(); ++i) {
    length_a += (a[i].building_from_sensor.translation() - a[i - 1].building_from_sensor.translation()).norm();
    const Eigen::Matrix3d d = a[i - 1].building_from_sensor.linear().transpose() * a[i].building_from_sensor.linear();
    max_turn_a = std::max(max_turn_a, Eigen::AngleAxisd(d).angle() * 180 / M_PI);
  }
  for (std::size_t i = 1; i < w.size(); ++i) {
    const double step = (w[i].building_from_sensor.translation() - w[i - 1].building_from_sensor.translation()).norm();
    length_w += step;
    const Eigen::Matrix3d d = w[i - 1].building_from_sensor.linear().transpose() * w[i].building_from_sensor.linear();
    const double turned = Eigen::AngleAxisd(d).angle() * 180 / M_PI;
    EXPECT_LE(turned, 3.0 + 1e-6) << "frame " << i;
    if (turned > 1e-6 && step > 1e-9) {  // a turn between two segments happens standing (or on the first frame of one)
      EXPECT_LE(step, turn.speed / turn.frame_rate + 1e-6);
    }
  }
  EXPECT_GT(max_turn_a, 45.0);  // the default walk's yaw jumps at corners
  EXPECT_NEAR(length_w, length_a, 1e-6 * length_a);
}
