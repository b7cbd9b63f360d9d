// Up-view positioning: camera model, EXIF, light detection, nearest-light index, position.
// OpenCV stays in this file (and upview_synth.cpp).
#include "bimloc/survey/upview/upview.h"

#include <unistd.h>

#include <Eigen/Geometry>
#include <nlohmann/json.hpp>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <limits>
#include <sstream>

#include "bimloc/core/angles.h"
#include "bimloc/core/atomic_file.h"
#include "bimloc/core/camera.h"
#include "bimloc/core/gravity.h"
#include "bimloc/survey/common/image_io.h"

namespace bimloc::survey {

using Eigen::Matrix3d;
using Eigen::Vector2d;
using Eigen::Vector3d;

// ---- camera --------------------------------------------------------------------------------------

namespace {

cv::Mat as_mat(const core::GrayImage& g) {
  return cv::Mat(g.height, g.width, CV_8UC1, const_cast<std::uint8_t*>(g.pixels.data()));
}

}  // namespace

// ---- detection -----------------------------------------------------------------------------------

void DetectOptions::check() const {
  if (working_max_pixels < 0) throw std::invalid_argument("DetectOptions: working_max_pixels must be >= 0");
  if (!(min_contrast > 0)) throw std::invalid_argument("DetectOptions: min_contrast must be > 0");
  if (!(global_level > 0 && global_level < 1)) throw std::invalid_argument("DetectOptions: global_level in (0, 1)");
  if (!(edge_level > 0 && edge_level < 1)) throw std::invalid_argument("DetectOptions: edge_level in (0, 1)");
  if (!(square_max_aspect >= 1 && linear_min_aspect > square_max_aspect))
    throw std::invalid_argument("DetectOptions: need 1 <= square_max_aspect < linear_min_aspect");
  if (!(min_fill >= 0 && min_fill <= 1)) throw std::invalid_argument("DetectOptions: min_fill in [0, 1]");
  if (!(min_relative_area >= 0 && min_relative_area < 1))
    throw std::invalid_argument("DetectOptions: min_relative_area in [0, 1)");
  if (!(clipped_level > 10 && clipped_level <= 255))
    throw std::invalid_argument("DetectOptions: clipped_level in (10, 255]");
  if (!(min_clipped_fraction >= 0 && min_clipped_fraction <= 1))
    throw std::invalid_argument("DetectOptions: min_clipped_fraction in [0, 1]");
  if (!(part_max_area >= 0 && part_max_area < 1)) throw std::invalid_argument("DetectOptions: part_max_area in [0, 1)");
}

namespace {

double bilinear(const cv::Mat& m, double x, double y) {
  x = std::clamp(x, 0.0, m.cols - 1.001);
  y = std::clamp(y, 0.0, m.rows - 1.001);
  const int x0 = static_cast<int>(x), y0 = static_cast<int>(y);
  const double a = x - x0, b = y - y0;
  const float* r0 = m.ptr<float>(y0);
  const float* r1 = m.ptr<float>(y0 + 1);
  return (1 - a) * (1 - b) * r0[x0] + a * (1 - b) * r0[x0 + 1] + (1 - a) * b * r1[x0] + a * b * r1[x0 + 1];
}

double percentile(std::vector<float> v, double q) {
  if (v.empty()) return 0;
  const std::size_t k = static_cast<std::size_t>(q * static_cast<double>(v.size() - 1));
  std::nth_element(v.begin(), v.begin() + static_cast<long>(k), v.end());
  return v[k];
}

double polygon_area(const std::vector<Vector2d>& p, Vector2d* centroid = nullptr) {
  double a2 = 0;
  Vector2d c = Vector2d::Zero();
  for (std::size_t i = 0; i < p.size(); ++i) {
    const Vector2d& u = p[i];
    const Vector2d& w = p[(i + 1) % p.size()];
    const double cr = u.x() * w.y() - w.x() * u.y();
    a2 += cr;
    c += (u + w) * cr;
  }
  if (centroid && a2 != 0) *centroid = c / (3.0 * a2);
  return 0.5 * a2;
}

}  // namespace

DetectResult detect_lights(const core::GrayImage& image, const DetectOptions& o) {
  o.check();
  DetectResult r;
  if (image.empty()) return r;
  const cv::Mat full = as_mat(image);
  const double pixels = static_cast<double>(image.width) * image.height;
  r.scale =
      (o.working_max_pixels > 0 && pixels > o.working_max_pixels) ? std::sqrt(o.working_max_pixels / pixels) : 1.0;
  cv::Mat work8;
  if (r.scale < 1)
    cv::resize(full, work8, cv::Size(), r.scale, r.scale, cv::INTER_AREA);
  else
    work8 = full;
  cv::Mat work;
  work8.convertTo(work, CV_32F);
  cv::Mat smooth;
  cv::GaussianBlur(work, smooth, cv::Size(5, 5), 1.0);

  // Gross step: background = median, peak = brightest smoothed pixel; threshold between them.
  int hist[256] = {0};
  for (int y = 0; y < work8.rows; ++y) {
    const std::uint8_t* row = work8.ptr<std::uint8_t>(y);
    for (int x = 0; x < work8.cols; ++x) ++hist[row[x]];
  }
  long acc = 0, half = static_cast<long>(work8.total() / 2);
  int median = 0;
  for (; median < 255 && acc + hist[median] <= half; ++median) acc += hist[median];
  double peak = 0;
  cv::minMaxLoc(smooth, nullptr, &peak);
  r.background = median, r.peak = peak;
  if (peak - median < o.min_contrast) return r;
  r.threshold = median + o.global_level * (peak - median);
  cv::Mat binary = smooth > r.threshold;
  if (o.close_px > 0) {
    const cv::Mat k = cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(2 * o.close_px + 1, 2 * o.close_px + 1));
    cv::morphologyEx(binary, binary, cv::MORPH_CLOSE, k);
  }
  std::vector<std::vector<cv::Point>> contours;
  cv::findContours(binary, contours, cv::RETR_EXTERNAL, cv::CHAIN_APPROX_NONE);

