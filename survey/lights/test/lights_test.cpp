// Light extraction, exports and landmark labelling on the sample floor (data/office_floor.md §7, §8).
#include "bimloc/survey/lights/lights.h"

#include <ogrsf_frmts.h>

#include <gdal_priv.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>

#include "bimloc/core/angles.h"
#include "bimloc/model/citygml_reader.h"
#include "bimloc/survey/lights/lights_io.h"
#include "bimloc/survey/lights/lights_merge.h"

namespace bimloc::survey {
namespace {

using Eigen::Vector2d;
using Eigen::Vector3d;

// office_floor.md §7, typed from the table: id, room, kind, centre x y (local), size (m).
struct Expected {
  const char* id;
  const char* room;
  LightShape shape;
  double x, y;
  double size;  // Ø for downlights, side for panels, length for linear
  double width;
};
constexpr LightShape R = LightShape::Round, S = LightShape::Square, L = LightShape::Linear;
const Expected kExpected[] = {
    {"Light_Corridor_1", "Room_Corridor", R, 1.25, 5.0, 0.2, 0.2},
    {"Light_Corridor_2", "Room_Corridor", R, 3.75, 5.0, 0.2, 0.2},
    {"Light_Corridor_3", "Room_Corridor", R, 6.25, 5.0, 0.2, 0.2},
    {"Light_Corridor_4", "Room_Corridor", R, 8.75, 5.0, 0.2, 0.2},
    {"Light_Corridor_5", "Room_Corridor", R, 11.25, 5.0, 0.2, 0.2},
    {"Light_Corridor_6", "Room_Corridor", R, 13.75, 5.0, 0.2, 0.2},
    {"Light_Corridor_7", "Room_Corridor", R, 16.25, 5.0, 0.2, 0.2},
    {"Light_Corridor_8", "Room_Corridor", R, 18.75, 5.0, 0.2, 0.2},
    {"Light_OfficeA_1", "Room_OfficeA", S, 1.0, 2.0, 0.6, 0.6},
    {"Light_OfficeA_2", "Room_OfficeA", S, 3.0, 2.0, 0.6, 0.6},
    {"Light_OfficeB_1", "Room_OfficeB", S, 5.0, 2.0, 0.6, 0.6},
    {"Light_OfficeB_2", "Room_OfficeB", S, 7.0, 2.0, 0.6, 0.6},
    {"Light_Meeting_1", "Room_Meeting", S, 9.5, 2.0, 0.6, 0.6},
    {"Light_Meeting_2", "Room_Meeting", S, 12.5, 2.0, 0.6, 0.6},
    {"Light_Kitchen_1", "Room_Kitchen", S, 15.5, 2.0, 0.6, 0.6},
    {"Light_WC_1", "Room_WC", S, 18.5, 2.0, 0.6, 0.6},
    {"Light_OpenPlan_1", "Room_OpenPlan", L, 2.0, 8.0, 1.5, 0.1},
    {"Light_OpenPlan_2", "Room_OpenPlan", L, 5.0, 8.0, 1.5, 0.1},
    {"Light_OpenPlan_3", "Room_OpenPlan", L, 8.0, 8.0, 1.5, 0.1},
    {"Light_OpenPlan_4", "Room_OpenPlan", L, 2.0, 10.0, 1.5, 0.1},
    {"Light_OpenPlan_5", "Room_OpenPlan", L, 5.0, 10.0, 1.5, 0.1},
    {"Light_OpenPlan_6", "Room_OpenPlan", L, 8.0, 10.0, 1.5, 0.1},
    {"Light_Server_1", "Room_Server", S, 11.5, 8.0, 0.6, 0.6},
    {"Light_Storage_1", "Room_Storage", S, 15.0, 9.0, 0.6, 0.6},
    {"Light_Storage_2", "Room_Storage", S, 18.0, 9.0, 0.6, 0.6},
    {"Light_Stair_1", "Room_Stair", S, 11.5, 11.0, 0.6, 0.6},
};
// §1: z_building = z_local + 1.0 (origin H 409); light centre z 2.775 local, floor 0, ceiling 2.80.
constexpr double kZOffset = 1.0;
constexpr double kCentreZ = 2.775 + kZOffset;

const model::Building& floor_model() {
  static const model::Building b = model::read_citygml(std::string(BIMLOC_DATA_DIR) + "/office_floor.gml");
  return b;
}

std::map<std::string, Light> by_id(const std::vector<Light>& lights) {
  std::map<std::string, Light> m;
  for (const Light& l : lights) m[l.id.value] = l;
  return m;
}

std::string temp_dir() {
  const auto d = std::filesystem::temp_directory_path() / ("bimloc_lights_test_" + std::to_string(::getpid()));
  std::filesystem::create_directories(d);
  return d.string();
}

// swisstopo's approximate LV95 -> WGS84 formulas ("Approximate solution for the transformation
// CH1903+ <-> WGS84", about 1 m), written out independently of PROJ.
Vector2d swisstopo_lat_lon(double e, double n) {
  const double y = (e - 2600000.0) / 1e6, x = (n - 1200000.0) / 1e6;
  const double lon = 2.6779094 + 4.728982 * y + 0.791484 * y * x + 0.1306 * y * x * x - 0.0436 * y * y * y;
  const double lat =
      16.9023892 + 3.238272 * x - 0.270978 * y * y - 0.002528 * x * x - 0.0447 * y * y * x - 0.0140 * x * x * x;
  return {lat * 100.0 / 36.0, lon * 100.0 / 36.0};
}

TEST(LightsExtract, AllTwentySixLightsOfTheSampleFloor) {
  const LightsResult r = extract_lights(floor_model());
  ASSERT_EQ(r.status, core::Status::ok);
  EXPECT_EQ(r.lights.size(), 26u);
  EXPECT_EQ(r.semantic, 26);
  EXPECT_EQ(r.geometry, 0);
  const auto m = by_id(r.lights);
  for (const Expected& e : kExpected) {
    SCOPED_TRACE(e.id);
    ASSERT_TRUE(m.count(e.id));
    const Light& l = m.at(e.id);
    EXPECT_NEAR(l.center_in_building.x(), e.x, 0.01);
    EXPECT_NEAR(l.center_in_building.y(), e.y, 0.01);
    EXPECT_NEAR(l.center_in_building.z(), kCentreZ, 0.01);
    EXPECT_EQ(l.shape, e.shape) << to_string(l.shape) << " circularity " << l.circularity;
    EXPECT_NEAR(l.size_m, e.size, 0.01);
    EXPECT_NEAR(l.length_m, e.size, 0.01);
    EXPECT_NEAR(l.width_m, e.width, 0.01);
    EXPECT_NEAR(l.thickness_m, 0.05, 1e-6);
    EXPECT_EQ(l.room, e.room);
    EXPECT_EQ(l.storey, 0);
    EXPECT_NEAR(l.floor_z, 0.0 + kZOffset, 1e-6);
    EXPECT_NEAR(l.ceiling_height_m, 2.80, 1e-6);
    EXPECT_NEAR(l.face_z(), 2.75 + kZOffset, 1e-6);
    if (e.shape == L) {
      EXPECT_NEAR(l.yaw_deg, 0.0, 0.1);  // 1.5 m along x
    }
    // §7: E = 2683100 + x, N = 1247800 + y, H = 410 + z.
    EXPECT_NEAR(l.center_in_crs.x(), 2683100 + e.x, 0.01);
    EXPECT_NEAR(l.center_in_crs.y(), 1247800 + e.y, 0.01);
    EXPECT_NEAR(l.center_in_crs.z(), 412.775, 0.01);
    ASSERT_TRUE(l.center_wgs84.has_value());
  }
}

TEST(LightsExtract, NoRadiatorDeskChairWindowOrCableTray) {
  for (bool fallback : {true, false}) {
    LightRules rules;
    rules.geometry_fallback = fallback;
    for (const Light& l : extract_lights(floor_model(), rules).lights) {
      EXPECT_EQ(l.id.value.rfind("Light_", 0), 0u) << l.id.value << " taken for a light: " << l.matched;
    }
  }
}

TEST(LightsExtract, GeometryFallbackFindsTheSameLightsFlagged) {
  LightRules rules;
  rules.keywords.clear();  // no semantics at all: only the geometry says "flat, under a ceiling"
  const LightsResult r = extract_lights(floor_model(), rules);
  EXPECT_EQ(r.semantic, 0);
  EXPECT_EQ(r.geometry, 26);
  const auto m = by_id(r.lights);
  for (const Expected& e : kExpected) {
    ASSERT_TRUE(m.count(e.id)) << e.id;
    EXPECT_EQ(m.at(e.id).evidence, LightEvidence::Geometry);
    EXPECT_NEAR(m.at(e.id).size_m, e.size, 0.01);
  }
  rules.geometry_fallback = false;
  EXPECT_EQ(extract_lights(floor_model(), rules).status, core::Status::failed);
}

model::CityObject object_named(const std::string& name, const std::string& function = "") {
  model::CityObject o;
  o.cls = model::ObjectClass::IntBuildingInstallation;
  o.name = name;
  o.function.value = function;
  return o;
}

TEST(LightsRules, KeywordsInFourLanguagesInsideWordsCaseInsensitive) {
  const LightRules rules;
  for (const char* yes : {"Ceiling LIGHT", "Pendelleuchte", "Deckenlampe", "LED-Lichtband", "Notbeleuchtung",
                          "ÉCLAIRAGE de secours", "Plafonnier", "Lampada a sospensione", "Apparecchio illuminante",
                          "Illuminazione corridoio", "Luminaire encastré", "Downlight"}) {
    EXPECT_TRUE(match_light_rules(object_named(yes), rules)) << yes;
  }
  for (const char* no : {"Radiator", "Heizkörper", "Cable tray", "Desk", "Lichtschalter", "Light switch", "Skylight",
                         "Interrupteur", "Translucent panel", "Window"}) {
    EXPECT_FALSE(match_light_rules(object_named(no), rules)) << no;
  }
  // Function and generic attributes are searched too; code values match exactly.
  EXPECT_TRUE(match_light_rules(object_named("Object 12", "Leuchte"), rules));
  model::CityObject a = object_named("Object 13");
  a.attributes["Typ"] = "Einbauleuchte";
  EXPECT_TRUE(match_light_rules(a, rules));
  model::CityObject c = object_named("Object 14");
  c.class_code.value = "1080";
  EXPECT_FALSE(match_light_rules(c, rules));
  LightRules coded = parse_light_rules(R"({"code_values": ["1080"]})", "rules.json");
  const auto why = match_light_rules(c, coded);
  ASSERT_TRUE(why);
  EXPECT_NE(why->find("code"), std::string::npos);
}

TEST(LightsRules, JsonRulesAreCheckedWithClearMessages) {
  EXPECT_THROW(parse_light_rules("{", "r.json"), std::runtime_error);
  try {
    parse_light_rules(R"({"keyword": ["x"]})", "r.json");
    FAIL();
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("r.json: unknown field 'keyword'"), std::string::npos) << e.what();
  }
  try {
    parse_light_rules(R"({"classes": ["Lamp"]})", "r.json");
    FAIL();
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("unknown CityGML class 'Lamp'"), std::string::npos) << e.what();
  }
  EXPECT_THROW(parse_light_rules(R"({"ceiling_gap_m": -1})", "r.json"), std::runtime_error);
  const LightRules r = parse_light_rules(R"({"keywords": ["foo"], "classes": ["BuildingFurniture"]})", "r.json");
  ASSERT_EQ(r.classes.size(), 1u);
  EXPECT_EQ(r.classes[0], model::ObjectClass::BuildingFurniture);
  EXPECT_TRUE(match_light_rules(object_named("FOOBAR"), r));
}

