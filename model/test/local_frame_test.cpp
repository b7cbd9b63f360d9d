// Tests of srsName parsing and of LocalFrame. Reference values come from outside our code:
// swisstopo's published check point and approximate LV95 -> WGS84 formulas, GeographicLib's UTM and
// transverse Mercator implementations, and simple closed-form geodesy written out here.
#include "bimloc/model/local_frame.h"

#include <GeographicLib/Geocentric.hpp>
#include <GeographicLib/Geodesic.hpp>
#include <GeographicLib/TransverseMercator.hpp>
#include <GeographicLib/UTMUPS.hpp>
#include <gtest/gtest.h>

#include <cmath>
#include <stdexcept>
#include <string>
#include <vector>

namespace bimloc::model {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kDeg = kPi / 180.0;

// WGS84 radii of curvature, to turn degree differences into metres.
constexpr double kA = 6378137.0;
constexpr double kE2 = 6.69437999014e-3;
double meridian_radius(double lat_deg) {
  const double s = std::sin(lat_deg * kDeg);
  return kA * (1 - kE2) / std::pow(1 - kE2 * s * s, 1.5);
}
double normal_radius(double lat_deg) {
  const double s = std::sin(lat_deg * kDeg);
  return kA / std::sqrt(1 - kE2 * s * s);
}
// Horizontal distance (m) between two nearby (lat, lon) positions.
double horizontal_m(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  const double north = (a.x() - b.x()) * kDeg * meridian_radius(a.x());
  const double east = (a.y() - b.y()) * kDeg * normal_radius(a.x()) * std::cos(a.x() * kDeg);
  return std::hypot(north, east);
}

// swisstopo's approximate formulas, LV95 -> WGS84 ("Approximate formulas for the transformation
// between Swiss projection coordinates and WGS84"), accurate to about 1 m. Returns (lat, lon, h).
Eigen::Vector3d swisstopo_wgs84_from_lv95(double e, double n, double height) {
  const double y = (e - 2600000.0) / 1e6;
  const double x = (n - 1200000.0) / 1e6;
  const double lambda = 2.6779094 + 4.728982 * y + 0.791484 * y * x + 0.1306 * y * x * x - 0.0436 * y * y * y;
  const double phi =
      16.9023892 + 3.238272 * x - 0.270978 * y * y - 0.002528 * x * x - 0.0447 * y * y * x - 0.0140 * x * x * x;
  const double h = height + 49.55 - 12.60 * y - 22.64 * x;
  return {phi * 100.0 / 36.0, lambda * 100.0 / 36.0, h};
}

// Azimuth (deg, clockwise from true north) of LV95 grid north at (e, n), by a finite difference of
// swisstopo's formulas.
double swisstopo_convergence_deg(double e, double n) {
  const Eigen::Vector3d p0 = swisstopo_wgs84_from_lv95(e, n, 0.0);
  const Eigen::Vector3d p1 = swisstopo_wgs84_from_lv95(e, n + 100.0, 0.0);
  const double north = (p1.x() - p0.x()) * kDeg * meridian_radius(p0.x());
  const double east = (p1.y() - p0.y()) * kDeg * normal_radius(p0.x()) * std::cos(p0.x() * kDeg);
  return std::atan2(east, north) / kDeg;
}

// Points inside Switzerland spanning E 2 495 000..2 830 000, N 1 080 000..1 284 000. The corners
// of that box lie abroad, where the approximate formulas (fitted to Switzerland) are off by several
// metres, so the points follow the country.
// swisstopo's rigorous formulas ("Formulas and constants for the calculation of the Swiss conformal
// cylindrical projection", 2016): inverse Swiss oblique Mercator on the Bessel ellipsoid, then the
// CH1903+ -> CHTRS95 (= WGS84 here) translation, done with GeographicLib's Geocentric. Independent of
// PROJ; z is the Bessel ellipsoidal height, as PROJ takes it. Returns (lat, lon).
Eigen::Vector2d swisstopo_rigorous_wgs84_from_lv95(double e_coord, double n_coord, double z) {
  const double a = 6377397.155, f = 1 / 299.1528128;
  const double e2 = f * (2 - f), e = std::sqrt(e2);
  const double phi0 = (46.0 + 57.0 / 60 + 8.66 / 3600) * kDeg, lambda0 = (7.0 + 26.0 / 60 + 22.50 / 3600) * kDeg;
  const double s0 = std::sin(phi0);
  const double r = a * std::sqrt(1 - e2) / (1 - e2 * s0 * s0);
  const double alpha = std::sqrt(1 + e2 / (1 - e2) * std::pow(std::cos(phi0), 4));
  const double b0 = std::asin(s0 / alpha);
  const double k = std::log(std::tan(kPi / 4 + b0 / 2)) - alpha * std::log(std::tan(kPi / 4 + phi0 / 2)) +
                   alpha * e / 2 * std::log((1 + e * s0) / (1 - e * s0));
  const double l_bar = (e_coord - 2600000.0) / r;
  const double b_bar = 2 * (std::atan(std::exp((n_coord - 1200000.0) / r)) - kPi / 4);
  const double b = std::asin(std::cos(b0) * std::sin(b_bar) + std::sin(b0) * std::cos(b_bar) * std::cos(l_bar));
  const double l = std::atan(std::sin(l_bar) / (std::cos(b0) * std::cos(l_bar) - std::sin(b0) * std::tan(b_bar)));
  const double lambda = lambda0 + l / alpha;
  double phi = b;
  for (int i = 0; i < 20; ++i) {
    const double s = (std::log(std::tan(kPi / 4 + b / 2)) - k) / alpha +
                     e * std::log(std::tan(kPi / 4 + std::asin(e * std::sin(phi)) / 2));
    phi = 2 * std::atan(std::exp(s)) - kPi / 2;
  }
  const GeographicLib::Geocentric bessel(a, f);
  double x = 0, y = 0, zc = 0;
  bessel.Forward(phi / kDeg, lambda / kDeg, z, x, y, zc);
  double lat = 0, lon = 0, h = 0;
  GeographicLib::Geocentric::WGS84().Reverse(x + 674.374, y + 15.056, zc + 405.346, lat, lon, h);
  return {lat, lon};
}

std::vector<Eigen::Vector3d> swiss_points() {
  return {
      {2495000.0, 1115000.0, 380.0},   // west of Geneva
      {2538000.0, 1152000.0, 500.0},   // Lausanne
      {2593000.0, 1120000.0, 500.0},   // Sion
      {2600000.0, 1200000.0, 540.0},   // Bern
      {2611000.0, 1267000.0, 260.0},   // Basel
      {2683000.0, 1248000.0, 408.0},   // Zurich
      {2690000.0, 1284000.0, 400.0},   // Schaffhausen
      {2721000.0, 1080000.0, 240.0},   // Chiasso
      {2746000.0, 1254000.0, 670.0},   // St. Gallen
      {2760000.0, 1191000.0, 590.0},   // Chur
      {2785000.0, 1152000.0, 1800.0},  // St. Moritz
      {2830000.0, 1168000.0, 1250.0},  // Val Müstair
  };
}

LocalFrame lv95_frame(const Eigen::Vector3d& origin) { return LocalFrame::create(parse_srs_name("EPSG:2056"), origin); }

// ---------------------------------------------------------------------------------------------
// srsName
// ---------------------------------------------------------------------------------------------

void expect_codes(const std::string& srs, int h, int v) {
  SCOPED_TRACE(srs);
  const CrsInfo info = parse_srs_name(srs);
  EXPECT_TRUE(info.recognised());
  EXPECT_EQ(info.horizontal_epsg, h);
  EXPECT_EQ(info.vertical_epsg, v);
  EXPECT_FALSE(info.legacy_mapped);
  EXPECT_EQ(info.srs_name, srs);
}

TEST(SrsName, EpsgCode) {
  expect_codes("EPSG:2056", 2056, 0);
  expect_codes("epsg:2056", 2056, 0);
  expect_codes("  EPSG:2056 \n", 2056, 0);
}

TEST(SrsName, OgcUrn) {
  expect_codes("urn:ogc:def:crs:EPSG::2056", 2056, 0);
  expect_codes("urn:ogc:def:crs:EPSG:6.12:2056", 2056, 0);
  expect_codes("URN:OGC:DEF:CRS:epsg::25832", 25832, 0);
  expect_codes("urn:x-ogc:def:crs:EPSG:6.6:31467", 31467, 0);
}

TEST(SrsName, OgcCompoundUrn) {
  expect_codes("urn:ogc:def:crs,crs:EPSG::25832,crs:EPSG::5783", 25832, 5783);
  expect_codes("urn:ogc:def:crs,crs:EPSG:6.12:25832,crs:EPSG:6.12:5783", 25832, 5783);
  EXPECT_EQ(parse_srs_name("urn:ogc:def:crs,crs:EPSG::25832,crs:EPSG::5783").proj_definition(), "EPSG:25832+5783");
}

TEST(SrsName, OgcHttpUri) {
  expect_codes("http://www.opengis.net/def/crs/EPSG/0/2056", 2056, 0);
  expect_codes("https://www.opengis.net/def/crs/EPSG/0/25833", 25833, 0);
}

TEST(SrsName, OgcHttpCompound) {
  expect_codes(
      "http://www.opengis.net/def/crs-compound?1=http://www.opengis.net/def/crs/EPSG/0/25832&2=http://www.opengis.net/"
      "def/crs/EPSG/0/5783",
      25832, 5783);
  // The keys, not the order, say which component is which.
  expect_codes(
      "http://www.opengis.net/def/crs-compound?2=http://www.opengis.net/def/crs/EPSG/0/5783&1=http://www.opengis.net/"
      "def/crs/EPSG/0/25832",
      25832, 5783);
}

TEST(SrsName, ProjDefinitionParsesBack) {
  EXPECT_EQ(parse_srs_name("EPSG:2056").proj_definition(), "EPSG:2056");
  expect_codes("EPSG:25832+5783", 25832, 5783);
}

TEST(SrsName, LegacyNames) {
  struct Case {
    const char* name;
    int h, v;
  };
  const Case cases[] = {
      {"urn:adv:crs:ETRS89_UTM32", 25832, 0},
      {"urn:adv:crs:ETRS89_UTM33", 25833, 0},
      {"urn:adv:crs:DE_DHDN_3GK2", 31466, 0},
      {"urn:adv:crs:DE_DHDN_3GK3", 31467, 0},
      {"urn:adv:crs:DE_DHDN_3GK4", 31468, 0},
      {"urn:adv:crs:DE_DHDN_3GK5", 31469, 0},
      {"urn:adv:crs:ETRS89_UTM32*DE_DHHN92_NH", 25832, 5783},
      {"urn:adv:crs:ETRS89_UTM32*DE_DHHN2016_NH", 25832, 7837},
      {"CH1903+ / LV95", 2056, 0},
      {"CH1903+_LV95", 2056, 0},
      {"LV95", 2056, 0},
      {"lv95 ", 2056, 0},
      {"LV03", 21781, 0},
      {"CH1903 / LV03", 21781, 0},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.name);
    const CrsInfo info = parse_srs_name(c.name);
    EXPECT_TRUE(info.recognised());
    EXPECT_EQ(info.horizontal_epsg, c.h);
    EXPECT_EQ(info.vertical_epsg, c.v);
    EXPECT_TRUE(info.legacy_mapped);
    EXPECT_NE(info.note.find("EPSG:" + std::to_string(c.h)), std::string::npos) << info.note;
  }
}