  struct Candidate {
    LightDetection d;
    double clipped = 0;  // fraction of its pixels within 10 grey levels of clipped_level
  };
  std::vector<Candidate> found;
  const double inv = 1.0 / r.scale;
  auto touches_border = [&](const cv::Rect& box) {
    return box.x <= o.border_margin_px || box.y <= o.border_margin_px ||
           box.x + box.width >= work.cols - o.border_margin_px || box.y + box.height >= work.rows - o.border_margin_px;
  };
  auto too_small = [&](const std::vector<cv::Point>& c) {
    return cv::contourArea(c) + static_cast<double>(c.size()) / 2 < o.min_area_px;
  };
  // Measures one blob (its refined outline, plateau, shape) and keeps it unless it is no light.
  auto measure = [&](const std::vector<cv::Point>& c, bool cut) {
    const cv::Rect box = cv::boundingRect(c);
    // Region of interest with a ring of background around the blob.
    const int pad = std::max(4, static_cast<int>(0.25 * std::min(box.width, box.height)) + o.close_px);
    const cv::Rect roi =
        (box + cv::Size(2 * pad, 2 * pad) - cv::Point(pad, pad)) & cv::Rect(0, 0, work.cols, work.rows);
    cv::Mat blob = cv::Mat::zeros(roi.size(), CV_8U);
    cv::drawContours(blob, std::vector<std::vector<cv::Point>>{c}, 0, cv::Scalar(255), cv::FILLED, cv::LINE_8,
                     cv::noArray(), 0, -roi.tl());
    cv::Mat ring;
    cv::dilate(blob, ring, cv::getStructuringElement(cv::MORPH_RECT, cv::Size(5, 5)));
    std::vector<float> inside, outside;
    int near_clip = 0;
    const cv::Mat s_roi = smooth(roi);
    for (int y = 0; y < roi.height; ++y)
      for (int x = 0; x < roi.width; ++x) {
        const float v = s_roi.at<float>(y, x);
        if (blob.at<std::uint8_t>(y, x)) {
          inside.push_back(v);
          near_clip += work8.at<std::uint8_t>(y + roi.y, x + roi.x) >= o.clipped_level - 10;
        } else if (!ring.at<std::uint8_t>(y, x)) {
          outside.push_back(v);
        }
      }
    Candidate cand;
    LightDetection& d = cand.d;
    d.cut_by_border = cut;
    cand.clipped = inside.empty() ? 0 : static_cast<double>(near_clip) / static_cast<double>(inside.size());
    d.plateau = percentile(inside, 0.9);
    d.background = outside.size() > 8 ? percentile(outside, 0.5) : median;
    if (d.plateau - d.background < o.min_contrast) {
      ++r.rejected_dim;
      return;
    }
    // Edge refinement: the iso-line at edge_level between the local background and the plateau,
    // found with sub-pixel precision along the gradient. For a symmetric blur this is where the
    // gradient peaks, i.e. what the paper's Canny/Laplacian edge step finds, but it keeps its place
    // under over-exposure (the plateau clips, the mid-level crossing does not move).
    const double level = d.background + o.edge_level * (d.plateau - d.background);
    cv::Mat local = s_roi > level;
    if (o.close_px > 0) {
      const cv::Mat k = cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(2 * o.close_px + 1, 2 * o.close_px + 1));
      cv::morphologyEx(local, local, cv::MORPH_CLOSE, k);
    }
    local &= ring;  // stay on this blob
    std::vector<std::vector<cv::Point>> lc;
    cv::findContours(local, lc, cv::RETR_EXTERNAL, cv::CHAIN_APPROX_NONE);
    if (lc.empty()) return;
    const auto best = std::max_element(
        lc.begin(), lc.end(), [](const auto& a, const auto& b) { return cv::contourArea(a) < cv::contourArea(b); });
    std::vector<Vector2d> outline;
    outline.reserve(best->size());
    for (const cv::Point& p : *best) {
      const double px = p.x + roi.x, py = p.y + roi.y;
      Vector2d e(px, py);
      if (o.refine_edges && o.close_px == 0) {
        const double gx = bilinear(smooth, px + 1, py) - bilinear(smooth, px - 1, py);
        const double gy = bilinear(smooth, px, py + 1) - bilinear(smooth, px, py - 1);
        const double g = std::hypot(gx, gy);
        if (g > 1e-3) {
          const Vector2d n(-gx / g, -gy / g);  // outwards: intensity falls
          double prev = bilinear(smooth, px - n.x(), py - n.y());
          for (double t = -0.75; t <= 2.5; t += 0.25) {
            const double v = bilinear(smooth, px + t * n.x(), py + t * n.y());
            if (prev >= level && v < level) {
              const double f = (prev - level) / (prev - v);
              e = Vector2d(px, py) + (t - 0.25 + 0.25 * f) * n;
              break;
            }
            prev = v;
          }
        }
      } else {
        // Without refinement the contour runs through the boundary pixels' centres: half a pixel in.
      }
      outline.push_back((e + Vector2d(0.5, 0.5)) * inv - Vector2d(0.5, 0.5));
    }
    Vector2d centroid = Vector2d::Zero();
    const double area = std::abs(polygon_area(outline, &centroid));
    std::vector<cv::Point2f> pts;
    for (const Vector2d& p : outline) pts.emplace_back(static_cast<float>(p.x()), static_cast<float>(p.y()));
    std::vector<cv::Point2f> hull;
    cv::convexHull(pts, hull);
    const double hull_area = cv::contourArea(hull), hull_perimeter = cv::arcLength(hull, true);
    const cv::RotatedRect rect = cv::minAreaRect(pts);
    d.length_px = std::max(rect.size.width, rect.size.height);
    d.width_px = std::min(rect.size.width, rect.size.height);
    double angle = rect.angle + (rect.size.width >= rect.size.height ? 0.0 : 90.0);
    d.angle_deg = std::fmod(std::fmod(angle, 180.0) + 180.0, 180.0);
    d.area_px = area;
    d.centroid_px = centroid;
    d.circularity = hull_perimeter > 0 ? 4 * M_PI * hull_area / (hull_perimeter * hull_perimeter) : 0;
    // Lights are convex; sky and branches seen through a window are not.
    if (hull_area > 0 && area / hull_area < o.min_solidity) {
      ++r.rejected_shape;
      return;
    }
    const double aspect = d.width_px > 0 ? d.length_px / d.width_px : 1e9;
    const double fill = d.length_px * d.width_px > 0 ? hull_area / (d.length_px * d.width_px) : 0;
    if (aspect >= o.linear_min_aspect)
      d.shape = LightShape::Linear;
    else if (fill < o.round_max_fill && aspect < 2.0)
      d.shape = LightShape::Round;
    else if (aspect <= o.square_max_aspect)
      d.shape = LightShape::Square;
    else
      d.shape = LightShape::Rectangular;
    // A tube or panel fills its rectangle; one cut obliquely by a beam in front of it does not.
    if (d.shape != LightShape::Round && !cut && area < o.min_fill * d.length_px * d.width_px) {
      ++r.rejected_shape;
      return;
    }
    d.outline_px = std::move(outline);
    found.push_back(std::move(cand));
  };

  // Blobs cut by the border are kept as partial lights. Luminaires butted end to end form one blob;
  // when that blob runs out of the image, a higher threshold splits the fully visible ones off at
  // their (slightly darker) end caps; a split piece narrower than its blob is the bright core of a
  // louvred tube, not a luminaire.
  const bool split = o.split_level > o.global_level;
  cv::Mat cut_blob = cv::Mat::zeros(work.size(), CV_32S);  // 1 + index into cut_width
  std::vector<double> cut_width;                           // short side of each cut blob (working px)
  for (const std::vector<cv::Point>& c : contours) {
    if (too_small(c)) {
      ++r.rejected_small;
    } else if (!touches_border(cv::boundingRect(c))) {
      measure(c, false);
    } else {
      ++r.rejected_border;  // not fully in view: its size would be wrong
      if (!split) {
        measure(c, true);
        continue;
      }
      const cv::Size2f size = cv::minAreaRect(c).size;
      cut_width.push_back(std::min(size.width, size.height));
      cv::drawContours(cut_blob, std::vector<std::vector<cv::Point>>{c}, 0,
                       cv::Scalar(static_cast<double>(cut_width.size())), cv::FILLED);
    }
  }
  if (!cut_width.empty()) {
    cv::Mat high = (smooth > median + o.split_level * (peak - median)) & (cut_blob > 0);
    std::vector<std::vector<cv::Point>> parts;
    cv::findContours(high, parts, cv::RETR_EXTERNAL, cv::CHAIN_APPROX_NONE);
    std::vector<const std::vector<cv::Point>*> at_border(cut_width.size(), nullptr);  // largest piece per cut blob
    for (const std::vector<cv::Point>& c : parts) {
      if (too_small(c)) {
        ++r.rejected_small;
        continue;
      }
      const int parent = cut_blob.at<int>(c.front());
      if (touches_border(cv::boundingRect(c))) {
        const std::vector<cv::Point>*& piece = at_border[static_cast<std::size_t>(std::max(parent, 1) - 1)];
        if (!piece || cv::contourArea(c) > cv::contourArea(*piece)) piece = &c;
        continue;
      }
      const cv::RotatedRect rect = cv::minAreaRect(c);
      if (parent > 0 &&
          std::min(rect.size.width, rect.size.height) < 0.7 * cut_width[static_cast<std::size_t>(parent - 1)]) {
        ++r.rejected_part;
        continue;
      }
      measure(c, false);
    }
    for (const std::vector<cv::Point>* c : at_border)
      if (c) measure(*c, true);
  }

  // Reflections and glare are much dimmer than the lights themselves; daylight does not clip when
  // the lights do; highlights are much smaller than the lights.
  double brightest = 0, brightest_plateau = 0, largest = 0;
  for (const Candidate& c : found) {
    if (c.d.cut_by_border) continue;  // a window at the border may clip, or outshine the lights
    brightest = std::max(brightest, c.d.plateau - c.d.background);
    brightest_plateau = std::max(brightest_plateau, c.d.plateau);
    largest = std::max(largest, c.d.area_px);
  }
  const bool clips = o.min_clipped_fraction > 0 && brightest_plateau >= o.clipped_level;
  std::vector<const LightDetection*> kept;
  for (const Candidate& c : found) {
    if (c.d.plateau - c.d.background < o.min_relative_level * brightest)
      ++r.rejected_dim;
    else if (clips && c.clipped < o.min_clipped_fraction)
      ++r.rejected_unclipped;
    else if (!c.d.cut_by_border && c.d.area_px < o.min_relative_area * largest)
      ++r.rejected_small;
    else
      kept.push_back(&c.d);
  }
  // End caps and brackets: small, just beyond a linear light's end, on its axis.
  auto part_of_another = [&](const LightDetection& d) {
    for (const LightDetection* t : kept) {
      if (t == &d || t->shape != LightShape::Linear || d.area_px > o.part_max_area * t->area_px) continue;
      const double a = core::rad_from_deg(t->angle_deg);
      const Vector2d axis(std::cos(a), std::sin(a)), v = d.centroid_px - t->centroid_px;
      const double along = std::abs(v.dot(axis)), beside = std::abs(axis.x() * v.y() - axis.y() * v.x());
      const double half = 0.5 * t->length_px;
      if (along > half - 0.5 * t->width_px &&
          along < half + 0.5 * std::max(d.length_px, d.width_px) + std::max(t->width_px, 0.05 * t->length_px) &&
          beside < t->width_px)
        return true;
    }
    return false;
  };
  for (const LightDetection* d : kept) {
    if (part_of_another(*d))
      ++r.rejected_part;
    else
      (d->cut_by_border ? r.partial : r.lights).push_back(*d);
  }
  r.status = r.lights.empty() ? core::Status::failed : core::Status::ok;
  if (r.lights.empty()) r.reason = "no light in the image";
  return r;
}