std::vector<Vector2d> rectangle(double cx, double cy, double l, double w, double yaw_deg) {
  const double c = std::cos(core::rad_from_deg(yaw_deg)), s = std::sin(core::rad_from_deg(yaw_deg));
  std::vector<Vector2d> p;
  for (auto [u, v] : {std::pair{-1, -1}, {1, -1}, {1, 1}, {-1, 1}}) {
    const double x = 0.5 * l * u, y = 0.5 * w * v;
    p.emplace_back(cx + c * x - s * y, cy + s * x + c * y);
  }
  return p;
}

TEST(LightsShape, RoundSquareRectangularLinearAndYaw) {
  const LightRules rules;
  std::vector<Vector2d> circle;
  for (int i = 0; i < 32; ++i)
    circle.emplace_back(3 + 0.15 * std::cos(i * M_PI / 16), 4 + 0.15 * std::sin(i * M_PI / 16));
  Light l;
  Vector2d c = classify_footprint(measure_footprint(circle), rules, l);
  EXPECT_EQ(l.shape, LightShape::Round);
  EXPECT_NEAR(l.size_m, 0.30, 0.005);
  EXPECT_NEAR((c - Vector2d(3, 4)).norm(), 0, 1e-9);

  c = classify_footprint(measure_footprint(rectangle(1, 2, 0.62, 0.6, 20)), rules, l);
  EXPECT_EQ(l.shape, LightShape::Square);
  EXPECT_NEAR(l.size_m, 0.61, 1e-9);
  EXPECT_NEAR((c - Vector2d(1, 2)).norm(), 0, 1e-9);

  classify_footprint(measure_footprint(rectangle(0, 0, 1.2, 0.6, 30)), rules, l);
  EXPECT_EQ(l.shape, LightShape::Rectangular);
  EXPECT_NEAR(l.length_m, 1.2, 1e-9);
  EXPECT_NEAR(l.width_m, 0.6, 1e-9);
  EXPECT_NEAR(l.yaw_deg, 30, 1e-6);

  classify_footprint(measure_footprint(rectangle(0, 0, 1.5, 0.1, 120)), rules, l);
  EXPECT_EQ(l.shape, LightShape::Linear);
  EXPECT_NEAR(l.size_m, 1.5, 1e-9);
  EXPECT_NEAR(l.yaw_deg, 120, 1e-6);
  classify_footprint(measure_footprint(rectangle(0, 0, 1.5, 0.1, -60)), rules, l);
  EXPECT_NEAR(l.yaw_deg, 120, 1e-6);  // the axis, not a direction: -60 and 120 are one line
}

