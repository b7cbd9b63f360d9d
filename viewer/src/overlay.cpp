#include "bimloc/viewer/overlay.h"

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "bimloc/core/atomic_file.h"
#include "bimloc/survey/common/image_io.h"

namespace bimloc::viewer {
namespace {

using model::ObjectClass;

// BGR, as OpenCV draws.
const cv::Scalar kWall(70, 70, 70), kOpening(200, 120, 40), kObject(175, 175, 175), kBefore(40, 40, 220),
    kAfter(40, 170, 40), kCamera(0, 0, 0), kText(20, 20, 20), kFrameLine(120, 120, 120);

cv::Scalar model_colour(ObjectClass c) {
  if (model::is_opening(c)) return kOpening;
  if (c == ObjectClass::BuildingFurniture || c == ObjectClass::IntBuildingInstallation ||
      c == ObjectClass::BuildingInstallation)
    return kObject;
  return kWall;
}

// A panel: where it sits in the image and how world (u, v) maps into it.
struct Panel {
  cv::Rect rect;
  PanelTransform transform;  // image pixels
};

// Square panel around the (u, v) bounds, scaled to fit with the margin.
Panel fit_panel(const cv::Rect& rect, Eigen::Vector2d lo, Eigen::Vector2d hi, double margin) {
  lo.array() -= margin;
  hi.array() += margin;
  const double extent = std::max({hi.x() - lo.x(), hi.y() - lo.y(), 1e-3});
  Panel p;
  p.rect = rect;
  p.transform.metres_per_px = extent / static_cast<double>(std::min(rect.width, rect.height));
  const Eigen::Vector2d centre = 0.5 * (lo + hi);
  // pixel(centre) = rect centre.
  p.transform.origin_px = Eigen::Vector2d(rect.x + 0.5 * rect.width, rect.y + 0.5 * rect.height) -
                          Eigen::Vector2d(centre.x(), -centre.y()) / p.transform.metres_per_px;
  return p;
}

cv::Point to_cv(const Eigen::Vector2d& px) {
  return {static_cast<int>(std::lround(px.x())), static_cast<int>(std::lround(px.y()))};
}

// Horizontal unit direction of the optical axis (falls back to the camera's y when looking straight up/down).
Eigen::Vector2d viewing_direction(const Eigen::Isometry3d& building_from_sensor) {
  Eigen::Vector2d d = building_from_sensor.linear().col(2).head<2>();
  if (d.norm() < 1e-6) d = -building_from_sensor.linear().col(1).head<2>();
  if (d.norm() < 1e-6) d = Eigen::Vector2d::UnitX();
  return d.normalized();
}

void draw_model(cv::Mat& img, const Panel& panel, const model::Building& b, bool side, const Eigen::Vector2d& dir,
                const Eigen::Vector2d& lo, const Eigen::Vector2d& hi) {
  cv::Mat roi = img(panel.rect);
  const Eigen::Vector2d offset(panel.rect.x, panel.rect.y);
  for (const model::CityObject& o : b.objects) {
    if (!model::is_boundary_surface(o.cls) && !model::is_opening(o.cls) && o.cls != ObjectClass::BuildingFurniture &&
        o.cls != ObjectClass::IntBuildingInstallation && o.cls != ObjectClass::BuildingInstallation)
      continue;
    const cv::Scalar colour = model_colour(o.cls);
    for (const model::GeometryProperty& g : o.geometry) {
      for (const model::PolygonUse& use : g.polygons) {
        const model::Ring& ring = b.polygons[use.polygon].exterior;
        if (ring.size() < 2) continue;
        // Only what lies over the top view's area: the side view would otherwise stack every wall of the floor.
        bool near = false;
        for (const Eigen::Vector3d& q : ring) {
          near = near || (q.x() >= lo.x() && q.x() <= hi.x() && q.y() >= lo.y() && q.y() <= hi.y());
        }
        if (!near) continue;
        std::vector<cv::Point> pts;
        pts.reserve(ring.size());
        for (const Eigen::Vector3d& q : ring) {
          const Eigen::Vector2d uv =
              side ? Eigen::Vector2d(dir.dot(q.head<2>()), q.z()) : Eigen::Vector2d(q.x(), q.y());
          pts.push_back(to_cv(panel.transform.pixel(uv) - offset));
        }
        cv::polylines(roi, pts, true, colour, 1, cv::LINE_AA);
      }
    }
  }
}

void draw_points(cv::Mat& img, const Panel& panel, const std::vector<Eigen::Vector2d>& uv, const cv::Scalar& colour,
                 int radius) {
  cv::Mat roi = img(panel.rect);
  const Eigen::Vector2d offset(panel.rect.x, panel.rect.y);
  for (const Eigen::Vector2d& q : uv) {
    const cv::Point p = to_cv(panel.transform.pixel(q) - offset);
    if (radius <= 0) {
      if (p.x >= 0 && p.y >= 0 && p.x < roi.cols && p.y < roi.rows)
        roi.at<cv::Vec3b>(p) = {static_cast<std::uint8_t>(colour[0]), static_cast<std::uint8_t>(colour[1]),
                                static_cast<std::uint8_t>(colour[2])};
    } else {
      cv::circle(roi, p, radius, colour, cv::FILLED);
    }
  }
}

void draw_camera(cv::Mat& img, const Panel& panel, const Eigen::Vector2d& centre_uv, const Eigen::Vector2d& axis_uv) {
  cv::Mat roi = img(panel.rect);
  const Eigen::Vector2d offset(panel.rect.x, panel.rect.y);
  const cv::Point c = to_cv(panel.transform.pixel(centre_uv) - offset);
  const cv::Point a = to_cv(panel.transform.pixel(centre_uv + axis_uv) - offset);
  cv::arrowedLine(roi, c, a, kCamera, 2, cv::LINE_AA, 0, 0.25);
  cv::circle(roi, c, 4, kCamera, cv::FILLED);
}

void draw_label_and_scale(cv::Mat& img, const Panel& panel, const std::string& label) {
  cv::rectangle(img, panel.rect, kFrameLine, 1);
  cv::putText(img, label, {panel.rect.x + 6, panel.rect.y + 16}, cv::FONT_HERSHEY_SIMPLEX, 0.45, kText, 1, cv::LINE_AA);
  // Scale bar: the largest of 0.1, 0.2, 0.5, 1, 2, 5, 10 m that fits a quarter of the panel.
  const double quarter = 0.25 * panel.rect.width * panel.transform.metres_per_px;
  double bar = 0.1;
  for (double s : {0.2, 0.5, 1.0, 2.0, 5.0, 10.0, 20.0, 50.0}) {
    if (s <= quarter) bar = s;
  }
  const int len = static_cast<int>(std::lround(bar / panel.transform.metres_per_px));
  const cv::Point a(panel.rect.x + 10, panel.rect.y + panel.rect.height - 12), b(a.x + len, a.y);
  cv::line(img, a, b, kText, 2);
  char text[32];
  std::snprintf(text, sizeof text, "%g m", bar);
  cv::putText(img, text, {b.x + 6, b.y + 4}, cv::FONT_HERSHEY_SIMPLEX, 0.4, kText, 1, cv::LINE_AA);
}

std::vector<Eigen::Vector3d> finite_points(const std::vector<Eigen::Vector3f>& points, std::size_t max_points) {
  std::size_t finite = 0;
  for (const auto& p : points) finite += p.allFinite() ? 1 : 0;
  const std::size_t stride = std::max<std::size_t>(1, (finite + max_points - 1) / std::max<std::size_t>(1, max_points));
  std::vector<Eigen::Vector3d> out;
  out.reserve(finite / stride + 1);
  std::size_t k = 0;
  for (const auto& p : points) {
    if (!p.allFinite()) continue;
    if (k++ % stride == 0) out.push_back(p.cast<double>());
  }
  return out;
}

// World-pose panels (top and side) for the frame placed by building_from_sensor.
void world_panels(cv::Mat& img, const cv::Rect& top_rect, const cv::Rect& side_rect, const model::Building& b,
                  const std::vector<Eigen::Vector3d>& points_in_sensor, const Eigen::Isometry3d& building_from_sensor,
                  const cv::Scalar& colour, const OverlayOptions& options, const std::string& what, Panel* top_out,
                  Panel* side_out) {
  const Eigen::Vector3d cam = building_from_sensor.translation();
  const Eigen::Vector2d dir = viewing_direction(building_from_sensor);
  std::vector<Eigen::Vector2d> top_uv, side_uv;
  Eigen::Vector2d tlo = cam.head<2>(), thi = cam.head<2>();
  Eigen::Vector2d slo(dir.dot(cam.head<2>()), cam.z()), shi = slo;
  for (const Eigen::Vector3d& p : points_in_sensor) {
    const Eigen::Vector3d q = building_from_sensor * p;
    top_uv.emplace_back(q.x(), q.y());
    side_uv.emplace_back(dir.dot(q.head<2>()), q.z());
    tlo = tlo.cwiseMin(top_uv.back());
    thi = thi.cwiseMax(top_uv.back());
    slo = slo.cwiseMin(side_uv.back());
    shi = shi.cwiseMax(side_uv.back());
  }
  // The side view also spans the storey's floor and ceiling near the camera.
  for (const model::Room& r : b.rooms) {
    if (cam.z() >= r.floor_elevation - 0.5 && cam.z() <= r.floor_elevation + r.height + 0.5) {
      slo.y() = std::min(slo.y(), r.floor_elevation);
      shi.y() = std::max(shi.y(), r.floor_elevation + r.height);
    }
  }
  Panel top = fit_panel(top_rect, tlo, thi, options.margin_m);
  Panel side = fit_panel(side_rect, slo, shi, options.margin_m);
  const Eigen::Vector2d view_lo = tlo.array() - options.margin_m, view_hi = thi.array() + options.margin_m;
  draw_model(img, top, b, false, dir, view_lo, view_hi);
  draw_model(img, side, b, true, dir, view_lo, view_hi);
  draw_points(img, top, top_uv, colour, options.point_radius_px);
  draw_points(img, side, side_uv, colour, options.point_radius_px);
  const Eigen::Vector3d axis = building_from_sensor.linear().col(2) * 0.5;
  draw_camera(img, top, cam.head<2>(), axis.head<2>());
  draw_camera(img, side, {dir.dot(cam.head<2>()), cam.z()}, {dir.dot(axis.head<2>()), axis.z()});
  draw_label_and_scale(img, top, what + ": top view (x east, y north)");
  draw_label_and_scale(img, side, what + ": side view (along the viewing direction, z up)");
  *top_out = top;
  *side_out = side;
}

}  // namespace

void OverlayOptions::check() const {
  if (panel_px < 64 || panel_px > 4096) throw std::invalid_argument("overlay: panel_px must be in [64, 4096]");
  if (!(margin_m >= 0) || !std::isfinite(margin_m)) throw std::invalid_argument("overlay: margin_m must be >= 0");
  if (max_points == 0) throw std::invalid_argument("overlay: max_points must be > 0");
  if (point_radius_px < 0 || point_radius_px > 10) throw std::invalid_argument("overlay: point_radius_px in [0, 10]");
}

Overlay render_registration_overlay(const model::Building& building,
                                    const std::vector<Eigen::Vector3f>& points_in_sensor,
                                    const std::optional<Eigen::Isometry3d>& before_building_from_sensor,
                                    const Eigen::Isometry3d& after_building_from_sensor,
                                    const OverlayOptions& options) {
  options.check();
  const int n = options.panel_px;
  Overlay out;
  out.title_px = 28;
  cv::Mat img(out.title_px + 2 * n, 2 * n, CV_8UC3, cv::Scalar(255, 255, 255));
  const std::vector<Eigen::Vector3d> pts = finite_points(points_in_sensor, options.max_points);
  const cv::Rect r00(0, out.title_px, n, n), r01(n, out.title_px, n, n), r10(0, out.title_px + n, n, n),
      r11(n, out.title_px + n, n, n);

  Panel top, side;
  if (before_building_from_sensor) {
    world_panels(img, r00, r01, building, pts, *before_building_from_sensor, kBefore, options, "before (guess)", &top,
                 &side);
  } else {
    // No guess: the frame as the camera sees it, image plane (x right, y down) and from the side (z forward).
    Eigen::Vector2d ilo(0, 0), ihi(0, 0), slo(0, 0), shi(0, 0);
    std::vector<Eigen::Vector2d> image_uv, side_uv;
    for (const Eigen::Vector3d& p : pts) {
      image_uv.emplace_back(p.x(), -p.y());
      side_uv.emplace_back(p.z(), -p.y());
      ilo = ilo.cwiseMin(image_uv.back());
      ihi = ihi.cwiseMax(image_uv.back());
      slo = slo.cwiseMin(side_uv.back());
      shi = shi.cwiseMax(side_uv.back());
    }
    top = fit_panel(r00, ilo, ihi, options.margin_m);
    side = fit_panel(r01, slo, shi, options.margin_m);
    draw_points(img, top, image_uv, kBefore, options.point_radius_px);
    draw_points(img, side, side_uv, kBefore, options.point_radius_px);
    draw_camera(img, side, {0, 0}, {0.5, 0});
    draw_label_and_scale(img, top, "before (no guess): sensor view (x right, y down)");
    draw_label_and_scale(img, side, "before: sensor side view (z forward, y down)");
  }
  out.before_top = top.transform;
  out.before_side = side.transform;
  world_panels(img, r10, r11, building, pts, after_building_from_sensor, kAfter, options, "after", &top, &side);
  out.after_top = top.transform;
  out.after_side = side.transform;
  if (!options.title.empty()) {
    cv::putText(img, options.title, {8, 19}, cv::FONT_HERSHEY_SIMPLEX, 0.55, kText, 1, cv::LINE_AA);
  }

  out.image.width = img.cols;
  out.image.height = img.rows;
  out.image.rgb.resize(static_cast<std::size_t>(img.cols) * static_cast<std::size_t>(img.rows) * 3);
  cv::Mat rgb(img.rows, img.cols, CV_8UC3, out.image.rgb.data());
  cv::cvtColor(img, rgb, cv::COLOR_BGR2RGB);
  return out;
}

std::string encode_png(const RgbImage& image, const std::string& path) {
  if (image.width <= 0 || image.height <= 0 ||
      image.rgb.size() != static_cast<std::size_t>(image.width) * static_cast<std::size_t>(image.height) * 3)
    throw std::runtime_error(path + ": empty or inconsistent image");
  cv::Mat rgb(image.height, image.width, CV_8UC3, const_cast<std::uint8_t*>(image.rgb.data()));
  cv::Mat bgr;
  cv::cvtColor(rgb, bgr, cv::COLOR_RGB2BGR);
  return survey::encode_png(bgr.ptr(), bgr.cols, bgr.rows, 3, path);
}

void write_png(const std::string& path, const RgbImage& image) {
  core::write_file_atomic(path, encode_png(image, path));
}

}  // namespace bimloc::viewer
