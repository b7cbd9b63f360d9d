#include "bimloc/survey/tof/sensor.h"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <fstream>

#include "test_scenes.h"

using namespace bimloc::survey;

TEST(Presets, MatchTheIssueFigures) {
  struct Expect {
    const char* name;
    int w, h;
    double hfov, vfov, f_mhz;
  } cases[] = {{"sr4000", 176, 144, 43.6, 34.6, 30},
               {"sr4000_15mhz", 176, 144, 43.6, 34.6, 15},
               {"camcube", 204, 204, 40, 40, 20},
               {"kinect2", 512, 424, 70.6, 60, 16}};
  for (const auto& c : cases) {
    const SensorModel s = read_sensor(test::preset(c.name));
    EXPECT_EQ(s.camera.width, c.w) << c.name;
    EXPECT_EQ(s.camera.height, c.h) << c.name;
    EXPECT_NEAR(s.horizontal_fov_deg(), c.hfov, 0.05) << c.name;
    EXPECT_NEAR(s.vertical_fov_deg(), c.vfov, 0.05) << c.name;
    EXPECT_DOUBLE_EQ(s.modulation_frequency, c.f_mhz * 1e6) << c.name;
    EXPECT_GT(s.reflectivity_of(bimloc::model::ObjectClass::InteriorWallSurface), 0.0);
  }
  EXPECT_NEAR(read_sensor(test::preset("sr4000")).ambiguity_range(), 5.0, 0.01);         // 30 MHz → 5 m
  EXPECT_NEAR(read_sensor(test::preset("sr4000_15mhz")).ambiguity_range(), 10.0, 0.01);  // 15 MHz → 10 m
  EXPECT_EQ(load_sensor("sr4000", BIMLOC_DATA_DIR).name, "sr4000");
}

TEST(Presets, MissingFieldNamesFileAndField) {
  std::ifstream in(test::preset("sr4000"));
  nlohmann::json j;
  in >> j;
  j["noise"].erase("contrast");
  try {
    parse_sensor(j.dump(), "broken.json");
    FAIL() << "no error";
  } catch (const SensorError& e) {
    EXPECT_NE(std::string(e.what()).find("broken.json"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("noise.contrast"), std::string::npos) << e.what();
  }
  j = nlohmann::json::parse(std::ifstream(test::preset("sr4000")));
  j["reflectivity"].erase("FloorSurface");
  EXPECT_THROW(parse_sensor(j.dump(), "x.json"), SensorError);
  j = nlohmann::json::parse(std::ifstream(test::preset("sr4000")));
  j["fov_deg"] = {50.0, 34.6};  // disagrees with the intrinsics
  EXPECT_THROW(parse_sensor(j.dump(), "x.json"), SensorError);
  EXPECT_THROW(load_sensor("nosuchcamera", BIMLOC_DATA_DIR), SensorError);
  EXPECT_THROW(parse_sensor("{not json", "x.json"), SensorError);
}

TEST(Presets, JsonRoundTrip) {
  const SensorModel a = read_sensor(test::preset("camcube"));
  const SensorModel b = parse_sensor(sensor_to_json(a), "copy");
  EXPECT_EQ(a.camera.width, b.camera.width);
  EXPECT_DOUBLE_EQ(a.camera.fx, b.camera.fx);
  EXPECT_DOUBLE_EQ(a.noise.electrons_per_count, b.noise.electrons_per_count);
  EXPECT_EQ(a.reflectivity, b.reflectivity);
}

TEST(Frames, Sr4000NativeIsTurnedAboutTheOpticalAxis) {
  // A point right of and below the image centre, 2 m ahead, in the optical frame.
  const Eigen::Vector3d p_opt(0.3, 0.2, 2.0);
  const Eigen::Vector3d p_native = sr4000_from_optical(p_opt);
  EXPECT_LT(p_native.x(), 0);  // native x points left
  EXPECT_LT(p_native.y(), 0);  // native y points up
  EXPECT_DOUBLE_EQ(p_native.z(), 2.0);
  EXPECT_TRUE(optical_from_sr4000(p_native).isApprox(p_opt));
  // A proper rotation (right-handed frames on both sides): the cross product is preserved.
  const Eigen::Vector3d a(1, 2, 3), b(-2, 0.5, 1);
  EXPECT_TRUE(optical_from_sr4000(a.cross(b)).isApprox(optical_from_sr4000(a).cross(optical_from_sr4000(b))));
  // The optical ray of a pixel right of the principal point has x > 0.
  const SensorModel s = read_sensor(test::preset("sr4000"));
  EXPECT_GT(s.ray(s.camera.width - 1, s.camera.cy).x(), 0);
  EXPECT_GT(s.ray(s.camera.cx, s.camera.height - 1).y(), 0);
}
