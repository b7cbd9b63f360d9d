// Reader correctness on real files (tests/data) and on small hand-written documents.
// Expected numbers are read off the source files by hand (coordinates quoted in the comments).
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <string>

#include "bimloc/model/citygml_reader.h"
#include "bimloc/model/geometry.h"
#include "bimloc/model/summary.h"

using namespace bimloc::model;

namespace {

const std::string kShared = BIMLOC_PUBLIC_DATA_DIR;
const std::string kSig3d = kShared + "/citygml2-sig3d-lod4-building/lod4_building_v2.gml";
const std::string kSig3dOgc = kShared + "/citygml2-sig3d-lod4-building/Building_LOD4-EPSG25832.ogc-copy.gml";
const std::string kFzk = kShared + "/citygml1-fzk-haus-lod3/FZK-House-LoD3-KIT-IAI-KHH-V2.gml";

int count(const BuildingSummary& s, ObjectClass c) { return s.counts[static_cast<std::size_t>(c)]; }
double area(const BuildingSummary& s, ObjectClass c) { return s.area_m2[static_cast<std::size_t>(c)]; }

const Polygon* find_polygon(const Building& b, const std::string& id) {
  for (const Polygon& p : b.polygons)
    if (p.gml_id == id) return &p;
  return nullptr;
}

// A CityGML 2.0 document around `body` (members of the CityModel), with the usual prefixes.
std::string doc2(const std::string& body, const std::string& extra_ns = "") {
  return R"(<?xml version="1.0" encoding="UTF-8"?>
<core:CityModel xmlns:core="http://www.opengis.net/citygml/2.0" xmlns:bldg="http://www.opengis.net/citygml/building/2.0"
 xmlns:gen="http://www.opengis.net/citygml/generics/2.0" xmlns:gml="http://www.opengis.net/gml"
 xmlns:xlink="http://www.w3.org/1999/xlink" )" +
         extra_ns + R"(>
<gml:boundedBy><gml:Envelope srsName="EPSG:2056" srsDimension="3"><gml:lowerCorner>2600000 1200000 500</gml:lowerCorner>
<gml:upperCorner>2600010 1200010 510</gml:upperCorner></gml:Envelope></gml:boundedBy>
)" + body +
         "\n</core:CityModel>\n";
}

std::string square(const std::string& id, double x0, double y0, double z, double side) {
  auto num = [](double v) { return std::to_string(v); };
  std::string p = num(x0) + " " + num(y0) + " " + num(z) + " " + num(x0 + side) + " " + num(y0) + " " + num(z) + " " +
                  num(x0 + side) + " " + num(y0 + side) + " " + num(z) + " " + num(x0) + " " + num(y0 + side) + " " +
                  num(z) + " " + num(x0) + " " + num(y0) + " " + num(z);
  return "<gml:Polygon" + (id.empty() ? std::string() : " gml:id=\"" + id + "\"") +
         "><gml:exterior><gml:LinearRing><gml:posList srsDimension=\"3\">" + p +
         "</gml:posList></gml:LinearRing></gml:exterior></gml:Polygon>";
}

}  // namespace

TEST(ReaderSig3d, CountsAsInTheSpecificationSample) {
  const Building b = read_citygml(kSig3d);
  const BuildingSummary s = summarize(b);
  EXPECT_EQ(b.citygml_version, "2.0");
  EXPECT_EQ(count(s, ObjectClass::Building), 1);
  EXPECT_EQ(count(s, ObjectClass::Room), 1);
  EXPECT_EQ(count(s, ObjectClass::BuildingFurniture), 1);
  EXPECT_EQ(count(s, ObjectClass::Door), 2);
  EXPECT_EQ(count(s, ObjectClass::Window), 4);
  EXPECT_EQ(count(s, ObjectClass::InteriorWallSurface), 4);
  EXPECT_EQ(count(s, ObjectClass::FloorSurface), 1);
  EXPECT_EQ(count(s, ObjectClass::CeilingSurface), 2);
  EXPECT_EQ(count(s, ObjectClass::WallSurface), 4);
  EXPECT_EQ(count(s, ObjectClass::RoofSurface), 2);
  EXPECT_EQ(count(s, ObjectClass::GroundSurface), 1);
  // 998 gml:Polygon elements in the file (grep -c), all valid, each stored once however often referenced.
  EXPECT_EQ(s.polygons, 998u);
}

