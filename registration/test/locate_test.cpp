#include "bimloc/registration/locate.h"

#include <Eigen/Dense>
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <cstring>
#include <random>
#include <stdexcept>
#include <tuple>

#include "bimloc/core/angles.h"
#include "bimloc/registration/evaluation/synthetic_frames.h"
#include "bimloc/registration/multipath.h"

using namespace bimloc;
using namespace bimloc::registration;

namespace {
const std::string kData = BIMLOC_DATA_DIR;
const model::Building& office() { return synthetic::office(kData); }
const LocationMap& office_map() {
  static const LocationMap m = build_location_map(office());
  return m;
}
const synthetic::Simulator& sim() {
  static const synthetic::Simulator s(office(), kData);
  return s;
}
bool near_truth(const Eigen::Isometry3d& T, const Eigen::Isometry3d& truth) {
  return translation_error_m(T, truth) < 0.05 && rotation_error_deg(T, truth) < 1.0;
}
bool truth_among(const LocateResult& r, const Eigen::Isometry3d& truth) {
  for (const auto& a : r.alternatives)
    if (near_truth(a.building_from_sensor, truth)) return true;
  return false;
}
}  // namespace

TEST(Locate, MapHasRoomsWallsAndTheModelYaw) {
  const LocationMap& m = office_map();
  ASSERT_EQ(m.rooms.size(), 10u);
  for (const auto& r : m.rooms) {
    EXPECT_GE(r.walls.size(), 4u) << r.gml_id;
    EXPECT_NEAR(r.ceiling_z - r.floor_z, 2.8, 1e-6) << r.gml_id;
  }
  EXPECT_NEAR(std::remainder(m.model_yaw, M_PI / 2), 0.0, 1e-3);
}

// Global localisation with no guess: frames in distinct rooms; the truth is found, and never a
// wrong pose reported as ok.
TEST(Locate, FindsTheRoomAndPoseInDistinctRooms) {
  const model::Building& b = office();
  struct C {
    const char* room;
    double x, y, h, yaw, pitch;
  };
  // Corners and walls with furniture or windows in view (data/office_floor.md §3, §8, §9).
  const C cases[] = {{"Room_Meeting", 11.5, 2.5, 1.5, -M_PI / 4, -0.35},
                     {"Room_OpenPlan", 7.0, 9.0, 1.5, M_PI / 4, -0.3},
                     {"Room_Storage", 16.0, 9.0, 1.4, -M_PI / 4, -0.35},
                     {"Room_Kitchen", 16.5, 2.5, 1.3, 3 * M_PI / 4, -0.4}};
  int ok_or_amb = 0;
  for (const C& c : cases) {
    const Eigen::Isometry3d truth = synthetic::pose_in(b, c.x, c.y, c.h, c.yaw, c.pitch);
    const auto pts = sim().frame(truth, 3);
    ASSERT_TRUE(synthetic::sees_two_walls_and_floor(pts, truth)) << c.room;
    const LocateResult r = locate(office_map(), pts);
    SCOPED_TRACE(std::string(c.room) + ": " + std::string(to_string(r.status)) + " " + r.reason + " in " + r.room_id);
    ASSERT_NE(r.status, Status::failed);
    if (r.status == Status::ok) {
      EXPECT_EQ(r.room_id, c.room);
      EXPECT_TRUE(near_truth(r.building_from_sensor, truth))
          << translation_error_m(r.building_from_sensor, truth) << " m "
          << rotation_error_deg(r.building_from_sensor, truth) << " deg";
      EXPECT_LT(translation_error_m(r.building_from_sensor, truth), 0.02);
      EXPECT_LT(rotation_error_deg(r.building_from_sensor, truth), 0.3);
    }
    EXPECT_TRUE(truth_among(r, truth));
    ok_or_amb += 1;
    EXPECT_GT(r.quality, 0.8);
    EXPECT_GT(r.hypotheses, 0);
  }
  EXPECT_EQ(ok_or_amb, 4);
}

// A camera aimed steeply down into a corner (66-68° below level, the corner 0.6-0.7 m away) sees
// both walls within 60° of the floor's direction in its frame, and the nearer one larger than the
// floor: the floor is found all the same (pitched beyond 60°, at a small roll) and the true pose is
// among the answers. Taking the wall as the floor puts every hypothesis 90° off.
TEST(Locate, AFrameAimedSteeplyDownIntoACornerFindsTheFloor) {
  const model::Building& b = office();
  struct C {
    const char* room;
    double x, y, h, yaw_deg, pitch_deg;
  };
  const C cases[] = {{"Room_Kitchen", 14.30, 0.70, 1.36, -113.1, -65.8},
                     {"Room_Server", 10.51, 6.52, 1.75, -134.4, -67.8}};
  for (const C& c : cases) {
    const Eigen::Isometry3d truth =
        synthetic::pose_in(b, c.x, c.y, c.h, core::rad_from_deg(c.yaw_deg), core::rad_from_deg(c.pitch_deg));
    const auto pts = sim().frame(truth, 5);
    ASSERT_TRUE(synthetic::sees_two_walls_and_floor(pts, truth)) << c.room;
    const LocateResult r = locate(office_map(), pts);
    SCOPED_TRACE(std::string(c.room) + ": " + std::string(to_string(r.status)) + " " + r.reason);
    ASSERT_NE(r.status, Status::failed);
    EXPECT_TRUE(truth_among(r, truth));
    if (r.status == Status::ok) EXPECT_TRUE(near_truth(r.building_from_sensor, truth));
  }
}

