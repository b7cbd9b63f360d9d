// bimloc images build DIR --labels LABELS.csv [--poses P] [--camera CAM.json] [--model FILE] [--depth DIR]
//                     [--features fast-sift|sift|orb|akaze] -o DB.sqlite [--json]
// bimloc images query DB.sqlite IMAGE [--camera CAM.json] [--prior x,y,r] [--json]
// bimloc images eval DB.sqlite QUERIES_DIR --labels LABELS.csv [--poses P] [--camera CAM.json] [--json]
//
// Image-retrieval positioning: the room of a photo, and its pose where the database holds
// 2D–3D links. Positions are in the building frame of the model the database was labelled against
// (position_local), and in the CRS / WGS84 when that model had a LocalFrame.
#include <Eigen/Geometry>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <iostream>
#include <map>
#include <sstream>

#include "bimloc/core/angles.h"
#include "bimloc/core/camera.h"
#include "bimloc/core/exif.h"
#include "bimloc/mapping/building_db.h"
#include "bimloc/service/answers.h"
#include "bimloc/survey/images/images.h"

#include "cli_util.h"
#include "commands.h"
#include "model_io.h"

namespace bimloc::apps {
namespace {

// An image database, or the building database that includes one (`bimloc prepare --images`).
survey::ImageDatabase open_image_database(const std::string& path) {
  if (mapping::is_building_db(path) && !mapping::BuildingDb(path).has_images())
    throw std::runtime_error(path + ": a building database without reference images (prepare it with --images DB)");
  return survey::read_image_database(path);
}

using nlohmann::json;
namespace fs = std::filesystem;

// Query intrinsics: CAM.json (scaled to the image), else EXIF with a 35 mm focal length, else none
// (room only).
std::optional<core::PinholeCamera> query_camera(const std::string& camera_path, const std::string& image_path,
                                                const core::GrayImage& img) {
  if (!camera_path.empty()) {
    core::PinholeCamera c = core::read_camera_json(camera_path);
    if (c.width == img.width && c.height == img.height) return c;
    const double s = static_cast<double>(img.width) / c.width;
    if (std::abs(c.height * s - img.height) > 1.0)
      throw std::runtime_error(camera_path + ": camera " + std::to_string(c.width) + "x" + std::to_string(c.height) +
                               " does not fit the image " + image_path + " (" + std::to_string(img.width) + "x" +
                               std::to_string(img.height) + ", EXIF orientation applied)");
    return c.scaled(s);
  }
  const auto exif = core::read_jpeg_exif(image_path);
  if (!exif || !(exif->focal_35mm > 0)) return std::nullopt;
  return core::camera_from_exif(*exif, img.width, img.height);
}

// The building frame the database was labelled in, for position_crs and wgs84; none without a model.
std::optional<model::LocalFrame> database_frame(const survey::ImageDatabase& db) {
  if (db.frame_srs_name.empty()) return std::nullopt;
  try {
    return model::LocalFrame::create(model::parse_srs_name(db.frame_srs_name), db.frame_origin_in_crs);
  } catch (const std::exception& e) {
    warning(std::string("the database's frame (") + db.frame_srs_name + ") cannot be rebuilt: " + e.what());
    return std::nullopt;
  }
}

json result_json(const survey::ImageDatabase& db, const survey::QueryResult& r, const std::string& image) {
  const std::optional<model::LocalFrame> frame = r.has_pose ? database_frame(db) : std::nullopt;
  json j = service::image_query_answer(db, r, frame ? &*frame : nullptr);
  j["image"] = image;
  return j;
}

int run_images_build(int argc, char** argv) {
  CLI::App app{"Build a reference-image database (SQLite) from labelled photos", "images build"};
  std::string dir, labels, poses, camera, model_path, depth, features = "fast-sift", out;
  survey::ImageDbOptions o;
  bool as_json = false;
  app.add_option("DIR", dir, "folder of reference images")->required();
  app.add_option("--labels", labels, "CSV 'image,room' (file names relative to DIR)")->required();
  app.add_option("--poses", poses,
                 "TUM (id tx ty tz qx qy qz qw, building_from_camera), COLMAP images.txt or Redwood .log");
  app.add_option("--camera", camera, "CAM.json for every image (default: from EXIF)");
  app.add_option("--model", model_path,
                 "CityGML model or building database: posed keypoints get 3D points and classes by ray casting");
  app.add_option("--depth", depth,
                 "folder of 16-bit depth PNGs (mm) named like the images: 3D points by back-projection");
  app.add_option("--features", features, "fast-sift | sift | orb | akaze")->capture_default_str();
  app.add_option("--max-features", o.features.max_features, "keypoints per image")->capture_default_str();
  app.add_option("--words", o.vocabulary.k, "vocabulary size (k-means)")->capture_default_str();
  app.add_option("--salient", o.features.salient_fraction,
                 "keep keypoints in this top fraction of SLIC superpixels (0: off)")
      ->capture_default_str();
  app.add_option("-o,--output", out, "database (SQLite)")->required();
  app.add_flag("--json", as_json, "print a JSON summary on stdout");
  bool quiet = false;
  add_quiet_flag(app, quiet);
  if (int rc = parse(app, argc, argv); rc >= 0) return rc;
  return guarded([&] {
    const auto type = survey::feature_type_from_string(features);
    if (!type) throw std::invalid_argument("--features: unknown type '" + features + "' (fast-sift, sift, orb, akaze)");
    o.features.type = *type;
    check_options([&] { o.check(); },
                  {{"max_features", "--max-features"}, {"salient_fraction", "--salient"}, {"k", "--words"}});
    const auto refs = survey::read_reference_images(dir, labels, poses, camera, depth);
    std::optional<model::Building> b;
    if (!model_path.empty()) b = load_model(model_path);
    survey::BuildStats st;
    core::Progress progress("images build: images", refs.size(), progress_options(quiet));
    o.progress = progress.callback();
    survey::ImageDatabase db = survey::build_image_database(refs, b ? &*b : nullptr, o, &st);
    progress.update(refs.size());
    progress.finish();
    json prov = json::parse(db.provenance);
    prov["image_dir"] = dir;
    prov["labels"] = labels;
    if (!poses.empty()) prov["poses"] = poses;
    if (!camera.empty()) prov["camera"] = camera;
    if (!depth.empty()) prov["depth"] = depth;
    db.provenance = prov.dump(-1, ' ', false, kJsonReplaceInvalidUtf8);
    survey::write_image_database(out, db);
    int posed = 0;
    for (const auto& r : refs) posed += r.building_from_camera ? 1 : 0;
    const json j = {{"output", out},
                    {"images", st.images},
                    {"posed", posed},
                    {"keypoints", st.keypoints},
                    {"points_depth", st.points_depth},
                    {"points_raycast", st.points_raycast},
                    {"words", db.vocabulary.k},
                    {"features", survey::to_string(o.features.type)},
                    {"seconds", st.total_s},
                    {"images_per_s", st.total_s > 0 ? st.images / st.total_s : 0.0}};
    if (as_json)
      std::cout << j.dump(2, ' ', false, kJsonReplaceInvalidUtf8) << "\n";
    else
      std::cout << out << ": " << st.images << " images (" << posed << " posed), " << st.keypoints << " keypoints, "
                << st.points_depth + st.points_raycast << " 3D points, " << db.vocabulary.k << " words, " << st.total_s
                << " s\n";
    return kExitOk;
  });
}

int run_images_query(int argc, char** argv) {
  CLI::App app{"Find the room (and pose) of a photo in a reference-image database", "images query"};
  std::string db_path, image, camera, prior;
  survey::QueryOptions o;
  bool as_json = false;
  app.add_option("DB", db_path, "database from `bimloc images build`, or a building database that includes one")
      ->required();
  app.add_option("IMAGE", image, "query photo (EXIF orientation applied)")->required();
  app.add_option("--camera", camera, "CAM.json of the query camera (default: from EXIF; none: room only)");
  app.add_option("--prior", prior,
                 "x,y,r: coarse position (building frame) and radius (m): posed images within it only");
  app.add_option("--top-k", o.top_k, "VLAD shortlist verified geometrically")->capture_default_str();
  app.add_option("--min-inliers", o.min_inliers, "inliers for a verified image")->capture_default_str();
  app.add_flag("--json", as_json, "print JSON on stdout");
  if (int rc = parse(app, argc, argv); rc >= 0) return rc;
  return guarded([&] {
    if (!prior.empty()) {
      const auto p = numbers(prior, 3, "--prior");
      o.prior = survey::AreaPrior{Eigen::Vector2d(p[0], p[1]), p[2]};
    }
    check_options([&] { o.check(); }, {{"top_k", "--top-k"}, {"min_inliers", "--min-inliers"}, {"prior", "--prior"}});
    const survey::ImageDatabase db = open_image_database(db_path);
    const core::GrayImage img = survey::read_working_image(image, db.options.features.working_max_pixels).image;
    const auto cam = query_camera(camera, image, img);
    const survey::QueryResult r = survey::query_image_database(db, img, cam, o);
    const json j = result_json(db, r, image);
    if (as_json) {
      std::cout << j.dump(2, ' ', false, kJsonReplaceInvalidUtf8) << "\n";
    } else if (r.status == core::Status::ok) {
      std::cout << image << ": room " << r.room << " (confidence " << r.confidence << ", " << r.top[0].inliers
                << " inliers with " << db.images[static_cast<std::size_t>(r.top[0].image)].name << ")";
      if (r.has_pose)
        std::cout << ", position_local " << j["position_local"].dump(-1, ' ', false, kJsonReplaceInvalidUtf8);
      std::cout << "\n";
    } else if (r.status == core::Status::ambiguous) {
      std::cout << image << ": room ambiguous:";
      for (const std::string& room : r.rooms) std::cout << " " << room;
      std::cout << "\n";
    }
    if (!r.reason.empty() && r.status != core::Status::failed) warning(image + ": " + r.reason);
    if (r.status == core::Status::failed) {
      error(image + ": room unknown: " + r.reason);
      return kExitData;
    }
    return kExitOk;
  });
}

double median(std::vector<double> v) {
  if (v.empty()) return std::nan("");
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

int run_images_eval(int argc, char** argv) {
  CLI::App app{"Evaluate a reference-image database on labelled query photos: recall@1/@5, pose errors, timing",
               "images eval"};
  std::string db_path, dir, labels, poses, camera;
  survey::QueryOptions o;
  bool as_json = false;
  app.add_option("DB", db_path, "database")->required();
  app.add_option("QUERIES_DIR", dir, "folder of query photos")->required();
  app.add_option("--labels", labels, "CSV 'image,room' of the queries")->required();
  app.add_option("--poses", poses, "true poses of the queries (TUM, COLMAP images.txt, Redwood .log)");
  app.add_option("--camera", camera, "CAM.json of the query camera (default: from EXIF)");
  app.add_flag("--json", as_json, "print JSON on stdout");
  if (int rc = parse(app, argc, argv); rc >= 0) return rc;
  return guarded([&] {
    o.check();
    const survey::ImageDatabase db = open_image_database(db_path);
    const auto queries = survey::read_reference_images(dir, labels, poses);
    int hit1 = 0, hit5 = 0, unknown = 0, posed = 0, pose_ok = 0, pose_1m = 0;
    std::vector<double> et, er, times;
    json rows = json::array();
    for (const survey::ReferenceImage& q : queries) {
      const core::GrayImage img = survey::read_working_image(q.path, db.options.features.working_max_pixels).image;
      const auto cam = query_camera(camera, q.path, img);
      const auto t0 = std::chrono::steady_clock::now();
      const survey::QueryResult r = survey::query_image_database(db, img, cam, o);
      times.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
      // recall@N: the true room among the rooms of the first N candidates (verified first).
      std::vector<std::string> rooms;
      for (const survey::Candidate& c : r.top) {
        const std::string& room = db.images[static_cast<std::size_t>(c.image)].room;
        if (std::find(rooms.begin(), rooms.end(), room) == rooms.end()) rooms.push_back(room);
      }
      const bool at1 = r.status == core::Status::ok && r.room == q.room;
      const bool at5 =
          at1 || std::find(rooms.begin(), rooms.begin() + static_cast<long>(std::min<std::size_t>(5, rooms.size())),
                           q.room) != rooms.begin() + static_cast<long>(std::min<std::size_t>(5, rooms.size()));
      hit1 += at1, hit5 += at5, unknown += r.status != core::Status::ok;
      json row = {{"image", q.name},
                  {"room", q.room},
                  {"found", r.status == core::Status::ok ? json(r.room) : json(nullptr)},
                  {"confidence", r.confidence},
                  {"ms", times.back()}};
      if (q.building_from_camera) {
        ++posed;
        if (r.has_pose) {
          const double t = (r.building_from_camera.translation() - q.building_from_camera->translation()).norm();
          const double a = core::deg_from_rad(
              Eigen::AngleAxisd(r.building_from_camera.linear().transpose() * q.building_from_camera->linear())
                  .angle());
          et.push_back(t), er.push_back(a);
          pose_ok += (t <= 0.25 && a <= 2.0), pose_1m += t <= 1.0;
          row["error_m"] = t, row["error_deg"] = a;
        }
      }
      rows.push_back(row);
    }
    const double n = static_cast<double>(queries.size());
    json j = {{"queries", queries.size()}, {"recall_at_1", hit1 / n},    {"recall_at_5", hit5 / n},
              {"unknown", unknown},        {"median_ms", median(times)}, {"results", rows}};
    if (posed > 0) {
      j["posed"] = posed;
      j["posed_with_pose"] = et.size();
      j["median_error_m"] = et.empty() ? json(nullptr) : json(median(et));
      j["median_error_deg"] = er.empty() ? json(nullptr) : json(median(er));
      j["within_0.25m_2deg"] = pose_ok / static_cast<double>(posed);
      j["within_1m"] = pose_1m / static_cast<double>(posed);
    }
    if (as_json) {
      std::cout << j.dump(2, ' ', false, kJsonReplaceInvalidUtf8) << "\n";
    } else {
      std::cout << "queries " << queries.size() << ": recall@1 " << hit1 / n << ", recall@5 " << hit5 / n
                << ", unknown " << unknown << ", median " << median(times) << " ms per query\n";
      if (posed > 0)
        std::cout << "poses: " << et.size() << "/" << posed << " computed, median error " << median(et) << " m "
                  << median(er) << " deg, within 0.25 m/2 deg " << pose_ok << ", within 1 m " << pose_1m << "\n";
    }
    return kExitOk;
  });
}

}  // namespace

int run_images(int argc, char** argv) {
  return run_subcommands("images",
                         "Reference-image database and image-retrieval positioning\n\n"
                         "Usage: bimloc images build DIR --labels LABELS.csv [...] -o DB.sqlite\n"
                         "       bimloc images query DB.sqlite IMAGE [--camera CAM.json] [--prior x,y,r] [--json]\n"
                         "       bimloc images eval DB.sqlite QUERIES_DIR --labels LABELS.csv [--poses P] [--json]\n",
                         {{"build", run_images_build}, {"query", run_images_query}, {"eval", run_images_eval}}, argc,
                         argv);
}

}  // namespace bimloc::apps