TEST(ReaderSig3d, EveryXlinkResolved) {
  const Building b = read_citygml(kSig3d);
  EXPECT_EQ(b.diagnostics.count(Code::DanglingXlink), 0);
  EXPECT_EQ(b.diagnostics.count(Code::CyclicXlink), 0);
  EXPECT_EQ(b.diagnostics.count(Code::XlinkWrongType), 0);
  // The Room's lod4Solid is 10 OrientableSurface/baseSurface xlinks (lines 397-452 of the file): 8 to
  // polygons and 2 to CompositeSurfaces, the east wall (line 501, 4 polygons) and the south wall
  // (line 565, 9 polygons).
  const CityObject* room = nullptr;
  for (const CityObject& o : b.objects)
    if (o.cls == ObjectClass::Room) room = &o;
  ASSERT_NE(room, nullptr);
  ASSERT_EQ(room->geometry.size(), 1u);
  EXPECT_EQ(room->geometry[0].property, "lod4Solid");
  ASSERT_EQ(room->geometry[0].polygons.size(), 8u + 4u + 9u);
  // The interior door references the exterior door's polygon GML_8f988da9 with orientation "-".
  const Polygon* door = find_polygon(b, "GML_8f988da9-22d7-41e5-ae94-880afd46a3c9");
  ASSERT_NE(door, nullptr);
  int uses_reversed = 0, uses_forward = 0;
  for (const CityObject& o : b.objects) {
    if (o.cls != ObjectClass::Door) continue;
    for (const auto& g : o.geometry)
      for (const auto& u : g.polygons)
        if (&b.polygons[u.polygon] == door) (u.reversed ? uses_reversed : uses_forward)++;
  }
  EXPECT_EQ(uses_forward, 1);   // the exterior Door, inline
  EXPECT_EQ(uses_reversed, 1);  // the interior Door, OrientableSurface "-"
  // The shared polygon itself is not flipped: its ring is as written, x = 458884.9 constant, going
  // (y, z) = (5438352, 112.2) -> (5438353, 112.2) -> (5438353, 114.2): Newell normal along +x.
  EXPECT_GT(polygon_normal(*door).x(), 0.99);
}

TEST(ReaderSig3d, AreasWorkedOutFromTheCoordinates) {
  const Building b = read_citygml(kSig3d);
  const BuildingSummary s = summarize(b);
  // Tolerance 1e-8 m²: decimal coordinates such as 458884.8 are not exact in binary, and their
  // representation error (up to 3e-11 m at this magnitude) survives the exact origin reduction.
  const double tol = 1e-8;
  // Floor (line 700): 9.6 x 4.6 plus the 0.1 x 1.0 door niche.
  EXPECT_NEAR(area(s, ObjectClass::FloorSurface), 9.6 * 4.6 + 0.1 * 1.0, tol);
  // Two ceilings (lines 719, 737): 9.6 long, rising 1.84 m over 2.3 m.
  EXPECT_NEAR(area(s, ObjectClass::CeilingSurface), 2 * 9.6 * std::hypot(2.3, 1.84), tol);
  // Doors: one 1.0 x 2.0 polygon (line 272) shared by both Door objects: counted once.
  EXPECT_NEAR(area(s, ObjectClass::Door), 2.0, tol);
  ASSERT_EQ(b.rooms.size(), 1u);
  EXPECT_NEAR(b.rooms[0].floor_area, 9.6 * 4.6 + 0.1, tol);
  EXPECT_NEAR(b.rooms[0].height, 116.74387503050269 - 112.2, tol);
  // The room's openings: the interior door and the two interior windows (the other two windows and the
  // exterior door belong to exterior wall surfaces, outside any room).
  EXPECT_EQ(b.rooms[0].openings.size(), 3u);
  EXPECT_EQ(b.storeys.size(), 1u);
}

