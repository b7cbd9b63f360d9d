// Reference-image inputs (labels, poses) and the SQLite image database.
//
// Schema (version 1; blobs little-endian, as written by x86-64 / ARM64):
//   meta(key TEXT PRIMARY KEY, value TEXT)       format = bimloc-image-db, schema_version, features,
//                                                vocabulary_options, db_options (JSON), frame_srs_name,
//                                                frame_origin_in_crs, provenance (JSON)
//   vocabulary(id = 0, k, dim, centers BLOB)     float32 k × dim
//   images(id, name UNIQUE, room, full_width, full_height, width, height, scale,
//          fx fy cx cy k1 k2 p1 p2 k3 (NULL: no camera; working resolution),
//          tx ty tz qx qy qz qw (NULL: no pose; building_from_camera))
//   keypoints(image_id, count, data BLOB)        float32 × 4 per keypoint: x y (working px) size angle
//   descriptors(image_id, count, bytes, data BLOB)  uint8 count × bytes
//   points3d(image_id, count, xyz BLOB, class BLOB)  float32 × 3 (NaN: none, building frame), int8
//   vlad(image_id, dim, data BLOB)               float32
// The file is built in memory in one transaction, serialised (sqlite3_serialize) and written through
// write_file_atomic, so an interrupted build leaves no half-written database.
#include <nlohmann/json.hpp>
#include <sqlite3.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <sstream>
#include <stdexcept>

#include "bimloc/core/atomic_file.h"
#include "bimloc/core/camera.h"
#include "bimloc/core/limits.h"
#include "bimloc/core/text.h"
#include "bimloc/survey/images/images.h"

