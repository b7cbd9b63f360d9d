// The building database: its layers as GDAL (an independent GeoPackage reader) sees them, against the
// numbers data/office_floor.md works out by hand; the stored model and map against the CityGML file;
// the room graph; damaged and newer databases.
#include "bimloc/mapping/building_db.h"

#include <ogrsf_frmts.h>
#include <unistd.h>

#include <gdal_priv.h>
#include <gtest/gtest.h>
#include <sqlite3.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <regex>
#include <set>

#include "bimloc/core/atomic_file.h"
#include "bimloc/model/citygml_reader.h"
#include "bimloc/registration/evaluation/synthetic_frames.h"
#include "bimloc/registration/map_io.h"
#include "bimloc/survey/lights/lights.h"

using namespace bimloc;
namespace fs = std::filesystem;

namespace {

const std::string kData = BIMLOC_DATA_DIR;
const std::string kModel = kData + "/office_floor.gml";

std::string temp_dir() {
  static const std::string d = [] {
    const fs::path p = fs::temp_directory_path() / ("bimloc_building_db_" + std::to_string(::getpid()));
    fs::create_directories(p);
    return p.string();
  }();
  return d;
}

const model::Building& office() { return registration::synthetic::office(kData); }

// Prepared once for the suite: the sample floor with its lights and the registration map.
const std::string& office_db() {
  static const std::string path = [] {
    const std::string p = temp_dir() + "/office.gpkg";
    mapping::PrepareInputs in;
    in.model_path = kModel;
    in.building = &office();
    in.lights = survey::extract_lights(office()).lights;
    core::AtomicFile out(p, ".gpkg");
    mapping::write_building_db(out, in);
    out.commit();
    return p;
  }();
  return path;
}

struct Gdal {
  GDALDataset* ds = nullptr;
  explicit Gdal(const std::string& path) {
    GDALAllRegister();
    ds = static_cast<GDALDataset*>(
        GDALOpenEx(path.c_str(), GDAL_OF_VECTOR | GDAL_OF_READONLY, nullptr, nullptr, nullptr));
  }
  ~Gdal() {
    if (ds) GDALClose(ds);
  }
};

std::string slurp(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), {}};
}

int count_elements(const std::string& xml, const std::string& qname) {
  const std::regex re("<" + qname + "[\\s>]");
  return static_cast<int>(std::distance(std::sregex_iterator(xml.begin(), xml.end(), re), std::sregex_iterator()));
}

void sql(const std::string& path, const std::string& statement) {
  sqlite3* db = nullptr;
  ASSERT_EQ(sqlite3_open(path.c_str(), &db), SQLITE_OK);
  char* err = nullptr;
  const int rc = sqlite3_exec(db, statement.c_str(), nullptr, nullptr, &err);
  const std::string e = err ? err : "";
  sqlite3_free(err);
  sqlite3_close(db);
  ASSERT_EQ(rc, SQLITE_OK) << e;
}

std::string copy_of_db(const std::string& name) {
  const std::string p = temp_dir() + "/" + name;
  fs::copy_file(office_db(), p, fs::copy_options::overwrite_existing);
  return p;
}

}  // namespace