TEST(ReaderSig3d, PolygonWithTwoHoles) {
  const Building b = read_citygml(kSig3d);
  // Interior Wall South (file line ~624): 9.6 x 2.70387503050269 with two 1.5 x 1.0 window holes.
  const Polygon* p = find_polygon(b, "GML_cf0b79ba-f31f-4bae-a10f-5bcc85ce2cf6");
  ASSERT_NE(p, nullptr);
  EXPECT_EQ(p->interiors.size(), 2u);
  EXPECT_NEAR(polygon_area(*p), 9.6 * (114.90387503050269 - 112.2) - 2 * 1.5 * 1.0, 1e-8);
}

TEST(ReaderSig3d, BothCopiesGiveIdenticalCountsAndAreas) {
  const BuildingSummary a = summarize(read_citygml(kSig3d));
  const BuildingSummary b = summarize(read_citygml(kSig3dOgc));
  EXPECT_EQ(a.counts, b.counts);
  EXPECT_EQ(a.polygons, b.polygons);
  for (int c = 0; c < kObjectClassCount; ++c) EXPECT_DOUBLE_EQ(a.area_m2[c], b.area_m2[c]) << to_string(ObjectClass(c));
}

TEST(ReaderSig3d, CrsAndExactLocalFrame) {
  const Building b = read_citygml(kSig3d);
  EXPECT_EQ(b.srs_name, "urn:ogc:def:crs,crs:EPSG::25832,crs:EPSG::5783");
  EXPECT_EQ(b.frame.crs().horizontal_epsg, 25832);
  EXPECT_EQ(b.frame.crs().vertical_epsg, 5783);
  // Origin: whole metres of the envelope's lowerCorner 458868.0 5438343.0 112.0.
  EXPECT_EQ(b.frame.origin_in_crs(), Eigen::Vector3d(458868.0, 5438343.0, 112.0));
  const Polygon* floor_door = find_polygon(b, "GML_8f988da9-22d7-41e5-ae94-880afd46a3c9");
  ASSERT_NE(floor_door, nullptr);
  // First point 458884.9 5438352 112.2, reduced exactly and restored bit for bit.
  EXPECT_EQ(b.frame.crs_from_building(floor_door->exterior[0]), Eigen::Vector3d(458884.9, 5438352, 112.2));
}

TEST(ReaderFzk, CityGml10WithThirteenOpenings) {
  const Building b = read_citygml(kFzk);
  const BuildingSummary s = summarize(b);
  EXPECT_EQ(b.citygml_version, "1.0");
  EXPECT_EQ(count(s, ObjectClass::Door), 2);
  EXPECT_EQ(count(s, ObjectClass::Window), 11);
  EXPECT_EQ(count(s, ObjectClass::WallSurface), 4);
  EXPECT_EQ(count(s, ObjectClass::RoofSurface), 2);
  EXPECT_EQ(count(s, ObjectClass::GroundSurface), 1);
  EXPECT_EQ(b.diagnostics.count(Code::DanglingXlink), 0);
  // urn:adv:crs:ETRS89_UTM32 is a legacy AdV name: mapped to EPSG:25832 and said so.
  EXPECT_EQ(b.frame.crs().horizontal_epsg, 25832);
  EXPECT_TRUE(b.frame.crs().legacy_mapped);
}

TEST(ReaderNamespaces, BuildingModuleOnAnyPrefixOrDefault) {
  const std::string room =
      R"(<core:cityObjectMember><B:Building gml:id="b"><B:interiorRoom><B:Room gml:id="r">
<B:boundedBy><B:FloorSurface><B:lod4MultiSurface><gml:MultiSurface><gml:surfaceMember>)" +
      square("f", 2600000, 1200000, 500, 2) +
      R"(</gml:surfaceMember></gml:MultiSurface></B:lod4MultiSurface></B:FloorSurface></B:boundedBy>