// ---- nearest-light index ---------------------------------------------------------------------------

LightIndex::LightIndex(std::vector<Light> lights, double cell_m) : lights_(std::move(lights)), cell_(cell_m) {
  if (!(cell_m > 0)) throw std::invalid_argument("LightIndex: cell_m must be > 0");
  Vector2d lo(1e300, 1e300), hi(-1e300, -1e300);
  for (const Light& l : lights_) {
    lo = lo.cwiseMin(l.center_in_building.head<2>());
    hi = hi.cwiseMax(l.center_in_building.head<2>());
  }
  if (lights_.empty()) lo = hi = Vector2d::Zero();
  origin_ = lo;
  nx_ = static_cast<int>((hi.x() - lo.x()) / cell_) + 1;
  ny_ = static_cast<int>((hi.y() - lo.y()) / cell_) + 1;
  cells_.assign(static_cast<std::size_t>(nx_) * static_cast<std::size_t>(ny_), {});
  for (std::size_t i = 0; i < lights_.size(); ++i) {
    const Vector2d q = (lights_[i].center_in_building.head<2>() - origin_) / cell_;
    const int cx = std::clamp(static_cast<int>(q.x()), 0, nx_ - 1),
              cy = std::clamp(static_cast<int>(q.y()), 0, ny_ - 1);
    cells_[static_cast<std::size_t>(cy) * static_cast<std::size_t>(nx_) + static_cast<std::size_t>(cx)].push_back(
        static_cast<int>(i));
  }
}

int LightIndex::nearest(const Vector2d& xy, double max_distance_m) const {
  if (lights_.empty()) return -1;
  const Vector2d q = (xy - origin_) / cell_;
  const int cx = std::clamp(static_cast<int>(std::floor(q.x())), 0, nx_ - 1);
  const int cy = std::clamp(static_cast<int>(std::floor(q.y())), 0, ny_ - 1);
  int best = -1;
  double best_d = max_distance_m;
  const int rings = std::max(nx_, ny_);
  for (int r = 0; r <= rings; ++r) {
    for (int y = cy - r; y <= cy + r; ++y) {
      if (y < 0 || y >= ny_) continue;
      const bool edge_row = y == cy - r || y == cy + r;
      for (int x = cx - r; x <= cx + r; x += (edge_row || r == 0) ? 1 : 2 * r) {
        if (x < 0 || x >= nx_) continue;
        for (int i :
             cells_[static_cast<std::size_t>(y) * static_cast<std::size_t>(nx_) + static_cast<std::size_t>(x)]) {
          const double d = (lights_[static_cast<std::size_t>(i)].center_in_building.head<2>() - xy).norm();
          if (d <= best_d) best_d = d, best = i;
        }
      }
    }
    // Every light in ring r + 1 or beyond is at least r·cell away.
    if (r * cell_ >= best_d) break;
  }
  return best;
}

std::vector<int> LightIndex::within(const Vector2d& xy, double radius_m) const {
  std::vector<int> out;
  if (lights_.empty() || !(radius_m >= 0)) return out;
  const Vector2d lo = (xy - origin_).array() / cell_ - radius_m / cell_,
                 hi = (xy - origin_).array() / cell_ + radius_m / cell_;
  const int x0 = std::max(0, static_cast<int>(std::floor(lo.x()))),
            x1 = std::min(nx_ - 1, static_cast<int>(std::floor(hi.x())));
  const int y0 = std::max(0, static_cast<int>(std::floor(lo.y()))),
            y1 = std::min(ny_ - 1, static_cast<int>(std::floor(hi.y())));
  for (int y = y0; y <= y1; ++y)
    for (int x = x0; x <= x1; ++x)
      for (int i : cells_[static_cast<std::size_t>(y) * static_cast<std::size_t>(nx_) + static_cast<std::size_t>(x)])
        if ((lights_[static_cast<std::size_t>(i)].center_in_building.head<2>() - xy).norm() <= radius_m)
          out.push_back(i);
  return out;
}