TEST(SrsName, UnknownIsNotRecognised) {
  for (const char* name :
       {"urn:foo:bar", "EPSG:abc", "", "   ", "urn:ogc:def:crs:EPSG::", "LV96",
        "urn:ogc:def:crs,crs:EPSG::25832,crs:EPSG::5783,crs:EPSG::1", "urn:adv:crs:ETRS89_UTM32*DE_FOO"}) {
    SCOPED_TRACE(name);
    const CrsInfo info = parse_srs_name(name);
    EXPECT_FALSE(info.recognised());
    EXPECT_EQ(info.horizontal_epsg, 0);
    EXPECT_EQ(info.vertical_epsg, 0);
    EXPECT_FALSE(info.note.empty());
    EXPECT_EQ(info.proj_definition(), "");
  }
  EXPECT_NE(parse_srs_name("urn:foo:bar").note.find("urn:foo:bar"), std::string::npos);
}

// ---------------------------------------------------------------------------------------------
// LocalFrame
// ---------------------------------------------------------------------------------------------

TEST(LocalFrame, DefaultIsIdentityWithoutGeodetic) {
  const LocalFrame frame;
  EXPECT_FALSE(frame.has_geodetic());
  EXPECT_FALSE(frame.crs().recognised());
  const Eigen::Vector3d p(1.5, -2.25, 3.0);
  EXPECT_EQ(frame.crs_from_building(p), p);
  EXPECT_EQ(frame.building_from_crs(p), p);
  EXPECT_THROW(frame.wgs84_from_crs(p), std::runtime_error);
  EXPECT_THROW(frame.crs_from_wgs84(p), std::runtime_error);
  EXPECT_THROW(frame.wgs84_from_building(p), std::runtime_error);
  EXPECT_THROW(frame.building_from_wgs84(p), std::runtime_error);
  EXPECT_THROW(frame.enu_from_building(p), std::runtime_error);
  EXPECT_THROW(frame.grid_convergence_deg(), std::runtime_error);
  try {
    frame.wgs84_from_crs(p);
  } catch (const std::runtime_error& e) {
    EXPECT_EQ(std::string(e.what()).rfind("no CRS", 0), 0u) << e.what();
  }
}

