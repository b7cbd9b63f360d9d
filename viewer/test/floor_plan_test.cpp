// The floor plan puts every light and pose where hand arithmetic from the sample floor's layout
// (data/office_floor.md: x 0–20 m, y 0–12 m) says, in its colour.
#include "bimloc/viewer/floor_plan.h"

#include <gtest/gtest.h>

#include "bimloc/model/citygml_reader.h"
#include "bimloc/survey/lights/lights.h"

namespace bimloc::viewer {
namespace {

const model::Building& sample_floor() {
  static const model::Building b = [] {
    model::ReadOptions ro;
    ro.geodetic = false;
    return model::read_citygml(BIMLOC_DATA_DIR "/office_floor.gml", ro);
  }();
  return b;
}

std::array<int, 3> rgb(const RgbImage& img, int x, int y) {
  return {img.at(x, y, 0), img.at(x, y, 1), img.at(x, y, 2)};
}

TEST(FloorPlan, SizeAndTransformFollowTheLayout) {
  const FloorPlan plan = render_floor_plan(sample_floor(), {}, {}, {});
  // 20 m + 2 × 1 m margin at 2 cm a pixel; 12 m + 2 m.
  EXPECT_EQ(plan.image.width, 1100);
  EXPECT_EQ(plan.image.height, 700);
  // Building (0, 12) — the north-west corner — is 1 m (50 px) in from the top left.
  EXPECT_NEAR(plan.transform.pixel({0, 12}).x(), 50, 1e-9);
  EXPECT_NEAR(plan.transform.pixel({0, 12}).y(), 50, 1e-9);
  EXPECT_NEAR(plan.transform.pixel({20, 0}).x(), 1050, 1e-9);
  EXPECT_NEAR(plan.transform.pixel({20, 0}).y(), 650, 1e-9);
}

TEST(FloorPlan, EveryLightIsYellowAtItsCentre) {
  const survey::LightsResult lr = survey::extract_lights(sample_floor());
  ASSERT_EQ(lr.lights.size(), 26u);  // office_floor.md: 26 luminaires
  const FloorPlan plan = render_floor_plan(sample_floor(), lr.lights, {}, {});
  for (const survey::Light& l : lr.lights) {
    // Column (x + 1) / 0.02, row (13 - y) / 0.02.
    const int col = static_cast<int>(std::lround((l.center_in_building.x() + 1.0) / 0.02));
    const int row = static_cast<int>(std::lround((13.0 - l.center_in_building.y()) / 0.02));
    EXPECT_EQ(rgb(plan.image, col, row), (std::array<int, 3>{255, 200, 0})) << l.id.value;
  }
}

TEST(FloorPlan, PosesAndTrackAreDrawn) {
  // A pose in the corridor (10, 5) looking east and a track along y = 4.5.
  const std::vector<PlanPose> poses{{{10, 5, 1.3}, {1, 0, 0}, "frame 1"}};
  const std::vector<Eigen::Vector3d> track{{2, 4.5, 1.3}, {18, 4.5, 1.3}};
  const FloorPlan plan = render_floor_plan(sample_floor(), {}, poses, track);
  EXPECT_EQ(rgb(plan.image, 550, 400), (std::array<int, 3>{220, 40, 40}));   // (10 + 1) / 0.02, (13 - 5) / 0.02
  EXPECT_EQ(rgb(plan.image, 350, 425), (std::array<int, 3>{200, 40, 200}));  // track at x 6, y 4.5
  // The arrow runs east: 0.3 m east of the pose is red, 0.3 m west is not.
  EXPECT_EQ(rgb(plan.image, 565, 400), (std::array<int, 3>{220, 40, 40}));
  EXPECT_NE(rgb(plan.image, 535, 400), (std::array<int, 3>{220, 40, 40}));
}

TEST(FloorPlan, RoomsAreFilledAndTheOutsideIsWhite) {
  const FloorPlan plan = render_floor_plan(sample_floor(), {}, {}, {});
  // Outside the building, in the margin: white.
  EXPECT_EQ(rgb(plan.image, 20, 300), (std::array<int, 3>{255, 255, 255}));
  // The corridor's floor at (12, 5.5) — between doors and away from walls — is a pastel fill.
  const auto c = rgb(plan.image, 650, 375);
  EXPECT_NE(c, (std::array<int, 3>{255, 255, 255}));
  EXPECT_GT(c[0], 200);
  EXPECT_GT(c[1], 200);
  EXPECT_GT(c[2], 200);
}

TEST(FloorPlan, BadOptionsAreRejected) {
  FloorPlanOptions o;
  o.metres_per_px = 0;
  EXPECT_THROW(o.check(), std::invalid_argument);
  o = {};
  o.storey = 7;
  EXPECT_THROW(render_floor_plan(sample_floor(), {}, {}, {}, o), std::invalid_argument);
  o = {};
  o.metres_per_px = 0.001;  // 22,000 px
  EXPECT_THROW(render_floor_plan(sample_floor(), {}, {}, {}, o), std::invalid_argument);
}

}  // namespace
}  // namespace bimloc::viewer
