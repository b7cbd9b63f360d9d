// Reference-image database build (features, vocabulary, VLAD, labels) and query (retrieval,
// verification, room, pose). OpenCV stays in this file and images_features.cpp.
#include "bimloc/survey/images/images.h"

#include <nlohmann/json.hpp>
#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>
#include <opencv2/features2d.hpp>
#include <opencv2/flann.hpp>
#include <opencv2/imgcodecs.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <set>
#include <sstream>
#include <stdexcept>

#include "bimloc/core/atomic_file.h"
#include "bimloc/core/camera.h"
#include "bimloc/core/exif.h"
#include "bimloc/core/timing.h"
#include "bimloc/survey/common/image_io.h"
#include "bimloc/survey/common/scene.h"

namespace bimloc::survey {

namespace fs = std::filesystem;
using core::Clock;

namespace {
using core::ms_since;
}  // namespace

void ImageDbOptions::check() const {
  features.check();
  vocabulary.check();
  if (!(depth_unit_m > 0)) throw std::invalid_argument("ImageDbOptions: depth_unit_m must be > 0");
  if (!(max_depth_m > 0)) throw std::invalid_argument("ImageDbOptions: max_depth_m must be > 0");
  if (!(max_ray_m > 0)) throw std::invalid_argument("ImageDbOptions: max_ray_m must be > 0");
}

void QueryOptions::check() const {
  if (top_k < 1) throw std::invalid_argument("QueryOptions: top_k must be >= 1");
  if (!(ratio > 0 && ratio <= 1)) throw std::invalid_argument("QueryOptions: ratio in (0, 1]");
  if (min_inliers < 8)
    throw std::invalid_argument("QueryOptions: min_inliers must be >= 8 (the fundamental matrix needs 8)");
  if (!(homography_px > 0 && fundamental_px > 0 && pnp_px > 0))
    throw std::invalid_argument("QueryOptions: thresholds must be > 0");
  if (min_pnp_inliers < 6) throw std::invalid_argument("QueryOptions: min_pnp_inliers must be >= 6");
  if (prior && !(prior->radius_m > 0 && prior->position_in_building.allFinite()))
    throw std::invalid_argument("QueryOptions: the prior needs a finite position and a radius > 0");
  if (!(room_ambiguity_ratio > 0 && room_ambiguity_ratio <= 1))
    throw std::invalid_argument("QueryOptions: room_ambiguity_ratio in (0, 1]");
}

int ImageRecord::labelled_points() const {
  int n = 0;
  for (const Eigen::Vector3f& p : points_in_building) n += std::isfinite(p.x()) ? 1 : 0;
  return n;
}

// ---- build -------------------------------------------------------------------------------------

namespace {

// The camera of an image at its full size: CAM.json scaled to it (same aspect), else EXIF.
std::optional<core::PinholeCamera> camera_for(const ReferenceImage& r, int width, int height) {
  if (r.camera) {
    core::PinholeCamera c = *r.camera;
    if (c.width == width && c.height == height) return c;
    const double s = static_cast<double>(width) / c.width;
    if (std::abs(c.height * s - height) > 1.0)
      throw std::runtime_error(r.path + ": the camera is " + std::to_string(c.width) + "x" + std::to_string(c.height) +
                               " but the image (EXIF orientation applied) is " + std::to_string(width) + "x" +
                               std::to_string(height));
    return c.scaled(s);
  }
  const auto exif = core::read_jpeg_exif(r.path);
  if (!exif || !(exif->focal_35mm > 0)) return std::nullopt;
  return core::camera_from_exif(*exif, width, height);
}

}  // namespace

WorkingImage read_working_image(const std::string& path, int max_pixels) {
  return decode_working_image(core::read_file(path), path, max_pixels);
}

WorkingImage decode_working_image(std::string_view bytes, const std::string& path, int max_pixels) {
  check_image_bytes(bytes, path);
  WorkingImage out;
  int w = 0, h = 0;
  int reduce = 1;
  if (is_jpeg(bytes) && image_header_size(bytes, w, h)) {
    for (int r : {8, 4, 2})
      if (reduce == 1 && double(w / r) * double(h / r) >= max_pixels) reduce = r;
  }
  if (reduce == 1) {
    out.image = decode_gray_image(bytes, path);
    out.full_width = out.image.width, out.full_height = out.image.height;
    return out;
  }
  const int flag = reduce == 8   ? cv::IMREAD_REDUCED_GRAYSCALE_8
                   : reduce == 4 ? cv::IMREAD_REDUCED_GRAYSCALE_4
                                 : cv::IMREAD_REDUCED_GRAYSCALE_2;
  const cv::Mat m =
      cv::imdecode(cv::Mat(1, static_cast<int>(bytes.size()), CV_8U, const_cast<char*>(bytes.data())), flag);
  if (m.empty())
    throw std::runtime_error(path + ": cannot read the image (missing, or not an image format OpenCV reads)");
  // The decoder applied the EXIF orientation: a portrait result of a landscape SOF is turned.
  const bool turned = (m.cols > m.rows) != (w > h);
  out.full_width = turned ? h : w, out.full_height = turned ? w : h;
  out.image.width = m.cols, out.image.height = m.rows;
  const cv::Mat c = m.isContinuous() ? m : m.clone();
  out.image.pixels.assign(c.datastart, c.dataend);
  return out;
}

ImageDatabase build_image_database(const std::vector<ReferenceImage>& images, const model::Building* building,
                                   const ImageDbOptions& options, BuildStats* stats) {
  options.check();
  const auto t0 = Clock::now();
  BuildStats st;
  ImageDatabase db;
  db.options = options;
  std::set<std::string> names;
  for (const ReferenceImage& r : images)
    if (!names.insert(r.name).second) throw std::runtime_error(r.path + ": duplicate image id '" + r.name + "'");
  std::optional<Scene> scene;
  if (building) {
    scene = Scene::build(*building);
    db.frame_srs_name = building->srs_name;
    db.frame_origin_in_crs = building->frame.origin_in_crs();
  }
  std::vector<std::vector<float>> vectors(images.size());
  int dim = 0;
  for (std::size_t i = 0; i < images.size(); ++i) {
    if (options.progress) options.progress(i, images.size());
    const ReferenceImage& r = images[i];
    const auto te = Clock::now();
    const WorkingImage wi = read_working_image(r.path, options.features.working_max_pixels);
    const core::GrayImage& g = wi.image;
    ImageRecord rec;
    rec.name = r.name;
    rec.room = r.room;
    rec.full_width = wi.full_width, rec.full_height = wi.full_height;
    rec.features = extract_features(g, options.features);
    st.extract_s += ms_since(te) / 1000;
    const ImageFeatures& f = rec.features;
    if (const auto cam = camera_for(r, g.width, g.height)) rec.camera = cam->scaled(f.scale);
    if (rec.camera && std::abs(rec.camera->width - f.width) + std::abs(rec.camera->height - f.height) > 0)
      rec.camera->width = f.width, rec.camera->height = f.height;  // rounding of the working size
    rec.building_from_camera = r.building_from_camera;
    if (!rec.camera && rec.building_from_camera && (!r.depth_path.empty() || scene))
      throw std::runtime_error(
          r.path +
          ": posed image to label (model or depth given) without intrinsics: no CAM.json and no EXIF "
          "FocalLengthIn35mmFilm; the camera intrinsics must be given");
    vectors[i] = descriptor_vectors(f, options.features, dim);
    st.keypoints += static_cast<int>(f.size());

    // Labels: depth back-projection (z-depth of a registered RGB-D frame) or ray casting the model.
    const auto tl = Clock::now();
    const float nan = std::numeric_limits<float>::quiet_NaN();
    if (rec.camera && rec.building_from_camera && (!r.depth_path.empty() || scene)) {
      rec.points_in_building.assign(f.size(), Eigen::Vector3f::Constant(nan));
      rec.classes.assign(f.size(), -1);
      const Eigen::Isometry3d& T = *rec.building_from_camera;
      if (!r.depth_path.empty()) {
        int dw = 0, dh = 0;
        const std::vector<std::uint16_t> depth = read_png16(r.depth_path, dw, dh);
        const double sx = static_cast<double>(dw) / f.width, sy = static_cast<double>(dh) / f.height;
        if (std::abs(sx * f.height - dh) > 1.0 + sx)
          throw std::runtime_error(r.depth_path + ": depth image " + std::to_string(dw) + "x" + std::to_string(dh) +
                                   " does not have the aspect of " + r.path);
        for (std::size_t j = 0; j < f.size(); ++j) {
          const int u = static_cast<int>(std::lround((f.keypoints_px[j].x() + 0.5) * sx - 0.5));
          const int v = static_cast<int>(std::lround((f.keypoints_px[j].y() + 0.5) * sy - 0.5));
          if (u < 1 || v < 1 || u >= dw - 1 || v >= dh - 1) continue;
          // Corners sit on depth edges: a point is kept only where its 3×3 neighbourhood agrees
          // within 2 % (else the depth of the background or a mixed pixel would be taken).
          int lo = 65535, hi = 0;
          for (int dy = -1; dy <= 1; ++dy)
            for (int dx = -1; dx <= 1; ++dx) {
              const int z = depth[static_cast<std::size_t>(v + dy) * static_cast<std::size_t>(dw) +
                                  static_cast<std::size_t>(u + dx)];
              lo = std::min(lo, z), hi = std::max(hi, z);
            }
          if (lo == 0 || (hi - lo) > 0.02 * lo) continue;
          const double z =
              depth[static_cast<std::size_t>(v) * static_cast<std::size_t>(dw) + static_cast<std::size_t>(u)] *
              options.depth_unit_m;
          if (!(z > 0) || z > options.max_depth_m) continue;
          const Eigen::Vector3d ray = rec.camera->ray(f.keypoints_px[j].cast<double>());  // (x, y, 1)
          rec.points_in_building[j] = (T * (ray * z)).cast<float>();
          ++st.points_depth;
        }
      } else {
        std::vector<Eigen::Vector3d> origins(f.size(), T.translation()), dirs(f.size());
        for (std::size_t j = 0; j < f.size(); ++j)
          dirs[j] = (T.linear() * rec.camera->ray(f.keypoints_px[j].cast<double>())).normalized();
        const std::vector<RayHit> hits = scene->cast(origins, dirs);
        for (std::size_t j = 0; j < f.size(); ++j) {
          if (!hits[j].hit() || hits[j].distance > options.max_ray_m) continue;
          rec.points_in_building[j] = (origins[j] + dirs[j] * hits[j].distance).cast<float>();
          rec.classes[j] = static_cast<std::int8_t>(hits[j].cls);
          ++st.points_raycast;
        }
      }
    }
    st.label_s += ms_since(tl) / 1000;
    db.images.push_back(std::move(rec));
  }
  const auto tv = Clock::now();
  std::vector<float> all;
  for (const auto& v : vectors) all.insert(all.end(), v.begin(), v.end());
  if (dim == 0)
    dim = is_binary(options.features.type) ? 8 * (options.features.type == FeatureType::Orb ? 32 : 61) : 128;
  db.vocabulary = train_vocabulary(all, dim, options.vocabulary);
  for (std::size_t i = 0; i < images.size(); ++i) db.images[i].vlad = compute_vlad(vectors[i], db.vocabulary);
  st.vocabulary_s = ms_since(tv) / 1000;
  st.images = static_cast<int>(images.size());
  st.total_s = ms_since(t0) / 1000;
  nlohmann::json prov = {{"tool", "bimloc images build"},
                         {"images", images.size()},
                         {"keypoints", st.keypoints},
                         {"points_depth", st.points_depth},
                         {"points_raycast", st.points_raycast}};
  if (building) prov["model"] = building->source_path;
  db.provenance = prov.dump();
  if (stats) *stats = st;
  return db;
}

// ---- query -------------------------------------------------------------------------------------

namespace {

struct Match {
  int query = -1, ref = -1;
};

// Binary descriptors as zero-padded 64-bit words (AKAZE's 61 bytes → 8 words).
std::vector<std::uint64_t> pack_words(const std::vector<std::uint8_t>& bytes, int per_row, int words) {
  const std::size_t rows = per_row ? bytes.size() / static_cast<std::size_t>(per_row) : 0;
  std::vector<std::uint64_t> out(rows * static_cast<std::size_t>(words), 0);
  for (std::size_t r = 0; r < rows; ++r)
    std::memcpy(out.data() + r * static_cast<std::size_t>(words), bytes.data() + r * static_cast<std::size_t>(per_row),
                static_cast<std::size_t>(per_row));
  return out;
}

#if defined(__x86_64__) && defined(__GNUC__) && !defined(__clang__)
__attribute__((target_clones("popcnt", "default")))
#endif
void hamming_2nn(const std::uint64_t* a, const std::uint64_t* q, std::size_t n, int words, int& b0, unsigned& d0, int& b1,
                 unsigned& d1) {
  for (std::size_t j = 0; j < n; ++j) {
    const std::uint64_t* b = q + j * static_cast<std::size_t>(words);
    unsigned d = 0;
    for (int w = 0; w < words; ++w) d += static_cast<unsigned>(__builtin_popcountll(a[w] ^ b[w]));
    if (d < d0) {
      d1 = d0, b1 = b0, d0 = d, b0 = static_cast<int>(j);
    } else if (d < d1) {
      d1 = d, b1 = static_cast<int>(j);
    }
  }
}

// Ratio-test matches between the query and one reference image, one per query keypoint (the
// nearest reference descriptor wins a query keypoint claimed twice). Float descriptors: FLANN
// kd-trees over the query (built once); binary: brute-force Hamming.
class Matcher {
 public:
  Matcher(const ImageFeatures& q, const FeatureOptions& o) : o_(o) {
    binary_ = is_binary(o.type);
    if (q.size() == 0) return;
    if (binary_) {
      qdesc_ = cv::Mat(static_cast<int>(q.size()), q.descriptor_bytes, CV_8U,
                       const_cast<std::uint8_t*>(q.descriptors.data()))
                   .clone();
      words_ = (q.descriptor_bytes + 7) / 8;
      qwords_ = pack_words(q.descriptors, q.descriptor_bytes, words_);
    } else {
      int dim = 0;
      const std::vector<float> v = descriptor_vectors(q, o, dim);
      qdesc_ = cv::Mat(static_cast<int>(q.size()), dim, CV_32F, const_cast<float*>(v.data())).clone();
      index_ = std::make_unique<cv::flann::Index>(qdesc_, cv::flann::KDTreeIndexParams(4), cvflann::FLANN_DIST_L2);
    }
  }
  std::vector<Match> match(const ImageFeatures& ref, double ratio) const {
    std::vector<Match> out;
    if (qdesc_.rows < 2 || ref.size() == 0) return out;
    cv::Mat idx, dist;
    if (binary_) {
      // Exhaustive Hamming 2-NN on 64-bit words: exact, and cheaper than OpenCV's per-pair calls.
      const std::vector<std::uint64_t> rw = pack_words(ref.descriptors, ref.descriptor_bytes, words_);
      idx.create(static_cast<int>(ref.size()), 2, CV_32S);
      dist.create(static_cast<int>(ref.size()), 2, CV_32F);
      for (std::size_t i = 0; i < ref.size(); ++i) {
        int b0 = -1, b1 = -1;
        unsigned d0 = ~0u, d1 = ~0u;
        hamming_2nn(rw.data() + i * static_cast<std::size_t>(words_), qwords_.data(),
                    static_cast<std::size_t>(qdesc_.rows), words_, b0, d0, b1, d1);
        idx.at<int>(static_cast<int>(i), 0) = b0, idx.at<int>(static_cast<int>(i), 1) = b1;
        dist.at<float>(static_cast<int>(i), 0) = static_cast<float>(d0),
                                            dist.at<float>(static_cast<int>(i), 1) = static_cast<float>(d1);
      }
    } else {
      int dim = 0;
      const std::vector<float> v = descriptor_vectors(ref, o_, dim);
      const cv::Mat rdesc(static_cast<int>(ref.size()), dim, CV_32F, const_cast<float*>(v.data()));
      index_->knnSearch(rdesc, idx, dist, 2, cv::flann::SearchParams(32));
      cv::sqrt(dist, dist);  // FLANN returns squared L2
    }
    std::vector<std::pair<float, int>> best(static_cast<std::size_t>(qdesc_.rows), {1e30f, -1});
    for (int r = 0; r < idx.rows; ++r) {
      const int q = idx.at<int>(r, 0);
      const float d0 = dist.at<float>(r, 0), d1 = dist.at<float>(r, 1);
      if (q < 0 || idx.at<int>(r, 1) < 0 || !(d0 < ratio * d1)) continue;  // Lowe 2004 §7.1
      auto& b = best[static_cast<std::size_t>(q)];
      if (d0 < b.first) b = {d0, r};
    }
    for (std::size_t q = 0; q < best.size(); ++q)
      if (best[q].second >= 0) out.push_back({static_cast<int>(q), best[q].second});
    return out;
  }

