// Synthetic up-view images with ground truth: the database lights as a phone camera
// sees them — pinhole intrinsics, tilt, exposure and over-exposure, blur, noise, distractors.
#pragma once

#include <Eigen/Geometry>

#include <cstdint>
#include <vector>

#include "bimloc/core/camera.h"
#include "bimloc/survey/upview/upview.h"

namespace bimloc::survey {

struct SynthOptions {
  double background = 70;      // grey level of the ceiling at exposure 1
  double radiance = 230;       // grey level of a light face at exposure 1 (before clipping at 255)
  double exposure = 1.0;       // multiplies both; > 1.1 saturates the lights (over-exposure)
  double blur_sigma_px = 0.8;  // Gaussian, px (defocus + motion), 0 = none
  double noise_sigma = 2.0;    // grey levels, Gaussian read noise
  bool distractor = true;      // a bright window cut by the image border and a dim specular reflection
  std::uint32_t seed = 1;
  int circle_vertices = 96;  // outline of a round light
};

struct SynthLight {
  int light = -1;              // index into the lights given
  Eigen::Vector2d center_px;   // projection of the light face centre
  bool fully_in_view = false;  // the whole outline inside the image, with a 2 px margin
};

struct SynthUpview {
  core::GrayImage image;
  std::vector<SynthLight> truth;           // every light in front of the camera that touches the image
  Eigen::Isometry3d building_from_camera;  // the pose rendered
  Eigen::Vector3d gravity_in_camera;       // exact
};

// building_from_camera = Rz(heading) · R(tilt about the horizontal axis at tilt_azimuth) with the
// camera looking up (optical z = building +z when level).
Eigen::Matrix3d upview_rotation(double heading_deg, double tilt_deg, double tilt_azimuth_deg);
// The full pose: that rotation with the camera centre at camera_position_in_building.
Eigen::Isometry3d upview_pose(const Eigen::Vector3d& camera_position_in_building, double heading_deg, double tilt_deg,
                              double tilt_azimuth_deg);

// Outline of a light's emitting face, building frame (round: polygon; otherwise the 4 corners).
std::vector<Eigen::Vector3d> light_outline(const Light& light, int circle_vertices = 96);

SynthUpview render_upview(const std::vector<Light>& lights, const core::PinholeCamera& camera,
                          const Eigen::Isometry3d& building_from_camera, const SynthOptions& options = {});

}  // namespace bimloc::survey
