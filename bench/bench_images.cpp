// Image-retrieval positioning timings (targets: a query ≤ 50 ms against 1,000 images at
// about 1 MP, build ≥ 10 images/s). Prints `bench images ...` lines with medians.
//
// Build rate: (a) the six 12 MP TU Delft ceiling photos as they are (JPEG decode included, reduced
// DCT decode), (b) 24 synthetic 1 MP PNGs (rotated / scaled / cropped views of the photos).
// Query: a 1,000-image database synthesised cheaply: 24 views are extracted for real, then each of
// the 1,000 records takes one view's features with a random 80 % of its keypoints, jittered by
// 0.5 px, and its own VLAD (the vocabulary is trained on the 24 views). Queries are fresh warps of
// views. Ours: VLAD top-5 → matching → verification. Baseline, same process: matching +
// verification against every candidate without VLAD (top_k = all), measured on the first 100
// records and scaled to 1,000 (it is linear in the number of images; the full run takes minutes).
#include <unistd.h>

#include <Eigen/Geometry>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <random>
#include <string>
#include <vector>

#include "bimloc/core/angles.h"
#include "bimloc/core/timing.h"
#include "bimloc/survey/common/image_io.h"
#include "bimloc/survey/images/images.h"

using namespace bimloc::survey;
namespace core = bimloc::core;
using core::Clock;
namespace fs = std::filesystem;

namespace {

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.empty() ? 0 : v[v.size() / 2];
}

using core::ms_since;

// Similarity about the centre of `in` onto a w × h canvas (bilinear), grey 0 outside.
core::GrayImage view(const core::GrayImage& in, double angle_deg, double scale, double dx, double dy, int w, int h) {
  const double a = core::rad_from_deg(angle_deg), c = std::cos(a) / scale, s = std::sin(a) / scale;
  core::GrayImage out;
  out.width = w, out.height = h;
  out.pixels.assign(static_cast<std::size_t>(w) * h, 0);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      const double X = x - w / 2.0 - dx, Y = y - h / 2.0 - dy;
      const double u = c * X + s * Y + in.width / 2.0, v = -s * X + c * Y + in.height / 2.0;
      if (u < 0 || v < 0 || u >= in.width - 1 || v >= in.height - 1) continue;
      const int u0 = static_cast<int>(u), v0 = static_cast<int>(v);
      const double p = u - u0, q = v - v0;
      out.pixels[static_cast<std::size_t>(y) * w + x] =
          static_cast<std::uint8_t>((1 - p) * (1 - q) * in.at(u0, v0) + p * (1 - q) * in.at(u0 + 1, v0) +
                                    (1 - p) * q * in.at(u0, v0 + 1) + p * q * in.at(u0 + 1, v0 + 1));
    }
  return out;
}

}  // namespace