</B:Room></B:interiorRoom></B:Building></core:cityObjectMember>)";
  // Prefix B bound to the building namespace.
  std::string with_prefix = doc2(room, R"(xmlns:B="http://www.opengis.net/citygml/building/2.0")");
  Building a = read_citygml_buffer(with_prefix, "prefix.gml", ".");
  EXPECT_EQ(summarize(a).counts[static_cast<int>(ObjectClass::FloorSurface)], 1);
  EXPECT_NEAR(a.rooms.at(0).floor_area, 4.0, 1e-12);
  // The same elements with the building module as the default namespace, declared on the Building.
  std::string unprefixed = room;
  for (std::string::size_type p; (p = unprefixed.find("B:")) != std::string::npos;) unprefixed.erase(p, 2);
  std::string::size_type at = unprefixed.find("<Building ");
  unprefixed.insert(at + 9, " xmlns=\"http://www.opengis.net/citygml/building/2.0\"");
  Building c = read_citygml_buffer(doc2(unprefixed), "default.gml", ".");
  EXPECT_EQ(summarize(c).counts[static_cast<int>(ObjectClass::FloorSurface)], 1);
  // Prefix bldg bound to something else: the same elements are then not building elements.
  Building d = read_citygml_buffer(doc2(room, R"(xmlns:B="http://example.com/not-citygml")"), "wrong.gml", ".");
  EXPECT_EQ(summarize(d).counts[static_cast<int>(ObjectClass::FloorSurface)], 0);
  EXPECT_GT(d.diagnostics.count(Code::UnknownElement), 0);
}

TEST(ReaderGeometry, PosSequenceCoordinatesAndTriangles) {
  const std::string body = R"(<core:cityObjectMember><bldg:Building gml:id="b"><bldg:boundedBy><bldg:GroundSurface>
<bldg:lod2MultiSurface><gml:MultiSurface><gml:surfaceMember><gml:Polygon gml:id="pos"><gml:exterior><gml:LinearRing>
<gml:pos>2600000 1200000 500</gml:pos><gml:pos>2600003 1200000 500</gml:pos><gml:pos>2600003 1200002 500</gml:pos>
<gml:pos>2600000 1200002 500</gml:pos><gml:pos>2600000 1200000 500</gml:pos></gml:LinearRing></gml:exterior></gml:Polygon>
</gml:surfaceMember><gml:surfaceMember><gml:Polygon gml:id="coords"><gml:exterior><gml:LinearRing>
<gml:coordinates>2600005,1200000,500 2600006,1200000,500 2600006,1200004,500 2600005,1200004,500 2600005,1200000,500</gml:coordinates>
</gml:LinearRing></gml:exterior></gml:Polygon></gml:surfaceMember>
<gml:surfaceMember><gml:TriangulatedSurface><gml:trianglePatches>
<gml:Triangle><gml:exterior><gml:LinearRing><gml:posList>2600000 1200005 500 2600002 1200005 500 2600000 1200007 500 2600000 1200005 500</gml:posList></gml:LinearRing></gml:exterior></gml:Triangle>
<gml:Triangle><gml:exterior><gml:LinearRing><gml:posList>2600002 1200005 500 2600002 1200007 500 2600000 1200007 500 2600002 1200005 500</gml:posList></gml:LinearRing></gml:exterior></gml:Triangle>
</gml:trianglePatches></gml:TriangulatedSurface></gml:surfaceMember>
</gml:MultiSurface></bldg:lod2MultiSurface></bldg:GroundSurface></bldg:boundedBy></bldg:Building></core:cityObjectMember>)";
  Building b = read_citygml_buffer(doc2(body), "geom.gml", ".");
  const BuildingSummary s = summarize(b);
  // 3 x 2 (pos) + 1 x 4 (coordinates) + two triangles of a 2 x 2 square.
  EXPECT_NEAR(s.area_m2[static_cast<int>(ObjectClass::GroundSurface)], 6.0 + 4.0 + 4.0, 1e-9);
  EXPECT_EQ(s.polygons, 4u);
  EXPECT_EQ(b.diagnostics.total(), 0u) << b.diagnostics.items.front().format();
}

TEST(ReaderImplicit, InstancePlacedAtMatrixTimesPointPlusReference) {
  // Template: a 1 x 0.5 rectangle at z = 0.75 (a table top), shared by two instances through xlink.
  const std::string tmpl =
      R"(<gml:MultiSurface gml:id="TableTop"><gml:surfaceMember><gml:Polygon><gml:exterior><gml:LinearRing>
<gml:posList srsDimension="3">0 0 0.75 1 0 0.75 1 0.5 0.75 0 0.5 0.75 0 0 0.75</gml:posList></gml:LinearRing></gml:exterior></gml:Polygon>
</gml:surfaceMember></gml:MultiSurface>)";
  auto furniture = [&](const std::string& id, const std::string& matrix, const std::string& ref, bool inline_template) {
    return "<bldg:interiorFurniture><bldg:BuildingFurniture gml:id=\"" + id +
           "\"><bldg:lod4ImplicitRepresentation><core:ImplicitGeometry>"
           "<core:transformationMatrix>" +
           matrix + "</core:transformationMatrix>" +
           (inline_template ? "<core:relativeGMLGeometry>" + tmpl + "</core:relativeGMLGeometry>"
                            : "<core:relativeGMLGeometry xlink:href=\"#TableTop\"/>") +
           "<core:referencePoint><gml:Point><gml:pos srsDimension=\"3\">" + ref +
           "</gml:pos></gml:Point></core:referencePoint></core:ImplicitGeometry></bldg:lod4ImplicitRepresentation>"
           "</bldg:BuildingFurniture></bldg:interiorFurniture>";
  };
  // Instance 1: identity at (2600002, 1200003, 500). Instance 2: 90° about z (x' = -y, y' = x) plus a
  // matrix translation (0.5, 0, 0), at (2600005, 1200001, 500).
  const std::string body =
      "<core:cityObjectMember><bldg:Building gml:id=\"b\"><bldg:interiorRoom><bldg:Room gml:id=\"r\">" +
      furniture("t1", "1 0 0 0  0 1 0 0  0 0 1 0  0 0 0 1", "2600002 1200003 500", true) +
      furniture("t2", "0 -1 0 0.5  1 0 0 0  0 0 1 0  0 0 0 1", "2600005 1200001 500", false) +
      "</bldg:Room></bldg:interiorRoom></bldg:Building></core:cityObjectMember>";
  Building b = read_citygml_buffer(doc2(body), "implicit.gml", ".");
  ASSERT_EQ(b.implicit_geometry_instances, 2);
  const Eigen::Vector3d origin = b.frame.origin_in_crs();
  EXPECT_EQ(origin, Eigen::Vector3d(2600000, 1200000, 500));
  auto corners_in_crs = [&](const std::string& id) {
    for (const CityObject& o : b.objects)
      if (o.gml_id == id) {
        std::vector<Eigen::Vector3d> out;
        for (const auto& u : o.geometry.at(0).polygons)
          for (const auto& q : b.polygons[u.polygon].exterior) out.push_back(b.frame.crs_from_building(q));
        return out;
      }
    return std::vector<Eigen::Vector3d>{};
  };
  auto c1 = corners_in_crs("t1");
  ASSERT_EQ(c1.size(), 4u);
  EXPECT_TRUE(c1[2].isApprox(Eigen::Vector3d(2600003, 1200003.5, 500.75), 1e-12));
  // Template corner (1, 0.5, 0.75) -> M: (-0.5 + 0.5, 1, 0.75) = (0, 1, 0.75) -> + ref.
  auto c2 = corners_in_crs("t2");
  ASSERT_EQ(c2.size(), 4u);
  EXPECT_TRUE(c2[2].isApprox(Eigen::Vector3d(2600005, 1200002, 500.75), 1e-12));
  // Template corner (1, 0, 0.75) -> (0 + 0.5, 1, 0.75).
  EXPECT_TRUE(c2[1].isApprox(Eigen::Vector3d(2600005.5, 1200002, 500.75), 1e-12));
  EXPECT_NEAR(summarize(b).area_m2[static_cast<int>(ObjectClass::BuildingFurniture)], 2 * 0.5, 1e-12);
}