 private:
  FeatureOptions o_;
  bool binary_ = false;
  int words_ = 0;
  std::vector<std::uint64_t> qwords_;
  cv::Mat qdesc_;
  std::unique_ptr<cv::flann::Index> index_;
};

struct Verified {
  int inliers = 0, homography = 0, fundamental = 0;
  const char* model = "";
  std::vector<Match> inlier_matches;
};

// Two-view check (USAC MAGSAC, Barath et al. 2020): a homography for planar scenes (a ceiling) and
// a fundamental matrix for general 3D ones; the model with more inliers counts.
Verified verify(const ImageFeatures& q, const ImageFeatures& r, const std::vector<Match>& m, const QueryOptions& o) {
  Verified v;
  if (static_cast<int>(m.size()) < o.min_inliers) return v;
  std::vector<cv::Point2f> pq, pr;
  for (const Match& x : m) {
    pq.emplace_back(q.keypoints_px[static_cast<std::size_t>(x.query)].x(),
                    q.keypoints_px[static_cast<std::size_t>(x.query)].y());
    pr.emplace_back(r.keypoints_px[static_cast<std::size_t>(x.ref)].x(),
                    r.keypoints_px[static_cast<std::size_t>(x.ref)].y());
  }
  cv::setRNGSeed(1);  // reproducible answers for the same query
  std::vector<unsigned char> mh, mf;
  const cv::Mat H = cv::findHomography(pr, pq, cv::USAC_MAGSAC, o.homography_px, mh, 10000, 0.999);
  const cv::Mat F = cv::findFundamentalMat(pr, pq, cv::USAC_MAGSAC, o.fundamental_px, 0.999, 10000, mf);
  const int nh = H.empty() ? 0 : cv::countNonZero(mh);
  const int nf = F.empty() || F.rows != 3 ? 0 : cv::countNonZero(mf);
  const std::vector<unsigned char>& mask = nh >= nf ? mh : mf;
  v.inliers = std::max(nh, nf);
  v.homography = nh, v.fundamental = nf;
  v.model = v.inliers == 0 ? "" : (nh >= nf ? "homography" : "fundamental");
  if (v.inliers > 0)
    for (std::size_t i = 0; i < m.size(); ++i)
      if (mask[i]) v.inlier_matches.push_back(m[i]);
  return v;
}

}  // namespace

QueryResult query_image_database(const ImageDatabase& db, const core::GrayImage& image,
                                 const std::optional<core::PinholeCamera>& camera, const QueryOptions& options) {
  const auto t0 = Clock::now();
  const ImageFeatures f = extract_features(image, db.options.features);
  const double extract_ms = ms_since(t0);
  std::optional<core::PinholeCamera> cw;
  if (camera) {
    cw = camera->scaled(f.scale);
    cw->width = f.width, cw->height = f.height;
  }
  QueryResult r = query_image_database(db, f, cw, options);
  r.extract_ms = extract_ms;
  return r;
}

QueryResult query_image_database(const ImageDatabase& db, const ImageFeatures& f,
                                 const std::optional<core::PinholeCamera>& camera, const QueryOptions& o) {
  o.check();
  QueryResult res;
  if (db.images.empty()) {
    res.reason = "the database has no image";
    return res;
  }
  // 1. Candidates: all images, or the posed ones within the prior's radius (TC-Image's radio fix).
  auto t = Clock::now();
  std::vector<int> cand;
  for (std::size_t i = 0; i < db.images.size(); ++i) {
    const ImageRecord& im = db.images[i];
    if (o.prior) {
      if (!im.building_from_camera) continue;
      const Eigen::Vector2d d = im.building_from_camera->translation().head<2>() - o.prior->position_in_building;
      if (d.norm() > o.prior->radius_m) continue;
    }
    cand.push_back(static_cast<int>(i));
  }
  if (cand.empty()) {
    res.reason = "no posed reference image within the prior's radius";
    return res;
  }
  // 2. Global retrieval: cosine of the unit VLAD vectors, top-k.
  int dim = 0;
  const std::vector<float> qv = compute_vlad(descriptor_vectors(f, db.options.features, dim), db.vocabulary);
  std::vector<Candidate> scored;
  for (int i : cand) {
    const std::vector<float>& v = db.images[static_cast<std::size_t>(i)].vlad;
    double s = 0;
    for (std::size_t j = 0; j < v.size() && j < qv.size(); ++j) s += double(v[j]) * qv[j];
    Candidate c;
    c.image = i, c.score = s;
    scored.push_back(c);
  }
  const std::size_t k = std::min(scored.size(), static_cast<std::size_t>(o.top_k));
  std::partial_sort(scored.begin(), scored.begin() + static_cast<long>(k), scored.end(),
                    [](const Candidate& a, const Candidate& b) { return a.score > b.score; });
  scored.resize(k);
  res.retrieve_ms = ms_since(t);

  // 3. Ratio-test matching and geometric verification of the shortlist; re-rank by inliers.
  t = Clock::now();
  const auto tm0 = Clock::now();
  const Matcher matcher(f, db.options.features);
  res.match_ms += ms_since(tm0);
  std::vector<Verified> ver(scored.size());
  for (std::size_t c = 0; c < scored.size(); ++c) {
    const ImageRecord& im = db.images[static_cast<std::size_t>(scored[c].image)];
    const auto tm = Clock::now();
    const std::vector<Match> m = matcher.match(im.features, o.ratio);
    res.match_ms += ms_since(tm);
    scored[c].matches = static_cast<int>(m.size());
    ver[c] = verify(f, im.features, m, o);
    scored[c].inliers = ver[c].inliers;
    scored[c].model = ver[c].model;
    scored[c].homography_inliers = ver[c].homography;
    scored[c].fundamental_inliers = ver[c].fundamental;
  }
  std::vector<std::size_t> order(scored.size());
  for (std::size_t i = 0; i < order.size(); ++i) order[i] = i;
  auto verified = [&](std::size_t i) { return scored[i].inliers >= o.min_inliers; };
  std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) {
    if (verified(a) != verified(b)) return verified(a);
    if (verified(a)) return scored[a].inliers > scored[b].inliers;
    return scored[a].score > scored[b].score;
  });
  for (std::size_t i : order) res.top.push_back(scored[i]);
  res.verify_ms = ms_since(t);
  if (!verified(order[0])) {
    res.reason = "no reference image verified (best " + std::to_string(scored[order[0]].inliers) + " inliers < " +
                 std::to_string(o.min_inliers) + ")";
    return res;
  }
  // Room: that of the image with most inliers; confidence = its room's best inliers over the sum of
  // the best inliers of every room that verified (1 when only one room verifies).
  std::map<std::string, int> best_per_room;
  for (std::size_t i : order)
    if (verified(i)) {
      int& b = best_per_room[db.images[static_cast<std::size_t>(scored[i].image)].room];
      b = std::max(b, scored[i].inliers);
    }
  res.status = core::Status::ok;
  res.room = db.images[static_cast<std::size_t>(scored[order[0]].image)].room;
  double sum = 0;
  for (const auto& [room, n] : best_per_room) sum += n;
  res.confidence = best_per_room[res.room] / sum;
  {
    std::vector<std::pair<int, std::string>> close;  // (inliers, room) of the rooms near the best
    for (const auto& [room, n] : best_per_room)
      if (room != res.room && n >= o.room_ambiguity_ratio * best_per_room[res.room]) close.emplace_back(n, room);
    if (!close.empty()) {
      std::sort(close.rbegin(), close.rend());
      res.status = core::Status::ambiguous;
      res.rooms.push_back(res.room);
      std::string list = res.room + " (" + std::to_string(best_per_room[res.room]) + " inliers)";
      for (const auto& [n, room] : close) {
        res.rooms.push_back(room);
        list += ", " + room + " (" + std::to_string(n) + ")";
      }
      res.reason = "the photo verifies against several rooms about equally: " + list;
    }
  }

  // 4. Pose: 2D–3D links through the verified matches of the chosen room's images.
  if (!o.compute_pose || !camera) return res;
  t = Clock::now();
  std::vector<cv::Point3f> obj;
  std::vector<cv::Point2f> img;
  std::vector<char> used(f.size(), 0);
  for (std::size_t i : order) {
    if (!verified(i)) break;
    const ImageRecord& im = db.images[static_cast<std::size_t>(scored[i].image)];
    if (im.room != res.room || im.points_in_building.empty()) continue;
    for (const Match& m : ver[i].inlier_matches) {
      const Eigen::Vector3f& p = im.points_in_building[static_cast<std::size_t>(m.ref)];
      if (!std::isfinite(p.x()) || used[static_cast<std::size_t>(m.query)]) continue;
      used[static_cast<std::size_t>(m.query)] = 1;
      obj.emplace_back(p.x(), p.y(), p.z());
      img.emplace_back(f.keypoints_px[static_cast<std::size_t>(m.query)].x(),
                       f.keypoints_px[static_cast<std::size_t>(m.query)].y());
    }
  }
  res.pnp_correspondences = static_cast<int>(obj.size());
  if (static_cast<int>(obj.size()) < o.min_pnp_inliers) {
    res.reason =
        "room only: " + std::to_string(obj.size()) + " 2D-3D links (< " + std::to_string(o.min_pnp_inliers) + ")";
    res.pose_ms = ms_since(t);
    return res;
  }
  const core::PinholeCamera& c = *camera;
  const cv::Matx33d K(c.fx, 0, c.cx, 0, c.fy, c.cy, 0, 0, 1);
  const cv::Mat dist = (cv::Mat_<double>(1, 5) << c.k1, c.k2, c.p1, c.p2, c.k3);
  cv::UsacParams up;
  up.sampler = cv::SAMPLING_UNIFORM;
  up.score = cv::SCORE_METHOD_MAGSAC;
  up.loMethod = cv::LOCAL_OPTIM_SIGMA;
  up.maxIterations = 10000;
  up.confidence = 0.999;
  up.threshold = o.pnp_px;
  up.randomGeneratorState = 1;
  cv::Mat rvec, tvec, inl;
  cv::Mat K_mat(K);
  bool ok = false;
  try {
    ok = cv::solvePnPRansac(obj, img, K_mat, dist, rvec, tvec, inl, up);
  } catch (const cv::Exception&) {
    ok = false;
  }
  std::vector<int> inliers;
  if (ok && !inl.empty()) inliers.assign(inl.ptr<int>(0), inl.ptr<int>(0) + inl.total());
  if (!ok || static_cast<int>(inliers.size()) < o.min_pnp_inliers) {
    res.reason = "room only: PnP found " + std::to_string(inliers.size()) + " inliers (< " +
                 std::to_string(o.min_pnp_inliers) + ")";
    res.pose_ms = ms_since(t);
    return res;
  }
  // Levenberg–Marquardt on the inliers only (outliers would pull a least-squares refinement).
  std::vector<cv::Point3f> oi;
  std::vector<cv::Point2f> ii;
  for (int i : inliers) oi.push_back(obj[static_cast<std::size_t>(i)]), ii.push_back(img[static_cast<std::size_t>(i)]);
  cv::solvePnPRefineLM(oi, ii, K_mat, dist, rvec, tvec);
  std::vector<cv::Point2f> proj;
  cv::projectPoints(oi, rvec, tvec, K_mat, dist, proj);
  double ss = 0;
  for (std::size_t i = 0; i < ii.size(); ++i) ss += std::pow(cv::norm(proj[i] - ii[i]), 2);
  res.pnp_rms_px = std::sqrt(ss / static_cast<double>(ii.size()));
  cv::Matx33d R;
  cv::Rodrigues(rvec, R);
  Eigen::Isometry3d camera_from_building = Eigen::Isometry3d::Identity();
  for (int a = 0; a < 3; ++a) {
    for (int b = 0; b < 3; ++b) camera_from_building.linear()(a, b) = R(a, b);
    camera_from_building.translation()(a) = tvec.at<double>(a);
  }
  res.building_from_camera = camera_from_building.inverse();
  res.pnp_inliers = static_cast<int>(inliers.size());
  res.pose_ms = ms_since(t);
  const double from_prior_m =
      o.prior ? (res.building_from_camera.translation().head<2>() - o.prior->position_in_building).norm() : 0.0;
  if (o.prior && from_prior_m > o.prior->radius_m) {
    std::ostringstream os;
    os.precision(3);
    os << "the pose is " << from_prior_m << " m from the prior's centre, outside its " << o.prior->radius_m
       << " m: not an answer (the room stands)";
    res.reason = res.reason.empty() ? os.str() : res.reason + "; " + os.str();
    return res;
  }
  res.has_pose = true;
  return res;
}

}  // namespace bimloc::survey