// Office A and B are twins (4 x 4 m, same furniture shifted by 4 m): a view of a corner with the desk
// and the window cannot tell them apart.
TEST(Locate, TwinOfficesAreAmbiguous) {
  const model::Building& b = office();
  const Eigen::Isometry3d truth = synthetic::pose_in(b, 3.2, 3.3, 1.4, -2.3, -0.5);  // Office A, towards its SW corner
  const auto pts = sim().frame(truth, 5);
  const LocateResult r = locate(office_map(), pts);
  SCOPED_TRACE(std::string(to_string(r.status)) + " " + r.reason);
  ASSERT_NE(r.status, Status::failed);
  EXPECT_TRUE(truth_among(r, truth));
  if (r.status == Status::ambiguous) {
    bool a = false, bb = false;
    for (const auto& alt : r.alternatives) {
      a = a || alt.room_id == "Room_OfficeA";
      bb = bb || alt.room_id == "Room_OfficeB";
    }
    EXPECT_TRUE(a && bb);
  } else {
    EXPECT_TRUE(near_truth(r.building_from_sensor, truth));  // ok only with the right answer
  }
  // The same frame restricted to the right room (LocateOptions::room) names the answer.
  LocateOptions o;
  o.room = "Room_OfficeA";
  const LocateResult ra = locate(office_map(), pts, o);
  EXPECT_EQ(ra.room_id, "Room_OfficeA");
  EXPECT_TRUE(truth_among(ra, truth));
}

TEST(Locate, BadInputFailsWithAReason) {
  const LocateResult empty = locate(office_map(), {});
  EXPECT_EQ(empty.status, Status::failed);
  EXPECT_NE(empty.reason.find("empty"), std::string::npos) << empty.reason;

  std::vector<Eigen::Vector3f> nans(1000, Eigen::Vector3f::Constant(std::nanf("")));
  const LocateResult nan = locate(office_map(), nans);
  EXPECT_EQ(nan.status, Status::failed);
  EXPECT_NE(nan.reason.find("NaN"), std::string::npos) << nan.reason;

  const Eigen::Isometry3d truth = synthetic::pose_in(office(), 9.0, 3.0, 1.5, -0.6, -0.5);
  auto mm = sim().frame(truth, 3);
  for (auto& p : mm) p *= 1000.0f;
  const LocateResult r = locate(office_map(), mm);
  EXPECT_EQ(r.status, Status::failed);
  EXPECT_NE(r.reason.find("millimetres"), std::string::npos) << r.reason;

  model::Building no_rooms;
  const LocationMap empty_map = build_location_map(no_rooms);
  const LocateResult nr = locate(empty_map, sim().frame(truth, 3));
  EXPECT_EQ(nr.status, Status::failed);
  EXPECT_NE(nr.reason.find("no rooms"), std::string::npos) << nr.reason;
}

// A frame of a single wall (nothing else in view): never ok.
TEST(Locate, AFrameOfOneWallIsNotOk) {
  const Eigen::Isometry3d truth = synthetic::pose_in(office(), 10.0, 2.0, 1.4, -M_PI / 2, 0.0);  // 2 m from the S wall
  const auto pts = sim().frame(truth, 9);
  const LocateResult r = locate(office_map(), pts);
  EXPECT_NE(r.status, Status::ok) << r.room_id;
  EXPECT_FALSE(r.reason.empty());
}

// Two walls and nothing horizontal (a level camera close to a corner): no floor to level the frame
// by, so the vertical comes from the line the walls meet in, or from a device's gravity; the height
// is then unobservable, and the answer says so: ambiguous, the vertical named, never ok, with the
// truth among the alternatives in the other five degrees of freedom.
TEST(Locate, TwoWallsWithoutAFloorAreLevelledByTheirCommonLineOrByGravity) {
  const auto cases = synthetic::no_floor_cases(office(), sim(), 3, 404);
  ASSERT_EQ(cases.size(), 3u);
  for (const auto& c : cases) {
    const Eigen::Isometry3d& truth = c.building_from_sensor;
    LocateOptions with_gravity;
    // The truth's down in the sensor frame, 0.5° off (an accelerometer at rest).
    with_gravity.gravity_in_sensor = Eigen::AngleAxisd(core::rad_from_deg(0.5), Eigen::Vector3d(1, 1, 0).normalized()) *
                                     (truth.linear().transpose() * -Eigen::Vector3d::UnitZ());
    for (const LocateOptions& o : {LocateOptions{}, with_gravity}) {
      const LocateResult r = locate(office_map(), c.points, o);
      ASSERT_EQ(r.status, Status::ambiguous) << c.room << ": " << r.reason;
      EXPECT_GT(std::abs(r.unobservable_direction.z()), 0.99) << r.reason;
      EXPECT_NE(r.reason.find("height is unobservable"), std::string::npos) << r.reason;
      bool found = false;
      for (const auto& a : r.alternatives) {
        const Eigen::Vector3d d = a.building_from_sensor.translation() - truth.translation();
        found = found || (d.head<2>().norm() < 0.05 && rotation_error_deg(a.building_from_sensor, truth) < 1.0);
      }
      EXPECT_TRUE(found) << c.room << (o.gravity_in_sensor ? " with gravity" : " from the walls");
    }
  }
}

namespace {

// A level camera 2 m from the S wall of the office, the frame cut to the wall only (points whose
// height is within 0.4 m of the camera's: no floor, no ceiling).
std::vector<Eigen::Vector3f> one_wall_frame(Eigen::Isometry3d* truth_out) {
  const Eigen::Isometry3d truth = synthetic::pose_in(office(), 10.0, 2.0, 1.4, -M_PI / 2, 0.0);
  std::vector<Eigen::Vector3f> pts = sim().frame(truth, 9);
  for (auto& p : pts)
    if (std::abs((truth * p.cast<double>()).z() - truth.translation().z()) > 0.4) p.setConstant(NAN);
  *truth_out = truth;
  return pts;
}

}  // namespace

