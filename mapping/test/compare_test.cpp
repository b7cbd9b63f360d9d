// The as-built check against points placed by hand on the sample floor (data/office_floor.md: Office A
// spans x 0..4, y 0..4; its floor is at z_local 0 = building z 1.0, its ceiling 2.8 m higher; the
// south wall y = 0 has a 1.2 x 1.5 m window at x 1.4..2.6, z_local 0.9..2.4). Deviations are known by
// construction.
#include "bimloc/mapping/compare.h"

#include <gtest/gtest.h>

#include <cmath>
#include <map>

#include "bimloc/model/citygml_reader.h"

using namespace bimloc;

namespace {
const model::Building& office() {
  static const model::Building b = model::read_citygml(std::string(BIMLOC_DATA_DIR) + "/office_floor.gml");
  return b;
}
const mapping::SurfaceDeviation* find(const mapping::CompareResult& r, const std::string& id) {
  for (const auto& s : r.surfaces)
    if (s.id == id) return &s;
  return nullptr;
}
}  // namespace

TEST(Compare, KnownOffsetsPerSurfaceAndCoverage) {
  std::vector<Eigen::Vector3f> scan;
  // The south wall as built 3 cm into the room (x 0.3..1.1, z_local 0.3..2.5, 2 cm grid).
  for (double x = 0.3; x <= 1.1 + 1e-9; x += 0.02)
    for (double z = 0.3; z <= 2.5 + 1e-9; z += 0.02) scan.emplace_back(x, 0.03, 1.0 + z);
  const std::size_t wall_points = scan.size();
  // The floor 2 cm lower than modelled, under a free part of the room (x 0.2..0.6, y 3.0..3.6).
  for (double x = 0.2; x <= 0.6 + 1e-9; x += 0.02)
    for (double y = 3.0; y <= 3.6 + 1e-9; y += 0.02) scan.emplace_back(x, y, 1.0 - 0.02);
  const std::size_t floor_points = scan.size() - wall_points;
  // A point in the middle of the room, more than 0.3 m from every surface, and one not finite.
  scan.emplace_back(2.0, 2.0, 1.0 + 1.6);
  scan.emplace_back(std::nanf(""), 0, 0);

  const mapping::CompareResult r = mapping::compare_to_model(office(), scan);
  ASSERT_EQ(r.deviation_m.size(), scan.size());
  EXPECT_EQ(r.matched_points, wall_points + floor_points);
  EXPECT_TRUE(std::isnan(r.deviation_m[scan.size() - 2]));
  EXPECT_EQ(r.surface[scan.size() - 2], -1);

  const auto* wall = find(r, "OfficeA_Wall_S");
  ASSERT_NE(wall, nullptr);
  EXPECT_EQ(wall->points, wall_points);  // none went to the façade in the same plane
  EXPECT_NEAR(wall->mean_m, 0.03, 1e-5);
  EXPECT_NEAR(wall->rms_m, 0.03, 1e-5);
  EXPECT_NEAR(wall->p95_abs_m, 0.03, 1e-5);
  EXPECT_EQ(wall->room, "Room_OfficeA");
  // 4 x 2.8 m minus the 1.2 x 1.5 m window; the sampler's area estimate is within a few per cent.
  EXPECT_NEAR(wall->area_m2, 4 * 2.8 - 1.8, 0.05 * 9.4);
  // Covered: the scanned patch grown by the reach of a 5 cm sphere from 3 cm off the wall (4 cm).
  const double covered = (0.8 + 0.08) * (2.2 + 0.08) / 9.4;
  EXPECT_NEAR(wall->coverage, covered, 0.03);

  const auto* floor = find(r, "OfficeA_Floor");
  ASSERT_NE(floor, nullptr);
  EXPECT_EQ(floor->points, floor_points);
  EXPECT_NEAR(floor->mean_m, -0.02, 1e-5);  // below the floor: behind its normal (+z)
  const auto* facade = find(r, "Ext_Wall_S");
  ASSERT_NE(facade, nullptr);
  EXPECT_EQ(facade->points, 0u);
  // Never seen: the storage room's floor.
  const auto* storage = find(r, "Storage_Floor");
  ASSERT_NE(storage, nullptr);
  EXPECT_EQ(storage->points, 0u);
  EXPECT_EQ(storage->coverage, 0.0);
  EXPECT_NEAR(r.p95_abs_m, 0.03, 1e-5);
}

// Office A and B share the wall x = 4 (two surfaces of zero thickness, normals opposite): a point
// 2 cm on Office B's side goes to Office B's wall, in front of it.
TEST(Compare, SharedWallGoesToTheSideThePointIsOn) {
  std::vector<Eigen::Vector3f> scan;
  for (double y = 0.5; y <= 1.5; y += 0.05)
    for (double z = 0.5; z <= 2.0; z += 0.05) scan.emplace_back(4.02, y, 1.0 + z);
  const mapping::CompareResult r = mapping::compare_to_model(office(), scan);
  const auto* b_wall = find(r, "OfficeB_Wall_W");
  ASSERT_NE(b_wall, nullptr);
  std::string others;
  for (const auto& s : r.surfaces)
    if (s.points && s.id != "OfficeB_Wall_W") others += s.id + " " + std::to_string(s.points) + " ";
  EXPECT_EQ(b_wall->points, scan.size()) << others;
  EXPECT_NEAR(b_wall->mean_m, 0.02, 1e-5);
}

TEST(Compare, EmptyScanAndBadOptions) {
  const mapping::CompareResult r = mapping::compare_to_model(office(), {});
  EXPECT_EQ(r.matched_points, 0u);
  EXPECT_FALSE(r.surfaces.empty());
  for (const auto& s : r.surfaces) EXPECT_EQ(s.coverage, 0.0);
  mapping::CompareOptions o;
  o.max_distance_m = 0;
  EXPECT_THROW(mapping::compare_to_model(office(), {}, o), std::invalid_argument);
  o = {};
  o.coverage_distance_m = 1.0;  // beyond max_distance_m
  EXPECT_THROW(mapping::compare_to_model(office(), {}, o), std::invalid_argument);
}