// ---- positioning ---------------------------------------------------------------------------------

const char* to_string(UpviewMethod m) {
  switch (m) {
    case UpviewMethod::SimilarTriangles: return "similar_triangles";
    case UpviewMethod::Pinhole: return "pinhole";
    case UpviewMethod::PinholeMulti: return "pinhole_multi";
    case UpviewMethod::Pnp: return "pnp";
  }
  return "?";
}

std::optional<UpviewMethod> upview_method_from_string(std::string_view name) {
  for (UpviewMethod m :
       {UpviewMethod::SimilarTriangles, UpviewMethod::Pinhole, UpviewMethod::PinholeMulti, UpviewMethod::Pnp})
    if (name == to_string(m)) return m;
  return std::nullopt;
}

void LocateOptions::check() const {
  if (gravity_in_camera && !(gravity_in_camera->norm() > 0.5))
    throw std::invalid_argument("LocateOptions: gravity must be a unit vector (towards the floor, camera frame)");
  if (!(max_identity_distance_m > 0)) throw std::invalid_argument("LocateOptions: max_identity_distance_m must be > 0");
  if (!(prior_radius_m > 0)) throw std::invalid_argument("LocateOptions: prior_radius_m must be > 0");
  if (!(heading_tolerance_deg >= 0 && heading_tolerance_deg <= 180))
    throw std::invalid_argument("LocateOptions: heading_tolerance_deg must be in [0, 180]");
  if (!(size_tolerance > 0)) throw std::invalid_argument("LocateOptions: size_tolerance must be > 0");
  if (!(constellation_gate_m > 0)) throw std::invalid_argument("LocateOptions: constellation_gate_m must be > 0");
  if (!(constellation_distance_tolerance >= 0))
    throw std::invalid_argument("LocateOptions: constellation_distance_tolerance must be >= 0");
}

namespace {

std::string two_decimals(double x) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.2f", x);
  return buf;
}

Matrix3d rz(double deg) { return Eigen::AngleAxisd(core::rad_from_deg(deg), Vector3d::UnitZ()).toRotationMatrix(); }

// One detection cut with the horizontal plane one metre above the camera, in the level frame.
struct LevelView {
  std::vector<Vector2d> outline;  // at Δz = 1 (level frame x, y)
  Vector2d centroid = Vector2d::Zero();
  double area = 0, length = 0, width = 0, axis_deg = 0;  // at Δz = 1
  LightShape shape = LightShape::Square;
  double size_at(const Light& l) const {  // Δz that makes this view as big as the light
    if (l.shape == LightShape::Linear || shape == LightShape::Linear) return l.length_m / length;
    if (l.shape == LightShape::Round) return std::sqrt(M_PI * l.size_m * l.size_m / 4.0 / area);
    const double w = l.width_m > 0 ? l.width_m : l.size_m, len = l.length_m > 0 ? l.length_m : l.size_m;
    return std::sqrt(len * w / area);
  }
};

// The paper's similar triangles are this with level = I and the distortion ignored: the pixel
// offset times the scale size/pixels is the metric offset, f times the scale the distance.
LevelView level_view(const LightDetection& d, const core::PinholeCamera& cam, const Matrix3d& level, bool paper) {
  LevelView v;
  v.shape = d.shape;
  v.outline.reserve(d.outline_px.size());
  for (const Vector2d& p : d.outline_px) {
    Vector3d r =
        paper ? Vector3d((p.x() - cam.cx) / cam.fx, (p.y() - cam.cy) / cam.fy, 1.0) : Vector3d(level * cam.ray(p));
    if (r.z() <= 1e-6) r.z() = 1e-6;
    v.outline.emplace_back(r.x() / r.z(), r.y() / r.z());
  }
  v.area = std::abs(polygon_area(v.outline, &v.centroid));
  const Footprint f = measure_footprint(v.outline);
  v.length = f.length, v.width = f.width, v.axis_deg = f.yaw_deg;
  return v;
}

struct Pose {
  double heading_deg = 0;
  Vector3d position = Vector3d::Zero();
  double dz = 0;
};

// Camera pose from one light: p = C_face − Rz(ψ)·Δz·(c_x, c_y, 1).
Pose pose_from_one(const LevelView& v, const Light& l, double heading_deg) {
  Pose p;
  p.heading_deg = heading_deg;
  p.dz = v.size_at(l);
  const Vector3d offset = rz(heading_deg) * Vector3d(p.dz * v.centroid.x(), p.dz * v.centroid.y(), p.dz);
  p.position = Vector3d(l.center_in_building.x(), l.center_in_building.y(), l.face_z()) - offset;
  return p;
}

bool compatible(LightShape detected, LightShape db) {
  if (detected == LightShape::Round || db == LightShape::Round) return detected == db;
  if (detected == LightShape::Linear || db == LightShape::Linear) return detected == db;
  return true;  // square vs rectangular: perspective and blur blur the line between them
}

// Headings that align the view's long axis with the light's (the light is symmetric).
std::vector<double> heading_candidates(const LevelView& v, const Light& l) {
  if (l.shape == LightShape::Round) return {};
  const double period = l.shape == LightShape::Square ? 90.0 : 180.0;
  std::vector<double> out;
  for (double k = 0; k < 360.0; k += period) out.push_back(std::fmod(l.yaw_deg - v.axis_deg + k + 720.0, 360.0));
  return out;
}

// Least squares 2D similarity dst ≈ t + s·R(θ)·src (Umeyama 1991, 2D).
// The candidate nearest heading_deg (modulo 360°), or heading_deg itself when there is none.
double nearest_heading(const std::vector<double>& candidates_deg, double heading_deg) {
  double best = heading_deg, bestd = 1e9;
  for (double x : candidates_deg) {
    const double d = std::abs(std::remainder(x - heading_deg, 360.0));
    if (d < bestd) bestd = d, best = x;
  }
  return best;
}

bool fit_similarity(const std::vector<Vector2d>& src, const std::vector<Vector2d>& dst, double& s, double& theta,
                    Vector2d& t) {
  const std::size_t n = src.size();
  if (n < 2) return false;
  Vector2d ms = Vector2d::Zero(), md = Vector2d::Zero();
  for (std::size_t i = 0; i < n; ++i) ms += src[i], md += dst[i];
  ms /= static_cast<double>(n), md /= static_cast<double>(n);
  double a = 0, b = 0, var = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const Vector2d p = src[i] - ms, q = dst[i] - md;
    a += p.dot(q);
    b += p.x() * q.y() - p.y() * q.x();
    var += p.squaredNorm();
  }
  if (var <= 1e-15) return false;
  theta = std::atan2(b, a);
  s = std::hypot(a, b) / var;
  t = md - s * Eigen::Rotation2Dd(theta).toRotationMatrix() * ms;
  return true;
}

