// Synthetic up-view images: each light's outline projected through the camera and filled with
// anti-aliased sub-pixel edges, then exposure, clipping, blur and noise as a phone sensor adds them.
#include "bimloc/survey/upview/upview_synth.h"

#include <Eigen/Geometry>
#include <opencv2/imgproc.hpp>

#include <cmath>

#include "bimloc/core/angles.h"
#include "bimloc/core/camera.h"

namespace bimloc::survey {

using Eigen::Matrix3d;
using Eigen::Vector2d;
using Eigen::Vector3d;

Matrix3d upview_rotation(double heading_deg, double tilt_deg, double tilt_azimuth_deg) {
  const double az = core::rad_from_deg(tilt_azimuth_deg);
  const Matrix3d tilt =
      Eigen::AngleAxisd(core::rad_from_deg(tilt_deg), Vector3d(std::cos(az), std::sin(az), 0)).toRotationMatrix();
  return Eigen::AngleAxisd(core::rad_from_deg(heading_deg), Vector3d::UnitZ()).toRotationMatrix() * tilt;
}

std::vector<Vector3d> light_outline(const Light& l, int circle_vertices) {
  std::vector<Vector3d> out;
  const Vector3d c(l.center_in_building.x(), l.center_in_building.y(), l.face_z());
  if (l.shape == LightShape::Round) {
    for (int i = 0; i < circle_vertices; ++i) {
      const double a = 2 * M_PI * i / circle_vertices;
      out.push_back(c + 0.5 * l.size_m * Vector3d(std::cos(a), std::sin(a), 0));
    }
    return out;
  }
  const double len = l.length_m > 0 ? l.length_m : l.size_m, w = l.width_m > 0 ? l.width_m : l.size_m;
  const double cy = std::cos(core::rad_from_deg(l.yaw_deg)), sy = std::sin(core::rad_from_deg(l.yaw_deg));
  for (auto [a, b] : {std::pair{-0.5, -0.5}, {0.5, -0.5}, {0.5, 0.5}, {-0.5, 0.5}})
    out.push_back(c + Vector3d(cy * a * len - sy * b * w, sy * a * len + cy * b * w, 0));
  return out;
}

namespace {

// Points along each edge so that a distorted projection bends the edges as a lens does.
std::vector<Vector3d> densify(const std::vector<Vector3d>& ring, int per_edge) {
  std::vector<Vector3d> out;
  for (std::size_t i = 0; i < ring.size(); ++i) {
    const Vector3d& a = ring[i];
    const Vector3d& b = ring[(i + 1) % ring.size()];
    for (int k = 0; k < per_edge; ++k) out.push_back(a + (b - a) * (static_cast<double>(k) / per_edge));
  }
  return out;
}

}  // namespace

Eigen::Isometry3d upview_pose(const Vector3d& camera_position_in_building, double heading_deg, double tilt_deg,
                              double tilt_azimuth_deg) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = upview_rotation(heading_deg, tilt_deg, tilt_azimuth_deg);
  T.translation() = camera_position_in_building;
  return T;
}

