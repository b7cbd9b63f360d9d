// Local features, vocabulary and VLAD for the reference-image database.
// OpenCV stays in this file and images.cpp / images_db.cpp.
#include <opencv2/core.hpp>
#include <opencv2/features2d.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/ximgproc/slic.hpp>

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <numeric>
#include <random>
#include <stdexcept>

#include "bimloc/survey/images/images.h"

namespace bimloc::survey {

const char* to_string(FeatureType t) {
  switch (t) {
    case FeatureType::FastSift: return "fast-sift";
    case FeatureType::Sift: return "sift";
    case FeatureType::Orb: return "orb";
    case FeatureType::Akaze: return "akaze";
  }
  return "?";
}

std::optional<FeatureType> feature_type_from_string(const std::string& name) {
  for (FeatureType t : {FeatureType::FastSift, FeatureType::Sift, FeatureType::Orb, FeatureType::Akaze})
    if (name == to_string(t)) return t;
  return std::nullopt;
}

bool is_binary(FeatureType t) { return t == FeatureType::Orb || t == FeatureType::Akaze; }

void FeatureOptions::check() const {
  if (working_max_pixels < 10'000) throw std::invalid_argument("FeatureOptions: working_max_pixels must be >= 10000");
  if (max_features < 10) throw std::invalid_argument("FeatureOptions: max_features must be >= 10");
  if (fast_threshold < 1 || fast_threshold > 254)
    throw std::invalid_argument("FeatureOptions: fast_threshold in [1, 254]");
  if (!(fast_size_px >= 2)) throw std::invalid_argument("FeatureOptions: fast_size_px must be >= 2");
  if (!(salient_fraction >= 0 && salient_fraction <= 1))
    throw std::invalid_argument("FeatureOptions: salient_fraction in [0, 1]");
  if (slic_region_px < 4) throw std::invalid_argument("FeatureOptions: slic_region_px must be >= 4");
}

void VocabularyOptions::check() const {
  if (k < 1 || k > 4096) throw std::invalid_argument("VocabularyOptions: k in [1, 4096]");
  if (max_training < k) throw std::invalid_argument("VocabularyOptions: max_training must be >= k");
  if (iterations < 1) throw std::invalid_argument("VocabularyOptions: iterations must be >= 1");
}

namespace {

// Orientation of a corner by the intensity centroid (Rosin 1999; ORB, Rublee et al. 2011 eq. 2–3):
// θ = atan2(m01, m10) over a disc of radius r. FAST gives none, SIFT descriptors need one for
// rotation invariance (phones photograph a ceiling at any heading).
float intensity_centroid_deg(const cv::Mat& img, float x, float y, int r) {
  const int cx = static_cast<int>(std::lround(x)), cy = static_cast<int>(std::lround(y));
  double m01 = 0, m10 = 0;
  for (int dy = -r; dy <= r; ++dy) {
    const int yy = cy + dy;
    if (yy < 0 || yy >= img.rows) continue;
    const int half = static_cast<int>(std::sqrt(double(r * r - dy * dy)));
    const std::uint8_t* row = img.ptr<std::uint8_t>(yy);
    for (int dx = -half; dx <= half; ++dx) {
      const int xx = cx + dx;
      if (xx < 0 || xx >= img.cols) continue;
      m10 += dx * row[xx];
      m01 += dy * row[xx];
    }
  }
  float a = static_cast<float>(std::atan2(m01, m10) * 180.0 / CV_PI);
  if (a < 0) a += 360.0f;
  return a;
}

// TC-Image's salient superpixels: score = grey variance × grey-level entropy per SLIC region; the
// keypoints in the top fraction of regions (by score) are kept.
void keep_salient(const cv::Mat& img, const FeatureOptions& o, std::vector<cv::KeyPoint>& kps) {
  cv::Mat lab;
  cv::cvtColor(img, lab, cv::COLOR_GRAY2BGR);
  auto slic = cv::ximgproc::createSuperpixelSLIC(lab, cv::ximgproc::SLICO, o.slic_region_px);
  slic->iterate(5);
  cv::Mat labels;
  slic->getLabels(labels);
  const int n = slic->getNumberOfSuperpixels();
  std::vector<std::array<int, 16>> hist(static_cast<std::size_t>(n));
  std::vector<double> sum(n, 0), sum2(n, 0), count(n, 0);
  for (auto& h : hist) h.fill(0);
  for (int y = 0; y < img.rows; ++y) {
    const int* l = labels.ptr<int>(y);
    const std::uint8_t* p = img.ptr<std::uint8_t>(y);
    for (int x = 0; x < img.cols; ++x) {
      const int s = l[x];
      if (s < 0 || s >= n) continue;
      sum[s] += p[x], sum2[s] += double(p[x]) * p[x], count[s] += 1;
      ++hist[static_cast<std::size_t>(s)][p[x] >> 4];
    }
  }
  std::vector<double> score(n, 0);
  for (int s = 0; s < n; ++s) {
    if (count[s] < 1) continue;
    const double mean = sum[s] / count[s], var = sum2[s] / count[s] - mean * mean;
    double entropy = 0;
    for (int b : hist[static_cast<std::size_t>(s)])
      if (b > 0) entropy -= (b / count[s]) * std::log2(b / count[s]);
    score[s] = std::max(0.0, var) * entropy;
  }
  std::vector<double> sorted = score;
  std::sort(sorted.begin(), sorted.end(), std::greater<>());
  const std::size_t keep = std::max<std::size_t>(1, static_cast<std::size_t>(std::ceil(o.salient_fraction * n)));
  const double cut = sorted[std::min(keep, sorted.size()) - 1];
  std::vector<cv::KeyPoint> out;
  for (const cv::KeyPoint& k : kps) {
    const int s = labels.at<int>(std::clamp(static_cast<int>(k.pt.y), 0, img.rows - 1),
                                 std::clamp(static_cast<int>(k.pt.x), 0, img.cols - 1));
    if (s >= 0 && s < n && score[s] >= cut) out.push_back(k);
  }
  kps.swap(out);
}

}  // namespace

ImageFeatures extract_features(const core::GrayImage& image, const FeatureOptions& o) {
  o.check();
  if (image.empty()) throw std::invalid_argument("extract_features: empty image");
  const cv::Mat full(image.height, image.width, CV_8UC1, const_cast<std::uint8_t*>(image.pixels.data()));
  ImageFeatures f;
  const double pixels = double(image.width) * image.height;
  cv::Mat img;
  if (pixels > o.working_max_pixels) {
    f.scale = std::sqrt(o.working_max_pixels / pixels);
    const cv::Size size(static_cast<int>(std::lround(image.width * f.scale)),
                        static_cast<int>(std::lround(image.height * f.scale)));
    cv::resize(full, img, size, 0, 0, cv::INTER_AREA);
  } else {
    img = full;
  }
  f.width = img.cols, f.height = img.rows;

  std::vector<cv::KeyPoint> kps;
  cv::Mat desc;
  auto detect = [&](const cv::Ptr<cv::Feature2D>& detector) { detector->detect(img, kps); };
  switch (o.type) {
    case FeatureType::FastSift: {
      cv::FAST(img, kps, o.fast_threshold, true, cv::FastFeatureDetector::TYPE_9_16);
      // Away from the border by the descriptor's support, so that every descriptor sees image.
      const int margin = static_cast<int>(std::ceil(o.fast_size_px));
      cv::KeyPointsFilter::runByImageBorder(kps, img.size(), margin);
      break;
    }
    case FeatureType::Sift: detect(cv::SIFT::create(0, 3, 0.04, 10, 1.6, CV_8U)); break;
    case FeatureType::Orb: detect(cv::ORB::create(o.max_features * 2)); break;
    case FeatureType::Akaze: detect(cv::AKAZE::create()); break;
  }
  if (o.salient_fraction > 0 && !kps.empty()) keep_salient(img, o, kps);
  cv::KeyPointsFilter::retainBest(kps, o.max_features);
  if (kps.size() > static_cast<std::size_t>(o.max_features)) kps.resize(static_cast<std::size_t>(o.max_features));
  if (!kps.empty()) {
    switch (o.type) {
      case FeatureType::FastSift: {
        const int r = static_cast<int>(std::lround(o.fast_size_px));
        for (cv::KeyPoint& k : kps) {
          k.size = static_cast<float>(o.fast_size_px);
          k.angle = intensity_centroid_deg(img, k.pt.x, k.pt.y, r);
          k.octave = 0;  // first octave, no up-sampling: SIFT computes one octave of its pyramid only
        }
        cv::SIFT::create(0, 3, 0.04, 10, 1.6, CV_8U)->compute(img, kps, desc);
        break;
      }
      case FeatureType::Sift: cv::SIFT::create(0, 3, 0.04, 10, 1.6, CV_8U)->compute(img, kps, desc); break;
      case FeatureType::Orb: cv::ORB::create(o.max_features * 2)->compute(img, kps, desc); break;
      case FeatureType::Akaze: cv::AKAZE::create()->compute(img, kps, desc); break;
    }
  }
  if (!desc.empty() && desc.type() != CV_8U) throw std::logic_error("extract_features: descriptors are not 8-bit");
  f.descriptor_bytes = desc.empty() ? 0 : desc.cols;
  f.keypoints_px.reserve(kps.size());
  for (std::size_t i = 0; i < kps.size(); ++i) {
    f.keypoints_px.emplace_back(kps[i].pt.x, kps[i].pt.y);
    f.sizes_px.push_back(kps[i].size);
    f.angles_deg.push_back(kps[i].angle);
  }
  if (!desc.empty()) {
    if (!desc.isContinuous()) desc = desc.clone();
    f.descriptors.assign(desc.datastart, desc.dataend);
  }
  return f;
}

std::vector<float> descriptor_vectors(const ImageFeatures& f, const FeatureOptions& o, int& dim) {
  const std::size_t n = f.size();
  std::vector<float> v;
  if (is_binary(o.type)) {
    dim = 8 * f.descriptor_bytes;
    v.resize(n * static_cast<std::size_t>(dim));
    for (std::size_t i = 0; i < n; ++i)
      for (int b = 0; b < f.descriptor_bytes; ++b) {
        const std::uint8_t byte =
            f.descriptors[i * static_cast<std::size_t>(f.descriptor_bytes) + static_cast<std::size_t>(b)];
        for (int bit = 0; bit < 8; ++bit)
          v[i * static_cast<std::size_t>(dim) + static_cast<std::size_t>(8 * b + bit)] = float((byte >> bit) & 1);
      }
    return v;
  }
  dim = f.descriptor_bytes;
  v.resize(n * static_cast<std::size_t>(dim));
  for (std::size_t i = 0; i < n; ++i) {
    float* row = v.data() + i * static_cast<std::size_t>(dim);
    const std::uint8_t* d = f.descriptors.data() + i * static_cast<std::size_t>(dim);
    double l1 = 0, l2 = 0;
    for (int j = 0; j < dim; ++j) l1 += d[j], l2 += double(d[j]) * d[j];
    for (int j = 0; j < dim; ++j) {
      // RootSIFT: L1-normalise, then square root (Arandjelović & Zisserman 2012 §2.1); plain SIFT: L2.
      row[j] = o.root_sift ? static_cast<float>(std::sqrt(l1 > 0 ? d[j] / l1 : 0.0))
                           : static_cast<float>(l2 > 0 ? d[j] / std::sqrt(l2) : 0.0);
    }
  }
  return v;
}

Vocabulary train_vocabulary(const std::vector<float>& vectors, int dim, const VocabularyOptions& o) {
  o.check();
  if (dim <= 0 || vectors.size() % static_cast<std::size_t>(dim) != 0)
    throw std::invalid_argument("train_vocabulary: vectors are not a multiple of dim");
  const std::size_t n = vectors.size() / static_cast<std::size_t>(dim);
  if (n == 0)
    throw std::runtime_error("train_vocabulary: no descriptors to train a vocabulary on (no keypoints in any image)");
  std::vector<std::size_t> idx(n);
  std::iota(idx.begin(), idx.end(), 0);
  std::mt19937_64 rng(o.seed);
  if (n > static_cast<std::size_t>(o.max_training)) {
    std::shuffle(idx.begin(), idx.end(), rng);
    idx.resize(static_cast<std::size_t>(o.max_training));
  }
  cv::Mat data(static_cast<int>(idx.size()), dim, CV_32F);
  for (std::size_t i = 0; i < idx.size(); ++i)
    std::copy_n(vectors.data() + idx[i] * static_cast<std::size_t>(dim), dim, data.ptr<float>(static_cast<int>(i)));
  Vocabulary v;
  v.dim = dim;
  v.k = std::min<int>(o.k, data.rows);
  cv::Mat labels, centers;
  cv::setRNGSeed(static_cast<int>(o.seed & 0x7fffffff));
  cv::kmeans(data, v.k, labels,
             cv::TermCriteria(cv::TermCriteria::MAX_ITER + cv::TermCriteria::EPS, o.iterations, 1e-4), 1,
             cv::KMEANS_PP_CENTERS, centers);
  v.centers.assign(centers.ptr<float>(0),
                   centers.ptr<float>(0) + static_cast<std::size_t>(v.k) * static_cast<std::size_t>(dim));
  return v;
}

std::vector<float> compute_vlad(const std::vector<float>& x, const Vocabulary& voc) {
  const std::size_t d = static_cast<std::size_t>(voc.dim), k = static_cast<std::size_t>(voc.k);
  std::vector<double> v(k * d, 0.0);
  const std::size_t n = d ? x.size() / d : 0;
  cv::Mat nearest;
  if (n > 0) {
    // Nearest word of every descriptor (OpenCV's vectorised batch distance; ties go to the lower index).
    const cv::Mat X(static_cast<int>(n), static_cast<int>(d), CV_32F, const_cast<float*>(x.data()));
    const cv::Mat C(static_cast<int>(k), static_cast<int>(d), CV_32F, const_cast<float*>(voc.centers.data()));
    cv::Mat dist;
    cv::batchDistance(X, C, dist, CV_32F, nearest, cv::NORM_L2SQR, 1);
  }
  for (std::size_t i = 0; i < n; ++i) {
    const float* xi = x.data() + i * d;
    const std::size_t best = static_cast<std::size_t>(nearest.at<int>(static_cast<int>(i), 0));
    const float* cb = voc.centers.data() + best * d;
    for (std::size_t j = 0; j < d; ++j) v[best * d + j] += double(xi[j]) - cb[j];  // Jégou 2010 eq. (1)
  }
  for (double& e : v) e = (e < 0 ? -1.0 : 1.0) * std::sqrt(std::abs(e));  // signed square root (power law α = 0.5)
  double total = 0;
  for (std::size_t c = 0; c < k; ++c) {  // intra-normalisation (Arandjelović & Zisserman 2013 §3)
    double s = 0;
    for (std::size_t j = 0; j < d; ++j) s += v[c * d + j] * v[c * d + j];
    if (s > 0) {
      const double inv = 1.0 / std::sqrt(s);
      for (std::size_t j = 0; j < d; ++j) v[c * d + j] *= inv;
      total += 1.0;
    }
  }
  std::vector<float> out(k * d, 0.0f);
  if (total > 0) {
    const double inv = 1.0 / std::sqrt(total);  // every non-empty block has unit norm: global L2 = √blocks
    for (std::size_t i = 0; i < out.size(); ++i) out[i] = static_cast<float>(v[i] * inv);
  }
  return out;
}

}  // namespace bimloc::survey