// No prior, two or more lights in view: every database pair (La, Lb) as far apart as the view's
// anchor and partner are at the anchor's Δz (La's size) gives the heading (the angle between the two
// vectors) and with it a pose (pose_from_one). A pose is kept when it puts every light in view on a
// database light of its shape within the gate (a cheap test first, then the full solution with that
// pose as the prior). One distinct pose: Ok; several: Ambiguous with the others as alternatives.
UpviewResult locate_by_constellation(const DetectResult& det, const core::PinholeCamera& cam, const LightIndex& db,
                                     const LocateOptions& o, const std::vector<LevelView>& views, std::size_t anchor) {
  const std::vector<Light>& lights = db.lights();
  const LevelView& av = views[anchor];
  UpviewResult res;
  res.method = o.method;
  std::size_t partner = anchor;
  double lever = 0;
  for (std::size_t i = 0; i < views.size(); ++i) {
    const double d = (views[i].centroid - av.centroid).norm();
    if (i != anchor && d > lever) lever = d, partner = i;
  }
  if (partner == anchor || lever < 1e-6) {
    res.status = core::Status::failed;
    res.reason = "the lights in view coincide: a coarse position (prior) is needed";
    return res;
  }
  const Vector2d v_ab = views[partner].centroid - av.centroid;
  const std::size_t n = views.size();
  // Every light in view explained; with three or more, one may be a distractor (a reflection).
  const std::size_t need = n >= 3 ? n - 1 : n;
  std::vector<UpviewResult> found;
  for (std::size_t a = 0; a < lights.size(); ++a) {
    const Light& la = lights[a];
    if (!compatible(av.shape, la.shape)) continue;
    const double dz = av.size_at(la);
    if (!(dz > 0.2 && dz < 50.0)) continue;
    const double distance = dz * v_ab.norm();
    const double tol = o.constellation_distance_tolerance * distance + 0.1;
    for (int b : db.within(la.center_in_building.head<2>(), distance + tol)) {
      if (static_cast<std::size_t>(b) == a) continue;
      const Light& lb = lights[static_cast<std::size_t>(b)];
      if (!compatible(views[partner].shape, lb.shape) || std::abs(lb.face_z() - la.face_z()) > 0.1) continue;
      const Vector2d w = lb.center_in_building.head<2>() - la.center_in_building.head<2>();
      if (std::abs(w.norm() - distance) > tol) continue;
      const double heading = core::deg_from_rad((std::atan2(w.y(), w.x()) - std::atan2(v_ab.y(), v_ab.x())));
      // A compass heading, when given, rules out the turned copies of a symmetric pair.
      if (o.heading_deg && std::abs(std::remainder(heading - *o.heading_deg, 360.0)) > 45.0) continue;
      const Pose pose = pose_from_one(av, la, heading);
      std::size_t explained = 0;
      for (std::size_t i = 0; i < n; ++i) {
        const Vector3d off = rz(heading) * Vector3d(dz * views[i].centroid.x(), dz * views[i].centroid.y(), 0);
        const int id = db.nearest(pose.position.head<2>() + off.head<2>(), o.constellation_gate_m);
        explained += (id >= 0 && compatible(views[i].shape, lights[static_cast<std::size_t>(id)].shape)) ? 1 : 0;
      }
      if (explained < need) continue;
      LocateOptions po = o;
      po.prior_xy = pose.position.head<2>();
      po.heading_deg = heading;
      po.max_identity_distance_m = 2.0 * o.constellation_gate_m;
      UpviewResult r = locate_upview(det, cam, db, po);
      if (r.status != core::Status::ok || r.used.size() < need) continue;
      bool close = true;
      for (const UsedLight& u : r.used) close = close && u.residual_m <= o.constellation_gate_m;
      if (!close) continue;
      bool duplicate = false;
      for (const UpviewResult& f : found)
        duplicate =
            duplicate || ((f.building_from_camera.translation() - r.building_from_camera.translation()).norm() < 0.2 &&
                          std::abs(std::remainder(f.heading_deg - r.heading_deg, 360.0)) < 10.0);
      if (!duplicate) found.push_back(std::move(r));
    }
  }
  if (found.empty()) {
    res.status = core::Status::failed;
    res.reason = "no arrangement of database lights matches the " + std::to_string(n) +
                 " lights in view: a coarse position (prior) is needed";
    return res;
  }
  // The answers that explain the most lights compete; fewer-explaining ones are not answers.
  std::size_t most = 0;
  for (const UpviewResult& f : found) most = std::max(most, f.used.size());
  std::vector<UpviewResult> best;
  for (UpviewResult& f : found)
    if (f.used.size() == most) best.push_back(std::move(f));
  std::sort(best.begin(), best.end(),
            [](const UpviewResult& x, const UpviewResult& y) { return x.error_estimate_m < y.error_estimate_m; });
  res = best.front();
  res.from_constellation = true;
  for (std::size_t k = 1; k < best.size(); ++k) {
    res.alternatives.push_back(best[k].building_from_camera.translation());
    res.alternative_headings_deg.push_back(best[k].heading_deg);
  }
  if (best.size() > 1) {
    res.status = core::Status::ambiguous;
    res.reason = std::to_string(best.size()) +
                 " poses explain the lights in view (a symmetric layout): a coarse position (prior) tells them apart";
  }
  return res;
}

}  // namespace

