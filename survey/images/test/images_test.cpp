// Reference-image database: VLAD by hand, synthetic warps and noise, SQLite round trip,
// ray-cast labels against a hand-built ceiling, real ceiling photos (TU Delft) and Redwood RGB-D poses.
#include "bimloc/survey/images/images.h"

#include <unistd.h>

#include <gtest/gtest.h>
#include <sqlite3.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <random>

#include "bimloc/core/angles.h"
#include "bimloc/core/atomic_file.h"
#include "bimloc/core/camera.h"
#include "bimloc/survey/common/image_io.h"

#include "test_scenes.h"

namespace bimloc::survey {
namespace {

namespace fs = std::filesystem;

const std::string kShared = BIMLOC_PUBLIC_DATA_DIR;
const std::string kCeiling = kShared + "/tud-ceiling-images-fixture";
const std::string kRedwood = kShared + "/open3d-redwood-livingroom1-rgbd";

class TempDir {
 public:
  TempDir() {
    static int n = 0;
    path_ =
        fs::temp_directory_path() / ("bimloc_images_test_" + std::to_string(::getpid()) + "_" + std::to_string(n++));
    fs::create_directories(path_);
  }
  ~TempDir() {
    std::error_code ec;
    fs::remove_all(path_, ec);
  }
  std::string operator/(const std::string& name) const { return (path_ / name).string(); }
  std::string str() const { return path_.string(); }