TEST(LightsExport, GeoJsonParsesBackWithLonLatOrder) {
  const model::Building& b = floor_model();
  const LightsResult r = extract_lights(b);
  const std::string dir = temp_dir();
  const std::string path = dir + "/lights.geojson";
  write_lights_geojson(path, r.lights, b.frame);
  std::ifstream in(path);
  const nlohmann::json j = nlohmann::json::parse(in);
  ASSERT_EQ(j["type"], "FeatureCollection");
  ASSERT_EQ(j["features"].size(), 26u);
  bool seen = false;
  for (const auto& f : j["features"]) {
    ASSERT_EQ(f["geometry"]["type"], "Point");
    const auto& p = f["properties"];
    for (const char* k : {"id", "room", "storey", "shape", "size_m", "length_m", "width_m", "yaw_deg", "center_local",
                          "center_crs", "floor_projection_local", "ceiling_height_m"})
      EXPECT_TRUE(p.contains(k)) << k;
    if (p["id"] != "Light_OfficeA_1") continue;
    seen = true;
    const double lon = f["geometry"]["coordinates"][0], lat = f["geometry"]["coordinates"][1];
    const Vector2d ref = swisstopo_lat_lon(2683101.0, 1247802.0);  // §7: E 2683101, N 1247802
    const double north_m = (lat - ref.x()) * 111195.0,
                 east_m = (lon - ref.y()) * 111195.0 * std::cos(core::rad_from_deg(ref.x()));
    EXPECT_LT(std::hypot(north_m, east_m), 1.5) << "lon " << lon << " lat " << lat;
    EXPECT_GT(lon, 8.0);  // lon first: ~8.5 E, lat ~47.5 N (the swapped order would be far off)
    EXPECT_LT(lon, 9.0);
    EXPECT_NEAR(p["center_crs"][0].get<double>(), 2683101.0, 1e-6);
    EXPECT_EQ(p["shape"], "square");
    EXPECT_NEAR(p["floor_projection_local"][2].get<double>(), kZOffset, 1e-9);
  }
  EXPECT_TRUE(seen);
  // And our own reader gets the lights back.
  const std::vector<Light> back = read_lights_geojson(path, b.frame);
  ASSERT_EQ(back.size(), 26u);
  const auto m = by_id(back);
  for (const Light& l : r.lights) {
    EXPECT_NEAR((m.at(l.id.value).center_in_building - l.center_in_building).norm(), 0, 1e-9);
    EXPECT_EQ(m.at(l.id.value).shape, l.shape);
  }
  std::filesystem::remove_all(dir);
}