namespace {

UpviewResult locate_among(const DetectResult& det, const core::PinholeCamera& cam, const LightIndex& db,
                          const LocateOptions& o) {
  UpviewResult res;
  res.method = o.method;
  const std::vector<Light>& lights = db.lights();
  if (det.lights.empty()) {
    res.status = core::Status::failed;
    res.reason = "no light in the image";
    return res;
  }
  if (lights.empty()) {
    res.status = core::Status::failed;
    res.reason = "the light database is empty";
    return res;
  }
  const bool paper = o.method == UpviewMethod::SimilarTriangles;
  const Matrix3d level =
      (!paper && o.gravity_in_camera) ? core::level_from_camera(*o.gravity_in_camera) : Matrix3d::Identity();
  std::vector<LevelView> views;
  for (const LightDetection& d : det.lights) views.push_back(level_view(d, cam, level, paper));

  // Anchor: the detection nearest the principal point (least distortion, least tilt leverage).
  std::size_t anchor = 0;
  double best_r = 1e300;
  for (std::size_t i = 0; i < det.lights.size(); ++i) {
    const double r = (det.lights[i].centroid_px - Vector2d(cam.cx, cam.cy)).norm();
    if (r < best_r) best_r = r, anchor = i;
  }
  const LevelView& av = views[anchor];

  // Identity of the anchor and the heading.
  auto identify = [&](const Vector2d& prior, double heading, const Light& size_ref) -> int {
    const double dz = av.size_at(size_ref);
    const Vector2d predicted =
        prior + (rz(heading) * Vector3d(dz * av.centroid.x(), dz * av.centroid.y(), 0)).head<2>();
    return db.nearest(predicted, o.max_identity_distance_m);
  };
  struct Hypothesis {
    int light = -1;
    Pose pose;
    double prior_distance = 0;
  };
  std::vector<Hypothesis> hyps;
  if (!o.prior_xy && lights.size() != 1 && det.lights.size() >= 2)
    return locate_by_constellation(det, cam, db, o, views, anchor);
  if (!o.prior_xy && lights.size() != 1) {
    res.status = core::Status::failed;
    res.reason = "several lights in the database, one in view and no prior: a coarse position (prior) is needed";
    return res;
  }
  const Vector2d prior = o.prior_xy ? *o.prior_xy : lights[0].center_in_building.head<2>();
  const int near_prior = db.nearest(prior, 1e9);
  // The other lights in view a pose explains: each lands within the gate of a database light of its shape.
  const double explain_gate_m = std::max(0.25, 0.5 * o.max_identity_distance_m);
  auto explained = [&](const Pose& pose) {
    int n = 0;
    for (std::size_t i = 0; i < views.size(); ++i) {
      if (i == anchor) continue;
      const Vector3d off =
          rz(pose.heading_deg) * Vector3d(pose.dz * views[i].centroid.x(), pose.dz * views[i].centroid.y(), 0);
      const int id = db.nearest(pose.position.head<2>() + off.head<2>(), explain_gate_m);
      n += id >= 0 && compatible(views[i].shape, lights[static_cast<std::size_t>(id)].shape);
    }
    return n;
  };
  // The anchor's headings for a database light: its symmetric candidates (or the compass alone), those
  // within the compass's tolerance when there is one.
  auto headings_for = [&](const Light& l) {
    std::vector<double> out;
    if (o.heading_deg && (paper || !o.refine_heading_from_light)) return std::vector<double>{*o.heading_deg};
    for (double x : heading_candidates(av, l))
      if (!o.heading_deg || std::abs(std::remainder(x - *o.heading_deg, 360.0)) <= o.heading_tolerance_deg)
        out.push_back(x);
    if (out.empty() && o.heading_deg)  // the nearest candidate, as the compass is the weaker of the two
      out.push_back(nearest_heading(heading_candidates(av, l), *o.heading_deg));
    return out;
  };
  // A prior disc (every pose inside it is an answer), or the nearest pose (the paper's rule; or the
  // database's only light).
  const bool disc = o.prior_xy && !o.prior_picks_nearest;
  bool no_heading = false;
  if (!disc) {
    // The nearest light to where the anchor lands (the paper's rule; or the database's only light).
    std::vector<double> headings;
    if (o.heading_deg) {
      headings = {nearest_heading(headings_for(lights[static_cast<std::size_t>(near_prior)]), *o.heading_deg)};
    } else {
      headings = heading_candidates(av, lights[static_cast<std::size_t>(near_prior)]);
    }
    no_heading = headings.empty();
    for (double h : headings) {
      int id = lights.size() == 1 ? 0 : identify(prior, h, lights[static_cast<std::size_t>(near_prior)]);
      if (id >= 0 && lights.size() > 1)
        id = identify(prior, h, lights[static_cast<std::size_t>(id)]);  // with its own size
      if (id < 0 || !compatible(av.shape, lights[static_cast<std::size_t>(id)].shape)) continue;
      double heading = h;
      if (!o.heading_deg || (o.refine_heading_from_light && !paper))  // against the identified light's own yaw
        heading = nearest_heading(heading_candidates(av, lights[static_cast<std::size_t>(id)]), h);
      Hypothesis hy{id, pose_from_one(av, lights[static_cast<std::size_t>(id)], heading), 0};
      hy.prior_distance = (hy.pose.position.head<2>() - prior).norm();
      hyps.push_back(hy);
    }
  } else {
    // Every database light of the anchor's shape, under each of its headings, that puts the camera
    // inside the prior disc.
    for (std::size_t id = 0; id < lights.size(); ++id) {
      const Light& l = lights[id];
      if (!compatible(av.shape, l.shape)) continue;
      const double reach = o.prior_radius_m + av.size_at(l) * av.centroid.norm() + 0.5;
      if ((l.center_in_building.head<2>() - prior).norm() > reach) continue;
      const std::vector<double> hs = headings_for(l);
      no_heading = no_heading || hs.empty();
      for (double h : hs) {
        Hypothesis hy{static_cast<int>(id), pose_from_one(av, l, h), 0};
        hy.prior_distance = (hy.pose.position.head<2>() - prior).norm();
        if (hy.prior_distance <= o.prior_radius_m) hyps.push_back(hy);
      }
    }
  }
  if (hyps.empty() && no_heading) {
    res.status = core::Status::ambiguous;
    res.reason = "one round light and no heading: the compass heading is needed";
    return res;
  }
  if (hyps.empty()) {
    res.status = core::Status::failed;
    res.reason = !disc ? "no database light of the detected shape near where the image puts it (prior too far off?)"
                       : "no database light of the detected shape puts the camera within " +
                             two_decimals(o.prior_radius_m) + " m of the prior";
    return res;
  }
  // Those that explain the most lights in view, nearest the prior first; distinct poses among them.
  std::vector<int> n_explained(hyps.size());
  int most = 0;
  for (std::size_t i = 0; i < hyps.size(); ++i)
    most = std::max(most, n_explained[i] = disc ? explained(hyps[i].pose) : 0);  // the paper's rule keeps all
  std::vector<Hypothesis> best;
  for (std::size_t i = 0; i < hyps.size(); ++i)
    if (n_explained[i] == most) best.push_back(hyps[i]);
  std::sort(best.begin(), best.end(),
            [](const Hypothesis& a, const Hypothesis& b) { return a.prior_distance < b.prior_distance; });
  hyps.clear();
  for (const Hypothesis& c : best) {
    bool same = false;
    for (const Hypothesis& k : hyps)
      same = same || ((c.pose.position - k.pose.position).head<2>().norm() < 0.1 &&
                      std::abs(std::remainder(c.pose.heading_deg - k.pose.heading_deg, 360.0)) < 5.0);
    if (!same) hyps.push_back(c);
  }
  Hypothesis h = hyps[0];

  // Other lights in view: where the pose puts them (same ceiling plane), nearest database light.
  std::vector<UsedLight> used = {{static_cast<int>(anchor), h.light, 0}};
  for (std::size_t i = 0; i < views.size(); ++i) {
    if (i == anchor) continue;
    const Vector3d off =
        rz(h.pose.heading_deg) * Vector3d(h.pose.dz * views[i].centroid.x(), h.pose.dz * views[i].centroid.y(), 0);
    const Vector2d predicted = h.pose.position.head<2>() + off.head<2>();
    const int id = db.nearest(predicted, std::max(0.25, 0.5 * o.max_identity_distance_m));
    if (id < 0 || !compatible(views[i].shape, lights[static_cast<std::size_t>(id)].shape)) continue;
    bool taken = false;
    for (const UsedLight& u : used) taken = taken || u.light == id;
    if (!taken)
      used.push_back({static_cast<int>(i), id,
                      (lights[static_cast<std::size_t>(id)].center_in_building.head<2>() - predicted).norm()});
  }
  Pose pose = h.pose;
  UpviewMethod method = paper ? UpviewMethod::SimilarTriangles : UpviewMethod::Pinhole;
  const double z_face = lights[static_cast<std::size_t>(h.light)].face_z();

  if (!paper && used.size() >= 2 && (o.method == UpviewMethod::PinholeMulti || o.method == UpviewMethod::Pnp)) {
    // Level-plane centres (Δz = 1) against the database: scale = Δz, rotation = heading.
    std::vector<Vector2d> src, dst;
    for (const UsedLight& u : used) {
      src.push_back(views[static_cast<std::size_t>(u.detection)].centroid);
      dst.push_back(lights[static_cast<std::size_t>(u.light)].center_in_building.head<2>());
    }
    double s = 0, theta = 0;
    Vector2d t;
    if (fit_similarity(src, dst, s, theta, t) && s > 0) {
      pose.dz = s;
      pose.heading_deg = core::deg_from_rad(theta);
      pose.position = Vector3d(t.x(), t.y(), z_face - s);
      method = UpviewMethod::PinholeMulti;
    }
  }
  Matrix3d building_from_camera = rz(pose.heading_deg) * level;

  if (!paper && o.method == UpviewMethod::Pnp && used.size() >= 2) {
    // PnP on the light outlines: centres plus the corners of non-round lights, image points taken
    // from the level-plane cut (so a centre is the projection of the true centre, not the blob's
    // centroid); corners paired with the database corners by the current pose.
    std::vector<cv::Point3d> object;
    std::vector<cv::Point2d> image;
    const Matrix3d camera_from_building = building_from_camera.transpose();
    auto to_pixel = [&](const Vector2d& level_xy) {
      const Vector3d ray_cam = level.transpose() * Vector3d(level_xy.x(), level_xy.y(), 1.0);
      return cam.project(ray_cam);
    };
    for (const UsedLight& u : used) {
      const Light& l = lights[static_cast<std::size_t>(u.light)];
      const LevelView& v = views[static_cast<std::size_t>(u.detection)];
      const Vector3d c(l.center_in_building.x(), l.center_in_building.y(), l.face_z());
      object.emplace_back(c.x(), c.y(), c.z());
      const Vector2d pc = to_pixel(v.centroid);
      image.emplace_back(pc.x(), pc.y());
      if (l.shape == LightShape::Round || v.outline.size() < 4) continue;
      // Detected corners: minimum-area rectangle of the level-plane outline.
      std::vector<cv::Point2f> pts;
      for (const Vector2d& q : v.outline) pts.emplace_back(static_cast<float>(q.x()), static_cast<float>(q.y()));
      const cv::RotatedRect rr = cv::minAreaRect(pts);
      cv::Point2f corners[4];
      rr.points(corners);
      const double cy = std::cos(core::rad_from_deg(l.yaw_deg)), sy = std::sin(core::rad_from_deg(l.yaw_deg));
      Vector3d model_corner[4];
      Vector2d predicted[4], detected[4];
      bool visible = true;
      for (int k = 0; k < 4; ++k) {
        const double a = (k == 0 || k == 3) ? -0.5 : 0.5, b = (k < 2) ? -0.5 : 0.5;
        model_corner[k] =
            c + Vector3d(cy * a * l.length_m - sy * b * l.width_m, sy * a * l.length_m + cy * b * l.width_m, 0);
        const Vector3d in_cam = camera_from_building * (model_corner[k] - pose.position);
        visible = visible && in_cam.z() > 0;
        if (visible) predicted[k] = cam.project(in_cam);
        detected[k] = to_pixel(Vector2d(corners[k].x, corners[k].y));
      }
      if (!visible) continue;
      // One-to-one: the cyclic order (either direction) of the detected corners closest to the prediction.
      double best = 1e300;
      int best_shift = 0, best_dir = 1;
      for (int dir : {1, -1})
        for (int shift = 0; shift < 4; ++shift) {
          double sum = 0;
          for (int k = 0; k < 4; ++k) sum += (detected[((shift + dir * k) % 4 + 4) % 4] - predicted[k]).squaredNorm();
          if (sum < best) best = sum, best_shift = shift, best_dir = dir;
        }
      for (int k = 0; k < 4; ++k) {
        const Vector2d& pm = detected[((best_shift + best_dir * k) % 4 + 4) % 4];
        object.emplace_back(model_corner[k].x(), model_corner[k].y(), model_corner[k].z());
        image.emplace_back(pm.x(), pm.y());
      }
    }
    if (object.size() >= 4) {
      const cv::Matx33d K(cam.fx, 0, cam.cx, 0, cam.fy, cam.cy, 0, 0, 1);
      const std::vector<double> dist = {cam.k1, cam.k2, cam.p1, cam.p2, cam.k3};
      cv::Matx33d Rcb;
      for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j) Rcb(i, j) = camera_from_building(i, j);
      cv::Vec3d rvec, tvec;
      cv::Rodrigues(Rcb, rvec);
      const Vector3d tcb = -camera_from_building * pose.position;
      tvec = cv::Vec3d(tcb.x(), tcb.y(), tcb.z());
      if (cv::solvePnP(object, image, K, dist, rvec, tvec, true, cv::SOLVEPNP_ITERATIVE)) {
        cv::Matx33d R;
        cv::Rodrigues(rvec, R);
        Matrix3d Re;
        for (int i = 0; i < 3; ++i)
          for (int j = 0; j < 3; ++j) Re(i, j) = R(i, j);
        const Vector3d p = -Re.transpose() * Vector3d(tvec[0], tvec[1], tvec[2]);
        // Accept when it stays near the closed-form answer (a PnP local minimum would not).
        if ((p - pose.position).norm() < 0.25 * std::max(1.0, pose.dz)) {
          building_from_camera = Re.transpose();
          pose.position = p;
          const Vector3d x_axis = building_from_camera.col(0);
          pose.heading_deg = core::deg_from_rad(std::atan2(x_axis.y(), x_axis.x()));
          pose.dz = z_face - p.z();
          method = UpviewMethod::Pnp;
        }
      }
    }
  }