namespace bimloc::survey {

namespace fs = std::filesystem;
using nlohmann::json;

// ---- labels and poses ------------------------------------------------------------------------------

namespace {

std::string trim(std::string_view s) { return std::string(core::trim(s)); }

std::vector<std::string> tokens(const std::string& line) {
  std::istringstream ss(line);
  std::vector<std::string> out;
  for (std::string t; ss >> t;) out.push_back(t);
  return out;
}

double number(const std::string& s, const std::string& where) {
  double v = 0;
  if (!core::parse_number(s, v)) throw std::runtime_error(where + ": '" + s + "' is not a number");
  return v;
}

bool all_digits(const std::string& s) {
  return !s.empty() &&
         std::all_of(s.begin(), s.end(), [](char c) { return std::isdigit(static_cast<unsigned char>(c)); });
}

Eigen::Isometry3d from_tq(const Eigen::Vector3d& t, const Eigen::Quaterniond& q, const std::string& where) {
  if (!(q.norm() > 1e-9)) throw std::runtime_error(where + ": zero quaternion");
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = q.normalized().toRotationMatrix();
  T.translation() = t;
  return T;
}

}  // namespace

std::vector<NamedPose> read_image_poses(const std::string& path) {
  core::require_regular_file(path);
  std::ifstream in(path);
  if (!in) throw std::runtime_error(path + ": cannot open the pose file");
  std::vector<std::string> lines;
  int line_number = 0;
  for (std::string l; core::next_line(in, l, line_number);) lines.push_back(l);
  std::vector<NamedPose> out;
  const std::string ext = fs::path(path).extension().string();
  const bool colmap =
      fs::path(path).filename() == "images.txt" || std::any_of(lines.begin(), lines.end(), [](const std::string& l) {
        return l.rfind("# Image list with two lines of data per image", 0) == 0;
      });
  if (ext == ".log") {
    // Redwood / Open3D trajectory: "i j n" then 4 rows of a camera-to-world matrix (optical frame).
    std::size_t i = 0;
    auto next = [&]() -> std::pair<std::size_t, std::vector<std::string>> {
      while (i < lines.size() && trim(lines[i]).empty()) ++i;
      if (i >= lines.size()) return {0, {}};
      ++i;
      return {i, tokens(lines[i - 1])};
    };
    for (;;) {
      auto [ln, head] = next();
      if (head.empty()) break;
      const std::string where = path + ":" + std::to_string(ln);
      if (head.size() != 3) throw std::runtime_error(where + ": expected 'i j n' (Redwood .log)");
      Eigen::Matrix4d M;
      for (int r = 0; r < 4; ++r) {
        auto [lr, row] = next();
        const std::string w = path + ":" + std::to_string(lr);
        if (row.size() != 4) throw std::runtime_error(w + ": expected 4 numbers of the 4x4 matrix");
        for (int c = 0; c < 4; ++c) M(r, c) = number(row[static_cast<std::size_t>(c)], w);
      }
      NamedPose p;
      p.id = std::to_string(static_cast<long long>(number(head[0], where)));
      Eigen::Matrix3d R = M.topLeftCorner<3, 3>();
      if (std::abs(R.determinant() - 1) > 1e-3 || !(R.transpose() * R).isIdentity(1e-3))
        throw std::runtime_error(where + ": the matrix is not a rigid transform");
      p.building_from_camera.linear() = Eigen::Quaterniond(R).normalized().toRotationMatrix();
      p.building_from_camera.translation() = M.topRightCorner<3, 1>();
      out.push_back(p);
    }
    return out;
  }
  bool expect_points = false;
  for (std::size_t n = 0; n < lines.size(); ++n) {
    const std::string l = trim(lines[n]);
    const std::string where = path + ":" + std::to_string(n + 1);
    if (colmap) {
      if (!l.empty() && l[0] == '#') continue;
      if (expect_points) {  // the POINTS2D line of the image above (may be empty)
        expect_points = false;
        continue;
      }
      if (l.empty()) continue;
      // IMAGE_ID QW QX QY QZ TX TY TZ CAMERA_ID NAME: camera_from_world (COLMAP's convention).
      const auto t = tokens(l);
      if (t.size() < 10)
        throw std::runtime_error(where +
                                 ": expected 'IMAGE_ID QW QX QY QZ TX TY TZ CAMERA_ID NAME' (COLMAP images.txt)");
      const Eigen::Quaterniond q(number(t[1], where), number(t[2], where), number(t[3], where), number(t[4], where));
      const Eigen::Vector3d tr(number(t[5], where), number(t[6], where), number(t[7], where));
      NamedPose p;
      p.id = t[9];
      p.building_from_camera = from_tq(tr, q, where).inverse();
      out.push_back(p);
      expect_points = true;
      continue;
    }
    if (l.empty() || l[0] == '#') continue;
    const auto t = tokens(l);
    if (t.size() != 8)
      throw std::runtime_error(where + ": expected 'id tx ty tz qx qy qz qw' (TUM), got " + std::to_string(t.size()) +
                               " fields");
    const Eigen::Vector3d tr(number(t[1], where), number(t[2], where), number(t[3], where));
    const Eigen::Quaterniond q(number(t[7], where), number(t[4], where), number(t[5], where), number(t[6], where));
    NamedPose p;
    p.id = t[0];
    p.building_from_camera = from_tq(tr, q, where);
    out.push_back(p);
  }
  return out;
}

std::vector<ReferenceImage> read_reference_images(const std::string& image_dir, const std::string& labels_csv,
                                                  const std::string& poses_path, const std::string& camera_path,
                                                  const std::string& depth_dir) {
  core::require_regular_file(labels_csv);
  std::ifstream in(labels_csv);
  if (!in) throw std::runtime_error(labels_csv + ": cannot open the label file");
  std::vector<ReferenceImage> out;
  std::map<std::string, std::size_t> line_of;
  std::string line;
  for (int n = 0; core::next_line(in, line, n);) {
    const std::string l = trim(line);
    const std::string where = labels_csv + ":" + std::to_string(n);
    if (l.empty() || l[0] == '#') continue;
    const std::size_t comma = l.find(',');
    if (comma == std::string::npos || l.find(',', comma + 1) != std::string::npos)
      throw std::runtime_error(where + ": expected 'image,room'");
    ReferenceImage r;
    r.name = trim(l.substr(0, comma));
    r.room = trim(l.substr(comma + 1));
    if (out.empty() && line_of.empty() && r.name == "image" && r.room == "room") {
      line_of[""] = n;  // header
      continue;
    }
    if (r.name.empty() || r.room.empty()) throw std::runtime_error(where + ": empty image name or room");
    if (auto it = line_of.find(r.name); it != line_of.end())
      throw std::runtime_error(where + ": duplicate image id '" + r.name + "' (first on line " +
                               std::to_string(it->second) + ")");
    line_of[r.name] = n;
    r.path = (fs::path(image_dir) / r.name).string();
    if (!fs::is_regular_file(r.path))
      throw std::runtime_error(where + ": image '" + r.name + "' not found in " + image_dir);
    out.push_back(r);
  }
  if (out.empty()) throw std::runtime_error(labels_csv + ": no image listed");
  if (!poses_path.empty()) {
    std::map<std::string, std::size_t> by_key;  // name, stem, numeric stem → image
    for (std::size_t i = 0; i < out.size(); ++i) {
      const std::string stem = fs::path(out[i].name).stem().string();
      by_key.emplace(out[i].name, i);
      by_key.emplace(stem, i);
      if (std::uint64_t n = 0; all_digits(stem) && core::parse_number(stem, n)) by_key.emplace(std::to_string(n), i);
    }
    std::map<std::size_t, std::string> seen;
    for (const NamedPose& p : read_image_poses(poses_path)) {
      auto it = by_key.find(p.id);
      if (std::uint64_t n = 0; it == by_key.end() && all_digits(p.id) && core::parse_number(p.id, n))
        it = by_key.find(std::to_string(n));
      if (it == by_key.end()) {
        // A numeric TUM timestamp such as 3.000000 names frame 3.
        double v = -1;
        if (core::parse_number(p.id, v) && v >= 0 && v == std::floor(v) && v < 1e12)
          it = by_key.find(std::to_string(static_cast<long long>(v)));
      }
      if (it == by_key.end()) continue;  // a trajectory may cover more frames than the database uses
      if (seen.count(it->second))
        throw std::runtime_error(poses_path + ": two poses for image '" + out[it->second].name + "' ('" +
                                 seen[it->second] + "' and '" + p.id + "')");
      seen[it->second] = p.id;
      out[it->second].building_from_camera = p.building_from_camera;
    }
    if (seen.empty())
      throw std::runtime_error(poses_path + ": no pose names an image of " + labels_csv +
                               " (ids match a file name, its stem, or its number: '3' or '00003' for 00003.jpg)");
  }
  if (!camera_path.empty()) {
    const core::PinholeCamera c = core::read_camera_json(camera_path);
    for (ReferenceImage& r : out) r.camera = c;
  }
  if (!depth_dir.empty()) {
    if (!fs::is_directory(depth_dir)) throw std::runtime_error(depth_dir + ": depth directory not found");
    for (ReferenceImage& r : out) {
      const fs::path d = fs::path(depth_dir) / (fs::path(r.name).stem().string() + ".png");
      if (fs::is_regular_file(d)) r.depth_path = d.string();
    }
  }
  return out;
}

// ---- SQLite ------------------------------------------------------------------------------------------

namespace {

struct Db {
  sqlite3* db = nullptr;
  std::string name;
  ~Db() {
    if (db) sqlite3_close(db);
  }
  [[noreturn]] void fail(const std::string& what) const {
    throw std::runtime_error(name + ": " + what + (db ? std::string(" (") + sqlite3_errmsg(db) + ")" : std::string()));
  }
  void exec(const char* sql) const {
    char* err = nullptr;
    if (sqlite3_exec(db, sql, nullptr, nullptr, &err) != SQLITE_OK) {
      const std::string m = err ? err : "?";
      sqlite3_free(err);
      throw std::runtime_error(name + ": SQLite: " + m);
    }
  }
};

struct Stmt {
  sqlite3_stmt* s = nullptr;
  const Db& db;
  Stmt(const Db& d, const char* sql) : db(d) {
    if (sqlite3_prepare_v2(d.db, sql, -1, &s, nullptr) != SQLITE_OK)
      d.fail(std::string("cannot prepare '") + sql + "'");
  }
  ~Stmt() { sqlite3_finalize(s); }
  Stmt& text(int i, const std::string& v) {
    sqlite3_bind_text(s, i, v.c_str(), static_cast<int>(v.size()), SQLITE_TRANSIENT);
    return *this;
  }
  Stmt& integer(int i, long long v) {
    sqlite3_bind_int64(s, i, v);
    return *this;
  }
  Stmt& real(int i, double v) {
    sqlite3_bind_double(s, i, v);
    return *this;
  }
  Stmt& null(int i) {
    sqlite3_bind_null(s, i);
    return *this;
  }
  Stmt& blob(int i, const void* p, std::size_t n) {
    sqlite3_bind_blob64(s, i, n ? p : "", n, SQLITE_STATIC);
    return *this;
  }
  void run() {
    if (sqlite3_step(s) != SQLITE_DONE) db.fail("write failed");
    sqlite3_reset(s);
    sqlite3_clear_bindings(s);
  }
  bool row() {
    const int rc = sqlite3_step(s);
    if (rc == SQLITE_ROW) return true;
    if (rc != SQLITE_DONE) db.fail("read failed");
    return false;
  }
  bool is_null(int c) const { return sqlite3_column_type(s, c) == SQLITE_NULL; }
  long long col_int(int c) const { return sqlite3_column_int64(s, c); }
  double col_real(int c) const { return sqlite3_column_double(s, c); }
  std::string col_text(int c) const {
    const unsigned char* t = sqlite3_column_text(s, c);
    return t ? std::string(reinterpret_cast<const char*>(t), static_cast<std::size_t>(sqlite3_column_bytes(s, c)))
             : std::string();
  }
  // A blob of `count` records of `per_record` T each. The declared count comes from the database: it
  // is checked against the blob's size by division, so that no product of a lying count can wrap.
  template <class T>
  std::vector<T> col_blob(int c, std::int64_t count, const std::string& what, std::size_t per_record = 1) const {
    const std::size_t bytes = static_cast<std::size_t>(sqlite3_column_bytes(s, c));
    const std::size_t record_bytes = sizeof(T) * per_record;
    if (record_bytes == 0 || count < 0 || bytes % record_bytes != 0 ||
        bytes / record_bytes != static_cast<std::uint64_t>(count))
      db.fail(what + ": blob of " + std::to_string(bytes) + " bytes does not hold the " + std::to_string(count) +
              " records of " + std::to_string(record_bytes) + " bytes the row declares");
    const std::size_t expected_count = bytes / sizeof(T);
    std::vector<T> v(expected_count);
    if (bytes) std::memcpy(static_cast<void*>(v.data()), sqlite3_column_blob(s, c), bytes);
    return v;
  }
};

json features_json(const FeatureOptions& f) {
  return {{"type", to_string(f.type)},
          {"working_max_pixels", f.working_max_pixels},
          {"max_features", f.max_features},
          {"fast_threshold", f.fast_threshold},
          {"fast_size_px", f.fast_size_px},
          {"root_sift", f.root_sift},
          {"salient_fraction", f.salient_fraction},
          {"slic_region_px", f.slic_region_px}};
}

// A whole number of a build parameter (an int; a float or an out-of-range value is refused).
int whole(const json& j, const char* key) {
  const json& v = j.at(key);
  if (!v.is_number_integer() || v.get<std::int64_t>() < 0 || v.get<std::int64_t>() > (std::int64_t{1} << 30))
    throw std::runtime_error(std::string("'") + key + "' must be a whole number from 0 to 2^30");
  return static_cast<int>(v.get<std::int64_t>());
}

FeatureOptions features_from_json(const json& j) {
  FeatureOptions f;
  const auto t = feature_type_from_string(j.at("type").get<std::string>());
  if (!t) throw std::runtime_error("unknown feature type '" + j.at("type").get<std::string>() + "'");
  f.type = *t;
  f.working_max_pixels = whole(j, "working_max_pixels");
  f.max_features = whole(j, "max_features");
  f.fast_threshold = whole(j, "fast_threshold");
  f.fast_size_px = j.at("fast_size_px").get<double>();
  f.root_sift = j.at("root_sift").get<bool>();
  f.salient_fraction = j.at("salient_fraction").get<double>();
  f.slic_region_px = whole(j, "slic_region_px");
  f.check();
  return f;
}

int expected_descriptor_bytes(FeatureType t) {
  switch (t) {
    case FeatureType::FastSift:
    case FeatureType::Sift: return 128;
    case FeatureType::Orb: return 32;
    case FeatureType::Akaze: return 61;
  }
  return 0;
}

}  // namespace

void write_image_database(const std::string& path, const ImageDatabase& idb) {
  Db d;
  d.name = path;
  if (sqlite3_open_v2(":memory:", &d.db, SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE, nullptr) != SQLITE_OK)
    d.fail("cannot create an SQLite database in memory");
  d.exec("BEGIN");
  d.exec(
      "CREATE TABLE meta(key TEXT PRIMARY KEY, value TEXT NOT NULL);"
      "CREATE TABLE vocabulary(id INTEGER PRIMARY KEY CHECK(id = 0), k INTEGER NOT NULL, dim INTEGER NOT NULL, centers "
      "BLOB NOT NULL);"
      "CREATE TABLE images(id INTEGER PRIMARY KEY, name TEXT NOT NULL UNIQUE, room TEXT NOT NULL,"
      " full_width INTEGER NOT NULL, full_height INTEGER NOT NULL, width INTEGER NOT NULL, height INTEGER NOT NULL, "
      "scale REAL NOT NULL,"
      " fx REAL, fy REAL, cx REAL, cy REAL, k1 REAL, k2 REAL, p1 REAL, p2 REAL, k3 REAL,"
      " tx REAL, ty REAL, tz REAL, qx REAL, qy REAL, qz REAL, qw REAL);"
      "CREATE TABLE keypoints(image_id INTEGER PRIMARY KEY REFERENCES images(id), count INTEGER NOT NULL, data BLOB "
      "NOT NULL);"
      "CREATE TABLE descriptors(image_id INTEGER PRIMARY KEY REFERENCES images(id), count INTEGER NOT NULL, bytes "
      "INTEGER NOT NULL, data BLOB NOT NULL);"
      "CREATE TABLE points3d(image_id INTEGER PRIMARY KEY REFERENCES images(id), count INTEGER NOT NULL, xyz BLOB NOT "
      "NULL, class BLOB NOT NULL);"
      "CREATE TABLE vlad(image_id INTEGER PRIMARY KEY REFERENCES images(id), dim INTEGER NOT NULL, data BLOB NOT "
      "NULL);");
  {
    Stmt m(d, "INSERT INTO meta(key, value) VALUES(?, ?)");
    const ImageDbOptions& o = idb.options;
    const json vo = {{"k", o.vocabulary.k},
                     {"max_training", o.vocabulary.max_training},
                     {"iterations", o.vocabulary.iterations},
                     {"seed", o.vocabulary.seed}};
    const json dbo = {{"depth_unit_m", o.depth_unit_m}, {"max_depth_m", o.max_depth_m}, {"max_ray_m", o.max_ray_m}};
    const std::pair<const char*, std::string> rows[] = {
        {"format", "bimloc-image-db"},
        {"schema_version", std::to_string(idb.schema_version)},
        {"features", features_json(o.features).dump()},
        {"vocabulary_options", vo.dump()},
        {"db_options", dbo.dump()},
        {"frame_srs_name", idb.frame_srs_name},
        {"frame_origin_in_crs",
         json{idb.frame_origin_in_crs.x(), idb.frame_origin_in_crs.y(), idb.frame_origin_in_crs.z()}.dump()},
        {"provenance", idb.provenance.empty() ? std::string("{}") : idb.provenance}};
    for (const auto& [k, v] : rows) m.text(1, k).text(2, v).run();
  }
  Stmt(d, "INSERT INTO vocabulary(id, k, dim, centers) VALUES(0, ?, ?, ?)")
      .integer(1, idb.vocabulary.k)
      .integer(2, idb.vocabulary.dim)
      .blob(3, idb.vocabulary.centers.data(), idb.vocabulary.centers.size() * sizeof(float))
      .run();
  Stmt im(d,
          "INSERT INTO images(id, name, room, full_width, full_height, width, height, scale, fx, fy, cx, cy, k1, k2, "
          "p1, p2, k3,"
          " tx, ty, tz, qx, qy, qz, qw) VALUES(?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?)");
  Stmt kp(d, "INSERT INTO keypoints(image_id, count, data) VALUES(?, ?, ?)");
  Stmt de(d, "INSERT INTO descriptors(image_id, count, bytes, data) VALUES(?, ?, ?, ?)");
  Stmt pt(d, "INSERT INTO points3d(image_id, count, xyz, class) VALUES(?, ?, ?, ?)");
  Stmt vl(d, "INSERT INTO vlad(image_id, dim, data) VALUES(?, ?, ?)");
  for (std::size_t i = 0; i < idb.images.size(); ++i) {
    const ImageRecord& r = idb.images[i];
    const ImageFeatures& f = r.features;
    const long long id = static_cast<long long>(i);
    im.integer(1, id).text(2, r.name).text(3, r.room).integer(4, r.full_width).integer(5, r.full_height);
    im.integer(6, f.width).integer(7, f.height).real(8, f.scale);
    if (r.camera) {
      const core::PinholeCamera& c = *r.camera;
      const double v[] = {c.fx, c.fy, c.cx, c.cy, c.k1, c.k2, c.p1, c.p2, c.k3};
      for (int k = 0; k < 9; ++k) im.real(9 + k, v[k]);
    } else {
      for (int k = 0; k < 9; ++k) im.null(9 + k);
    }
    if (r.building_from_camera) {
      const Eigen::Vector3d t = r.building_from_camera->translation();
      const Eigen::Quaterniond q(r.building_from_camera->linear());
      const double v[] = {t.x(), t.y(), t.z(), q.x(), q.y(), q.z(), q.w()};
      for (int k = 0; k < 7; ++k) im.real(18 + k, v[k]);
    } else {
      for (int k = 0; k < 7; ++k) im.null(18 + k);
    }
    im.run();
    std::vector<float> k4;
    k4.reserve(4 * f.size());
    for (std::size_t j = 0; j < f.size(); ++j)
      k4.insert(k4.end(), {f.keypoints_px[j].x(), f.keypoints_px[j].y(), f.sizes_px[j], f.angles_deg[j]});
    kp.integer(1, id).integer(2, static_cast<long long>(f.size())).blob(3, k4.data(), k4.size() * sizeof(float)).run();
    de.integer(1, id)
        .integer(2, static_cast<long long>(f.size()))
        .integer(3, f.descriptor_bytes)
        .blob(4, f.descriptors.data(), f.descriptors.size())
        .run();
    if (!r.points_in_building.empty()) {
      pt.integer(1, id)
          .integer(2, static_cast<long long>(r.points_in_building.size()))
          .blob(3, r.points_in_building.data(), r.points_in_building.size() * sizeof(Eigen::Vector3f))
          .blob(4, r.classes.data(), r.classes.size())
          .run();
    }
    vl.integer(1, id)
        .integer(2, static_cast<long long>(r.vlad.size()))
        .blob(3, r.vlad.data(), r.vlad.size() * sizeof(float))
        .run();
  }
  d.exec("COMMIT");
  sqlite3_int64 size = 0;
  unsigned char* bytes = sqlite3_serialize(d.db, "main", &size, 0);
  if (!bytes) d.fail("cannot serialise the database");
  std::unique_ptr<unsigned char, void (*)(void*)> hold(bytes, sqlite3_free);
  core::write_file_atomic(path, std::string_view(reinterpret_cast<const char*>(bytes), static_cast<std::size_t>(size)));
}

ImageDatabase read_image_database(const std::string& path, const FeatureOptions* expected) {
  if (!fs::is_regular_file(path)) throw std::runtime_error(path + ": image database not found");
  Db d;
  d.name = path;
  if (sqlite3_open_v2(path.c_str(), &d.db, SQLITE_OPEN_READONLY, nullptr) != SQLITE_OK)
    d.fail("cannot open the image database");
  std::map<std::string, std::string> meta;
  {
    sqlite3_stmt* s = nullptr;
    if (sqlite3_prepare_v2(d.db, "SELECT key, value FROM meta", -1, &s, nullptr) != SQLITE_OK) {
      sqlite3_finalize(s);
      throw std::runtime_error(path + ": not a bimloc image database (" + sqlite3_errmsg(d.db) + ")");
    }
    while (sqlite3_step(s) == SQLITE_ROW) {
      const unsigned char* k = sqlite3_column_text(s, 0);
      const unsigned char* v = sqlite3_column_text(s, 1);
      meta[k ? reinterpret_cast<const char*>(k) : ""] = v ? reinterpret_cast<const char*>(v) : "";
    }
    sqlite3_finalize(s);
  }
  if (meta["format"] != "bimloc-image-db")
    throw std::runtime_error(path + ": not a bimloc image database (meta.format missing)");
  ImageDatabase idb;
  if (const auto v = meta.find("schema_version"); v == meta.end() || !core::parse_number(v->second, idb.schema_version))
    throw std::runtime_error(path + ": meta.schema_version missing or not a number");
  if (idb.schema_version != kImageDbSchemaVersion)
    throw std::runtime_error(path + ": image database schema version " + std::to_string(idb.schema_version) +
                             ", this bimloc reads version " + std::to_string(kImageDbSchemaVersion) +
                             ": rebuild it with `bimloc images build`");
  auto required = [&](const char* key) -> const std::string& {
    const auto it = meta.find(key);
    if (it == meta.end()) throw std::runtime_error(std::string("meta.") + key + " is missing");
    return it->second;
  };
  try {
    idb.options.features = features_from_json(json::parse(required("features")));
    const json vo = json::parse(required("vocabulary_options"));
    idb.options.vocabulary.k = whole(vo, "k");
    idb.options.vocabulary.max_training = whole(vo, "max_training");
    idb.options.vocabulary.iterations = whole(vo, "iterations");
    idb.options.vocabulary.seed = vo.at("seed").get<std::uint64_t>();
    const json dbo = json::parse(required("db_options"));
    idb.options.depth_unit_m = dbo.at("depth_unit_m").get<double>();
    idb.options.max_depth_m = dbo.at("max_depth_m").get<double>();
    idb.options.max_ray_m = dbo.at("max_ray_m").get<double>();
    idb.frame_srs_name = meta["frame_srs_name"];
    const json o = json::parse(required("frame_origin_in_crs"));
    idb.frame_origin_in_crs = Eigen::Vector3d(o.at(0).get<double>(), o.at(1).get<double>(), o.at(2).get<double>());
    idb.provenance = meta["provenance"];
  } catch (const std::exception& e) {
    throw std::runtime_error(path + ": build parameters in meta are unreadable: " + core::json_error_text(e.what()));
  }
  const FeatureOptions& fo = idb.options.features;
  if (expected && !(*expected == fo))
    throw std::runtime_error(path + ": built with other feature parameters (" + features_json(fo).dump() +
                             ") than expected (" + features_json(*expected).dump() +
                             "): rebuild the database or query with its parameters");
  const int bytes = expected_descriptor_bytes(fo.type);
  const int dim = is_binary(fo.type) ? 8 * bytes : bytes;
  {
    Stmt v(d, "SELECT k, dim, centers FROM vocabulary WHERE id = 0");
    if (!v.row()) d.fail("no vocabulary");
    const std::int64_t k = v.col_int(0), vocabulary_dim = v.col_int(1);
    if (k < 1 || k > (1 << 24) || vocabulary_dim != dim)
      d.fail("vocabulary of " + std::to_string(k) + " x " + std::to_string(vocabulary_dim) + " does not fit " +
             to_string(fo.type) + " descriptors (dim " + std::to_string(dim) + ")");
    idb.vocabulary.k = static_cast<int>(k);
    idb.vocabulary.dim = static_cast<int>(vocabulary_dim);
    if (idb.vocabulary.dim != dim || idb.vocabulary.k < 1)
      d.fail("vocabulary of " + std::to_string(idb.vocabulary.k) + " x " + std::to_string(idb.vocabulary.dim) +
             " does not fit " + to_string(fo.type) + " descriptors (dim " + std::to_string(dim) + ")");
    idb.vocabulary.centers = v.col_blob<float>(2, k, "vocabulary", static_cast<std::size_t>(dim));
  }
  Stmt im(
      d,
      "SELECT i.id, name, room, full_width, full_height, width, height, scale, fx, fy, cx, cy, k1, k2, p1, p2, k3,"
      " tx, ty, tz, qx, qy, qz, qw, k.count, k.data, d.count, d.bytes, d.data, v.dim, v.data, p.count, p.xyz, p.class"
      " FROM images i JOIN keypoints k ON k.image_id = i.id JOIN descriptors d ON d.image_id = i.id"
      " JOIN vlad v ON v.image_id = i.id LEFT JOIN points3d p ON p.image_id = i.id ORDER BY i.id");
  std::size_t expected_rows = 0;
  {
    Stmt c(d, "SELECT COUNT(*) FROM images");
    if (c.row()) expected_rows = static_cast<std::size_t>(c.col_int(0));
  }
  while (im.row()) {
    ImageRecord r;
    r.name = im.col_text(1);
    r.room = im.col_text(2);
    const std::string what = "image '" + r.name + "'";
    const std::uint64_t max_pixels = core::input_limits().max_image_pixels;
    if (!core::image_size_allowed(im.col_int(3), im.col_int(4), max_pixels) ||
        !core::image_size_allowed(im.col_int(5), im.col_int(6), max_pixels))
      d.fail(what + ": image sizes out of range");
    r.full_width = static_cast<int>(im.col_int(3));
    r.full_height = static_cast<int>(im.col_int(4));
    ImageFeatures& f = r.features;
    f.width = static_cast<int>(im.col_int(5));
    f.height = static_cast<int>(im.col_int(6));
    f.scale = im.col_real(7);
    if (!im.is_null(8)) {
      core::PinholeCamera c;
      c.width = f.width, c.height = f.height;
      double* v[] = {&c.fx, &c.fy, &c.cx, &c.cy, &c.k1, &c.k2, &c.p1, &c.p2, &c.k3};
      for (int k = 0; k < 9; ++k) *v[k] = im.col_real(8 + k);
      r.camera = c;
    }
    if (!im.is_null(17)) {
      const Eigen::Quaterniond q(im.col_real(23), im.col_real(20), im.col_real(21), im.col_real(22));
      r.building_from_camera =
          from_tq(Eigen::Vector3d(im.col_real(17), im.col_real(18), im.col_real(19)), q, path + ": " + what);
    }
    const std::vector<float> k4 = im.col_blob<float>(25, im.col_int(24), what + " keypoints", 4);
    const std::size_t n = k4.size() / 4;
    for (std::size_t j = 0; j < n; ++j) {
      f.keypoints_px.emplace_back(k4[4 * j], k4[4 * j + 1]);
      f.sizes_px.push_back(k4[4 * j + 2]);
      f.angles_deg.push_back(k4[4 * j + 3]);
    }
    if (static_cast<std::size_t>(im.col_int(26)) != n) d.fail(what + ": descriptor and keypoint counts differ");
    if (n > 0 && im.col_int(27) != bytes)
      d.fail(what + ": descriptors of " + std::to_string(im.col_int(27)) + " bytes, " + to_string(fo.type) + " has " +
             std::to_string(bytes));
    f.descriptor_bytes = bytes;
    f.descriptors = im.col_blob<std::uint8_t>(28, static_cast<std::int64_t>(n), what + " descriptors",
                                              static_cast<std::size_t>(bytes));
    const std::int64_t vd = im.col_int(29);
    if (vd != static_cast<std::int64_t>(idb.vocabulary.k) * dim)
      d.fail(what + ": VLAD size does not fit the vocabulary");
    r.vlad = im.col_blob<float>(30, vd, what + " VLAD");
    if (!im.is_null(31)) {
      if (im.col_int(31) != static_cast<std::int64_t>(n)) d.fail(what + ": 3D point and keypoint counts differ");
      r.points_in_building = im.col_blob<Eigen::Vector3f>(32, static_cast<std::int64_t>(n), what + " 3D points");
      r.classes = im.col_blob<std::int8_t>(33, static_cast<std::int64_t>(n), what + " classes");
    }
    idb.images.push_back(std::move(r));
  }
  if (idb.images.size() != expected_rows) d.fail("some images lack keypoints, descriptors or VLAD rows");
  return idb;
}

}  // namespace bimloc::survey