TEST(LightsExport, GeoPackageReadableByOgr) {
  const model::Building& b = floor_model();
  const LightsResult r = extract_lights(b);
  const std::string dir = temp_dir();
  const std::string path = dir + "/lights.gpkg";
  write_lights_gpkg(path, r.lights, b.frame);
  write_lights_gpkg(path, r.lights, b.frame);  // overwriting through the rename works too
  GDALAllRegister();
  GDALDataset* ds = static_cast<GDALDataset*>(GDALOpenEx(path.c_str(), GDAL_OF_VECTOR, nullptr, nullptr, nullptr));
  ASSERT_NE(ds, nullptr);
  OGRLayer* layer = ds->GetLayerByName("lights");
  ASSERT_NE(layer, nullptr);
  EXPECT_EQ(layer->GetFeatureCount(), 26);
  int found = 0;
  layer->ResetReading();
  while (OGRFeature* f = layer->GetNextFeature()) {
    if (std::string(f->GetFieldAsString("id")) == "Light_OpenPlan_2") {
      ++found;
      EXPECT_STREQ(f->GetFieldAsString("shape"), "linear");
      EXPECT_NEAR(f->GetFieldAsDouble("length_m"), 1.5, 0.01);
      EXPECT_NEAR(f->GetFieldAsDouble("center_crs_x"), 2683105.0, 0.01);
      const OGRPoint* pt = f->GetGeometryRef()->toPoint();
      EXPECT_NEAR(pt->getX(), 8.5, 0.5);   // lon
      EXPECT_NEAR(pt->getY(), 47.5, 0.5);  // lat
    }
    OGRFeature::DestroyFeature(f);
  }
  EXPECT_EQ(found, 1);
  GDALClose(ds);
  for (const auto& e : std::filesystem::directory_iterator(dir))
    EXPECT_EQ(e.path().filename().string().find(".tmp"), std::string::npos) << e.path();
  std::filesystem::remove_all(dir);
}

