// Registration overlay: a PNG a person checks at a glance. The frame's points over the
// model's outlines, top view (x east, y north) and side view (vertical plane through the camera along
// its horizontal viewing direction), before (the guess, or the frame as the camera sees it when there
// was no guess) and after (the answer).
//
// Colours: model walls, floors and ceilings dark grey, doors and windows blue, furniture and
// installations light grey; frame points red before, green after; the camera a black dot with its
// optical axis. No OpenCV type appears here.
#pragma once

#include <Eigen/Geometry>

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "bimloc/model/building.h"

namespace bimloc::viewer {

struct RgbImage {
  int width = 0, height = 0;
  std::vector<std::uint8_t> rgb;  // row-major, 3 bytes a pixel
  std::uint8_t at(int x, int y, int channel) const {
    return rgb[(static_cast<std::size_t>(y) * static_cast<std::size_t>(width) + static_cast<std::size_t>(x)) * 3 +
               static_cast<std::size_t>(channel)];
  }
};

// Metres to pixels of one panel: pixel = origin_px + (u, -v) / metres_per_px, with (u, v) the panel's
// horizontal and vertical world coordinates (top view: x, y; side view: along the viewing direction, z).
struct PanelTransform {
  Eigen::Vector2d origin_px = Eigen::Vector2d::Zero();  // pixel of (u, v) = (0, 0), image coordinates
  double metres_per_px = 0.01;
  Eigen::Vector2d pixel(const Eigen::Vector2d& uv) const {
    return origin_px + Eigen::Vector2d(uv.x(), -uv.y()) / metres_per_px;
  }
};

struct OverlayOptions {
  int panel_px = 480;              // px: side of each square panel
  double margin_m = 0.75;          // m: around the frame's points and the camera
  std::size_t max_points = 30000;  // frame points drawn (fixed-stride subsample above it)
  int point_radius_px = 1;
  std::string title;   // printed above the panels (status, room, quality)
  void check() const;  // throws std::invalid_argument
};

struct Overlay {
  RgbImage image;  // 2 × 2 panels: row 0 before (top, side), row 1 after (top, side), title strip above
  PanelTransform before_top, before_side, after_top, after_side;  // in pixels of `image`
  int title_px = 0;                                               // height of the title strip
};

// points_in_sensor: the frame as read (NaNs skipped). before: the initial guess, if there was one.
Overlay render_registration_overlay(const model::Building& building,
                                    const std::vector<Eigen::Vector3f>& points_in_sensor,
                                    const std::optional<Eigen::Isometry3d>& before_building_from_sensor,
                                    const Eigen::Isometry3d& after_building_from_sensor,
                                    const OverlayOptions& options = {});

// PNG, written to a temporary file and renamed. Throws std::runtime_error naming the path.
// PNG bytes of the image (path names it in errors), for writers that commit several outputs together.
std::string encode_png(const RgbImage& image, const std::string& path);
void write_png(const std::string& path, const RgbImage& image);

}  // namespace bimloc::viewer
