// Maps from real survey scans (tests/data), no model: PCL's two laser scans of one room, the Redwood
// living room (RGB-D frames with the dataset's own trajectory), PCL's Kinect captures of a desk scene.
// The right room and a pose that agrees with an independent registration: PCL's NDT from the PCL
// tutorial's initial guess for the laser scans, the dataset's trajectory log for Redwood; a scan of
// a room that is not in the map is never ok.
#include "bimloc/mapping/scan_map.h"

#include <gtest/gtest.h>

#include <cstdio>

#include "bimloc/registration/frame.h"
#include "bimloc/registration/pcl_ndt.h"
#include "bimloc/registration/types.h"

#include "redwood.h"

using namespace bimloc;
using registration::rotation_error_deg;
using registration::translation_error_m;

namespace {
const std::string kPublic = BIMLOC_PUBLIC_DATA_DIR;
const std::string kRedwood = test::redwood_dir();

std::vector<Eigen::Vector3f> load(const std::string& rel) {
  std::vector<Eigen::Vector3f> out;
  for (const auto& p : registration::read_frame_pcd(kPublic + "/" + rel).points)
    if (p.allFinite()) out.push_back(p);
  return out;
}

using test::read_redwood_log;
using test::redwood_points;

// The world's up in Redwood's camera frame 0: the trajectory's world is y-up (ICL-NUIM), so up in the
// camera is R^T (0, 1, 0).
Eigen::Vector3d redwood_up(int k) {
  const auto traj = read_redwood_log(kRedwood + "/trajectory.log");
  return traj[static_cast<std::size_t>(k)].linear().transpose() * Eigen::Vector3d::UnitY();
}

const mapping::ScanMapResult& two_room_map() {
  static const mapping::ScanMapResult m = [] {
    std::vector<mapping::ScanRoom> rooms;
    rooms.push_back({"hall", "room_scan1.pcd", load("pcl-room-scans-ndt/room_scan1.pcd"), Eigen::Vector3d::UnitZ()});
    rooms.push_back({"living", "redwood 00000", redwood_points(0), redwood_up(0)});
    return mapping::build_scan_map(rooms);
  }();
  return m;
}
}  // namespace

TEST(ScanMap, TheScansBecomeRoomsWithFloorsCeilingsAndWalls) {
  const mapping::ScanMapResult& m = two_room_map();
  ASSERT_EQ(m.status, core::Status::ok) << m.reason;
  ASSERT_EQ(m.rooms.size(), 2u);
  // The hall: floor 1.27 m below the scanner, ceiling 1.65-1.70 m above it (the scan's z extent).
  EXPECT_NEAR(m.rooms[0].floor_z, -1.27, 0.03);
  EXPECT_NEAR(m.rooms[0].ceiling_z, 1.67, 0.05);
  EXPECT_GE(m.rooms[0].walls, 3u);
  EXPECT_GE(m.rooms[1].walls, 1u);
  EXPECT_EQ(m.map.rooms.size(), 2u);
}