  // Residuals of every used light under the final pose, and the error estimate.
  double sq = 0;
  for (UsedLight& u : used) {
    const LevelView& v = views[static_cast<std::size_t>(u.detection)];
    const Light& l = lights[static_cast<std::size_t>(u.light)];
    const double dz = l.face_z() - pose.position.z();
    const Vector3d off = rz(pose.heading_deg) * Vector3d(dz * v.centroid.x(), dz * v.centroid.y(), 0);
    u.residual_m = (pose.position.head<2>() + off.head<2>() - l.center_in_building.head<2>()).norm();
    sq += u.residual_m * u.residual_m;
  }
  const double pixel_m = pose.dz / cam.fx;  // one pixel on the ceiling
  const double offset_m = pose.dz * av.centroid.norm();
  const double single = std::hypot(0.3 * pixel_m, 0.005 * offset_m);  // 0.3 px edge noise, 0.5 % scale
  res.error_estimate_m = used.size() >= 2 ? std::hypot(single / std::sqrt(static_cast<double>(used.size())),
                                                       std::sqrt(sq / static_cast<double>(used.size())))
                                          : single;
  if (!disc) {
    res.status = (hyps.size() >= 2 && hyps[1].prior_distance - hyps[0].prior_distance < 0.1 && used.size() < 2)
                     ? core::Status::ambiguous
                     : core::Status::ok;
    if (res.status == core::Status::ambiguous)
      res.reason = "two headings fit the light equally well: the compass heading decides";
  } else if (hyps.size() >= 2) {
    // Several poses inside the prior disc explain the view equally: every one is listed.
    res.status = core::Status::ambiguous;
    res.reason = std::to_string(hyps.size()) + " poses within " + two_decimals(o.prior_radius_m) +
                 " m of the prior explain the lights in view" +
                 (o.heading_deg ? "" : " (a compass heading may tell them apart)");
    for (std::size_t k = 1; k < hyps.size(); ++k) {
      res.alternatives.push_back(hyps[k].pose.position);
      res.alternative_headings_deg.push_back(std::fmod(hyps[k].pose.heading_deg + 360.0, 360.0));
    }
  } else {
    res.status = core::Status::ok;
  }
  res.method = method;
  res.building_from_camera.linear() = building_from_camera;
  res.building_from_camera.translation() = pose.position;
  res.heading_deg = std::fmod(pose.heading_deg + 360.0, 360.0);
  res.distance_to_ceiling_m = pose.dz;
  res.used = used;
  return res;
}

}  // namespace

