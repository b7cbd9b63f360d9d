// Bad input: a clear diagnostic (or ReadError for an unusable file), never a crash; the rest loads.
#include <sys/resource.h>

#include <gtest/gtest.h>

#include <cstdio>
#include <fstream>
#include <string>
#include <utility>

#include "bimloc/model/citygml_reader.h"
#include "bimloc/model/summary.h"

using namespace bimloc::model;

namespace {

const std::string kHeader = R"(<?xml version="1.0"?>
<CityModel xmlns="http://www.opengis.net/citygml/2.0" xmlns:bldg="http://www.opengis.net/citygml/building/2.0"
 xmlns:gml="http://www.opengis.net/gml" xmlns:xlink="http://www.w3.org/1999/xlink">
)";

std::string building(const std::string& surface_members) {
  return kHeader + R"(<cityObjectMember><bldg:Building gml:id="B"><bldg:boundedBy><bldg:WallSurface gml:id="W">
<bldg:lod2MultiSurface><gml:MultiSurface>)" +
         surface_members +
         "</gml:MultiSurface></bldg:lod2MultiSurface></bldg:WallSurface></bldg:boundedBy></bldg:Building>"
         "</cityObjectMember></CityModel>";
}

std::string polygon(const std::string& id, const std::string& pos_list, const std::string& dim = "3") {
  return "<gml:surfaceMember><gml:Polygon gml:id=\"" + id +
         "\"><gml:exterior><gml:LinearRing><gml:posList srsDimension=\"" + dim + "\">" + pos_list +
         "</gml:posList></gml:LinearRing></gml:exterior></gml:Polygon></gml:surfaceMember>";
}

const std::string kGood = polygon("good", "0 0 0 1 0 0 1 0 1 0 0 1 0 0 0");

Building read(const std::string& xml) { return read_citygml_buffer(xml, "test.gml", "."); }

// The one kept diagnostic with this code (fails the test when there is not exactly one).
Diagnostic only(const Building& b, Code c) {
  std::vector<Diagnostic> found;
  for (const auto& d : b.diagnostics.items)
    if (d.code == c) found.push_back(d);
  EXPECT_EQ(found.size(), 1u) << "code " << code_label(c);
  return found.empty() ? Diagnostic{} : found.front();
}

double wall_area(const Building& b) { return summarize(b).area_m2[static_cast<int>(ObjectClass::WallSurface)]; }

}  // namespace

TEST(Robustness, TruncatedXmlThrowsWithLine) {
  std::string xml = building(kGood);
  xml.resize(xml.size() / 2);
  try {
    read(xml);
    FAIL() << "no error";
  } catch (const ReadError& e) {
    EXPECT_EQ(e.diagnostic().code, Code::XmlParseError);
    EXPECT_GT(e.diagnostic().line, 0);
    EXPECT_NE(std::string(e.what()).find("test.gml:"), std::string::npos);
  }
}

TEST(Robustness, XmlErrorsAreSaidInWordsAndUtf16IsNamed) {
  const std::pair<std::string, const char*> cases[] = {{"<a><b></a>", "an end tag does not match its start tag"},
                                                       {"", "holds no XML element"},
                                                       {std::string("\xFF\xFE<\0?\0x\0m\0l\0", 12), "UTF-16"},
                                                       {std::string("<\0?\0x\0m\0l\0", 10), "UTF-16"}};
  for (const auto& [xml, words] : cases) {
    try {
      read(xml);
      FAIL() << "no error";
    } catch (const ReadError& e) {
      const std::string what = e.what();
      EXPECT_NE(what.find(words), std::string::npos) << what;
      EXPECT_EQ(what.find("XML_ERROR"), std::string::npos) << "tinyxml2's enum names leak: " << what;
    }
  }
}

TEST(Robustness, MissingOrWrongNamespaceIsNotCityGml) {
  for (const std::string& root :
       {std::string("<CityModel><x/></CityModel>"), std::string("<CityModel xmlns=\"http://example.com/other\"/>"),
        std::string("<core:CityModel xmlns:core=\"http://www.opengis.net/citygml/2.0\"/>")}) {
    bool citygml = root.find("citygml/2.0") != std::string::npos;
    if (citygml) {
      EXPECT_NO_THROW(read(root));
      continue;
    }
    try {
      read(root);
      FAIL() << "accepted " << root;
    } catch (const ReadError& e) {
      EXPECT_EQ(e.diagnostic().code, Code::NotCityGml);
      EXPECT_NE(std::string(e.what()).find("namespace"), std::string::npos) << e.what();
    }
  }
}

TEST(Robustness, TwoPointRingReportedAndSkipped) {
  Building b = read(building(kGood + polygon("two", "0 0 0 1 0 0 0 0 0")));
  Diagnostic d = only(b, Code::RingTooFewPoints);
  EXPECT_GT(d.line, 0);
  EXPECT_NE(d.message.find("two"), std::string::npos) << d.message;
  EXPECT_NEAR(wall_area(b), 1.0, 1e-12);  // the good polygon still loads
}