TEST(LocalFrame, UnrecognisedCrsKeepsOriginWithoutGeodetic) {
  const Eigen::Vector3d origin(100.0, 200.0, 3.0);
  const LocalFrame frame = LocalFrame::create(parse_srs_name("urn:foo:bar"), origin);
  EXPECT_FALSE(frame.has_geodetic());
  EXPECT_EQ(frame.origin_in_crs(), origin);
  EXPECT_EQ(frame.building_from_crs(Eigen::Vector3d(101.0, 202.0, 6.0)), Eigen::Vector3d(1.0, 2.0, 3.0));
  EXPECT_THROW(frame.wgs84_from_crs(origin), std::runtime_error);
}

TEST(LocalFrame, UnknownEpsgCodeThrowsNamingSrsName) {
  const CrsInfo crs = parse_srs_name("urn:ogc:def:crs:EPSG::999999");
  ASSERT_TRUE(crs.recognised());  // syntactically fine; PROJ does not know the code
  try {
    LocalFrame::create(crs, Eigen::Vector3d::Zero());
    FAIL() << "expected std::runtime_error";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("urn:ogc:def:crs:EPSG::999999"), std::string::npos) << e.what();
  }
}

TEST(LocalFrame, UnknownVerticalCodeThrows) {
  EXPECT_THROW(LocalFrame::create(parse_srs_name("EPSG:25832+999999"), Eigen::Vector3d(458868.0, 5438343.0, 0.0)),
               std::runtime_error);
}