UpviewResult locate_upview(const DetectResult& det, const core::PinholeCamera& cam, const LightIndex& db,
                           const LocateOptions& o) {
  o.check();
  cam.check();
  // Only what can be a light of the database: a blob of no shape it has (a window pane under a
  // ceiling of tubes) would be taken as the anchor, or leave a constellation unexplained.
  bool round = false, linear = false, other = false;  // shapes the database has (square, rectangular: other)
  const auto has = [&](LightShape shape) -> bool& {
    return shape == LightShape::Round ? round : shape == LightShape::Linear ? linear : other;
  };
  for (const Light& l : db.lights()) has(l.shape) = true;
  std::vector<int> original;  // index in det.lights of each light kept
  for (std::size_t i = 0; i < det.lights.size(); ++i)
    if (has(det.lights[i].shape)) original.push_back(static_cast<int>(i));
  // Nothing left out, or no database to leave anything out by (locate_among says so).
  if (original.size() == det.lights.size() || db.lights().empty()) return locate_among(det, cam, db, o);
  if (original.empty()) {
    UpviewResult res;
    res.method = o.method;
    res.reason = "no light in the image has the shape of a light in the database (" +
                 std::to_string(det.lights.size()) + " detected)";
    return res;
  }
  DetectResult kept = det;
  kept.lights.clear();
  for (int i : original) kept.lights.push_back(det.lights[static_cast<std::size_t>(i)]);
  UpviewResult res = locate_among(kept, cam, db, o);
  for (UsedLight& u : res.used) u.detection = original[static_cast<std::size_t>(u.detection)];
  return res;
}

std::optional<double> heading_from_partial_lights(const DetectResult& det, const core::PinholeCamera& cam,
                                                  const LightIndex& db, const Vector3d& gravity_in_camera,
                                                  const Vector2d& near_xy, double radius_m, double heading_guess_deg,
                                                  double max_difference_deg) {
  const Matrix3d level = core::level_from_camera(gravity_in_camera);
  std::vector<double> yaws;  // of the linear lights near the camera
  for (int i : db.within(near_xy, radius_m)) {
    const Light& l = db.lights()[static_cast<std::size_t>(i)];
    if (l.shape == LightShape::Linear) yaws.push_back(l.yaw_deg);
  }
  if (yaws.empty()) return std::nullopt;
  std::vector<double> offsets;  // chosen heading − guess, per partial light
  for (const LightDetection& d : det.partial) {
    if (d.shape != LightShape::Linear) continue;
    const LevelView v = level_view(d, cam, level, false);
    double best = 1e9;
    for (double yaw : yaws)
      for (double k : {0.0, 180.0}) {
        const double diff = std::remainder(yaw - v.axis_deg + k - heading_guess_deg, 360.0);
        if (std::abs(diff) < std::abs(best)) best = diff;
      }
    if (std::abs(best) <= max_difference_deg) offsets.push_back(best);
  }
  if (offsets.empty()) return std::nullopt;
  std::nth_element(offsets.begin(), offsets.begin() + static_cast<long>(offsets.size() / 2), offsets.end());
  return std::remainder(heading_guess_deg + offsets[offsets.size() / 2], 360.0);
}

// ---- overlay -------------------------------------------------------------------------------------

void write_overlay_png(const std::string& path, const core::GrayImage& image, const DetectResult& det,
                       const UpviewResult* result, const LightIndex* database) {
  cv::Mat colour;
  cv::cvtColor(as_mat(image), colour, cv::COLOR_GRAY2BGR);
  const int thick = std::max(2, image.width / 600);
  for (std::size_t i = 0; i < det.lights.size(); ++i) {
    const LightDetection& d = det.lights[i];
    const cv::Scalar c = d.shape == LightShape::Linear  ? cv::Scalar(0, 200, 0)
                         : d.shape == LightShape::Round ? cv::Scalar(0, 0, 255)
                                                        : cv::Scalar(255, 80, 0);
    std::vector<cv::Point> poly;
    for (const Vector2d& p : d.outline_px)
      poly.emplace_back(static_cast<int>(std::lround(p.x())), static_cast<int>(std::lround(p.y())));
    cv::polylines(colour, std::vector<std::vector<cv::Point>>{poly}, true, c, thick);
    const cv::Point ctr(static_cast<int>(std::lround(d.centroid_px.x())),
                        static_cast<int>(std::lround(d.centroid_px.y())));
    cv::drawMarker(colour, ctr, c, cv::MARKER_CROSS, 6 * thick, thick);
    std::string label = std::to_string(i) + " " + to_string(d.shape);
    if (result && database)
      for (const UsedLight& u : result->used)
        if (u.detection == static_cast<int>(i))
          label += " " + database->lights()[static_cast<std::size_t>(u.light)].id.value;
    cv::putText(colour, label, ctr + cv::Point(4 * thick, -4 * thick), cv::FONT_HERSHEY_SIMPLEX, 0.4 * thick, c, thick);
  }
  for (const LightDetection& d : det.partial) {  // cut by the border: outline only, in cyan
    std::vector<cv::Point> poly;
    for (const Vector2d& p : d.outline_px)
      poly.emplace_back(static_cast<int>(std::lround(p.x())), static_cast<int>(std::lround(p.y())));
    cv::polylines(colour, std::vector<std::vector<cv::Point>>{poly}, true, cv::Scalar(255, 255, 0), thick);
  }
  std::ostringstream s;
  s.precision(3);
  s << std::fixed << det.lights.size() << " lights";
  if (!det.partial.empty()) s << " (+" << det.partial.size() << " cut by the border)";
  if (result && !det.lights.empty())
    s << ", " << to_string(result->method) << " " << result->building_from_camera.translation().x() << " "
      << result->building_from_camera.translation().y() << " " << result->building_from_camera.translation().z() << " ("
      << to_string(result->status) << ")";
  cv::putText(colour, s.str(), cv::Point(10, 30 * thick / 2 + 10), cv::FONT_HERSHEY_SIMPLEX, 0.5 * thick,
              cv::Scalar(0, 255, 255), thick);
  std::vector<unsigned char> bytes;
  core::write_file_atomic(path, encode_png(colour.ptr(), colour.cols, colour.rows, 3, path));
}

}  // namespace bimloc::survey
