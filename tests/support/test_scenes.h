// Hand-built buildings for the survey tests: planes whose ranges are known analytically.
#pragma once

#include <Eigen/Geometry>

#include "bimloc/model/building.h"
#include "bimloc/survey/tof/poses.h"
#include "bimloc/survey/tof/sensor.h"

namespace bimloc::survey::test {

inline void add_quad(model::Building& b, model::ObjectClass cls, const Eigen::Vector3d& p0, const Eigen::Vector3d& p1,
                     const Eigen::Vector3d& p2, const Eigen::Vector3d& p3) {
  model::Polygon poly;
  poly.exterior = {p0, p1, p2, p3};
  b.polygons.push_back(poly);
  model::CityObject o;
  o.cls = cls;
  model::GeometryProperty g;
  g.property = "lod4MultiSurface";
  g.polygons.push_back({static_cast<std::uint32_t>(b.polygons.size() - 1), false});
  o.geometry.push_back(g);
  b.objects.push_back(o);
}

// Plane x = x0 over y in [y0, y1], z in [z0, z1] (a wall facing the camera at the origin looking along +x).
inline void add_wall_x(model::Building& b, double x0, double y0, double y1, double z0 = -10, double z1 = 10,
                       model::ObjectClass cls = model::ObjectClass::InteriorWallSurface) {
  add_quad(b, cls, {x0, y0, z0}, {x0, y1, z0}, {x0, y1, z1}, {x0, y0, z1});
}
// Plane y = y0 over x in [x0, x1].
inline void add_wall_y(model::Building& b, double y0, double x0, double x1, double z0 = -10, double z1 = 10) {
  add_quad(b, model::ObjectClass::InteriorWallSurface, {x0, y0, z0}, {x1, y0, z0}, {x1, y0, z1}, {x0, y0, z1});
}
// Plane z = z0 over x in [x0, x1], y in [y0, y1].
inline void add_floor_z(model::Building& b, double z0, double x0, double x1, double y0, double y1,
                        model::ObjectClass cls = model::ObjectClass::FloorSurface) {
  add_quad(b, cls, {x0, y0, z0}, {x1, y0, z0}, {x1, y1, z0}, {x0, y1, z0});
}

// Camera at the origin looking along building +x (sensor z), x_sensor = −y_building, y_sensor = −z.
inline Eigen::Isometry3d looking_along_x(const Eigen::Vector3d& at = Eigen::Vector3d::Zero(), double yaw = 0) {
  return pose_from_yaw_pitch_roll(at, yaw, 0.0, 0.0);
}

// The centre w × h pixels of a sensor: same focal length, noise and reflectivities, fewer rays
// (keeps the statistical tests fast under sanitizers).
inline SensorModel centre_crop(SensorModel s, int w, int h) {
  s.camera.cx -= 0.5 * (s.camera.width - w);
  s.camera.cy -= 0.5 * (s.camera.height - h);
  s.camera.width = w;
  s.camera.height = h;
  return s;
}

inline std::string preset(const std::string& name) {
  return std::string(BIMLOC_DATA_DIR) + "/sensors/" + name + ".json";
}

}  // namespace bimloc::survey::test