// Without the CHGeo2004 grid PROJ's best EPSG:2056+5728 -> WGS84 operation is a "ballpark" one
// that also skips the CH1903+ datum shift (~100 m at Bern). The frame must not take it: the
// horizontal position still matches swisstopo's check value.
TEST(LocalFrame, CompoundWithoutGeoidKeepsHorizontalDatumShift) {
  const Eigen::Vector3d bern(2600000.0, 1200000.0, 0.0);
  const LocalFrame frame = LocalFrame::create(parse_srs_name("urn:ogc:def:crs,crs:EPSG::2056,crs:EPSG::5728"), bern);
  const Eigen::Vector3d g = frame.wgs84_from_crs(bern);
  EXPECT_NEAR(g.x(), 46.95108277, 1e-6);  // 1e-6: with a geoid grid, h (and so the Helmert input) differs
  EXPECT_NEAR(g.y(), 7.43863242, 1e-6);
  if (!frame.heights_converted()) {
    EXPECT_EQ(g.z(), bern.z());
    EXPECT_NE(frame.transformation_note().find("5728"), std::string::npos) << frame.transformation_note();
  }
}

TEST(LocalFrame, RoundOriginIsFloor) {
  EXPECT_EQ(LocalFrame::round_origin(Eigen::Vector3d(2600123.75, 1200456.001, -3.2)),
            Eigen::Vector3d(2600123.0, 1200456.0, -4.0));
}

