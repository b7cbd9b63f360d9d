#include "bimloc/viewer/floor_plan.h"

#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <stdexcept>

#include "bimloc/core/angles.h"

namespace bimloc::viewer {
namespace {

using model::ObjectClass;

// BGR.
const cv::Scalar kWall(60, 60, 60), kOpening(200, 120, 40), kObject(170, 170, 170), kLightFill(0, 200, 255),
    kLightEdge(0, 90, 140), kPose(40, 40, 220), kTrack(200, 40, 200), kText(20, 20, 20);

// Pastel room fills, cycled.
cv::Scalar room_fill(int i) {
  static const cv::Scalar fills[] = {{230, 240, 250}, {225, 245, 230}, {245, 235, 225},
                                     {240, 228, 245}, {228, 240, 240}, {240, 245, 225}};
  return fills[static_cast<std::size_t>(i) % (sizeof fills / sizeof fills[0])];
}

bool on_storey(const model::Building& b, model::RoomId room, int storey) {
  if (storey < 0) return true;
  return room.valid() && b.room(room).storey == storey;
}

// Room of an object: its own, or its parent chain's (surfaces belong to rooms through their parent).
model::RoomId room_of(const model::Building& b, const model::CityObject& o) {
  if (o.room.valid()) return o.room;
  model::ObjectId p = o.parent;
  for (int guard = 0; p.valid() && guard < 16; ++guard) {
    const model::CityObject& q = b.object(p);
    if (q.room.valid()) return q.room;
    if (q.cls == ObjectClass::Room) break;
    p = q.parent;
  }
  return {};
}

}  // namespace

void FloorPlanOptions::check() const {
  if (!(metres_per_px > 0) || !std::isfinite(metres_per_px))
    throw std::invalid_argument("floor plan: metres_per_px must be > 0");
  if (!(margin_m >= 0) || !std::isfinite(margin_m)) throw std::invalid_argument("floor plan: margin_m must be >= 0");
  if (storey < -1) throw std::invalid_argument("floor plan: storey must be >= -1");
  if (max_side_px < 64) throw std::invalid_argument("floor plan: max_side_px must be >= 64");
}

FloorPlan render_floor_plan(const model::Building& b, const std::vector<survey::Light>& lights,
                            const std::vector<PlanPose>& poses, const std::vector<Eigen::Vector3d>& track,
                            const FloorPlanOptions& o) {
  o.check();
  if (o.storey >= static_cast<int>(b.storeys.size()))
    throw std::invalid_argument("floor plan: storey " + std::to_string(o.storey) + " does not exist (" +
                                std::to_string(b.storeys.size()) + " storeys)");
  // Extent: every polygon of the storey's rooms (or of the whole model without rooms).
  Eigen::Vector2d lo(1e300, 1e300), hi(-1e300, -1e300);
  std::vector<char> drawn(b.objects.size(), 0);
  for (std::size_t i = 0; i < b.objects.size(); ++i) {
    const model::CityObject& obj = b.objects[i];
    const model::RoomId room = room_of(b, obj);
    if (!b.rooms.empty() && (!room.valid() || !on_storey(b, room, o.storey))) continue;
    drawn[i] = 1;
    for (const auto& g : obj.geometry)
      for (const auto& use : g.polygons)
        for (const Eigen::Vector3d& q : b.polygons[use.polygon].exterior) {
          lo = lo.cwiseMin(q.head<2>());
          hi = hi.cwiseMax(q.head<2>());
        }
  }
  if (!(lo.x() <= hi.x())) throw std::runtime_error(b.source_path + ": nothing to draw on the floor plan");
  lo.array() -= o.margin_m;
  hi.array() += o.margin_m;
  // Sizes compared as doubles: a fine resolution would overflow an int.
  const double w_px = std::ceil((hi.x() - lo.x()) / o.metres_per_px),
               h_px = std::ceil((hi.y() - lo.y()) / o.metres_per_px);
  if (!(w_px <= o.max_side_px && h_px <= o.max_side_px)) {
    char size[96];
    std::snprintf(size, sizeof size, "%.0f x %.0f px", w_px, h_px);
    throw std::invalid_argument("floor plan: " + std::string(size) + " is larger than max_side_px (" +
                                std::to_string(o.max_side_px) + "); choose a coarser metres_per_px");
  }
  const int width = static_cast<int>(w_px), height = static_cast<int>(h_px);

  FloorPlan plan;
  plan.transform.metres_per_px = o.metres_per_px;
  plan.transform.origin_px = Eigen::Vector2d(-lo.x(), hi.y()) / o.metres_per_px;  // (lo.x, hi.y) -> (0, 0)
  const PanelTransform& tf = plan.transform;
  auto px = [&](const Eigen::Vector2d& xy) {
    const Eigen::Vector2d p = tf.pixel(xy);
    return cv::Point(static_cast<int>(std::lround(p.x())), static_cast<int>(std::lround(p.y())));
  };
  cv::Mat img(height, width, CV_8UC3, cv::Scalar(255, 255, 255));

  // Room floors first, then the outlines on top.
  for (std::size_t i = 0; i < b.objects.size(); ++i) {
    const model::CityObject& obj = b.objects[i];
    if (!drawn[i] || obj.cls != ObjectClass::FloorSurface) continue;
    const model::RoomId room = room_of(b, obj);
    for (const auto& g : obj.geometry)
      for (const auto& use : g.polygons) {
        std::vector<cv::Point> pts;
        for (const Eigen::Vector3d& q : b.polygons[use.polygon].exterior) pts.push_back(px(q.head<2>()));
        if (pts.size() >= 3) cv::fillPoly(img, std::vector<std::vector<cv::Point>>{pts}, room_fill(room.value));
      }
  }
  for (std::size_t i = 0; i < b.objects.size(); ++i) {
    const model::CityObject& obj = b.objects[i];
    if (!drawn[i]) continue;
    cv::Scalar colour;
    int thickness = 1;
    if (obj.cls == ObjectClass::InteriorWallSurface || obj.cls == ObjectClass::WallSurface ||
        obj.cls == ObjectClass::ClosureSurface) {
      colour = kWall;
      thickness = 2;
    } else if (model::is_opening(obj.cls)) {
      colour = kOpening;
      thickness = 3;
    } else if (obj.cls == ObjectClass::BuildingFurniture || obj.cls == ObjectClass::IntBuildingInstallation ||
               obj.cls == ObjectClass::BuildingInstallation) {
      colour = kObject;
    } else {
      continue;  // floors drawn, ceilings would hide them
    }
    for (const auto& g : obj.geometry)
      for (const auto& use : g.polygons) {
        std::vector<cv::Point> pts;
        for (const Eigen::Vector3d& q : b.polygons[use.polygon].exterior) pts.push_back(px(q.head<2>()));
        if (pts.size() >= 2) cv::polylines(img, pts, true, colour, thickness, cv::LINE_AA);
      }
  }
  if (o.room_names) {
    for (const model::Room& r : b.rooms) {
      if (o.storey >= 0 && r.storey != o.storey) continue;
      // Centre of the room's floor vertices.
      Eigen::Vector2d c = Eigen::Vector2d::Zero();
      int n = 0;
      for (std::size_t i = 0; i < b.objects.size(); ++i) {
        const model::CityObject& obj = b.objects[i];
        if (obj.cls != ObjectClass::FloorSurface ||
            !(room_of(b, obj) == model::RoomId{static_cast<std::int32_t>(&r - b.rooms.data())}))
          continue;
        for (const auto& g : obj.geometry)
          for (const auto& use : g.polygons)
            for (const Eigen::Vector3d& q : b.polygons[use.polygon].exterior) {
              c += q.head<2>();
              ++n;
            }
      }
      if (n == 0) continue;
      const std::string name = r.name.empty() ? r.gml_id : r.name;
      const cv::Size ts = cv::getTextSize(name, cv::FONT_HERSHEY_SIMPLEX, 0.45, 1, nullptr);
      cv::putText(img, name, px(c / n) - cv::Point(ts.width / 2, -ts.height - 14), cv::FONT_HERSHEY_SIMPLEX, 0.45,
                  kText, 1, cv::LINE_AA);
    }
  }

  // Lights: the emitting footprint at its size and yaw.
  for (const survey::Light& l : lights) {
    if (o.storey >= 0 && l.storey >= 0 && l.storey != o.storey) continue;
    const cv::Point c = px(l.center_in_building.head<2>());
    if (l.shape == survey::LightShape::Round) {
      const int r = std::max(2, static_cast<int>(std::lround(0.5 * l.size_m / o.metres_per_px)));
      cv::circle(img, c, r, kLightFill, cv::FILLED, cv::LINE_AA);
      cv::circle(img, c, r, kLightEdge, 1, cv::LINE_AA);
    } else {
      const double len = std::max(l.length_m, l.size_m), wid = l.width_m > 0 ? l.width_m : l.size_m;
      const double a = core::rad_from_deg(l.yaw_deg);
      const Eigen::Vector2d u(std::cos(a), std::sin(a)), v(-std::sin(a), std::cos(a));
      std::vector<cv::Point> pts;
      for (const auto& [su, sv] : {std::pair{1, 1}, {-1, 1}, {-1, -1}, {1, -1}})
        pts.push_back(px(l.center_in_building.head<2>() + 0.5 * (su * len * u + sv * wid * v)));
      cv::fillPoly(img, std::vector<std::vector<cv::Point>>{pts}, kLightFill, cv::LINE_AA);
      cv::polylines(img, pts, true, kLightEdge, 1, cv::LINE_AA);
    }
  }

  // Track, then poses on top.
  if (track.size() >= 2) {
    std::vector<cv::Point> pts;
    for (const Eigen::Vector3d& p : track) pts.push_back(px(p.head<2>()));
    cv::polylines(img, pts, false, kTrack, 2, cv::LINE_AA);
  }
  for (const PlanPose& p : poses) {
    const cv::Point c = px(p.position_in_building.head<2>());
    Eigen::Vector2d d = p.view_in_building.head<2>();
    d = d.norm() > 1e-9 ? d.normalized() : Eigen::Vector2d::Zero();
    cv::arrowedLine(img, c, px(p.position_in_building.head<2>() + 0.6 * d), kPose, 2, cv::LINE_AA, 0, 0.3);
    cv::circle(img, c, 4, kPose, cv::FILLED, cv::LINE_AA);
    if (!p.label.empty())
      cv::putText(img, p.label, c + cv::Point(6, -6), cv::FONT_HERSHEY_SIMPLEX, 0.4, kPose, 1, cv::LINE_AA);
  }

  // Scale bar (1, 2, 5 or 10 m: the largest under a fifth of the width) and north arrow in the margin.
  double bar = 1.0;
  for (double s : {2.0, 5.0, 10.0, 20.0, 50.0})
    if (s / o.metres_per_px < 0.2 * width) bar = s;
  const cv::Point a(8, height - 10), e(8 + static_cast<int>(std::lround(bar / o.metres_per_px)), height - 10);
  cv::line(img, a, e, kText, 2);
  cv::putText(img, std::to_string(static_cast<int>(bar)) + " m", e + cv::Point(6, 4), cv::FONT_HERSHEY_SIMPLEX, 0.4,
              kText, 1, cv::LINE_AA);
  cv::arrowedLine(img, {width - 16, 40}, {width - 16, 12}, kText, 2, cv::LINE_AA, 0, 0.35);
  cv::putText(img, "N", {width - 21, 54}, cv::FONT_HERSHEY_SIMPLEX, 0.4, kText, 1, cv::LINE_AA);

  plan.image.width = width;
  plan.image.height = height;
  plan.image.rgb.resize(static_cast<std::size_t>(width) * static_cast<std::size_t>(height) * 3);
  cv::Mat rgb(height, width, CV_8UC3, plan.image.rgb.data());
  cv::cvtColor(img, rgb, cv::COLOR_BGR2RGB);
  return plan;
}

}  // namespace bimloc::viewer