TEST(ReaderOpenings, DoorSharedByTwoRoomsKeptOnceWithConnectivity) {
  auto wall = [&](const std::string& opening) {
    return "<bldg:boundedBy><bldg:InteriorWallSurface><bldg:lod4MultiSurface><gml:MultiSurface><gml:surfaceMember>" +
           square("", 2600000, 1200000, 500, 1) + "</gml:surfaceMember></gml:MultiSurface></bldg:lod4MultiSurface>" +
           opening + "</bldg:InteriorWallSurface></bldg:boundedBy>";
  };
  const std::string door =
      "<bldg:opening><bldg:Door gml:id=\"D1\"><bldg:lod4MultiSurface><gml:MultiSurface><gml:surfaceMember>" +
      square("dp", 2600000, 1200000, 500, 0.5) +
      "</gml:surfaceMember></gml:MultiSurface></bldg:lod4MultiSurface></bldg:Door></bldg:opening>";
  const std::string body =
      "<core:cityObjectMember><bldg:Building gml:id=\"b\">"
      "<bldg:interiorRoom><bldg:Room gml:id=\"A\">" +
      wall("<bldg:opening xlink:href=\"#D1\"/>") +
      "</bldg:Room></bldg:interiorRoom><bldg:interiorRoom><bldg:Room gml:id=\"B\">" + wall(door) +
      "</bldg:Room></bldg:interiorRoom><bldg:interiorRoom><bldg:Room gml:id=\"C\">" + wall("") +
      "</bldg:Room></bldg:interiorRoom></bldg:Building></core:cityObjectMember>";
  Building b = read_citygml_buffer(doc2(body), "door.gml", ".");
  const BuildingSummary s = summarize(b);
  EXPECT_EQ(s.counts[static_cast<int>(ObjectClass::Door)], 1);
  ASSERT_EQ(b.rooms.size(), 3u);
  EXPECT_EQ(b.rooms[0].openings.size(), 1u);
  EXPECT_EQ(b.rooms[1].openings.size(), 1u);
  EXPECT_EQ(b.rooms[2].openings.size(), 0u);
  ASSERT_EQ(b.rooms[0].connected.size(), 1u);
  EXPECT_EQ(b.room(b.rooms[0].connected[0]).gml_id, "B");
  ASSERT_EQ(b.rooms[1].connected.size(), 1u);
  EXPECT_EQ(b.room(b.rooms[1].connected[0]).gml_id, "A");
  EXPECT_TRUE(b.rooms[2].connected.empty());
}