// swisstopo's check value: the old Bern observatory, LV95 (2 600 000, 1 200 000). At height 0: PROJ
// feeds z into the 3D Helmert shift, and the published value is for the ellipsoid.
TEST(LocalFrame, Lv95BernCheckValue) {
  const LocalFrame frame = lv95_frame(Eigen::Vector3d(2600000.0, 1200000.0, 0.0));
  ASSERT_TRUE(frame.has_geodetic());
  const Eigen::Vector3d g = frame.wgs84_from_crs(Eigen::Vector3d(2600000.0, 1200000.0, 0.0));
  EXPECT_NEAR(g.x(), 46.95108277, 1e-7);
  EXPECT_NEAR(g.y(), 7.43863242, 1e-7);
}

TEST(LocalFrame, Lv95AgreesWithSwisstopoRigorousFormulas) {
  const LocalFrame frame = lv95_frame(Eigen::Vector3d(2600000.0, 1200000.0, 0.0));
  for (const Eigen::Vector3d& p : swiss_points()) {
    SCOPED_TRACE(testing::Message() << "E " << p.x() << " N " << p.y());
    const Eigen::Vector3d g = frame.wgs84_from_crs(p);
    const Eigen::Vector2d ref = swisstopo_rigorous_wgs84_from_lv95(p.x(), p.y(), p.z());
    EXPECT_LT(horizontal_m(g, Eigen::Vector3d(ref.x(), ref.y(), 0.0)), 1e-3);
  }
}

TEST(LocalFrame, Lv95AgreesWithSwisstopoApproximateFormulas) {
  const LocalFrame frame = lv95_frame(Eigen::Vector3d(2600000.0, 1200000.0, 0.0));
  // EPSG:2056 has no vertical part: z is handed through as the ellipsoidal height. proj-data on
  // Debian 12 has no CHGeo2004 grid, so a compound EPSG:2056+5728 would not convert heights either.
  EXPECT_FALSE(frame.heights_converted());
  for (const Eigen::Vector3d& p : swiss_points()) {
    SCOPED_TRACE(testing::Message() << "E " << p.x() << " N " << p.y());
    const Eigen::Vector3d g = frame.wgs84_from_crs(p);
    const Eigen::Vector3d approx = swisstopo_wgs84_from_lv95(p.x(), p.y(), p.z());
    // The approximate formulas are good to ~1 m in the middle of the country but drift towards
    // the western edge: near Geneva (E < 2 520 000) they are ~2.5 m off the rigorous projection
    // (checked against the rigorous formulas above, which agree with PROJ to < 1 mm there).
    const double tolerance = p.x() < 2520000.0 ? 3.0 : 1.5;
    EXPECT_LT(horizontal_m(g, approx), tolerance);
    // What PROJ does with the height: returns it unchanged. The approximate formula adds the
    // geoid undulation plus datum offset (~50 m), which PROJ does not apply here.
    EXPECT_EQ(g.z(), p.z());
    EXPECT_GT(approx.z() - g.z(), 40.0);
    EXPECT_LT(approx.z() - g.z(), 60.0);
  }
}

TEST(LocalFrame, Lv95RoundTripBelowOneMillimetre) {
  const LocalFrame frame = lv95_frame(Eigen::Vector3d(2600000.0, 1200000.0, 0.0));
  for (const Eigen::Vector3d& p : swiss_points()) {
    SCOPED_TRACE(testing::Message() << "E " << p.x() << " N " << p.y());
    const Eigen::Vector3d back = frame.crs_from_wgs84(frame.wgs84_from_crs(p));
    EXPECT_LT((back - p).norm(), 1e-3);
  }
}

