// Synthetic ToF frames in the sample floor for the registration tests and bench_locate: the survey
// simulator's exact ranges (Embree ray casting, SR4000 preset: 176 x 144 px, 43.6° x 34.6°) plus
// Gaussian range noise along each pixel ray (5 mm by default, the figure the accuracy targets
// assume). With `realistic` the simulator's own phasor noise is used instead (shot noise grows with
// the square of the range and with dark surfaces: centimetres at 4 m; fixed-pattern noise 3 mm).
#pragma once

#include <Eigen/Geometry>

#include <cmath>
#include <random>
#include <string>
#include <vector>

#include "bimloc/model/citygml_reader.h"
#include "bimloc/registration/frame.h"
#include "bimloc/survey/tof/poses.h"
#include "bimloc/survey/tof/sensor.h"
#include "bimloc/survey/tof/simulate.h"

namespace bimloc::registration::synthetic {

inline const model::Building& office(const std::string& data_dir) {
  static const model::Building b = [&] {
    model::ReadOptions o;
    o.geodetic = true;
    return model::read_citygml(data_dir + "/office_floor.gml", o);
  }();
  return b;
}

struct Simulator {
  survey::Scene scene;
  survey::SensorModel sensor;
  survey::NoiseOptions noise;
  double range_sigma = 0.005;  // m, Gaussian along the ray (when !realistic)
  bool realistic = false;
  Simulator(const model::Building& b, const std::string& data_dir, bool realistic_noise = false)
      : scene(survey::Scene::build(b)),
        sensor(survey::load_sensor("sr4000", data_dir)),
        noise(survey::NoiseOptions::none()),
        realistic(realistic_noise) {
    if (realistic) {
      noise.shot_noise = true;
      noise.fixed_pattern = true;
    }
  }
  std::vector<Eigen::Vector3f> frame(const Eigen::Isometry3d& building_from_sensor, std::uint64_t seed) const {
    const survey::SimulatedFrame f = survey::simulate_frame(scene, sensor, building_from_sensor, noise, seed, 0);
    std::vector<Eigen::Vector3f> pts = f.image.point_in_sensor;
    if (!realistic) {
      std::mt19937_64 rng(seed * 7919 + 17);
      std::normal_distribution<float> g(0.0f, static_cast<float>(range_sigma));
      for (auto& p : pts) {
        const float r = p.norm();
        if (r == r && r > 0) p *= (r + g(rng)) / r;
      }
    }
    return pts;
  }
};

// Walls seen along two building axes and the floor: a frame the global step can solve ("poses that
// see at least two non-parallel planes", read as two non-parallel walls besides the floor).
inline bool sees_two_walls_and_floor(const std::vector<Eigen::Vector3f>& points, const Eigen::Isometry3d& truth) {
  const PreprocessResult pre = preprocess(points);
  if (!pre.reason.empty()) return false;
  int nx = 0, ny = 0, nz = 0;
  for (const auto& n : pre.frame.normals) {
    const Eigen::Vector3d nb = truth.linear() * n.cast<double>();
    nx += std::abs(nb.x()) > 0.95;
    ny += std::abs(nb.y()) > 0.95;
    nz += nb.z() > 0.95;
  }
  const double s = static_cast<double>(pre.frame.size());
  return nx > 0.08 * s && ny > 0.08 * s && nz > 0.05 * s;
}

// A pose inside room ROOM (gml:id) at (x, y, height above floor) looking along yaw (rad), pitch (rad).
inline Eigen::Isometry3d pose_in(const model::Building& b, double x, double y, double height, double yaw, double pitch,
                                 double roll = 0) {
  const double floor_z = b.rooms.empty() ? 0.0 : b.rooms.front().floor_elevation;
  return survey::pose_from_yaw_pitch_roll(Eigen::Vector3d(x, y, floor_z + height), yaw, pitch, roll);
}

struct Case {
  std::string room;
  Eigen::Isometry3d building_from_sensor;
  std::vector<Eigen::Vector3f> points;
};

// n random frames (fixed seed) that see two walls and the floor, from survey::random_poses.
inline std::vector<Case> random_cases(const model::Building& b, const Simulator& sim, int n, std::uint64_t seed,
                                      const std::string& room = "") {
  std::vector<Case> out;
  survey::RandomPoseOptions ro;
  ro.count = 8 * n + 16;
  ro.seed = seed;
  ro.room = room;
  ro.min_pitch_deg = -40;
  ro.max_pitch_deg = -5;
  ro.min_height = 0.8;
  ro.max_height = 1.8;
  const auto poses = survey::random_poses(b, ro);
  std::uint64_t k = 0;
  for (const auto& p : poses) {
    if (static_cast<int>(out.size()) >= n) break;
    auto pts = sim.frame(p.building_from_sensor, seed * 1000 + k++);
    if (!sees_two_walls_and_floor(pts, p.building_from_sensor)) continue;
    const auto r = survey::room_containing(b, p.building_from_sensor.translation());
    out.push_back({r ? b.room(*r).gml_id : std::string(), p.building_from_sensor, std::move(pts)});
  }
  return out;
}

}  // namespace bimloc::registration::synthetic