TEST(ReaderStoreys, DerivedFromFloorHeights) {
  auto room = [&](const std::string& id, double z) {
    return "<bldg:interiorRoom><bldg:Room gml:id=\"" + id +
           "\"><bldg:boundedBy><bldg:FloorSurface><bldg:lod4MultiSurface><gml:MultiSurface><gml:surfaceMember>" +
           square("", 2600000, 1200000, z, 3) +
           "</gml:surfaceMember></gml:MultiSurface></bldg:lod4MultiSurface></bldg:FloorSurface></bldg:boundedBy>"
           "</bldg:Room></bldg:interiorRoom>";
  };
  // Floors at 500, 500.3 (a step), 503 and 506: three storeys.
  const std::string body = "<core:cityObjectMember><bldg:Building gml:id=\"b\">" + room("g1", 500) + room("g2", 500.3) +
                           room("f1", 503) + room("f2", 506) + "</bldg:Building></core:cityObjectMember>";
  Building b = read_citygml_buffer(doc2(body), "storeys.gml", ".");
  ASSERT_EQ(b.storeys.size(), 3u);
  EXPECT_EQ(b.rooms[0].storey, 0);
  EXPECT_EQ(b.rooms[1].storey, 0);
  EXPECT_EQ(b.rooms[2].storey, 1);
  EXPECT_EQ(b.rooms[3].storey, 2);
  EXPECT_NEAR(b.storeys[1].elevation, 3.0, 1e-9);
}