TEST(LocalFrame, BuildingCrsRoundTripIsExact) {
  const Eigen::Vector3d min_corner(2600100.2504, 1200400.7503, 500.5002);
  const Eigen::Vector3d origin = LocalFrame::round_origin(min_corner);
  EXPECT_EQ(origin, Eigen::Vector3d(2600100.0, 1200400.0, 500.0));
  const LocalFrame frame = lv95_frame(origin);
  for (const Eigen::Vector3d& p : {min_corner, Eigen::Vector3d(2600123.4567891, 1200456.7891234, 543.2109876),
                                   Eigen::Vector3d(2601999.0000003, 1201234.9999997, 999.0000001)}) {
    const Eigen::Vector3d b = frame.building_from_crs(p);
    const Eigen::Vector3d c = frame.crs_from_building(b);
    EXPECT_EQ(c.x(), p.x());
    EXPECT_EQ(c.y(), p.y());
    EXPECT_EQ(c.z(), p.z());
    EXPECT_EQ(frame.building_from_crs(c), b);
  }
}

TEST(LocalFrame, BuildingWgs84GoesThroughOrigin) {
  const Eigen::Vector3d origin(2683000.0, 1248000.0, 400.0);
  const LocalFrame frame = lv95_frame(origin);
  const Eigen::Vector3d b(12.5, -7.25, 3.0);
  const Eigen::Vector3d via_building = frame.wgs84_from_building(b);
  const Eigen::Vector3d via_crs = frame.wgs84_from_crs(origin + b);
  EXPECT_EQ(via_building, via_crs);
  EXPECT_LT((frame.building_from_wgs84(via_building) - b).norm(), 1e-6);
}

// ETRS89 / UTM 32N + DHHN92 near Karlsruhe. GeographicLib's UTM uses WGS84, whose ellipsoid
// differs from GRS80 by 0.1 mm in the semi-minor axis, and ETRS89 -> WGS84 is the null
// transformation in EPSG, so the two must agree far below 1e-6 deg.
TEST(LocalFrame, Utm32Dhhn92Karlsruhe) {
  const CrsInfo crs = parse_srs_name("urn:ogc:def:crs,crs:EPSG::25832,crs:EPSG::5783");
  const Eigen::Vector3d p(458868.0, 5438343.0, 112.0);
  const LocalFrame frame = LocalFrame::create(crs, p);
  ASSERT_TRUE(frame.has_geodetic());
  const Eigen::Vector3d g = frame.wgs84_from_crs(p);

  double lat = 0, lon = 0;
  GeographicLib::UTMUPS::Reverse(32, true, p.x(), p.y(), lat, lon);
  EXPECT_NEAR(g.x(), lat, 1e-6);
  EXPECT_NEAR(g.y(), lon, 1e-6);
  EXPECT_NEAR(g.x(), 49.09, 0.01);
  EXPECT_NEAR(g.y(), 8.43, 0.01);

  if (frame.heights_converted()) {
    // GCG2016 grid installed: DHHN92 height + quasigeoid (~48 m at Karlsruhe).
    EXPECT_GT(g.z() - p.z(), 44.0);
    EXPECT_LT(g.z() - p.z(), 52.0);
  } else {
    // Debian 12's proj-data has no German geoid grid: the DHHN92 part is dropped and the height
    // is handed through.
    EXPECT_EQ(g.z(), p.z());
    EXPECT_NE(frame.transformation_note().find("5783"), std::string::npos) << frame.transformation_note();
  }
  EXPECT_LT((frame.crs_from_wgs84(g) - p).norm(), 1e-3);
}