TEST(LightsExport, CsvRoundTripAndAtomicFailure) {
  const model::Building& b = floor_model();
  const LightsResult r = extract_lights(b);
  const std::vector<Light> back = parse_lights_csv(lights_to_csv(r.lights), "lights.csv", b.frame);
  ASSERT_EQ(back.size(), r.lights.size());
  for (std::size_t i = 0; i < back.size(); ++i) {
    EXPECT_EQ(back[i].id, r.lights[i].id);
    EXPECT_NEAR((back[i].center_in_building - r.lights[i].center_in_building).norm(), 0, 1e-9);
    EXPECT_EQ(back[i].shape, r.lights[i].shape);
    EXPECT_NEAR(back[i].size_m, r.lights[i].size_m, 1e-9);
    EXPECT_NEAR(back[i].ceiling_height_m, 2.8, 1e-9);
  }
  EXPECT_THROW(write_lights_csv("/nonexistent-dir/lights.csv", r.lights), std::runtime_error);
}

// A surveyor's list, hand-edited from the model: Light_WC_1 not surveyed, Light_Kitchen_1 12 cm
// off, an extra light in the storage room, Light_Stair_1 surveyed as "ST-1" 2 cm off, Light_OfficeB_2
// surveyed as a 0.3 m panel; everything else within 1-2 cm (a tape measure).
const char* kSurvey = R"(# surveyed 2026-12-01
id,x_local,y_local,z_local,shape,size_m
Light_Corridor_1,1.255,5.0,3.775,round,0.2
Light_Corridor_2,3.75,5.01,3.775,round,0.2
Light_Corridor_3,6.25,5.0,3.775,round,0.2
Light_Corridor_4,8.75,5.0,3.775,round,0.2
Light_Corridor_5,11.25,5.0,3.775,round,0.2
Light_Corridor_6,13.75,5.0,3.775,round,0.2
Light_Corridor_7,16.25,5.0,3.775,round,0.2
Light_Corridor_8,18.75,4.99,3.775,round,0.2
Light_OfficeA_1,1.0,2.0,3.775,square,0.6
Light_OfficeA_2,3.0,2.0,3.775,square,0.6
Light_OfficeB_1,5.0,2.0,3.775,square,0.6
Light_OfficeB_2,7.0,2.0,3.775,square,0.3
Light_Meeting_1,9.5,2.0,3.775,square,0.6
Light_Meeting_2,12.5,2.0,3.775,square,0.6
Light_Kitchen_1,15.62,2.0,3.775,square,0.6
Light_OpenPlan_1,2.0,8.0,3.775,linear,1.5
Light_OpenPlan_2,5.0,8.0,3.775,linear,1.5
Light_OpenPlan_3,8.0,8.0,3.775,linear,1.5
Light_OpenPlan_4,2.0,10.0,3.775,linear,1.5
Light_OpenPlan_5,5.0,10.0,3.775,linear,1.5
Light_OpenPlan_6,8.0,10.0,3.775,linear,1.5
Light_Server_1,11.5,8.0,3.775,square,0.6
Light_Storage_1,15.0,9.0,3.775,square,0.6
Light_Storage_2,18.0,9.0,3.775,square,0.6
ST-1,11.52,11.0,3.775,square,0.6
NEW-1,16.5,11.0,3.775,round,0.2
)";