 private:
  fs::path path_;
};

void write_text(const std::string& path, const std::string& text) {
  std::ofstream out(path);
  out << text;
}

template <class F>
std::string error_of(F&& f) {
  try {
    f();
  } catch (const std::exception& e) {
    return e.what();
  }
  return "(no error)";
}

// Bilinear inverse warp: out(p) = in(H⁻¹ p), grey 0 outside. Written here so that the ground truth
// does not come from the code under test.
core::GrayImage warp(const core::GrayImage& in, const Eigen::Matrix3d& H, int w, int h) {
  const Eigen::Matrix3d Hi = H.inverse();
  core::GrayImage out;
  out.width = w, out.height = h;
  out.pixels.assign(static_cast<std::size_t>(w) * h, 0);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      const Eigen::Vector3d s = Hi * Eigen::Vector3d(x, y, 1);
      const double u = s.x() / s.z(), v = s.y() / s.z();
      if (u < 0 || v < 0 || u >= in.width - 1 || v >= in.height - 1) continue;
      const int u0 = static_cast<int>(u), v0 = static_cast<int>(v);
      const double a = u - u0, b = v - v0;
      const double g = (1 - a) * (1 - b) * in.at(u0, v0) + a * (1 - b) * in.at(u0 + 1, v0) +
                       (1 - a) * b * in.at(u0, v0 + 1) + a * b * in.at(u0 + 1, v0 + 1);
      out.pixels[static_cast<std::size_t>(y) * w + x] = static_cast<std::uint8_t>(std::lround(g));
    }
  return out;
}

// ---- VLAD ----------------------------------------------------------------------------------------

TEST(Vlad, MatchesHandComputation) {
  // Centres (0,0), (10,0), (0,10). x1 = (1,1), x2 = (2,0) → word 0, residual sum (3,1);
  // x3 = (11,1) → word 1, residual (1,1); word 2 empty.
  // SSR: (√3, 1), (1, 1); intra-norm: (√3, 1)/2, (1, 1)/√2; global L2 over 2 unit blocks: /√2.
  Vocabulary voc{3, 2, {0, 0, 10, 0, 0, 10}};
  const std::vector<float> v = compute_vlad({1, 1, 2, 0, 11, 1}, voc);
  ASSERT_EQ(v.size(), 6u);
  const double r2 = std::sqrt(2.0);
  EXPECT_NEAR(v[0], std::sqrt(3.0) / 2 / r2, 1e-6);
  EXPECT_NEAR(v[1], 0.5 / r2, 1e-6);
  EXPECT_NEAR(v[2], 1 / r2 / r2, 1e-6);
  EXPECT_NEAR(v[3], 1 / r2 / r2, 1e-6);
  EXPECT_EQ(v[4], 0);
  EXPECT_EQ(v[5], 0);
  // Negative residuals keep their sign through the signed square root: x = (−4, 0) at word 0.
  const std::vector<float> s = compute_vlad({-4, 0}, voc);
  EXPECT_NEAR(s[0], -1.0, 1e-6);
  EXPECT_TRUE(compute_vlad({}, voc) == std::vector<float>(6, 0.0f));
}

TEST(Vlad, UnitNormAndIntraNormalisedBlocks) {
  std::mt19937 rng(7);
  std::normal_distribution<float> g(0, 1);
  const int dim = 16, n = 300;
  std::vector<float> x(static_cast<std::size_t>(n * dim));
  for (float& e : x) e = g(rng);
  const Vocabulary voc = train_vocabulary(x, dim, {8, 1000, 20, 3});
  ASSERT_EQ(voc.k, 8);
  const std::vector<float> v = compute_vlad(std::vector<float>(x.begin(), x.begin() + 40 * dim), voc);
  double total = 0;
  std::vector<double> blocks;
  for (int k = 0; k < voc.k; ++k) {
    double s = 0;
    for (int j = 0; j < dim; ++j)
      s += double(v[static_cast<std::size_t>(k * dim + j)]) * v[static_cast<std::size_t>(k * dim + j)];
    total += s;
    if (s > 0) blocks.push_back(std::sqrt(s));
  }
  EXPECT_NEAR(total, 1.0, 1e-5);
  ASSERT_GE(blocks.size(), 2u);
  for (double b : blocks) EXPECT_NEAR(b, 1.0 / std::sqrt(double(blocks.size())), 1e-5);  // all blocks equal
}

TEST(Features, BinaryUnpackingGivesHammingDistance) {
  ImageFeatures f;
  f.keypoints_px = {{0, 0}, {1, 1}};
  f.sizes_px = {1, 1};
  f.angles_deg = {0, 0};
  f.descriptor_bytes = 32;
  f.descriptors.assign(64, 0);
  f.descriptors[0] = 0xFF;   // 8 bits differ
  f.descriptors[33] = 0x05;  // 2 more
  FeatureOptions o;
  o.type = FeatureType::Orb;
  int dim = 0;
  const std::vector<float> v = descriptor_vectors(f, o, dim);
  ASSERT_EQ(dim, 256);
  double d2 = 0;
  for (int j = 0; j < dim; ++j)
    d2 += std::pow(v[static_cast<std::size_t>(j)] - v[static_cast<std::size_t>(dim + j)], 2);
  EXPECT_EQ(d2, 10.0);
}

TEST(Features, SalientRegionsKeepTheTexturedHalf) {
  // Left half: texture of amplitude ±40 grey levels; right half: the same pattern at ±100. The
  // variance × entropy score of SLIC regions is higher on the right, so with the top 40 % of regions
  // kept, the keypoints must come from the right half (without selection both halves have corners).
  std::mt19937 rng(3);
  std::uniform_int_distribution<int> u(-1, 1);
  core::GrayImage img;
  img.width = 640, img.height = 480;
  for (int y = 0; y < 480; ++y)
    for (int x = 0; x < 640; ++x) {
      const int blob = ((x / 6) * 7 + (y / 6) * 13) % 5 - 2 + u(rng);  // blocky pattern: FAST corners at block edges
      const int amp = x < 320 ? 40 : 100;
      img.pixels.push_back(static_cast<std::uint8_t>(std::clamp(128 + amp * blob / 3, 0, 255)));
    }
  FeatureOptions o;
  o.fast_threshold = 10;
  o.max_features = 100000;  // keep every corner: the strongest-first cut would favour the right half by itself
  auto right_share = [&](const ImageFeatures& f) {
    int right = 0;
    for (const auto& p : f.keypoints_px) right += p.x() >= 320;
    return f.size() ? double(right) / f.size() : 0.0;
  };
  const ImageFeatures all = extract_features(img, o);
  o.salient_fraction = 0.4;
  const ImageFeatures salient = extract_features(img, o);
  ASSERT_GT(all.size(), 200u);
  ASSERT_GT(salient.size(), 50u);
  EXPECT_LT(right_share(all), 0.9);
  EXPECT_GT(right_share(salient), 0.95);
}

// ---- synthetic queries -----------------------------------------------------------------------------

struct SyntheticDb {
  TempDir dir;
  core::GrayImage base;
  ImageDatabase db;
};

// Two reference images: a real texture (Redwood colour frame 0) and a texture of random grey blocks
// of the same size (no scene in common: another Redwood frame of the same room, even turned 180°,
// verifies against the first with rotation-invariant features).
std::unique_ptr<SyntheticDb> synthetic_db(FeatureType type) {
  auto s = std::make_unique<SyntheticDb>();
  s->base = read_gray_image(kRedwood + "/color/00000.jpg");
  core::GrayImage other = s->base;
  std::mt19937 rng(5);
  std::uniform_int_distribution<int> grey(0, 255);
  std::vector<std::uint8_t> blocks(static_cast<std::size_t>((other.width / 8 + 1) * (other.height / 8 + 1)));
  for (auto& b : blocks) b = static_cast<std::uint8_t>(grey(rng));
  for (int y = 0; y < other.height; ++y)
    for (int x = 0; x < other.width; ++x)
      other.pixels[static_cast<std::size_t>(y * other.width + x)] =
          blocks[static_cast<std::size_t>((y / 8) * (other.width / 8 + 1) + x / 8)];
  write_png(s->dir / "a.png", s->base);
  write_png(s->dir / "b.png", other);
  std::vector<ReferenceImage> refs = {{"a.png", s->dir / "a.png", "A", {}, {}, {}},
                                      {"b.png", s->dir / "b.png", "B", {}, {}, {}}};
  ImageDbOptions o;
  o.features.type = type;
  o.vocabulary.k = 16;
  s->db = build_image_database(refs, nullptr, o);
  return s;
}

TEST(Query, HomographyWarpVerifiesForEveryFeatureType) {
  for (FeatureType type : {FeatureType::FastSift, FeatureType::Sift, FeatureType::Orb, FeatureType::Akaze}) {
    SCOPED_TRACE(to_string(type));
    const auto s = synthetic_db(type);
    // 20° rotation, 0.9 scale, mild perspective, about the image centre.
    const double a = core::rad_from_deg(20), sc = 0.9;
    Eigen::Matrix3d T1, R, T2, P;
    T1 << 1, 0, -320, 0, 1, -240, 0, 0, 1;
    R << sc * std::cos(a), -sc * std::sin(a), 0, sc * std::sin(a), sc * std::cos(a), 0, 0, 0, 1;
    T2 << 1, 0, 320, 0, 1, 240, 0, 0, 1;
    P << 1, 0, 0, 0, 1, 0, 1e-4, 5e-5, 1;
    const core::GrayImage q = warp(s->base, T2 * P * R * T1, 640, 480);
    const QueryResult r = query_image_database(s->db, q, std::nullopt);
    ASSERT_EQ(r.status, core::Status::ok) << r.reason;
    EXPECT_EQ(r.room, "A");
    ASSERT_FALSE(r.top.empty());
    EXPECT_EQ(s->db.images[static_cast<std::size_t>(r.top[0].image)].name, "a.png");
    EXPECT_GE(r.top[0].inliers, 40);
    EXPECT_GT(r.confidence, 0.5);
  }
}

// The same ceiling in two rooms (one texture filed under A and under B): a photo of it verifies
// against both, so the room is ambiguous with both listed, never ok for either.
TEST(Query, ARepeatedCeilingIsAmbiguousBetweenItsRooms) {
  TempDir dir;
  const core::GrayImage base = read_gray_image(kRedwood + "/color/00000.jpg");
  write_png(dir / "a.png", base);
  write_png(dir / "b.png", base);
  std::vector<ReferenceImage> refs = {{"a.png", dir / "a.png", "A", {}, {}, {}},
                                      {"b.png", dir / "b.png", "B", {}, {}, {}}};
  ImageDbOptions o;
  o.vocabulary.k = 16;
  const ImageDatabase db = build_image_database(refs, nullptr, o);
  const QueryResult r = query_image_database(db, base, std::nullopt);
  ASSERT_EQ(r.status, core::Status::ambiguous) << r.reason;
  ASSERT_EQ(r.rooms.size(), 2u);
  EXPECT_NE(std::find(r.rooms.begin(), r.rooms.end(), "A"), r.rooms.end());
  EXPECT_NE(std::find(r.rooms.begin(), r.rooms.end(), "B"), r.rooms.end());
  EXPECT_NE(r.reason.find("several rooms"), std::string::npos) << r.reason;
}

TEST(Query, RandomNoiseIsUnknown) {
  const auto s = synthetic_db(FeatureType::FastSift);
  std::mt19937 rng(11);
  std::uniform_int_distribution<int> u(0, 255);
  core::GrayImage noise;
  noise.width = 640, noise.height = 480;
  for (int i = 0; i < 640 * 480; ++i) noise.pixels.push_back(static_cast<std::uint8_t>(u(rng)));
  const QueryResult r = query_image_database(s->db, noise, std::nullopt);
  EXPECT_EQ(r.status, core::Status::failed);
  EXPECT_TRUE(r.room.empty());
  for (const Candidate& c : r.top) EXPECT_LT(c.inliers, QueryOptions{}.min_inliers);
}

TEST(Database, SqliteRoundTripIsExact) {
  auto s = synthetic_db(FeatureType::FastSift);
  s->db.images[0].building_from_camera = test::looking_along_x({1, 2, 3}, 0.3);
  core::PinholeCamera c;
  c.width = 640, c.height = 480, c.fx = c.fy = 525, c.cx = 319.5, c.cy = 239.5, c.k1 = 0.01;
  s->db.images[0].camera = c;
  s->db.images[0].points_in_building.assign(s->db.images[0].features.size(), Eigen::Vector3f(1.5f, -2.25f, 3.125f));
  s->db.images[0].points_in_building[0] = Eigen::Vector3f::Constant(std::numeric_limits<float>::quiet_NaN());
  s->db.images[0].classes.assign(s->db.images[0].features.size(), 5);
  const std::string path = s->dir / "db.sqlite";
  write_image_database(path, s->db);
  for (const auto& e : fs::directory_iterator(s->dir.str()))
    EXPECT_EQ(e.path().string().find(".tmp"), std::string::npos) << "temporary file left: " << e.path();
  const ImageDatabase r = read_image_database(path);
  EXPECT_EQ(r.options.features, s->db.options.features);
  EXPECT_EQ(r.vocabulary.centers, s->db.vocabulary.centers);
  ASSERT_EQ(r.images.size(), 2u);
  for (std::size_t i = 0; i < 2; ++i) {
    const ImageRecord &a = s->db.images[i], &b = r.images[i];
    EXPECT_EQ(a.name, b.name);
    EXPECT_EQ(a.room, b.room);
    EXPECT_EQ(a.features.descriptors, b.features.descriptors);
    ASSERT_EQ(a.features.size(), b.features.size());
    for (std::size_t j = 0; j < a.features.size(); ++j) {
      EXPECT_EQ(a.features.keypoints_px[j], b.features.keypoints_px[j]);
      EXPECT_EQ(a.features.angles_deg[j], b.features.angles_deg[j]);
    }
    EXPECT_EQ(a.vlad, b.vlad);
    EXPECT_EQ(a.classes, b.classes);
    ASSERT_EQ(a.points_in_building.size(), b.points_in_building.size());
    for (std::size_t j = 1; j < a.points_in_building.size(); ++j)
      EXPECT_EQ(a.points_in_building[j], b.points_in_building[j]);
  }
  EXPECT_TRUE(std::isnan(r.images[0].points_in_building[0].x()));
  ASSERT_TRUE(r.images[0].camera && r.images[0].building_from_camera);
  EXPECT_EQ(r.images[0].camera->k1, 0.01);
  EXPECT_TRUE(r.images[0].building_from_camera->isApprox(*s->db.images[0].building_from_camera, 1e-12));
  EXPECT_FALSE(r.images[1].camera.has_value());
}

// ---- labels ------------------------------------------------------------------------------------------

TEST(Labels, RayCastPointsLieOnTheCeilingUnderTheirPixels) {
  // Ceiling z = 3 over a large square; camera at (0, 0, 1) looking straight up (building_from_camera
  // = identity rotation: camera x = east, y = north, z = up). A keypoint at (u, v) must hit
  // (2 (u − cx)/fx, 2 (v − cy)/fy, 3) as a CeilingSurface.
  model::Building b;
  test::add_floor_z(b, 3.0, -20, 20, -20, 20, model::ObjectClass::CeilingSurface);
  TempDir dir;
  write_png(dir / "c.png", read_gray_image(kRedwood + "/color/00002.jpg"));
  ReferenceImage ref{"c.png", dir / "c.png", "R", {}, {}, {}};
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.translation() = Eigen::Vector3d(0, 0, 1);
  ref.building_from_camera = T;
  core::PinholeCamera c;
  c.width = 640, c.height = 480, c.fx = c.fy = 500, c.cx = 319.5, c.cy = 239.5;
  ref.camera = c;
  ImageDbOptions o;
  o.vocabulary.k = 8;
  BuildStats st;
  const ImageDatabase db = build_image_database({ref}, &b, o, &st);
  const ImageRecord& r = db.images[0];
  ASSERT_GT(r.features.size(), 100u);
  EXPECT_EQ(r.labelled_points(), static_cast<int>(r.features.size()));
  EXPECT_EQ(st.points_raycast, static_cast<int>(r.features.size()));
  for (std::size_t j = 0; j < r.features.size(); ++j) {
    const Eigen::Vector2f& px = r.features.keypoints_px[j];
    EXPECT_NEAR(r.points_in_building[j].x(), 2 * (px.x() - 319.5) / 500, 1e-4);
    EXPECT_NEAR(r.points_in_building[j].y(), 2 * (px.y() - 239.5) / 500, 1e-4);
    EXPECT_NEAR(r.points_in_building[j].z(), 3.0, 1e-4);
    EXPECT_EQ(r.classes[j], static_cast<std::int8_t>(model::ObjectClass::CeilingSurface));
  }
}

// ---- poses -----------------------------------------------------------------------------------------

TEST(Poses, ColmapCameraFromWorldIsInverted) {
  TempDir dir;
  // A camera at world (1, 2, 3) rotated 90° about z: camera_from_world = [Rᵀ | −Rᵀ c].
  const Eigen::Matrix3d R = Eigen::AngleAxisd(M_PI / 2, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  const Eigen::Vector3d centre(1, 2, 3);
  const Eigen::Quaterniond q(R.transpose());
  const Eigen::Vector3d t = -R.transpose() * centre;
  std::ostringstream s;
  s << "# Image list with two lines of data per image:\n1 " << q.w() << " " << q.x() << " " << q.y() << " " << q.z()
    << " " << t.x() << " " << t.y() << " " << t.z() << " 1 img.jpg\n10 20 -1\n";
  write_text(dir / "images.txt", s.str());
  const auto p = read_image_poses(dir / "images.txt");
  ASSERT_EQ(p.size(), 1u);
  EXPECT_EQ(p[0].id, "img.jpg");
  EXPECT_TRUE(p[0].building_from_camera.translation().isApprox(centre, 1e-9));
  EXPECT_TRUE(p[0].building_from_camera.linear().isApprox(R, 1e-9));
  write_text(dir / "p.tum", "# id tx ty tz qx qy qz qw\n00003 1 2 3 0 0 0.7071067811865476 0.7071067811865476\n");
  const auto tum = read_image_poses(dir / "p.tum");
  ASSERT_EQ(tum.size(), 1u);
  EXPECT_TRUE(tum[0].building_from_camera.linear().isApprox(R, 1e-9));
  write_text(dir / "bad.tum", "a 1 2 3\n");
  EXPECT_NE(error_of([&] { read_image_poses(dir / "bad.tum"); }).find("bad.tum:1:"), std::string::npos);
}

// ---- bad input -------------------------------------------------------------------------------------

TEST(BadInput, ClearMessagesNamingTheFile) {
  TempDir dir;
  fs::create_directories(dir / "imgs");
  fs::copy_file(kCeiling + "/database/430_db_photo.jpg", dir / "imgs/good.jpg");
  {
    std::ifstream in(kCeiling + "/database/470_db_photo.jpg", std::ios::binary);
    std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    write_text(dir / "imgs/cut.jpg", bytes.substr(0, bytes.size() / 2));
    write_text(dir / "imgs/junk.jpg", "this is not an image");
  }
  write_text(dir / "missing.csv", "image,room\ngood.jpg,430\nnone.jpg,470\n");
  EXPECT_NE(error_of([&] {
              read_reference_images(dir / "imgs", dir / "missing.csv");
            }).find("missing.csv:3: image 'none.jpg' not found"),
            std::string::npos);
  write_text(dir / "dup.csv", "good.jpg,430\ngood.jpg,470\n");
  EXPECT_NE(error_of([&] {
              read_reference_images(dir / "imgs", dir / "dup.csv");
            }).find("dup.csv:2: duplicate image id 'good.jpg' (first on line 1)"),
            std::string::npos);
  write_text(dir / "bad.csv", "good.jpg;430\n");
  EXPECT_NE(
      error_of([&] { read_reference_images(dir / "imgs", dir / "bad.csv"); }).find("bad.csv:1: expected 'image,room'"),
      std::string::npos);

  ImageDbOptions o;
  o.vocabulary.k = 8;
  write_text(dir / "good.csv", "good.jpg,430\n");
  write_text(dir / "cut.csv", "cut.jpg,470\n");
  const std::string cut =
      error_of([&] { build_image_database(read_reference_images(dir / "imgs", dir / "cut.csv"), nullptr, o); });
  EXPECT_NE(cut.find("cut.jpg: truncated"), std::string::npos) << cut;
  write_text(dir / "junk.csv", "junk.jpg,470\n");
  const std::string junk =
      error_of([&] { build_image_database(read_reference_images(dir / "imgs", dir / "junk.csv"), nullptr, o); });
  EXPECT_NE(junk.find("junk.jpg: cannot read the image"), std::string::npos) << junk;
  const std::vector<ReferenceImage> dups = {{"x", dir / "imgs/good.jpg", "1", {}, {}, {}},
                                            {"x", dir / "imgs/good.jpg", "2", {}, {}, {}}};
  EXPECT_NE(error_of([&] { build_image_database(dups, nullptr, o); }).find("duplicate image id 'x'"),
            std::string::npos);

  write_text(dir / "other.tum", "1305031102.175 1 2 3 0 0 0 1\n");
  EXPECT_NE(error_of([&] {
              read_reference_images(dir / "imgs", dir / "good.csv", dir / "other.tum");
            }).find("other.tum: no pose names an image"),
            std::string::npos);

  // Missing EXIF where intrinsics are needed: a posed PNG (no EXIF) to be labelled against a model.
  model::Building ceiling;
  test::add_floor_z(ceiling, 3.0, -20, 20, -20, 20, model::ObjectClass::CeilingSurface);
  write_png(dir / "imgs/noexif.png", read_gray_image(kRedwood + "/color/00001.jpg"));
  ReferenceImage posed{"noexif.png", dir / "imgs/noexif.png", "R", Eigen::Isometry3d::Identity(), {}, {}};
  const std::string exif = error_of([&] { build_image_database({posed}, &ceiling, o); });
  EXPECT_NE(exif.find("noexif.png: posed image to label (model or depth given) without intrinsics"), std::string::npos)
      << exif;

  // A database from another schema version, with other parameters, or no database at all.
  const std::string db_path = dir / "db.sqlite";
  write_image_database(db_path,
                       build_image_database(read_reference_images(dir / "imgs", dir / "good.csv"), nullptr, o));
  FeatureOptions other;
  other.type = FeatureType::Orb;
  const std::string params = error_of([&] { read_image_database(db_path, &other); });
  EXPECT_NE(params.find("db.sqlite: built with other feature parameters"), std::string::npos) << params;
  EXPECT_NO_THROW(read_image_database(db_path, &o.features));
  sqlite3* h = nullptr;
  ASSERT_EQ(sqlite3_open(db_path.c_str(), &h), SQLITE_OK);
  ASSERT_EQ(sqlite3_exec(h, "UPDATE meta SET value = '2' WHERE key = 'schema_version'", nullptr, nullptr, nullptr),
            SQLITE_OK);
  sqlite3_close(h);
  const std::string version = error_of([&] { read_image_database(db_path); });
  EXPECT_NE(version.find("db.sqlite: image database schema version 2, this bimloc reads version 1"), std::string::npos)
      << version;
  const std::string not_db = error_of([&] { read_image_database(dir / "imgs/junk.jpg"); });
  EXPECT_NE(not_db.find("junk.jpg: not a bimloc image database"), std::string::npos) << not_db;
  EXPECT_NE(error_of([&] { read_image_database(dir / "none.sqlite"); }).find("none.sqlite: image database not found"),
            std::string::npos);
  // A failed build writes nothing.
  EXPECT_FALSE(fs::exists(dir / "never.sqlite"));
}

// ---- real ceiling photos ---------------------------------------------------------------------------

TEST(Ceiling, EachUserPhotoRetrievesItsRoom) {
  ASSERT_TRUE(fs::is_directory(kCeiling)) << kCeiling << " missing";
  TempDir dir;
  write_text(dir / "labels.csv", "image,room\n430_db_photo.jpg,430\n470_db_photo.jpg,470\n");
  const auto refs = read_reference_images(kCeiling + "/database", dir / "labels.csv");
  const ImageDatabase db = build_image_database(refs, nullptr, ImageDbOptions{});
  // The reduced JPEG decode keeps the orientation and the full size of the full decode.
  for (std::size_t i = 0; i < 2; ++i) {
    const core::GrayImage full = read_gray_image(refs[i].path);
    EXPECT_EQ(db.images[i].full_width, full.width);
    EXPECT_EQ(db.images[i].full_height, full.height);
    const WorkingImage w = read_working_image(refs[i].path, 1'000'000);
    EXPECT_EQ(w.image.width, full.width / 2);
    EXPECT_EQ(w.image.height, full.height / 2);
  }
  for (const char* name : {"430_user_photo.jpg", "430_user1_photo.jpg", "470_user_photo.jpg", "470_user1_photo.jpg"}) {
    SCOPED_TRACE(name);
    const QueryResult r =
        query_image_database(db, read_working_image(kCeiling + "/user/" + name, 1'000'000).image, std::nullopt);
    ASSERT_EQ(r.status, core::Status::ok) << r.reason;
    EXPECT_EQ(r.room, std::string(name).substr(0, 3));
    std::printf("%s: room %s confidence %.2f inliers %d (%s) / %d\n", name, r.room.c_str(), r.confidence,
                r.top[0].inliers, r.top[0].model, r.top.size() > 1 ? r.top[1].inliers : -1);
  }
}

// ---- Redwood RGB-D poses -------------------------------------------------------------------------

// Median |z predicted − z measured| when frame a's depth is moved into frame b with the log's poses.
double reprojection_residual_m(const std::vector<NamedPose>& log, int a, int b) {
  int w = 0, h = 0, w2 = 0, h2 = 0;
  auto depth = [](int i) {
    char n[32];
    std::snprintf(n, sizeof n, "/depth/%05d.png", i);
    return kRedwood + n;
  };
  const auto da = read_png16(depth(a), w, h), db = read_png16(depth(b), w2, h2);
  const Eigen::Isometry3d b_from_a = log[static_cast<std::size_t>(b)].building_from_camera.inverse() *
                                     log[static_cast<std::size_t>(a)].building_from_camera;
  std::vector<double> res;
  for (int v = 0; v < h; v += 4)
    for (int u = 0; u < w; u += 4) {
      const double z = da[static_cast<std::size_t>(v * w + u)] * 1e-3;
      if (z <= 0) continue;
      const Eigen::Vector3d p = b_from_a * Eigen::Vector3d((u - 319.5) / 525 * z, (v - 239.5) / 525 * z, z);
      const int ub = static_cast<int>(std::lround(525 * p.x() / p.z() + 319.5)),
                vb = static_cast<int>(std::lround(525 * p.y() / p.z() + 239.5));
      if (ub < 0 || vb < 0 || ub >= w2 || vb >= h2) continue;
      const double zb = db[static_cast<std::size_t>(vb * w2 + ub)] * 1e-3;
      if (zb > 0) res.push_back(std::abs(zb - p.z()));
    }
  std::nth_element(res.begin(), res.begin() + static_cast<long>(res.size() / 2), res.end());
  return res[res.size() / 2];
}

double angle_deg(const Eigen::Matrix3d& a, const Eigen::Matrix3d& b) {
  return core::deg_from_rad(Eigen::AngleAxisd(a.transpose() * b).angle());
}

TEST(Redwood, PosesOfHeldOutFramesFromDepthLabelledDatabase) {
  ASSERT_TRUE(fs::is_directory(kRedwood)) << kRedwood << " missing";
  const auto odo = read_image_poses(kRedwood + "/odometry.log");
  const auto traj = read_image_poses(kRedwood + "/trajectory.log");
  ASSERT_EQ(odo.size(), 5u);
  ASSERT_EQ(traj.size(), 5u);
  // Which log agrees with the depth: reproject frame 0's depth into frame 4 (the widest baseline).
  double r_odo = 0, r_traj = 0, r_none = 0;
  for (auto [a, b] : {std::pair{0, 4}, {4, 0}, {0, 2}, {2, 4}, {1, 3}, {0, 3}, {1, 4}}) {
    const double o = reprojection_residual_m(odo, a, b), t = reprojection_residual_m(traj, a, b);
    const double n = reprojection_residual_m(std::vector<NamedPose>(5), a, b);  // no motion at all
    std::printf("depth reprojection %d->%d: odometry.log %.5f m, trajectory.log %.5f m, identity %.5f m\n", a, b, o, t,
                n);
    r_odo += o, r_traj += t, r_none += n;
  }
  // Both logs explain the depth to its noise (~5 mm median); trajectory.log (ICL-NUIM's rendering
  // poses, in its own world frame) agrees slightly better on the summed residual than odometry.log
  // (an estimate starting at a chosen identity frame), so it is the truth here.
  EXPECT_LT(r_traj, r_odo);
  EXPECT_LT(r_traj, 0.3 * r_none);  // and it explains the motion
  const auto& truth = traj;

  TempDir dir;
  write_text(dir / "labels.csv", "00000.jpg,living\n00004.jpg,living\n");
  write_text(dir / "cam.json", R"({"width": 640, "height": 480, "fx": 525, "fy": 525, "cx": 319.5, "cy": 239.5})");
  std::ostringstream tum;
  for (int i : {0, 4}) {
    const Eigen::Isometry3d& T = truth[static_cast<std::size_t>(i)].building_from_camera;
    const Eigen::Quaterniond q(T.linear());
    tum << i << " " << T.translation().x() << " " << T.translation().y() << " " << T.translation().z() << " " << q.x()
        << " " << q.y() << " " << q.z() << " " << q.w() << "\n";
  }
  char buf[64];
  write_text(dir / "poses.tum", tum.str());
  const auto refs = read_reference_images(kRedwood + "/color", dir / "labels.csv", dir / "poses.tum", dir / "cam.json",
                                          kRedwood + "/depth");
  ASSERT_TRUE(refs[0].building_from_camera && refs[1].building_from_camera && !refs[1].depth_path.empty());
  BuildStats st;
  const ImageDatabase db = build_image_database(refs, nullptr, ImageDbOptions{}, &st);
  EXPECT_GT(st.points_depth, 500);
  const core::PinholeCamera cam = core::read_camera_json(dir / "cam.json");
  int within_target = 0;
  for (int i : {1, 2, 3}) {
    std::snprintf(buf, sizeof buf, "/color/%05d.jpg", i);
    const QueryResult r = query_image_database(db, read_gray_image(kRedwood + buf), cam);
    ASSERT_EQ(r.status, core::Status::ok) << r.reason;
    ASSERT_TRUE(r.has_pose) << r.reason;
    const Eigen::Isometry3d& T = truth[static_cast<std::size_t>(i)].building_from_camera;
    const double et = (r.building_from_camera.translation() - T.translation()).norm();
    const double er = angle_deg(r.building_from_camera.linear(), T.linear());
    // Nearest database frame: what "the pose of the best reference image" would score.
    double dt = 1e9, dr = 1e9;
    for (int k : {0, 4}) {
      dt = std::min(dt,
                    (truth[static_cast<std::size_t>(k)].building_from_camera.translation() - T.translation()).norm());
      dr = std::min(dr, angle_deg(truth[static_cast<std::size_t>(k)].building_from_camera.linear(), T.linear()));
    }
    std::printf("frame %d: error %.4f m %.3f deg (nearest reference %.4f m %.3f deg), %d/%d PnP inliers, rms %.2f px\n",
                i, et, er, dt, dr, r.pnp_inliers, r.pnp_correspondences, r.pnp_rms_px);
    within_target += (et <= 0.25 && er <= 2.0) ? 1 : 0;
    // Better than handing back the nearest reference pose: PnP must have measured the motion.
    EXPECT_LT(et, 0.5 * dt);
    EXPECT_LT(er, 0.5 * dr + 0.1);
  }
  EXPECT_EQ(within_target, 3);  // pose target: ≤ 0.25 m / 2° for ≥ 50 %

  // A prior disc that holds reference frame 0 but not where frame 2 was taken: the room is still
  // found (frame 0 is a candidate), the pose, outside the disc, is not an answer.
  const Eigen::Vector2d p0 = truth[0].building_from_camera.translation().head<2>();
  const Eigen::Vector2d p2 = truth[2].building_from_camera.translation().head<2>();
  const double apart = (p0 - p2).norm();
  ASSERT_GT(apart, 0.02);
  QueryOptions qo;
  const double radius = 0.5;
  qo.prior = AreaPrior{p0 + (p0 - p2) / apart * (radius - 0.5 * apart), radius};
  const QueryResult r = query_image_database(db, read_gray_image(kRedwood + "/color/00002.jpg"), cam, qo);
  EXPECT_EQ(r.status, core::Status::ok) << r.reason;
  EXPECT_FALSE(r.has_pose);
  EXPECT_NE(r.reason.find("outside"), std::string::npos) << r.reason;
}

}  // namespace
}  // namespace bimloc::survey