// room_scan2 against the map of room_scan1, no guess. The independent answer: PCL's NDT from the PCL
// tutorial's initial guess (yaw 0.6931 rad, t = (1.79387, 0.720047, 0)).
TEST(ScanMap, SecondLaserScanIsInTheHallWherePclNdtPutsIt) {
  const mapping::ScanMapResult& m = two_room_map();
  ASSERT_EQ(m.status, core::Status::ok) << m.reason;
  const auto scan1 = load("pcl-room-scans-ndt/room_scan1.pcd"), scan2 = load("pcl-room-scans-ndt/room_scan2.pcd");
  const mapping::ScanLocateResult r = mapping::locate_in_scan_map(m.map, m.rooms, scan2);
  ASSERT_EQ(r.status, core::Status::ok) << r.reason;
  EXPECT_EQ(r.room, "hall");
  registration::PclNdtOptions no;
  no.source_voxel = 0.2;
  no.target_voxel = 0.1;
  const auto target = registration::PclNdtTarget::build(scan1, no);
  Eigen::Isometry3d guess = Eigen::Isometry3d::Identity();
  guess.linear() = Eigen::AngleAxisd(0.6931, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  guess.translation() = Eigen::Vector3d(1.79387, 0.720047, 0);
  const registration::PclNdtResult ndt = registration::align_pcl_ndt(target, scan2, guess, no);
  std::printf("ours: t %.3f %.3f %.3f, PCL NDT: t %.3f %.3f %.3f; %.3f m %.3f deg apart; %.0f ms\n",
              r.scan_from_sensor.translation().x(), r.scan_from_sensor.translation().y(),
              r.scan_from_sensor.translation().z(), ndt.building_from_sensor.translation().x(),
              ndt.building_from_sensor.translation().y(), ndt.building_from_sensor.translation().z(),
              translation_error_m(r.scan_from_sensor, ndt.building_from_sensor),
              rotation_error_deg(r.scan_from_sensor, ndt.building_from_sensor), r.time_ms);
  EXPECT_LT(translation_error_m(r.scan_from_sensor, ndt.building_from_sensor), 0.10);
  EXPECT_LT(rotation_error_deg(r.scan_from_sensor, ndt.building_from_sensor), 0.5);
}

// Redwood frames 2 and 4 against the map holding the hall and Redwood's frame 0 as the living room.
// Frame 0 shows one wall of the living room face on, so along that wall nothing fixes a frame's
// position: the fine step reports the direction as unconstrained, and the answer may not be ok in
// the living room unless it agrees with the dataset's trajectory; in the hall it must never be ok.
TEST(ScanMap, RedwoodFramesAreNeverOkAnywhereElse) {
  const mapping::ScanMapResult& m = two_room_map();
  ASSERT_EQ(m.status, core::Status::ok) << m.reason;
  const auto traj = read_redwood_log(kRedwood + "/trajectory.log");
  for (int k : {2, 4}) {
    mapping::ScanLocateOptions o;
    o.gravity_in_sensor = -redwood_up(k);
    const mapping::ScanLocateResult r = mapping::locate_in_scan_map(m.map, m.rooms, redwood_points(k), o);
    const Eigen::Isometry3d truth = traj[0].inverse() * traj[static_cast<std::size_t>(k)];
    std::printf("redwood %d: %s %s (%s)\n", k, std::string(core::to_string(r.status)).c_str(), r.room.c_str(),
                r.reason.c_str());
    if (r.status != core::Status::ok) continue;
    EXPECT_EQ(r.room, "living");
    EXPECT_LT(translation_error_m(r.scan_from_sensor, truth), 0.10);
    EXPECT_LT(rotation_error_deg(r.scan_from_sensor, truth), 0.5);
  }
}

// Scans of rooms that are not in the map: never ok.
TEST(ScanMap, AScanOfAnotherRoomIsNotOk) {
  const mapping::ScanMapResult& m = two_room_map();
  ASSERT_EQ(m.status, core::Status::ok) << m.reason;
  // PCL's Kinect captures (a desk scene seen by a camera looking down at about 30°: up is roughly -y).
  mapping::ScanLocateOptions o;
  o.gravity_in_sensor = Eigen::Vector3d(0, 1, 0);
  for (const char* f :
       {"pcl-kinect-pairwise-captures/capture0001.pcd", "pcl-kinect-pairwise-captures/capture0005.pcd"}) {
    const mapping::ScanLocateResult r = mapping::locate_in_scan_map(m.map, m.rooms, load(f), o);
    std::printf("%s: %s %s (%s)\n", f, std::string(core::to_string(r.status)).c_str(), r.room.c_str(),
                r.reason.c_str());
    EXPECT_NE(r.status, core::Status::ok) << f << " in " << r.room;
  }
  // The hall scanned again, against a map that holds only the living room.
  std::vector<mapping::ScanRoom> rooms;
  rooms.push_back({"living", "redwood 00000", redwood_points(0), redwood_up(0)});
  const mapping::ScanMapResult living = mapping::build_scan_map(rooms);
  ASSERT_EQ(living.status, core::Status::ok) << living.reason;
  const mapping::ScanLocateResult r =
      mapping::locate_in_scan_map(living.map, living.rooms, load("pcl-room-scans-ndt/room_scan2.pcd"));
  std::printf("room_scan2 against the living room only: %s (%s)\n", std::string(core::to_string(r.status)).c_str(),
              r.reason.c_str());
  EXPECT_NE(r.status, core::Status::ok);
}