TEST(LightsMerge, ConflictsOfAHandEditedSurvey) {
  const model::Building& b = floor_model();
  const std::vector<Light> model_lights = extract_lights(b).lights;
  const std::vector<Light> survey = parse_lights_csv(kSurvey, "survey.csv", b.frame);
  ASSERT_EQ(survey.size(), 26u);
  const MergeResult r = merge_lights(model_lights, survey);
  EXPECT_FALSE(r.conflicts.empty());
  std::map<std::string, std::string> got;  // kind -> ids
  for (const LightConflict& c : r.conflicts)
    got[to_string(c.kind)] += (c.model_id.value.empty() ? c.survey_id.value : c.model_id.value) + " ";
  EXPECT_EQ(got["missing"], "Light_WC_1 ");
  EXPECT_EQ(got["extra"], "NEW-1 ");
  EXPECT_EQ(got["moved"], "Light_Kitchen_1 ");
  EXPECT_EQ(got["renamed"], "Light_Stair_1 ");
  EXPECT_EQ(got["resized"], "Light_OfficeB_2 ");
  EXPECT_EQ(r.conflicts.size(), 5u);
  for (const LightConflict& c : r.conflicts) {
    if (c.kind == ConflictKind::Moved) {
      EXPECT_NEAR(c.distance_m, 0.12, 1e-6);
      EXPECT_NE(c.message.find("survey line 17"), std::string::npos) << c.message;
    }
  }
  EXPECT_EQ(r.merged.size(), 27u);  // 26 model lights (surveyed positions where matched) + NEW-1
  const auto m = by_id(r.merged);
  EXPECT_NEAR(m.at("Light_Kitchen_1").center_in_building.x(), 15.62, 1e-9);
  EXPECT_EQ(m.at("Light_Kitchen_1").room, "Room_Kitchen");  // model attributes kept
  EXPECT_TRUE(m.count("NEW-1"));
  // The model against itself: no conflicts.
  EXPECT_TRUE(merge_lights(model_lights, model_lights).conflicts.empty());
}