// A compound CRS whose geoid grid PROJ does have (egm96_15.gtx is in Debian's proj-data):
// WGS84 / UTM 32N + EGM96 height. EGM96's undulation near Karlsruhe is about 48 m.
TEST(LocalFrame, CompoundWithAvailableGeoidConvertsHeights) {
  const Eigen::Vector3d p(458868.0, 5438343.0, 112.0);
  const LocalFrame frame = LocalFrame::create(parse_srs_name("urn:ogc:def:crs,crs:EPSG::32632,crs:EPSG::5773"), p);
  // proj-data (installed by scripts/install-deps.sh) ships egm96_15.gtx: without it this must fail, not skip.
  ASSERT_TRUE(frame.heights_converted()) << "no EGM96 grid: " << frame.transformation_note();
  const Eigen::Vector3d g = frame.wgs84_from_crs(p);
  EXPECT_GT(g.z() - p.z(), 44.0);
  EXPECT_LT(g.z() - p.z(), 52.0);
  double lat = 0, lon = 0;
  GeographicLib::UTMUPS::Reverse(32, true, p.x(), p.y(), lat, lon);
  EXPECT_NEAR(g.x(), lat, 1e-6);
  EXPECT_NEAR(g.y(), lon, 1e-6);
  EXPECT_LT((frame.crs_from_wgs84(g) - p).norm(), 1e-3);
}

// DHDN / 3-degree Gauss-Krüger zone 3 via the legacy AdV name. Reference: transverse Mercator on
// the Bessel ellipsoid (GeographicLib) gives DHDN lat/lon; DHDN -> WGS84 moves points in Germany
// by well under 200 m, i.e. below 0.003 deg.
TEST(LocalFrame, LegacyGaussKruegerFrame) {
  const CrsInfo crs = parse_srs_name("urn:adv:crs:DE_DHDN_3GK3*DE_DHHN92_NH");
  ASSERT_EQ(crs.horizontal_epsg, 31467);
  const Eigen::Vector3d p(3458868.0, 5438343.0, 112.0);
  const LocalFrame frame = LocalFrame::create(crs, p);
  const Eigen::Vector3d g = frame.wgs84_from_crs(p);
  const GeographicLib::TransverseMercator bessel_tm(6377397.155, 1 / 299.1528128, 1.0);
  double lat = 0, lon = 0;
  bessel_tm.Reverse(9.0, p.x() - 3500000.0, p.y(), lat, lon);
  EXPECT_NEAR(g.x(), lat, 0.003);
  EXPECT_NEAR(g.y(), lon, 0.003);
}

// UTM: GeographicLib returns the meridian convergence gamma, "the bearing of grid north measured
// clockwise from true north" -- the documented meaning of grid_convergence_deg().
TEST(LocalFrame, UtmConvergenceMatchesGeographicLibGamma) {
  for (const Eigen::Vector3d& p : {Eigen::Vector3d(458868.0, 5438343.0, 112.0),    // west of 9 deg E
                                   Eigen::Vector3d(690000.0, 5900000.0, 30.0)}) {  // east of it
    const LocalFrame frame = LocalFrame::create(parse_srs_name("EPSG:25832"), p);
    double lat = 0, lon = 0, gamma = 0, k = 0;
    GeographicLib::UTMUPS::Reverse(32, true, p.x(), p.y(), lat, lon, gamma, k);
    EXPECT_NEAR(frame.grid_convergence_deg(), gamma, 1e-7) << "E " << p.x();
  }
}

TEST(LocalFrame, Lv95ConvergenceSign) {
  // Bern is the projection centre: grid north is CH1903+ north. What is left against WGS84 north
  // comes from the datum shift: the EPSG CH1903+ -> WGS84 translation (674.374, 15.056, 405.346) m
  // moves Bern east by e = -sin(lon) tx + cos(lon) ty ~ -72 m, and an eastward shift of constant
  // length along a meridian turns it by e tan(lat) / R (meridians converge), ~ -0.0007 deg.
  {
    const double conv = lv95_frame(Eigen::Vector3d(2600000.0, 1200000.0, 500.0)).grid_convergence_deg();
    EXPECT_NEAR(conv, 0.0, 1e-3);
    const double lat = 46.9510828 * kDeg, lon = 7.4386324 * kDeg;
    const double east_shift = -std::sin(lon) * 674.374 + std::cos(lon) * 15.056;
    EXPECT_NEAR(conv, east_shift * std::tan(lat) / normal_radius(46.95) / kDeg, 2e-5);
  }

  // 150 km east of Bern grid north points east of true north. Independent values: a finite
  // difference of swisstopo's formulas, and the conformal near-centre approximation
  // gamma ~ (dE / R) tan(phi0).
  const double e = 2750000.0, n = 1200000.0;
  const double conv = lv95_frame(Eigen::Vector3d(e, n, 500.0)).grid_convergence_deg();
  EXPECT_GT(conv, 0.0);
  EXPECT_NEAR(conv, swisstopo_convergence_deg(e, n), 0.01);
  const double rough = (e - 2600000.0) / 6378137.0 * std::tan(46.9524056 * kDeg) / kDeg;
  EXPECT_NEAR(conv, rough, 0.05 * rough);

  // West of Bern the sign flips.
  EXPECT_LT(lv95_frame(Eigen::Vector3d(2500000.0, 1150000.0, 500.0)).grid_convergence_deg(), 0.0);
  EXPECT_NEAR(lv95_frame(Eigen::Vector3d(2500000.0, 1150000.0, 500.0)).grid_convergence_deg(),
              swisstopo_convergence_deg(2500000.0, 1150000.0), 0.01);
}