// One wall and nothing else: neither the floor nor a second wall gives the vertical.
TEST(Locate, OneWallWithoutAFloorGivesNoVertical) {
  Eigen::Isometry3d truth;
  const std::vector<Eigen::Vector3f> pts = one_wall_frame(&truth);
  const LocateResult r = locate(office_map(), pts);
  EXPECT_EQ(r.status, Status::failed);
  EXPECT_NE(r.reason.find("gravity unknown"), std::string::npos) << r.reason;
  EXPECT_THROW(
      [] {
        LocateOptions o;
        o.gravity_in_sensor = Eigen::Vector3d::Zero();
        o.check();
      }(),
      std::invalid_argument);
}

// A sequence's gravity (an IMU's, per frame) reaches the tracker's global step: the one-wall frame
// that cannot be levelled alone gets past levelling, and a zero vector is refused.
TEST(Locate, TrackerTakesGravityPerFrame) {
  Eigen::Isometry3d truth;
  const std::vector<Eigen::Vector3f> pts = one_wall_frame(&truth);
  Tracker alone(office_map(), TrackerOptions{});
  const LocateResult r0 = alone.step(pts);
  EXPECT_EQ(r0.status, Status::failed);
  EXPECT_NE(r0.reason.find("gravity unknown"), std::string::npos) << r0.reason;
  Tracker with_imu(office_map(), TrackerOptions{});
  with_imu.set_gravity(Eigen::Vector3d(truth.linear().transpose() * -Eigen::Vector3d::UnitZ()));
  const LocateResult r1 = with_imu.step(pts);
  EXPECT_EQ(r1.reason.find("gravity unknown"), std::string::npos) << r1.reason;
  // One wall: yaw and the distance to it are known, the position along it and the height are not.
  EXPECT_NE(r1.status, Status::ok) << r1.room_id;
  EXPECT_THROW(with_imu.set_gravity(Eigen::Vector3d::Zero()), std::invalid_argument);
  with_imu.set_gravity(std::nullopt);
  EXPECT_NE(with_imu.step(pts).reason.find("gravity unknown"), std::string::npos);
}

// Tracking: a short straight walk with constant velocity, fine step only, each frame right.
TEST(Locate, TrackingFollowsAWalk) {
  const model::Building& b = office();
  Tracker tracker(office_map(), TrackerOptions{});
  // Meeting room, looking at its SE corner, then walking west while turning (5 cm, 1.1° a frame).
  auto truth_at = [&](int k) { return synthetic::pose_in(b, 11.5 - 0.05 * k, 2.5, 1.4, -M_PI / 4 - 0.02 * k, -0.35); };
  int tracked = 0;
  for (int k = 0; k < 8; ++k) {
    const Eigen::Isometry3d truth = truth_at(k);
    if (k == 0) {  // a bare corner is ambiguous for the global step: start from the known pose, 3 cm off
      Eigen::Isometry3d start = truth;
      start.translation() += Eigen::Vector3d(0.03, -0.02, 0.01);
      tracker.start(start);
      continue;
    }
    const LocateResult r = tracker.step(sim().frame(truth, 100 + k));
    ASSERT_NE(r.status, Status::failed) << "frame " << k << ": " << r.reason;
    if (r.status == Status::ok) {
      EXPECT_TRUE(near_truth(r.building_from_sensor, truth)) << "frame " << k;
    }
    tracked += r.tracked;
  }
  EXPECT_EQ(tracked, 7);
}

TEST(Locate, RefineFromAWrongRoomFails) {
  const Eigen::Isometry3d truth = synthetic::pose_in(office(), 9.0, 3.0, 1.5, -0.6, -0.5);
  const auto pts = sim().frame(truth, 3);
  Eigen::Isometry3d wrong = truth;
  wrong.translation().y() += 7.0;  // Open-plan / Server room instead of the meeting room
  const LocateResult r = refine(office_map(), pts, wrong);
  EXPECT_EQ(r.status, Status::failed);
}

// Tracking basin, 1 m / 30° (TrackerOptions::start_*_uncertainty): from starts 0.3 m and 1 m off,
// turned 10° and 30° about several axes, one tracking step answers ok within 5 cm / 1° of the truth.
// Frames are the bench's first four (bench_locate --basin); among them a furniture-filled meeting
// room whose coarse, structure-only levels pull even the true pose 27 cm away, and an open-plan frame
// where the fine step from 0.3 m off settles on a local fit 15 cm from the truth that passes the
// consistency check: a step that travels farther than distinct_translation is decided by the global
// step around the prediction, never reported from the fine step alone.
TEST(Locate, TrackingConvergesFromOneMetreAnd30Degrees) {
  const auto cases = synthetic::random_cases(office(), sim(), 4, 2026);
  ASSERT_EQ(cases.size(), 4u);
  std::mt19937_64 rng(11);
  std::normal_distribution<double> g(0, 1);
  int steps = 0;
  for (const auto& c : cases)
    for (double d : {0.3, 1.0})
      for (double a : {10.0, 30.0})
        for (int rep = 0; rep < 2; ++rep) {
          const Eigen::Vector3d dt(g(rng), g(rng), 0.3 * g(rng)), axis(g(rng), g(rng), g(rng));
          Eigen::Isometry3d start = c.building_from_sensor;
          start.translation() += d * dt.normalized();
          start.linear() =
              Eigen::AngleAxisd(core::rad_from_deg(a), axis.normalized()).toRotationMatrix() * start.linear();
          Tracker tracker(office_map(), TrackerOptions{});
          tracker.start(start);
          const LocateResult r = tracker.step(c.points);
          SCOPED_TRACE(c.room + ", start " + std::to_string(d) + " m " + std::to_string(a) + " deg off: " + r.reason);
          ASSERT_EQ(r.status, Status::ok);
          EXPECT_TRUE(near_truth(r.building_from_sensor, c.building_from_sensor))
              << translation_error_m(r.building_from_sensor, c.building_from_sensor) << " m";
          ++steps;
        }
  EXPECT_EQ(steps, 32);
}