TEST(Robustness, OddCoordinateCount) {
  Building b = read(building(kGood + polygon("odd", "0 0 0 1 0 0 1 0 1 0 0 1 0 0")));
  Diagnostic d = only(b, Code::CoordinateCountMismatch);
  EXPECT_NE(d.message.find("14 values"), std::string::npos) << d.message;
  EXPECT_NEAR(wall_area(b), 1.0, 1e-12);
}

TEST(Robustness, NanCoordinate) {
  Building b = read(building(kGood + polygon("nan", "0 0 0 1 0 0 1 NaN 1 0 0 1 0 0 0")));
  only(b, Code::NonFiniteCoordinate);
  EXPECT_NEAR(wall_area(b), 1.0, 1e-12);
}

TEST(Robustness, TextThatIsNotANumber) {
  Building b = read(building(kGood + polygon("txt", "0 0 0 1 0 zero 1 0 1 0 0 1 0 0 0")));
  only(b, Code::InvalidValue);
  EXPECT_NEAR(wall_area(b), 1.0, 1e-12);
}

TEST(Robustness, DanglingXlink) {
  Building b = read(building(kGood + "<gml:surfaceMember xlink:href=\"#nowhere\"/>"));
  Diagnostic d = only(b, Code::DanglingXlink);
  EXPECT_NE(d.message.find("nowhere"), std::string::npos);
  EXPECT_NEAR(wall_area(b), 1.0, 1e-12);
}

TEST(Robustness, CyclicXlink) {
  // Composite c1 contains a member pointing at c2, which points back at c1.
  const std::string members =
      kGood +
      "<gml:surfaceMember><gml:CompositeSurface gml:id=\"c1\"><gml:surfaceMember xlink:href=\"#c2\"/>"
      "</gml:CompositeSurface></gml:surfaceMember>"
      "<gml:surfaceMember><gml:CompositeSurface gml:id=\"c2\"><gml:surfaceMember xlink:href=\"#c1\"/>"
      "</gml:CompositeSurface></gml:surfaceMember>";
  Building b = read(building(members));
  EXPECT_GE(b.diagnostics.count(Code::CyclicXlink), 1);
  EXPECT_NEAR(wall_area(b), 1.0, 1e-12);
}

TEST(Robustness, SelfReferencingXlink) {
  Building b =
      read(building(kGood + "<gml:surfaceMember><gml:CompositeSurface gml:id=\"self\">"
                            "<gml:surfaceMember xlink:href=\"#self\"/></gml:CompositeSurface></gml:surfaceMember>"));
  EXPECT_GE(b.diagnostics.count(Code::CyclicXlink), 1);
}

TEST(Robustness, UnknownElementsSkippedAndCounted) {
  Building b =
      read(kHeader + R"(<cityObjectMember><bldg:Building gml:id="B"><bldg:fancyNewProperty>1</bldg:fancyNewProperty>
<bldg:fancyNewProperty>2</bldg:fancyNewProperty><foo xmlns="http://example.com/x"/></bldg:Building></cityObjectMember></CityModel>)");
  EXPECT_EQ(b.unknown_elements["bldg:fancyNewProperty"], 2);
  EXPECT_EQ(b.unknown_elements["foo"], 1);
  // One warning per distinct name, not per occurrence.
  EXPECT_EQ(b.diagnostics.count(Code::UnknownElement), 2);
  EXPECT_EQ(summarize(b).counts[static_cast<int>(ObjectClass::Building)], 1);
}

TEST(Robustness, DuplicateGmlId) {
  Building b = read(building(kGood + polygon("good", "0 0 0 2 0 0 2 0 2 0 0 2 0 0 0")));
  only(b, Code::DuplicateGmlId);
}

TEST(Robustness, EmptyFileAndNonexistentFile) {
  EXPECT_THROW(read(""), ReadError);
  try {
    read_citygml("/nonexistent/dir/model.gml");
    FAIL();
  } catch (const ReadError& e) {
    EXPECT_EQ(e.diagnostic().code, Code::FileError);
    EXPECT_NE(std::string(e.what()).find("/nonexistent/dir/model.gml"), std::string::npos);
  }
}