// The documented relation heading_true = heading_grid + convergence, checked on a 200 m line.
TEST(LocalFrame, TrueHeadingIsGridHeadingPlusConvergence) {
  const LocalFrame frame = lv95_frame(Eigen::Vector3d(2780000.0, 1180000.0, 1000.0));
  const double grid_heading = 30.0;
  const Eigen::Vector3d b(200.0 * std::sin(grid_heading * kDeg), 200.0 * std::cos(grid_heading * kDeg), 0.0);
  const Eigen::Vector3d g0 = frame.wgs84_from_building(Eigen::Vector3d::Zero());
  const Eigen::Vector3d g1 = frame.wgs84_from_building(b);
  double s12 = 0, azi1 = 0, azi2 = 0;
  GeographicLib::Geodesic::WGS84().Inverse(g0.x(), g0.y(), g1.x(), g1.y(), s12, azi1, azi2);
  EXPECT_NEAR(azi1, grid_heading + frame.grid_convergence_deg(), 1e-4);
}

// A point 10 m grid-east of the origin: ENU east ~10 m; north is -10 sin(convergence), because
// grid east is rotated clockwise from true east by the convergence; up is the Earth's curvature
// drop, d^2 / 2R ~ 8 micrometres.
TEST(LocalFrame, EnuOfPointTenMetresEast) {
  for (const Eigen::Vector3d& origin : {Eigen::Vector3d(2600000.0, 1200000.0, 540.0),     // Bern
                                        Eigen::Vector3d(2683000.0, 1248000.0, 408.0)}) {  // Zurich
    SCOPED_TRACE(testing::Message() << "origin E " << origin.x());
    const LocalFrame frame = lv95_frame(origin);
    const double conv = frame.grid_convergence_deg();
    const Eigen::Vector3d enu = frame.enu_from_building(Eigen::Vector3d(10.0, 0.0, 0.0));
    EXPECT_NEAR(enu.x(), 10.0, 0.02);  // LV95 scale error within Switzerland < 1e-3
    EXPECT_LE(std::abs(enu.y()), 10.0 * std::abs(std::sin(conv * kDeg)) + 0.01);
    EXPECT_NEAR(enu.y(), -10.0 * std::sin(conv * kDeg), 0.005);
    EXPECT_NEAR(enu.z(), 0.0, 0.01);
    const Eigen::Vector3d at_origin = frame.enu_from_building(Eigen::Vector3d::Zero());
    EXPECT_LT(at_origin.norm(), 1e-6);
  }
}

TEST(LocalFrame, CopiesOutliveTheOriginal) {
  LocalFrame copy;
  {
    const LocalFrame original = lv95_frame(Eigen::Vector3d(2600000.0, 1200000.0, 0.0));
    copy = original;
  }
  ASSERT_TRUE(copy.has_geodetic());
  EXPECT_NEAR(copy.wgs84_from_crs(Eigen::Vector3d(2600000.0, 1200000.0, 0.0)).x(), 46.95108277, 1e-7);
  EXPECT_FALSE(copy.transformation_note().empty());
}

}  // namespace
}  // namespace bimloc::model