SynthUpview render_upview(const std::vector<Light>& lights, const core::PinholeCamera& cam,
                          const Eigen::Isometry3d& building_from_camera_pose, const SynthOptions& o) {
  const Matrix3d building_from_camera = building_from_camera_pose.linear();
  const Vector3d camera_centre = building_from_camera_pose.translation();
  cam.check();
  SynthUpview s;
  s.building_from_camera = building_from_camera_pose;
  s.gravity_in_camera = building_from_camera.transpose() * Vector3d(0, 0, -1);
  const Matrix3d camera_from_building = building_from_camera.transpose();
  constexpr int kShift = 8;  // fillPoly fixed-point bits: 1/256 px
  constexpr int kSuper = 4;  // coverage from 4 × 4 samples per pixel
  cv::Mat radiance(cam.height, cam.width, CV_32F, cv::Scalar(o.background));
  const cv::Rect frame(0, 0, cam.width, cam.height);
  // The window distractor (drawn below): a bright quadrilateral cut by the right image border.
  const int w = cam.width, h = cam.height;
  const std::vector<cv::Point> window = {
      {w - w / 10, h / 5}, {w + 5, h / 6}, {w + 5, h / 2}, {w - w / 12, h / 2 - h / 20}};
  const cv::Rect window_box = cv::boundingRect(window) + cv::Size(8, 8) - cv::Point(4, 4);
  for (std::size_t i = 0; i < lights.size(); ++i) {
    const Light& l = lights[i];
    const std::vector<Vector3d> outline =
        l.shape == LightShape::Round ? light_outline(l, o.circle_vertices) : densify(light_outline(l), 16);
    std::vector<Vector2d> px;
    bool in_front = true, inside = true;
    for (const Vector3d& p : outline) {
      const Vector3d pc = camera_from_building * (p - camera_centre);
      if (pc.z() < 0.05) {
        in_front = false;
        break;
      }
      px.push_back(cam.project(pc));
      if (px.back().x() < 2 || px.back().y() < 2 || px.back().x() > cam.width - 3 || px.back().y() > cam.height - 3)
        inside = false;
    }
    if (!in_front) continue;
    double x0 = 1e300, y0 = 1e300, x1 = -1e300, y1 = -1e300;
    for (const Vector2d& p : px)
      x0 = std::min(x0, p.x()), y0 = std::min(y0, p.y()), x1 = std::max(x1, p.x()), y1 = std::max(y1, p.y());
    const cv::Rect box = cv::Rect(static_cast<int>(std::floor(x0)) - 1, static_cast<int>(std::floor(y0)) - 1,
                                  static_cast<int>(std::ceil(x1 - x0)) + 3, static_cast<int>(std::ceil(y1 - y0)) + 3) &
                         frame;
    if (box.area() <= 0) continue;  // entirely outside the image
    SynthLight t;
    t.light = static_cast<int>(i);
    t.center_px =
        cam.project(camera_from_building *
                    (Vector3d(l.center_in_building.x(), l.center_in_building.y(), l.face_z()) - camera_centre));
    // A light that the window's glare swallows is not "fully in view" either.
    t.fully_in_view = inside && !(o.distractor && (box & window_box).area() > 0);
    s.truth.push_back(t);
    // Supersampled pixel j covers full-resolution [box.x - 0.5 + j/4, box.x - 0.5 + (j+1)/4]
    // (integer coordinates are pixel centres), so u maps to (u - box.x + 0.5)·4 - 0.5.
    std::vector<cv::Point> poly;
    for (const Vector2d& p : px)
      poly.emplace_back(static_cast<int>(std::lround(((p.x() - box.x + 0.5) * kSuper - 0.5) * (1 << kShift))),
                        static_cast<int>(std::lround(((p.y() - box.y + 0.5) * kSuper - 0.5) * (1 << kShift))));
    cv::Mat fine = cv::Mat::zeros(box.height * kSuper, box.width * kSuper, CV_32F);
    cv::fillPoly(fine, std::vector<std::vector<cv::Point>>{poly}, cv::Scalar(1.0), cv::LINE_8, kShift);
    cv::Mat cover;
    cv::resize(fine, cover, box.size(), 0, 0, cv::INTER_AREA);
    radiance(box) += cover * (o.radiance - o.background);
  }
  cv::RNG rng(o.seed);
  if (o.distractor) {
    // A window: a bright quadrilateral cut by the right image border (never fully in view).
    cv::fillPoly(radiance, std::vector<std::vector<cv::Point>>{window}, cv::Scalar(o.radiance * 1.1), cv::LINE_AA);
    // A specular reflection of a light on a glossy ceiling: soft and much dimmer than the lights.
    cv::Mat glare(cam.height, cam.width, CV_32F, cv::Scalar(0));
    cv::ellipse(glare, cv::Point(w / 5, h - h / 5), cv::Size(w / 25, h / 40), 20, 0, 360,
                cv::Scalar(0.25 * (o.radiance - o.background)), cv::FILLED);
    cv::GaussianBlur(glare, glare, cv::Size(0, 0), 4.0);
    radiance += glare;
  }
  radiance *= o.exposure;
  if (o.blur_sigma_px > 0) cv::GaussianBlur(radiance, radiance, cv::Size(0, 0), o.blur_sigma_px);
  if (o.noise_sigma > 0) {
    cv::Mat noise(cam.height, cam.width, CV_32F);
    rng.fill(noise, cv::RNG::NORMAL, 0.0, o.noise_sigma);
    radiance += noise;
  }
  cv::Mat out;
  radiance.convertTo(out, CV_8U);  // saturates at 0 and 255: over-exposure clips the plateau
  s.image.width = cam.width;
  s.image.height = cam.height;
  s.image.pixels.assign(out.datastart, out.dataend);
  return s;
}

}  // namespace bimloc::survey