TEST(Robustness, BadImplicitGeometry) {
  const std::string xml = kHeader + R"(<cityObjectMember><bldg:Building gml:id="B"><bldg:interiorFurniture>
<bldg:BuildingFurniture gml:id="F1"><bldg:lod4ImplicitRepresentation><ImplicitGeometry>
<transformationMatrix>1 0 0 0 1 0</transformationMatrix><libraryObject>missing.obj</libraryObject>
<referencePoint><gml:Point><gml:pos>0 0 0</gml:pos></gml:Point></referencePoint></ImplicitGeometry>
</bldg:lod4ImplicitRepresentation></bldg:BuildingFurniture></bldg:interiorFurniture>
<bldg:interiorFurniture><bldg:BuildingFurniture gml:id="F2"><bldg:lod4ImplicitRepresentation><ImplicitGeometry>
<libraryObject>chair.3ds</libraryObject><referencePoint><gml:Point><gml:pos>0 0 0</gml:pos></gml:Point></referencePoint>
</ImplicitGeometry></bldg:lod4ImplicitRepresentation></bldg:BuildingFurniture></bldg:interiorFurniture>
<bldg:interiorFurniture><bldg:BuildingFurniture gml:id="F3"><bldg:lod4ImplicitRepresentation><ImplicitGeometry>
<libraryObject>missing.obj</libraryObject><referencePoint><gml:Point><gml:pos>0 0 0</gml:pos></gml:Point></referencePoint>
</ImplicitGeometry></bldg:lod4ImplicitRepresentation></bldg:BuildingFurniture></bldg:interiorFurniture>
</bldg:Building></cityObjectMember></CityModel>)";
  Building b = read(xml);
  EXPECT_EQ(b.diagnostics.count(Code::InvalidValue), 1);          // 6-value matrix
  EXPECT_EQ(b.diagnostics.count(Code::UnsupportedElement), 1);    // .3ds
  EXPECT_EQ(b.diagnostics.count(Code::LibraryObjectMissing), 1);  // missing.obj (F3; F1 stopped at its matrix)
  EXPECT_EQ(b.implicit_geometry_instances, 0);
  EXPECT_EQ(summarize(b).counts[static_cast<int>(ObjectClass::BuildingFurniture)], 3);
}

// A file of about 200 MB: rooms of 40 small walls each, every wall also referenced by xlink from the
// room's solid. Work stays linear (no quadratic xlink or id handling) and memory bounded: peak RSS
// growth under 6x the file size. This is the worst case for a DOM reader (4-point polygons, ~10
// elements each): the tinyxml2 DOM alone is 3.6x the text (120 bytes per element), the model ~2x.
// A peak of 3x the file size is a target for realistic files, measured by bench/bench_model; a DOM
// reader does not meet it on this worst case.
TEST(RobustnessLarge, TwoHundredMegabytes) {
  const char* tmpdir = std::getenv("TMPDIR");
  const std::string path =
      std::string(tmpdir ? tmpdir : "/tmp") + "/bimloc_large_" + std::to_string(::getpid()) + ".gml";
  std::size_t rooms = 0;
  {
    std::ofstream out(path);
    out << kHeader << "<cityObjectMember><bldg:Building gml:id=\"B\">\n";
    std::size_t bytes = 0;
    const std::size_t target = 200u << 20;
    while (bytes < target) {
      std::string room = "<bldg:interiorRoom><bldg:Room gml:id=\"R" + std::to_string(rooms) + "\">";
      for (int w = 0; w < 40; ++w) {
        const std::string id = "P" + std::to_string(rooms) + "_" + std::to_string(w);
        room += "<bldg:boundedBy><bldg:InteriorWallSurface><bldg:lod4MultiSurface><gml:MultiSurface>" +
                polygon(id,
                        "2600000.125 1200000.25 500.5 2600004.125 1200000.25 500.5 2600004.125 1200000.25 503.5 "
                        "2600000.125 1200000.25 503.5 2600000.125 1200000.25 500.5") +
                "</gml:MultiSurface></bldg:lod4MultiSurface></bldg:InteriorWallSurface></bldg:boundedBy>";
      }
      // The room's solid references its walls by xlink, so the id index is exercised at scale.
      room += "<bldg:lod4Solid><gml:Solid><gml:exterior><gml:CompositeSurface>";
      for (int w = 0; w < 40; ++w)
        room += "<gml:surfaceMember xlink:href=\"#P" + std::to_string(rooms) + "_" + std::to_string(w) + "\"/>";
      room += "</gml:CompositeSurface></gml:exterior></gml:Solid></bldg:lod4Solid></bldg:Room></bldg:interiorRoom>\n";
      out << room;
      bytes += room.size();
      ++rooms;
    }
    out << "</bldg:Building></cityObjectMember></CityModel>\n";
  }
  std::ifstream in(path, std::ios::ate);
  const double file_mb = static_cast<double>(in.tellg()) / (1 << 20);
  rusage before{};
  getrusage(RUSAGE_SELF, &before);
  {
    Building b = read_citygml(path);
    EXPECT_EQ(b.rooms.size(), rooms);
    EXPECT_EQ(b.polygons.size(), rooms * 40);
    EXPECT_EQ(b.diagnostics.count(Code::DanglingXlink), 0);
    EXPECT_NEAR(summarize(b).area_m2[static_cast<int>(ObjectClass::InteriorWallSurface)], rooms * 40 * 12.0,
                1e-3 * rooms);
  }
  rusage after{};
  getrusage(RUSAGE_SELF, &after);
  std::remove(path.c_str());
  const double peak_growth_mb = static_cast<double>(after.ru_maxrss - before.ru_maxrss) / 1024.0;
  RecordProperty("file_mb", std::to_string(file_mb));
  RecordProperty("peak_growth_mb", std::to_string(peak_growth_mb));
  std::printf("file %.0f MB, peak RSS growth %.0f MB (%.2fx)\n", file_mb, peak_growth_mb, peak_growth_mb / file_mb);
  EXPECT_LT(peak_growth_mb, 6.0 * file_mb);
}