TEST(LightsList, BadInputGivesClearMessages) {
  const model::LocalFrame frame;
  auto message = [&](const std::string& csv) {
    try {
      parse_lights_csv(csv, "list.csv", frame);
    } catch (const LightListError& e) {
      return std::string(e.what());
    }
    return std::string("(no error)");
  };
  EXPECT_EQ(message("id,x,y,size_m\nL1,0,0,0.6\nL2,1,0,0.6\nL1,2,0,0.6\n"),
            "list.csv:4: duplicate id 'L1' (first at list.csv:2)");
  EXPECT_EQ(message("id,x,y,size_m\nL1,0,0,0.6\nL2,1,0,\n"),
            "list.csv:3: light 'L2' has no size (size_m or length_m > 0 needed)");
  EXPECT_EQ(message("id,x,y\nL1,0,0\n"), "list.csv:2: light 'L1' has no size (size_m or length_m > 0 needed)");
  EXPECT_EQ(message("id,x,size_m\nL1,0,0.6\n"),
            "list.csv:2: light 'L1' has no position (x_local,y_local or e_crs,n_crs)");
  EXPECT_EQ(message("id,x,y,size_m\nL1,0,zero,0.6\n"), "list.csv:2: 'y_local' is not a number: 'zero'");
  EXPECT_EQ(message("name,x,y\n"), "list.csv:1: the header has no 'id' column");
  EXPECT_EQ(message("id,x,y,size_m,shape\nL1,0,0,0.6,oval\n"),
            "list.csv:2: unknown shape 'oval' (round, square, rectangular, linear)");
  LightListOptions no_size;
  no_size.require_size = false;
  EXPECT_EQ(parse_lights_csv("id,x,y\nL1,0,0\n", "list.csv", frame, no_size).size(), 1u);

  const std::string dup = R"({"type":"FeatureCollection","features":[
    {"type":"Feature","geometry":null,"properties":{"id":"A","center_local":[0,0,3],"size_m":0.6}},
    {"type":"Feature","geometry":null,"properties":{"id":"A","center_local":[1,0,3],"size_m":0.6}}]})";
  try {
    parse_lights_geojson(dup, "l.geojson", frame);
    FAIL();
  } catch (const LightListError& e) {
    EXPECT_EQ(std::string(e.what()), "l.geojson: feature 1: duplicate id 'A' (first at l.geojson: feature 0)");
  }
  const std::string nosize = R"({"type":"FeatureCollection","features":[
    {"type":"Feature","geometry":null,"properties":{"id":"A","center_local":[0,0,3]}}]})";
  EXPECT_THROW(parse_lights_geojson(nosize, "l.geojson", frame), LightListError);
  EXPECT_THROW(parse_lights_geojson("[1,2]", "l.geojson", frame), LightListError);
}

TEST(LightsRoute, CorridorWalkMeetsTheDownlightsInOrder) {
  const std::vector<Light> lights = extract_lights(floor_model()).lights;
  RouteOptions o;
  o.max_offset_m = 0.5;
  // Entrance (x 0) to the east end, then back west along y 5.2: the first leg reaches every light.
  const std::vector<RouteStop> stops = order_along_route(lights, {{0, 5}, {20, 5}}, o);
  ASSERT_EQ(stops.size(), 8u);
  for (std::size_t k = 0; k < stops.size(); ++k) {
    EXPECT_EQ(lights[static_cast<std::size_t>(stops[k].light_index)].id.value,
              "Light_Corridor_" + std::to_string(k + 1));
    EXPECT_NEAR(stops[k].along_m, 1.25 + 2.5 * static_cast<double>(k), 1e-6);
  }
  // Walking west, the order reverses.
  const std::vector<RouteStop> back = order_along_route(lights, {{20, 5.1}, {0, 5.1}}, o);
  ASSERT_EQ(back.size(), 8u);
  EXPECT_EQ(lights[static_cast<std::size_t>(back.front().light_index)].id.value, "Light_Corridor_8");
  EXPECT_NEAR(back.front().offset_m, 0.1, 1e-6);  // y 5.0 lies south, i.e. left of a westward walk
}

}  // namespace
}  // namespace bimloc::survey