// From a prediction centimetres off, the step is the fine step itself (no global search).
TEST(Locate, TrackingFromANearPredictionIsTheFineStep) {
  const Eigen::Isometry3d truth = synthetic::pose_in(office(), 11.5, 2.5, 1.4, -M_PI / 4, -0.35);  // meeting room
  Eigen::Isometry3d start = truth;
  start.translation() += Eigen::Vector3d(0.04, -0.03, 0.02);
  start.linear() =
      Eigen::AngleAxisd(core::rad_from_deg(2.0), Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix() *
      truth.linear();
  Tracker tracker(office_map(), TrackerOptions{});
  tracker.start(start);
  const LocateResult r = tracker.step(sim().frame(truth, 21));
  ASSERT_EQ(r.status, Status::ok) << r.reason;
  EXPECT_TRUE(r.tracked);
  EXPECT_TRUE(near_truth(r.building_from_sensor, truth));
}

// A corridor seen along its axis with the far end out of range: the frame does not constrain the
// axis. Alone that is not an answer; with the motion prediction as a prior the axis stays where the
// prediction put it and every other direction comes from the data.
TEST(Locate, TrackingHoldsACorridorAxisByThePrediction) {
  const model::Building& b = office();
  const Eigen::Isometry3d truth = synthetic::pose_in(b, 3.0, 5.0, 1.3, 0.0, -0.35);  // corridor, looking east and down
  const auto pts = sim().frame(truth, 31);
  LocateOptions lo;
  lo.preprocess.max_range = 3.5;  // the east end out of range
  Eigen::Isometry3d guess = truth;
  guess.translation() += Eigen::Vector3d(0.03, 0.08, -0.06);
  const LocateResult alone = refine(office_map(), pts, guess, lo);
  ASSERT_EQ(alone.status, Status::failed);
  EXPECT_NE(alone.reason.find("degenerate"), std::string::npos) << alone.reason;

  TrackerOptions to;
  to.locate = lo;
  Tracker tracker(office_map(), to);
  tracker.start(guess);
  // Right after the start the axis is the start pose's alone (known to a metre): ambiguous, the axis
  // named. The frame after holds it by the motion prediction, but no frame has yet shown how far
  // the prediction misses (TrackerOptions::max_held_drift_m): still ambiguous, the axis named, the
  // pose on the track.
  const LocateResult first = tracker.step(pts);
  ASSERT_EQ(first.status, Status::ambiguous) << first.reason;
  EXPECT_GT(std::abs(first.unobservable_direction.x()), 0.95) << first.reason;
  const LocateResult r = tracker.step(pts);
  ASSERT_EQ(r.status, Status::ambiguous) << r.reason;
  EXPECT_TRUE(r.held_by_prior);
  EXPECT_TRUE(r.tracked);
  EXPECT_GT(std::abs(r.unobservable_direction.x()), 0.95) << r.reason;
  const Eigen::Vector3d d = r.building_from_sensor.translation() - truth.translation();
  EXPECT_NEAR(d.x(), 0.03, 0.01);    // the axis: the prediction's 3 cm stay
  EXPECT_LT(std::abs(d.y()), 0.01);  // across the corridor and in height: the walls and the floor
  EXPECT_LT(std::abs(d.z()), 0.01);
  // The covariance says the axis is known only to the prior (σ_x ≥ half the prior's 5 cm) and the
  // walls know the rest far better; their σ counts one independent error per metre cell
  // (FineOptions::error_correlation_m), not per point.
  std::printf("sigma x %.4f m (the prior's axis), y %.4f m\n", std::sqrt(r.covariance(3, 3)),
              std::sqrt(r.covariance(4, 4)));
  EXPECT_GT(std::sqrt(r.covariance(3, 3)), 0.025);
  EXPECT_LT(std::sqrt(r.covariance(4, 4)), 0.02);
  EXPECT_GT(r.covariance(3, 3), 4 * r.covariance(4, 4));
}

// Twin offices are ambiguous for the global step; a tracker that knows it is in Office A picks the
// Office A answer when it falls back to the global step (here forced: the finest level alone cannot
// pull a prediction 25 cm off).
TEST(Locate, TrackingPicksTheTwinThePredictionIsIn) {
  const model::Building& b = office();
  const Eigen::Isometry3d truth = synthetic::pose_in(b, 3.2, 3.3, 1.4, -2.3, -0.5);  // Office A
  const auto pts = sim().frame(truth, 5);
  TrackerOptions to;
  to.first_level = 3;  // 0.1 m voxels only
  Tracker tracker(office_map(), to);
  Eigen::Isometry3d start = truth;
  start.translation() += Eigen::Vector3d(0.25, 0, 0);
  tracker.start(start);
  const LocateResult r = tracker.step(pts);
  ASSERT_EQ(r.status, Status::ok) << r.reason;
  EXPECT_FALSE(r.tracked);  // it came from the global step
  EXPECT_EQ(r.room_id, "Room_OfficeA");
  EXPECT_TRUE(near_truth(r.building_from_sensor, truth));
}

// Tracking lost for a few frames (here: frames with no points) in Office A: the camera is still
// near where the motion predicts it (at rest: its last pose), so the frame after, which the global
// step finds ambiguous between the twin offices, is told apart by it. After more than max_lost_frames the last pose is
// no evidence any more: the same frame stays ambiguous.
TEST(Locate, TrackingLostForAFewFramesPicksTheTwinItWasIn) {
  const model::Building& b = office();
  const Eigen::Isometry3d truth = synthetic::pose_in(b, 3.2, 3.3, 1.4, -2.3, -0.5);  // Office A
  const auto pts = sim().frame(truth, 5);
  ASSERT_EQ(locate(office_map(), pts).status, Status::ambiguous);  // the twins, for the global step
  for (const int lost : {5, 16}) {
    SCOPED_TRACE(std::to_string(lost) + " frames lost");
    TrackerOptions to;
    ASSERT_EQ(to.max_lost_frames, 15);
    Tracker tracker(office_map(), to);
    tracker.start(truth);
    ASSERT_EQ(tracker.step(pts).status, Status::ok);
    for (int k = 0; k < lost; ++k) {
      const LocateResult none = tracker.step({});
      ASSERT_EQ(none.status, Status::failed);
      EXPECT_FALSE(tracker.has_pose());
    }
    const LocateResult r = tracker.step(pts);
    if (lost <= to.max_lost_frames) {
      ASSERT_EQ(r.status, Status::ok) << r.reason;
      EXPECT_EQ(r.room_id, "Room_OfficeA");
      EXPECT_TRUE(near_truth(r.building_from_sensor, truth));
      EXPECT_TRUE(tracker.has_pose());
    } else {
      EXPECT_EQ(r.status, Status::ambiguous) << r.reason;
    }
  }
}

// A tracked answer whose rotation the covariance knows less well than
// TrackerOptions::max_ok_rotation_sigma_deg is not ok, but the pose stays on the track.
TEST(Locate, TrackingIsOkOnlyWhileTheRotationIsKnown) {
  const Eigen::Isometry3d truth = synthetic::pose_in(office(), 11.5, 2.5, 1.4, -M_PI / 4, -0.35);  // meeting room
  const auto pts = sim().frame(truth, 21);
  Tracker tracker(office_map(), TrackerOptions{});
  tracker.start(truth);
  const LocateResult first = tracker.step(pts);
  ASSERT_EQ(first.status, Status::ok) << first.reason;
  const double sigma_deg = core::deg_from_rad(
      std::sqrt(Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(Eigen::Matrix3d(first.covariance.topLeftCorner<3, 3>()))
                    .eigenvalues()(2)));
  ASSERT_LT(sigma_deg, TrackerOptions{}.max_ok_rotation_sigma_deg);
  TrackerOptions strict;
  strict.max_ok_rotation_sigma_deg = sigma_deg / 4;
  Tracker strict_tracker(office_map(), strict);
  strict_tracker.start(truth);
  const LocateResult r = strict_tracker.step(pts);
  ASSERT_EQ(r.status, Status::ambiguous) << r.reason;
  EXPECT_NE(r.reason.find("rotation is known to"), std::string::npos) << r.reason;
  EXPECT_TRUE(r.tracked);
  EXPECT_TRUE(near_truth(r.building_from_sensor, truth));
  EXPECT_TRUE(strict_tracker.has_pose());
  EXPECT_TRUE(strict_tracker.step(pts).tracked);  // the next frame goes on from it
}

// The model planes the hypotheses are built from (data/office_floor.md §3, §9): each desk face once
// (Desk_OpenPlan_3/4 span x 5.7-7.3: two leg panels facing the same way are two planes, not their
// mean), desk tops (0.75 m) as heights, and walls two doors away (the meeting room sees through the
// corridor into the server room, whose east wall is x = 13 facing west).
TEST(Locate, MapHasFurnitureFacesDeskTopsAndWallsTwoDoorsAway) {
  const LocationMap& m = office_map();
  auto room = [&](const std::string& id) -> const RoomPlanes& {
    for (const auto& r : m.rooms)
      if (r.gml_id == id) return r;
    throw std::runtime_error("no room " + id);
  };
  auto has = [](const std::vector<RoomPlanes::Wall>& planes, const Eigen::Vector3d& n, double offset) {
    for (const auto& w : planes)
      if (w.normal.dot(n) > 0.999 && std::abs(w.offset - offset) < 0.01) return true;
    return false;
  };
  const RoomPlanes& open_plan = room("Room_OpenPlan");
  EXPECT_TRUE(has(open_plan.object_faces, Eigen::Vector3d::UnitX(), 7.3));    // east end of the desks
  EXPECT_TRUE(has(open_plan.object_faces, -Eigen::Vector3d::UnitX(), -5.7));  // west end
  for (const char* id : {"Room_OfficeA", "Room_OpenPlan", "Room_Meeting"}) {
    bool desk_top = false;
    for (double t : room(id).object_tops) desk_top = desk_top || std::abs(t - 0.75) < 0.01;
    EXPECT_TRUE(desk_top) << id;
  }
  EXPECT_TRUE(has(room("Room_Meeting").near_walls, -Eigen::Vector3d::UnitX(), -13.0));  // server room, east wall
  EXPECT_TRUE(has(room("Room_Corridor").near_walls, -Eigen::Vector3d::UnitX(), -5.7));  // open-plan desks, one door
}

// Frames whose truth the hypotheses can easily miss (bench_locate seeds 2026 and 7): a desk top as the
// only horizontal plane (no floor in view), desk ends as the only planes along an axis, the server
// room two doors away filling the view, a wall within 60° of the ceiling's direction taken as the
// ceiling, a bare corner that ties with the corners of other rooms, desks seen from the corridor.
// Each is found (ok within 5 cm / 1°, or ambiguous with the truth among the alternatives) and the
// truth itself passes the consistency check.
TEST(Locate, FindsFramesTheHypothesesUsedToMiss) {
  const model::Building& b = office();
  struct C {
    const char* what;
    double x, y, h, yaw_deg, pitch_deg;
    bool unique;  // nothing else in the building looks like it: ok expected
  };
  const C cases[] = {{"Office A, desk top without floor", 2.20, 1.59, 1.434, -34.4, -20.0, false},
                     {"Office B, desk top without floor", 5.72, 0.48, 1.653, 0.2, -23.5, false},
                     {"open plan, desk ends", 7.62, 11.12, 0.844, -119.5, -16.9, false},
                     {"open plan, desk end and wall", 4.47, 9.19, 0.880, -34.2, -25.7, false},
                     {"meeting room, two doors", 8.45, 2.97, 0.834, 59.6, -5.8, true},
                     {"kitchen, bare corner", 15.20, 0.85, 1.206, -134.8, -35.1, false},
                     {"Office A, wall as ceiling", 0.94, 0.37, 1.093, 167.0, -35.3, false},
                     {"corridor, desks through a door", 10.45, 5.10, 0.81, 127.1, -13.1, true}};
  for (const C& c : cases) {
    const Eigen::Isometry3d truth =
        synthetic::pose_in(b, c.x, c.y, c.h, core::rad_from_deg(c.yaw_deg), core::rad_from_deg(c.pitch_deg));
    const auto pts = sim().frame(truth, 3);
    ASSERT_TRUE(synthetic::sees_two_walls_and_floor(pts, truth)) << c.what;
    const LocateOptions o;
    const ConsistencyCheck at_truth = check_consistency(office_map(), preprocess(pts, o.preprocess).frame, truth, o);
    EXPECT_GE(at_truth.inlier_fraction, o.min_inlier_fraction) << c.what;
    EXPECT_LE(at_truth.through_fraction, o.max_through_fraction) << c.what;
    const LocateResult r = locate(office_map(), pts, o);
    SCOPED_TRACE(std::string(c.what) + ": " + std::string(to_string(r.status)) + " " + r.reason);
    EXPECT_NE(r.status, Status::failed);
    EXPECT_TRUE(truth_among(r, truth));
    if (r.status == Status::ok) {
      EXPECT_TRUE(near_truth(r.building_from_sensor, truth));
    }
    if (c.unique) {
      EXPECT_EQ(r.status, Status::ok);
    }
  }
}

// Phase wrapping: looking along the corridor, the SR4000 (5 m non-ambiguity at 30 MHz) reads the far
// end wall 5 m short. Those points are the only ones that fix the position along the corridor; with
// the sensor's non-ambiguity range the fine step and the check place them where the sensor read them
// from, and the pose is held by the data instead of by the prior.
TEST(Locate, WrappedPointsAreExplainedKRangesFarther) {
  const model::Building& b = office();
  const auto walk = survey::walk_poses(b, survey::WalkOptions{});
  ASSERT_GT(walk.size(), 2u);
  const Eigen::Isometry3d truth = walk[1].building_from_sensor;
  synthetic::Simulator wrapping(b, kData);
  wrapping.noise.wrapping = true;  // exact ranges otherwise
  const survey::SimulatedFrame f = survey::simulate_frame(wrapping.scene, wrapping.sensor, truth, wrapping.noise, 1, 0);
  int wrapped = 0;
  for (std::int8_t w : f.wraps) wrapped += w > 0;
  ASSERT_GT(wrapped, 200) << "the pose no longer sees beyond 5 m";
  Eigen::Isometry3d guess = truth;
  guess.translation() += Eigen::Vector3d(0.04, -0.03, 0.02);
  LocateOptions o;
  o.fine.prior_rotation_sigma = 0.035;  // as the tracker's step
  o.fine.prior_translation_sigma = 0.05;
  const LocateResult blind = refine(office_map(), f.image.point_in_sensor, guess, o);
  o.fine.ambiguity_range_m = wrapping.sensor.ambiguity_range();
  const LocateResult seen = refine(office_map(), f.image.point_in_sensor, guess, o);
  ASSERT_EQ(seen.status, Status::ok) << seen.reason;
  EXPECT_FALSE(seen.held_by_prior);
  EXPECT_LT(translation_error_m(seen.building_from_sensor, truth), 0.005);
  EXPECT_GT(seen.quality, blind.quality + 0.05);  // the wrapped points count as explained
  EXPECT_TRUE(blind.status != Status::ok || blind.held_by_prior ||
              translation_error_m(blind.building_from_sensor, truth) > 0.01)
      << "without the non-ambiguity range the corridor's axis should be unconstrained";
  std::printf("wrapped pixels %d; quality %.3f -> %.3f; error %.4f m -> %.4f m (held by prior %d -> %d)\n", wrapped,
              blind.quality, seen.quality, translation_error_m(blind.building_from_sensor, truth),
              translation_error_m(seen.building_from_sensor, truth), blind.held_by_prior, seen.held_by_prior);
}

// The same corridor under the simulator's full default noise, unwrapped by the model at the true pose:
// the simulator's own wrap counts are the truth. A wrapped pixel whose reading is gross (its range
// error beyond the check's tolerance there) may stay as read; nearly every other one must be moved
// (96 % at this pose: a few lie where the near query finds no surfel facing the camera), and
// nearly no pixel read within the first non-ambiguity range may be.
TEST(Locate, UnwrappingByTheModelRestoresTheWrapCount) {
  const model::Building& b = office();
  const auto walk = survey::walk_poses(b, survey::WalkOptions{});
  ASSERT_GT(walk.size(), 30u);
  const Eigen::Isometry3d truth = walk[25].building_from_sensor;
  synthetic::Simulator full(b, kData, synthetic::FrameNoise::full);
  const survey::SimulatedFrame f = survey::simulate_frame(full.scene, full.sensor, truth, full.noise, 3, 0);
  LocateOptions o;
  o.fine.ambiguity_range_m = full.sensor.ambiguity_range();
  const auto model = MultipathModel::build(b, full.sensor.camera, full.sensor.modulation_frequency);
  const auto compensated = model->compensate(f.image.point_in_sensor, truth);  // as the tracker does
  const auto unwrapped = unwrap_by_model(office_map(), compensated, truth, o);
  ASSERT_EQ(unwrapped.size(), f.image.point_in_sensor.size());
  int wrapped = 0, restored = 0, read = 0, moved = 0;
  for (std::size_t i = 0; i < unwrapped.size(); ++i) {
    const float r = compensated[i].norm();
    if (!f.image.valid(i) || !(r > 0) || !(f.true_range[i] == f.true_range[i])) continue;
    const bool shifted = unwrapped[i].norm() > r + 1.0f;
    if (f.wraps[i] == 0) {
      ++read;
      moved += shifted;
      continue;
    }
    const double error = r + f.wraps[i] * o.fine.ambiguity_range_m - f.true_range[i];
    if (std::abs(error) > o.inlier_distance + o.inlier_per_m2 * f.true_range[i] * f.true_range[i]) continue;
    ++wrapped;
    restored += shifted && std::abs(unwrapped[i].norm() - f.true_range[i]) < std::abs(error) + 1e-3;
  }
  std::printf("wrapped %d, restored %d; read within the first range %d, moved %d\n", wrapped, restored, read, moved);
  ASSERT_GT(wrapped, 1000) << "the pose no longer sees beyond 5 m";
  EXPECT_GT(restored, 0.95 * wrapped);
  EXPECT_LT(moved, 0.001 * read);
  LocateOptions blind;  // without the sensor's non-ambiguity range nothing is moved
  const auto as_is = unwrap_by_model(office_map(), compensated, truth, blind);
  ASSERT_EQ(as_is.size(), compensated.size());
  EXPECT_EQ(std::memcmp(as_is.data(), compensated.data(), as_is.size() * sizeof(Eigen::Vector3f)), 0);
}

// A frame of the walk under the full default noise (frame 335: office A's corner with the door,
// which the storage room's corner resembles turned half a turn, 12 m away): the true pose ranks
// 25th-28th by the coarse score. The answer is never the other corner alone: ambiguous with the
// truth among the alternatives, or ok and right.
TEST(Locate, ACornerLikeOneElsewhereIsNeverOkWrong) {
  const model::Building& b = office();
  const auto walk = survey::walk_poses(b, survey::WalkOptions{});
  ASSERT_GT(walk.size(), 336u);
  const Eigen::Isometry3d truth = walk[335].building_from_sensor;
  synthetic::Simulator full(b, kData, synthetic::FrameNoise::full);
  const LocateOptions o = synthetic::sensor_locate_options(b, full);
  const LocateResult r = locate(office_map(), full.frame(truth, 50000 + 335), o);
  ASSERT_NE(r.status, Status::failed) << r.reason;
  bool truth_listed = false;
  for (const Alternative& a : r.alternatives)
    truth_listed = truth_listed || (translation_error_m(a.building_from_sensor, truth) < 0.05 &&
                                    rotation_error_deg(a.building_from_sensor, truth) < 1.0);
  EXPECT_TRUE(truth_listed) << r.reason;
  if (r.status == Status::ok) {
    EXPECT_LT(translation_error_m(r.building_from_sensor, truth), 0.05);
    EXPECT_LT(rotation_error_deg(r.building_from_sensor, truth), 1.0);
  }
}

// Tracking along the corridor under the full default noise: the far end wall is read 5 m short and
// is all that fixes the position along the corridor. Its points unwrapped before the frame is
// thinned keep their voxels and normals; tried farther only inside the fine step, they pulled the
// answer 4-8 cm along the optical axis while it was reported ok.
TEST(Locate, TrackingAlongACorridorUnderFullNoiseIsRightWhenOk) {
  const model::Building& b = office();
  const auto walk = survey::walk_poses(b, survey::WalkOptions{});
  ASSERT_GT(walk.size(), 40u);
  synthetic::Simulator full(b, kData, synthetic::FrameNoise::full);
  TrackerOptions to;
  to.locate = synthetic::sensor_locate_options(b, full);
  Tracker tracker(office_map(), to);
  tracker.start(walk[20].building_from_sensor);
  int ok = 0;
  std::vector<double> errors;
  for (std::size_t k = 21; k < 40; ++k) {
    const Eigen::Isometry3d& truth = walk[k].building_from_sensor;
    const LocateResult r = tracker.step(full.frame(truth, 50000 + k));
    if (r.status != Status::ok) continue;
    ++ok;
    errors.push_back(translation_error_m(r.building_from_sensor, truth));
    EXPECT_LT(errors.back(), 0.05) << "frame " << k;
    EXPECT_LT(rotation_error_deg(r.building_from_sensor, truth), 1.0) << "frame " << k;
  }
  ASSERT_FALSE(errors.empty());
  std::sort(errors.begin(), errors.end());
  std::printf("ok %d of 19, error median %.1f mm, max %.1f mm\n", ok, errors[errors.size() / 2] * 1e3,
              errors.back() * 1e3);
  EXPECT_GE(ok, 17);
}

// Multipath: the model's prediction (one reflectivity for every surface, a 4× coarser pixel grid)
// against the simulator's lengthening at the same pose (per-class reflectivities, every pixel).
TEST(Multipath, ThePredictionFollowsTheSimulatedLengthening) {
  const model::Building& b = office();
  const Eigen::Isometry3d pose = synthetic::pose_in(b, 11.5, 2.5, 1.5, -M_PI / 4, -0.35);  // Meeting, SE corner
  const synthetic::Simulator& s = sim();
  survey::NoiseOptions bounce = survey::NoiseOptions::none();
  bounce.multipath = true;
  const survey::SimulatedFrame exact =
      survey::simulate_frame(s.scene, s.sensor, pose, survey::NoiseOptions::none(), 1, 0);
  const survey::SimulatedFrame with = survey::simulate_frame(s.scene, s.sensor, pose, bounce, 1, 0);
  const auto model = MultipathModel::build(b, s.sensor.camera, s.sensor.modulation_frequency);
  const std::vector<float> predicted = model->range_bias_m(pose);
  ASSERT_EQ(predicted.size(), exact.image.size());
  std::vector<double> truth, error;
  for (std::size_t i = 0; i < predicted.size(); ++i) {
    if (!exact.image.valid(i) || !with.image.valid(i) || !(predicted[i] == predicted[i])) continue;
    const double t = with.image.range[i] - exact.image.range[i];
    truth.push_back(t);
    error.push_back(std::abs(predicted[i] - t));
  }
  ASSERT_GT(truth.size(), 20000u);
  std::sort(truth.begin(), truth.end());
  std::sort(error.begin(), error.end());
  const double median_truth = truth[truth.size() / 2], median_error = error[error.size() / 2];
  std::printf("simulated lengthening median %.1f mm; prediction error median %.1f mm, p90 %.1f mm\n",
              median_truth * 1e3, median_error * 1e3, error[error.size() * 9 / 10] * 1e3);
  EXPECT_GT(median_truth, 0.01);                 // centimetres to remove
  EXPECT_LT(median_error, 0.35 * median_truth);  // most of it predicted
}

// Frames with the simulator's full default noise: with the prediction taken off, the answers are
// within the accuracy the clean frames reach; without it, centimetres off (the lengthening biases
// the pose towards the walls).
TEST(Multipath, CompensationTakesTheBiasOffThePose) {
  const model::Building& b = office();
  synthetic::Simulator full(b, kData, synthetic::FrameNoise::full);
  LocateOptions as_read;
  as_read.fine.ambiguity_range_m = full.sensor.ambiguity_range();
  LocateOptions compensated = as_read;
  compensated.multipath = MultipathModel::build(b, full.sensor.camera, full.sensor.modulation_frequency);
  std::vector<double> before, after;
  for (const auto& [x, y, h, yaw, pitch] :
       {std::tuple{11.5, 2.5, 1.5, -M_PI / 4, -0.35}, std::tuple{7.0, 9.0, 1.5, M_PI / 4, -0.3},
        std::tuple{16.0, 9.0, 1.4, -M_PI / 4, -0.35}, std::tuple{16.5, 2.5, 1.3, 3 * M_PI / 4, -0.4}}) {
    const Eigen::Isometry3d truth = synthetic::pose_in(b, x, y, h, yaw, pitch);
    const auto pts = full.frame(truth, 5);
    auto nearest = [&](const LocateResult& r) {
      double e = 1e9;
      for (const Alternative& a : r.alternatives) e = std::min(e, translation_error_m(a.building_from_sensor, truth));
      return std::min(e, translation_error_m(r.building_from_sensor, truth));
    };
    const LocateResult r0 = locate(office_map(), pts, as_read);
    const LocateResult r1 = locate(office_map(), pts, compensated);
    ASSERT_NE(r1.status, Status::failed) << r1.reason;
    if (r0.status != Status::failed) before.push_back(nearest(r0));
    after.push_back(nearest(r1));
    EXPECT_LT(after.back(), 0.03);
  }
  std::sort(before.begin(), before.end());
  std::sort(after.begin(), after.end());
  ASSERT_FALSE(before.empty());
  std::printf("translation error median: as read %.1f mm, compensated %.1f mm\n", before[before.size() / 2] * 1e3,
              after[after.size() / 2] * 1e3);
  EXPECT_LT(after[after.size() / 2], 0.5 * before[before.size() / 2]);
}

// Office B is Office A shifted 4 m along x: a view of a corner of A is the same view in B, so the
// multipath the model predicts is the same and B's alternative takes A's compensation step. Both
// alternatives must then be where the geometry puts them: the truth, and the truth shifted 4 m.
TEST(Multipath, TwinViewsShareTheirCompensation) {
  const model::Building& b = office();
  synthetic::Simulator full(b, kData, synthetic::FrameNoise::full);
  LocateOptions o;
  o.fine.ambiguity_range_m = full.sensor.ambiguity_range();
  const auto model = MultipathModel::build(b, full.sensor.camera, full.sensor.modulation_frequency);
  o.multipath = model;
  const Eigen::Isometry3d in_a = synthetic::pose_in(b, 3.2, 3.3, 1.4, -2.3, -0.5);              // towards A's SW corner
  const Eigen::Isometry3d in_b = synthetic::pose_in(b, 7.2, 3.3, 1.4, -2.3, -0.5);              // the same in B
  const Eigen::Isometry3d elsewhere = synthetic::pose_in(b, 11.5, 2.5, 1.5, -M_PI / 4, -0.35);  // Meeting
  EXPECT_TRUE(MultipathModel::views_agree(model->view(in_a), model->view(in_b)));
  EXPECT_FALSE(MultipathModel::views_agree(model->view(in_a), model->view(elsewhere)));

  const LocateResult r = locate(office_map(), full.frame(in_a, 7), o);
  ASSERT_EQ(r.status, Status::ambiguous) << r.reason;
  auto nearest = [&](const Eigen::Isometry3d& truth) {
    double t = 1e9, rot = 1e9;
    for (const Alternative& a : r.alternatives)
      if (translation_error_m(a.building_from_sensor, truth) < t)
        t = translation_error_m(a.building_from_sensor, truth), rot = rotation_error_deg(a.building_from_sensor, truth);
    return std::pair{t, rot};
  };
  const auto [ta, ra] = nearest(in_a);
  const auto [tb, rb] = nearest(in_b);
  std::printf("Office A: %.1f mm %.2f deg; Office B: %.1f mm %.2f deg\n", ta * 1e3, ra, tb * 1e3, rb);
  EXPECT_LT(ta, 0.02);
  EXPECT_LT(ra, 0.5);
  EXPECT_LT(tb, 0.02);
  EXPECT_LT(rb, 0.5);
}