int main() {
  const std::string shared = BIMLOC_PUBLIC_DATA_DIR;
  const std::string ceiling = shared + "/tud-ceiling-images-fixture";
  const std::vector<std::string> photos = {
      ceiling + "/database/430_db_photo.jpg", ceiling + "/database/470_db_photo.jpg",
      ceiling + "/user/430_user_photo.jpg",   ceiling + "/user/430_user1_photo.jpg",
      ceiling + "/user/470_user_photo.jpg",   ceiling + "/user/470_user1_photo.jpg"};
  for (const auto& p : photos)
    if (!fs::exists(p)) {
      std::fprintf(stderr, "bench_images: %s missing\n", p.c_str());
      return 1;
    }
  const fs::path tmp = fs::temp_directory_path() / ("bench_images_" + std::to_string(::getpid()));
  fs::create_directories(tmp);
  ImageDbOptions options;                                      // defaults: fast-sift, 4000 keypoints, 64 words, ~1 MP
  if (const char* t = std::getenv("BENCH_IMAGES_FEATURES")) {  // e.g. orb
    const auto type = feature_type_from_string(t);
    if (!type) {
      std::fprintf(stderr, "bench_images: BENCH_IMAGES_FEATURES=%s is not a feature type\n", t);
      return 2;
    }
    options.features.type = *type;
  }
  std::printf("bench images features %s, %d keypoints max, %d words\n", to_string(options.features.type),
              options.features.max_features, options.vocabulary.k);

  // (a) Build from the 12 MP photos.
  {
    std::vector<ReferenceImage> refs;
    for (std::size_t i = 0; i < photos.size(); ++i)
      refs.push_back({"p" + std::to_string(i), photos[i], "r", {}, {}, {}});
    std::vector<double> rate;
    for (int run = 0; run < 3; ++run) {
      BuildStats st;
      build_image_database(refs, nullptr, options, &st);
      rate.push_back(st.images / st.total_s);
      if (run == 0)
        std::printf(
            "bench images build 12MP-jpeg breakdown: decode + features %.2f s, vocabulary + VLAD %.2f s, total %.2f "
            "s\n",
            st.extract_s, st.vocabulary_s, st.total_s);
    }
    std::printf(
        "bench images build 12MP-jpeg: %.2f images/s (median of 3, %zu images, decode + features + vocabulary)\n",
        median(rate), refs.size());
  }

  // Views at ~1 MP (1152 × 864) of the photos.
  std::vector<core::GrayImage> sources;
  for (const auto& p : photos) sources.push_back(read_working_image(p, 1'000'000).image);
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> ang(-180, 180), sc(0.8, 1.2), sh(-100, 100);
  std::vector<core::GrayImage> views;
  std::vector<ReferenceImage> view_refs;
  for (int i = 0; i < 24; ++i) {
    views.push_back(
        view(sources[static_cast<std::size_t>(i) % sources.size()], ang(rng), sc(rng), sh(rng), sh(rng), 1152, 864));
    const std::string path = (tmp / ("v" + std::to_string(i) + ".png")).string();
    write_png(path, views.back());
    view_refs.push_back({"v" + std::to_string(i), path, "room" + std::to_string(i % 6), {}, {}, {}});
  }
  {
    std::vector<double> rd, ex;
    for (const auto& r : view_refs) {
      auto t = Clock::now();
      const WorkingImage w = read_working_image(r.path, 1'000'000);
      rd.push_back(ms_since(t));
      t = Clock::now();
      const ImageFeatures f = extract_features(w.image, options.features);
      ex.push_back(ms_since(t));
    }
    std::printf("bench images 1MP-png per image: read %.1f ms, features %.1f ms (medians)\n", median(rd), median(ex));
  }
  ImageDatabase base;
  {
    std::vector<double> rate;
    for (int run = 0; run < 3; ++run) {
      BuildStats st;
      base = build_image_database(view_refs, nullptr, options, &st);
      rate.push_back(st.images / st.total_s);
      if (run == 0)
        std::printf(
            "bench images build 1MP-png breakdown: decode + features %.2f s, vocabulary + VLAD %.2f s, total %.2f s\n",
            st.extract_s, st.vocabulary_s, st.total_s);
    }
    std::printf("bench images build 1MP-png: %.2f images/s (median of 3, %zu images)\n", median(rate),
                view_refs.size());
  }

  if (std::getenv("BENCH_IMAGES_BUILD_ONLY")) return 0;
  // The 1,000-record database.
  ImageDatabase db;
  db.options = base.options;
  db.vocabulary = base.vocabulary;
  std::normal_distribution<float> jitter(0, 0.5f);
  std::uniform_real_distribution<double> keep(0, 1);
  std::size_t kp_total = 0;
  for (int i = 0; i < 1000; ++i) {
    const ImageRecord& src = base.images[static_cast<std::size_t>(i) % base.images.size()];
    ImageRecord r;
    r.name = "s" + std::to_string(i);
    r.room = src.room;
    r.full_width = src.full_width, r.full_height = src.full_height;
    ImageFeatures& f = r.features;
    f.width = src.features.width, f.height = src.features.height, f.scale = src.features.scale;
    f.descriptor_bytes = src.features.descriptor_bytes;
    for (std::size_t j = 0; j < src.features.size(); ++j) {
      if (i >= static_cast<int>(base.images.size()) && keep(rng) > 0.8) continue;
      f.keypoints_px.push_back(src.features.keypoints_px[j] + Eigen::Vector2f(jitter(rng), jitter(rng)));
      f.sizes_px.push_back(src.features.sizes_px[j]);
      f.angles_deg.push_back(src.features.angles_deg[j]);
      const auto* d = src.features.descriptors.data() + j * static_cast<std::size_t>(f.descriptor_bytes);
      f.descriptors.insert(f.descriptors.end(), d, d + f.descriptor_bytes);
    }
    int dim = 0;
    r.vlad = compute_vlad(descriptor_vectors(f, db.options.features, dim), db.vocabulary);
    kp_total += f.size();
    db.images.push_back(std::move(r));
  }
  std::printf("bench images db: %zu records, %.0f keypoints each on average, vocabulary %d x %d\n", db.images.size(),
              double(kp_total) / db.images.size(), db.vocabulary.k, db.vocabulary.dim);
  ImageDatabase db100;
  db100.options = db.options;
  db100.vocabulary = db.vocabulary;
  db100.images.assign(db.images.begin(), db.images.begin() + 100);

  // Queries: fresh views of the sources (another rotation, scale and shift), features extracted once.
  std::vector<ImageFeatures> qf;
  std::vector<core::GrayImage> qimg;
  std::vector<double> extract;
  for (int i = 0; i < 9; ++i) {
    const std::size_t v = static_cast<std::size_t>(i) % views.size();
    qimg.push_back(view(views[v], ang(rng) / 6, sc(rng), sh(rng) / 4, sh(rng) / 4, 1152, 864));
    const auto t = Clock::now();
    qf.push_back(extract_features(qimg.back(), db.options.features));
    extract.push_back(ms_since(t));
  }
  std::vector<double> ours, ours_match, ours_retrieve, base_ms;
  int ours_ok = 0, base_ok = 0;
  for (std::size_t i = 0; i < qf.size(); ++i) {
    const std::string room = base.images[i % views.size()].room;
    const QueryResult r = query_image_database(db, qf[i], std::nullopt);
    ours.push_back(r.retrieve_ms + r.verify_ms + r.pose_ms);
    ours_match.push_back(r.match_ms);
    ours_retrieve.push_back(r.retrieve_ms);
    ours_ok += r.status == core::Status::ok && r.room == room;
    QueryOptions all;
    all.top_k = static_cast<int>(db100.images.size());
    if (i < 3) {  // the baseline is slow: three queries
      const QueryResult b = query_image_database(db100, qf[i], std::nullopt, all);
      base_ms.push_back((b.retrieve_ms + b.verify_ms) * 1000.0 / 100.0);
      base_ok += b.status == core::Status::ok && b.room == room;
    }
  }
  const double q_total = median(extract) + median(ours);
  std::printf(
      "bench images query 1000x1MP: extract %.1f ms + retrieve %.1f ms + match/verify %.1f ms (of it matching %.1f ms) "
      "= %.1f ms median; "
      "correct room %d/%zu\n",
      median(extract), median(ours_retrieve), median(ours) - median(ours_retrieve), median(ours_match), q_total,
      ours_ok, qf.size());
  std::printf(
      "bench images baseline (matching + verification against all, no VLAD; 100 records scaled x10): %.0f ms median; "
      "correct room %d/3\n",
      median(base_ms), base_ok);
  std::printf("bench images ratio baseline/ours (excluding extraction): %.1fx\n", median(base_ms) / median(ours));
  std::error_code ec;
  fs::remove_all(tmp, ec);
  return 0;
}