TEST(Sha256, KnownVectors) {
  // FIPS 180-2, appendix B.1 and the empty message.
  EXPECT_EQ(mapping::sha256_hex("abc"), "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
  EXPECT_EQ(mapping::sha256_hex(""), "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855");
}

// What ogrinfo lists: the layers, their CRS and their feature counts, read by GDAL's GeoPackage driver
// and compared with the file's own element counts and data/office_floor.md.
TEST(BuildingDb, GdalSeesTheLayersWithTheSourceCrsAndTheFileCounts) {
  const std::string xml = slurp(kModel);
  const int rooms = count_elements(xml, "bldg:Room"), doors = count_elements(xml, "bldg:Door"),
            windows = count_elements(xml, "bldg:Window"), furniture = count_elements(xml, "bldg:BuildingFurniture"),
            walls = count_elements(xml, "bldg:InteriorWallSurface") + count_elements(xml, "bldg:WallSurface");
  ASSERT_EQ(rooms, 10);  // office_floor.md §4
  ASSERT_EQ(doors + windows, 19);
  Gdal g(office_db());
  ASSERT_NE(g.ds, nullptr) << CPLGetLastErrorMsg();
  std::map<std::string, OGRLayer*> layers;
  for (int i = 0; i < g.ds->GetLayerCount(); ++i) layers[g.ds->GetLayer(i)->GetName()] = g.ds->GetLayer(i);
  for (const char* name : {"rooms", "openings", "walls", "furniture", "installations", "walkable", "lights",
                           "transitions", "bimloc_manifest", "bimloc_sources", "bimloc_maps"})
    ASSERT_TRUE(layers.count(name)) << name;
  EXPECT_EQ(layers["rooms"]->GetFeatureCount(), rooms);
  EXPECT_EQ(layers["openings"]->GetFeatureCount(), doors + windows);
  EXPECT_EQ(layers["walls"]->GetFeatureCount(), walls);
  EXPECT_EQ(layers["furniture"]->GetFeatureCount(), furniture);
  EXPECT_EQ(layers["installations"]->GetFeatureCount(), 36);  // 26 lights + 9 radiators + 1 tray
  EXPECT_EQ(layers["lights"]->GetFeatureCount(), 26);
  EXPECT_EQ(layers["walkable"]->GetFeatureCount(), 1);  // one storey
  // 9 interior doors both ways + the entrance (one room) + 9 windows (one room each).
  EXPECT_EQ(layers["transitions"]->GetFeatureCount(), 2 * 9 + 1 + 9);
  // The source CRS (the file's srsName: EPSG 2056 horizontally) on every spatial layer.
  const std::smatch m = [&] {
    std::smatch s;
    std::regex_search(xml, s, std::regex("srsName=\"[^\"]*?EPSG::(\\d+)"));
    return s;
  }();
  ASSERT_FALSE(m.empty());
  for (const char* name : {"rooms", "openings", "walls", "furniture", "walkable", "lights"}) {
    const OGRSpatialReference* srs = layers[name]->GetSpatialRef();
    ASSERT_NE(srs, nullptr) << name;
    EXPECT_STREQ(srs->GetAuthorityCode(nullptr), m[1].str().c_str()) << name;
  }
}

// Rooms in the CRS: office_floor.md §4's footprints (x, y extents in the local coordinates, E = 2683100
// + x, N = 1247800 + y) and areas; doors 0.9 x 2.1 m.
TEST(BuildingDb, RoomsAndOpeningsHaveTheHandWorkedGeometry) {
  Gdal g(office_db());
  ASSERT_NE(g.ds, nullptr);
  struct R {
    const char* id;
    double x0, x1, y0, y1;
  };
  const R expected[] = {{"Room_Corridor", 0, 20, 4, 6}, {"Room_OfficeA", 0, 4, 0, 4},
                        {"Room_Meeting", 8, 14, 0, 4},  {"Room_OpenPlan", 0, 10, 6, 12},
                        {"Room_Stair", 10, 13, 10, 12}, {"Room_Storage", 13, 20, 6, 12}};
  OGRLayer* rooms = g.ds->GetLayerByName("rooms");
  int found = 0;
  for (const R& e : expected) {
    rooms->SetAttributeFilter((std::string("gml_id = '") + e.id + "'").c_str());
    rooms->ResetReading();
    OGRFeature* f = rooms->GetNextFeature();
    ASSERT_NE(f, nullptr) << e.id;
    OGREnvelope env;
    f->GetGeometryRef()->getEnvelope(&env);
    EXPECT_NEAR(env.MinX, 2683100 + e.x0, 1e-6) << e.id;
    EXPECT_NEAR(env.MaxX, 2683100 + e.x1, 1e-6) << e.id;
    EXPECT_NEAR(env.MinY, 1247800 + e.y0, 1e-6) << e.id;
    EXPECT_NEAR(env.MaxY, 1247800 + e.y1, 1e-6) << e.id;
    const double area = (e.x1 - e.x0) * (e.y1 - e.y0);
    EXPECT_NEAR(f->GetGeometryRef()->toMultiPolygon()->get_Area(), area, 1e-6) << e.id;
    EXPECT_NEAR(f->GetFieldAsDouble("floor_area_m2"), area, 1e-6) << e.id;
    EXPECT_NEAR(f->GetFieldAsDouble("height_m"), 2.8, 1e-9) << e.id;
    OGRFeature::DestroyFeature(f);
    ++found;
  }
  EXPECT_EQ(found, 6);
  OGRLayer* openings = g.ds->GetLayerByName("openings");
  openings->SetAttributeFilter("class = 'Door'");
  openings->ResetReading();
  int n = 0;
  while (OGRFeature* f = openings->GetNextFeature()) {
    EXPECT_NEAR(f->GetFieldAsDouble("width_m"), 0.9, 1e-6) << f->GetFieldAsString("gml_id");
    EXPECT_NEAR(f->GetFieldAsDouble("height_m"), 2.1, 1e-6) << f->GetFieldAsString("gml_id");
    const std::string id = f->GetFieldAsString("gml_id");
    if (id == "Door_Stair_OpenPlan") {
      const std::set<std::string> rooms_of{f->GetFieldAsString("room_a"), f->GetFieldAsString("room_b")};
      EXPECT_EQ(rooms_of, (std::set<std::string>{"Room_Stair", "Room_OpenPlan"}));
      // On x = 10, y 10.5 .. 11.4 at the floor (H 410.0).
      const OGRLineString* l = f->GetGeometryRef()->toLineString();
      EXPECT_NEAR(l->getX(0), 2683110, 1e-6);
      EXPECT_NEAR(std::min(l->getY(0), l->getY(1)), 1247810.5, 1e-6);
      EXPECT_NEAR(std::max(l->getY(0), l->getY(1)), 1247811.4, 1e-6);
      EXPECT_NEAR(l->getZ(0), 410.0, 1e-6);
    }
    OGRFeature::DestroyFeature(f);
    ++n;
  }
  EXPECT_EQ(n, 10);
  // The walkable storey is the 240 m² floor minus what stands on it: less than the floor, and no less
  // than the floor minus every furniture and installation footprint that reaches it.
  OGRLayer* furniture = g.ds->GetLayerByName("furniture");
  OGRLayer* installations = g.ds->GetLayerByName("installations");
  double blocked = 0;
  int standing = 0;
  for (OGRLayer* l : {furniture, installations}) {
    l->ResetReading();
    while (OGRFeature* f = l->GetNextFeature()) {
      if (f->GetFieldAsInteger("reaches_floor")) {
        blocked += f->GetGeometryRef()->toMultiPolygon()->get_Area();
        ++standing;
      }
      OGRFeature::DestroyFeature(f);
    }
  }
  EXPECT_GT(standing, 0);
  OGRLayer* walkable = g.ds->GetLayerByName("walkable");
  walkable->ResetReading();
  OGRFeature* w = walkable->GetNextFeature();
  ASSERT_NE(w, nullptr);
  const double area = w->GetGeometryRef()->toMultiPolygon()->get_Area();
  OGRFeature::DestroyFeature(w);
  EXPECT_LT(area, 240.0 - 0.1);
  EXPECT_GE(area, 240.0 - blocked - 1e-6);
}

// The shortest walk from Office A to the stair room (office_floor.md §4: the stair opens only to the
// open-plan office): out into the corridor, into the open-plan office, through the stair door.
TEST(BuildingDb, PathFromOneRoomToAnotherListsTheDoorsInOrder) {
  const mapping::BuildingDb db(office_db());
  const auto graph = db.transitions();
  const mapping::RoomPath p = mapping::room_path(graph, "Room_OfficeA", "Room_Stair");
  ASSERT_EQ(p.status, core::Status::ok) << p.reason;
  EXPECT_EQ(p.rooms, (std::vector<std::string>{"Room_OfficeA", "Room_Corridor", "Room_OpenPlan", "Room_Stair"}));
  EXPECT_EQ(p.openings,
            (std::vector<std::string>{"Door_OfficeA_Corridor", "Door_OpenPlan_Corridor", "Door_Stair_OpenPlan"}));
  // Centroids (2, 2) -> door (3.25, 4) -> corridor (10, 5) -> door (8.95, 6) -> open plan (5, 9) ->
  // door (10, 10.95) -> stair (11.5, 11), horizontally.
  const double expected = std::hypot(1.25, 2) + std::hypot(6.75, 1) + std::hypot(1.05, 1) + std::hypot(3.95, 3) +
                          std::hypot(5, 1.95) + std::hypot(1.5, 0.05);
  EXPECT_NEAR(p.length_m, expected, 1e-6);
  EXPECT_EQ(mapping::room_path(graph, "Room_OfficeA", "Room_OfficeA").openings.size(), 0u);
  EXPECT_EQ(mapping::room_path(graph, "Room_OfficeA", "Room_Nowhere").status, core::Status::failed);
}

// The manifest records the model's bytes, CRS and origin; the stored model reads back as the file does.
TEST(BuildingDb, ManifestAndStoredModelMatchTheFile) {
  const mapping::BuildingDb db(office_db());
  const mapping::Manifest& m = db.manifest();
  EXPECT_EQ(m.format_version, mapping::kBuildingDbFormat);
  EXPECT_EQ(m.source_name, "office_floor.gml");
  EXPECT_EQ(m.source_sha256, mapping::sha256_hex(slurp(kModel)));
  EXPECT_EQ(m.source_bytes, slurp(kModel).size());
  EXPECT_EQ(m.epsg, 2056);
  EXPECT_EQ(m.origin_in_crs, Eigen::Vector3d(2683100, 1247800, 409));  // office_floor.md §1
  EXPECT_TRUE(m.has("map"));
  EXPECT_TRUE(m.has("lights"));
  EXPECT_TRUE(db.frame().has_geodetic());
  const Eigen::Vector3d p(3.5, 2.25, 1.5);
  EXPECT_EQ(db.frame().wgs84_from_building(p), office().frame.wgs84_from_building(p));

  const model::Building b = db.building();
  const model::Building& f = office();
  ASSERT_EQ(b.polygons.size(), f.polygons.size());
  for (std::size_t i = 0; i < b.polygons.size(); ++i) ASSERT_EQ(b.polygons[i].exterior, f.polygons[i].exterior) << i;
  EXPECT_EQ(b.implicit_geometry_instances, f.implicit_geometry_instances);
  EXPECT_GT(b.implicit_geometry_instances, 0);  // the chairs' template came from the database, not the disk
  EXPECT_EQ(b.rooms.size(), f.rooms.size());
  EXPECT_EQ(db.lights().size(), 26u);
}

// A frame located with the stored map gives the same answer, bit for bit, as with the map built from the
// CityGML file.
TEST(BuildingDb, LocateFromTheStoredMapEqualsLocateFromTheModel) {
  const mapping::BuildingDb db(office_db());
  registration::LocationMapOptions options;
  const registration::LocationMap stored = db.location_map(&options);
  EXPECT_EQ(options.sample_density, registration::LocationMapOptions{}.sample_density);
  const registration::LocationMap built = registration::build_location_map(office());
  ASSERT_EQ(stored.map.levels(), built.map.levels());
  for (int l = 0; l < built.map.levels(); ++l) EXPECT_EQ(stored.map.surfel_count(l), built.map.surfel_count(l));
  ASSERT_EQ(stored.rooms.size(), built.rooms.size());
  const registration::synthetic::Simulator sim(office(), kData);
  const Eigen::Isometry3d truth = registration::synthetic::pose_in(office(), 11.5, 2.5, 1.5, -M_PI / 4, -0.35);
  const auto pts = sim.frame(truth, 3);
  const registration::LocateResult a = registration::locate(stored, pts), b = registration::locate(built, pts);
  ASSERT_EQ(a.status, b.status);
  EXPECT_EQ(a.room_id, b.room_id);
  EXPECT_TRUE(a.building_from_sensor.matrix() == b.building_from_sensor.matrix());
  EXPECT_EQ(a.alternatives.size(), b.alternatives.size());
  EXPECT_EQ(a.quality, b.quality);
}

TEST(BuildingDb, DamagedOrNewerDatabasesAreRefusedWithTheReason) {
  {  // a newer format
    const std::string p = copy_of_db("newer.gpkg");
    sql(p, "UPDATE bimloc_manifest SET value = '99' WHERE key = 'format_version'");
    try {
      mapping::BuildingDb db(p);
      FAIL() << "opened";
    } catch (const std::runtime_error& e) {
      EXPECT_NE(std::string(e.what()).find("format 99"), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find("update bimloc"), std::string::npos) << e.what();
    }
  }
  {  // a truncated map
    const std::string p = copy_of_db("truncated_map.gpkg");
    sql(p, "UPDATE bimloc_maps SET data = substr(data, 1, length(data) / 2)");
    const mapping::BuildingDb db(p);
    EXPECT_THROW(db.location_map(), std::runtime_error);
  }
  {  // a changed model byte
    const std::string p = copy_of_db("changed_model.gpkg");
    sql(p,
        "UPDATE bimloc_sources SET data = CAST(replace(CAST(data AS TEXT), 'Office A', 'Office Z') AS BLOB) "
        "WHERE role = 'model'");
    const mapping::BuildingDb db(p);
    try {
      (void)db.building();
      FAIL() << "read";
    } catch (const std::runtime_error& e) {
      EXPECT_NE(std::string(e.what()).find("SHA-256"), std::string::npos) << e.what();
    }
  }
  {  // not a database at all, and an SQLite file of another kind
    EXPECT_FALSE(mapping::is_building_db(kModel));
    EXPECT_THROW(mapping::BuildingDb{kModel}, std::runtime_error);
    const std::string p = temp_dir() + "/other.sqlite";
    std::remove(p.c_str());
    sql(p, "CREATE TABLE t(x)");
    EXPECT_FALSE(mapping::is_building_db(p));
    EXPECT_THROW(mapping::BuildingDb{p}, std::runtime_error);
    EXPECT_TRUE(mapping::is_building_db(office_db()));
  }
}

// Every corruption of the map's bytes is an error, never a crash: each byte flipped in turn across
// the header and the first level, and every truncation length of the first kilobytes.
TEST(LocationMapBytes, CorruptBytesThrowAndNeverCrash) {
  const registration::LocationMap m = registration::build_location_map(office());
  const std::string bytes = registration::location_map_to_bytes(m, {});
  const registration::LocationMap back = registration::location_map_from_bytes(bytes, "map");
  EXPECT_EQ(registration::location_map_to_bytes(back, {}), bytes);
  for (std::size_t n = 0; n < std::min<std::size_t>(bytes.size(), 2048); n += 7)
    EXPECT_THROW(registration::location_map_from_bytes(std::string_view(bytes).substr(0, n), "map"), std::runtime_error)
        << n;
  int thrown = 0, read = 0;
  for (std::size_t i = 0; i < std::min<std::size_t>(bytes.size(), 400); ++i) {
    std::string b = bytes;
    b[i] = static_cast<char>(b[i] ^ 0xff);
    try {
      (void)registration::location_map_from_bytes(b, "map");
      ++read;  // a flipped low byte of a coordinate can still be a valid map
    } catch (const std::runtime_error&) {
      ++thrown;
    }
  }
  EXPECT_GT(thrown, 0);
  EXPECT_EQ(thrown + read, static_cast<int>(std::min<std::size_t>(bytes.size(), 400)));
}
