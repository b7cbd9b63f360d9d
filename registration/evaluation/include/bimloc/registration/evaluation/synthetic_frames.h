// Synthetic ToF frames in the sample floor for the registration tests and bench_locate: the survey
// simulator's exact ranges (Embree ray casting, SR4000 preset: 176 x 144 px, 43.6° x 34.6°) plus
// Gaussian range noise along each pixel ray (5 mm by default, the figure the accuracy targets
// assume), or the simulator's own noise (FrameNoise).
#pragma once

#include <Eigen/Geometry>

#include <cmath>
#include <random>
#include <string>
#include <vector>

#include "bimloc/core/angles.h"
#include "bimloc/model/citygml_reader.h"
#include "bimloc/registration/frame.h"
#include "bimloc/registration/locate.h"
#include "bimloc/registration/multipath.h"
#include "bimloc/survey/tof/filters.h"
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

// How the benchmark's frames are made: exact ranges plus Gaussian range noise; the simulator's
// random terms only (shot and fixed-pattern noise); or the simulator's full default noise (4 × 4
// supersampling, shot noise, one-bounce multipath, phase wrapping, cyclic error, fixed pattern),
// the sensor the tool is for.
enum class FrameNoise { gaussian, random_terms, full };
const char* frame_noise_name(FrameNoise n);

struct Simulator {
  survey::Scene scene;
  survey::SensorModel sensor;
  survey::NoiseOptions noise;
  double range_sigma = 0.005;  // m, Gaussian along the ray (FrameNoise::gaussian)
  FrameNoise kind = FrameNoise::gaussian;
  Simulator(const model::Building& b, const std::string& data_dir, FrameNoise frame_noise = FrameNoise::gaussian,
            const std::string& sensor_name = "sr4000")
      : scene(survey::Scene::build(b)),
        sensor(survey::load_sensor(sensor_name, data_dir)),
        noise(survey::NoiseOptions::none()),
        kind(frame_noise) {
    if (kind == FrameNoise::random_terms) {
      noise.shot_noise = true;
      noise.fixed_pattern = true;
    } else if (kind == FrameNoise::full) {
      noise = survey::NoiseOptions{};
    }
  }
  std::vector<Eigen::Vector3f> frame(const Eigen::Isometry3d& building_from_sensor, std::uint64_t seed) const {
    const survey::SimulatedFrame f = survey::simulate_frame(scene, sensor, building_from_sensor, noise, seed, 0);
    std::vector<Eigen::Vector3f> pts = f.image.point_in_sensor;
    if (kind == FrameNoise::gaussian) {
      std::mt19937_64 rng(seed * 7919 + 17);
      std::normal_distribution<float> g(0.0f, static_cast<float>(range_sigma));
      for (auto& p : pts) {
        const float r = p.norm();
        if (r == r && r > 0) p *= (r + g(rng)) / r;
      }
    }
    return pts;
  }
  // The frame as a user maps it: the simulator's own noise (not the Gaussian), then `bimloc filter
  // --unwrap` (confidence from the amplitude with the sensor's noise model, spatial phase
  // unwrapping, pixels too noisy to follow removed).
  std::vector<Eigen::Vector3f> unwrapped_frame(const Eigen::Isometry3d& building_from_sensor,
                                               std::uint64_t seed) const {
    survey::RangeImage f = survey::simulate_frame(scene, sensor, building_from_sensor, noise, seed, 0).image;
    for (std::size_t i = 0; i < f.size(); ++i)
      if (f.valid(i)) f.confidence[i] = static_cast<float>(sensor.confidence(f.amplitude[i]));
    survey::UnwrapOptions uo;
    uo.ambiguity_range = sensor.ambiguity_range();
    uo.amplitude_at_1m = sensor.noise.amplitude_at_1m;
    return survey::unwrap_phase(f, uo).point_in_sensor;
  }
};

inline const char* frame_noise_name(FrameNoise n) {
  switch (n) {
    case FrameNoise::gaussian: return "5 mm Gaussian";
    case FrameNoise::random_terms: return "simulator shot + fixed-pattern";
    case FrameNoise::full: return "simulator full default (multipath, wrapping, cyclic, shot, fixed-pattern)";
  }
  return "";
}

// Fractions of a frame's planar points (by the true pose) whose normal is along building x, along y,
// up (the floor, tops) and down (the ceiling). Empty when the frame has no usable points.
struct PlaneShares {
  double x = 0, y = 0, up = 0, down = 0;
  bool valid = false;
};
inline PlaneShares plane_shares(const std::vector<Eigen::Vector3f>& points, const Eigen::Isometry3d& truth) {
  PlaneShares s;
  const PreprocessResult pre = preprocess(points);
  if (!pre.reason.empty() || pre.frame.size() == 0) return s;
  for (const auto& n : pre.frame.normals) {
    const Eigen::Vector3d nb = truth.linear() * n.cast<double>();
    s.x += std::abs(nb.x()) > 0.95;
    s.y += std::abs(nb.y()) > 0.95;
    s.up += nb.z() > 0.95;
    s.down += nb.z() < -0.95;
  }
  const double n = static_cast<double>(pre.frame.size());
  s.x /= n, s.y /= n, s.up /= n, s.down /= n;
  s.valid = true;
  return s;
}

// Walls seen along two building axes and the floor: a frame the global step can solve ("poses that
// see at least two non-parallel planes", read as two non-parallel walls besides the floor).
inline bool sees_two_walls_and_floor(const std::vector<Eigen::Vector3f>& points, const Eigen::Isometry3d& truth) {
  const PlaneShares s = plane_shares(points, truth);
  return s.valid && s.x > 0.08 && s.y > 0.08 && s.up > 0.05;
}

// Two walls along the building axes and (almost) nothing horizontal: under 1 % of the points on an
// upward surface (floor, desk tops) and under 1 % on the ceiling.
inline bool sees_two_walls_only(const std::vector<Eigen::Vector3f>& points, const Eigen::Isometry3d& truth) {
  const PlaneShares s = plane_shares(points, truth);
  return s.valid && s.x > 0.08 && s.y > 0.08 && s.up < 0.01 && s.down < 0.01;
}

// A pose inside room ROOM (gml:id) at (x, y, height above floor) looking along yaw (rad), pitch (rad).
inline Eigen::Isometry3d pose_in(const model::Building& b, double x, double y, double height, double yaw, double pitch,
                                 double roll = 0) {
  const double floor_z = b.rooms.empty() ? 0.0 : b.rooms.front().floor_elevation;
  return survey::pose_from_yaw_pitch_roll(Eigen::Vector3d(x, y, floor_z + height), yaw, pitch, roll);
}

// What any user of the simulated sensor knows: where its phase wraps (its modulation frequency),
// and the model's prediction of its multipath (multipath.h), each where the simulator has the term.
inline LocateOptions sensor_locate_options(const model::Building& b, const Simulator& sim) {
  LocateOptions o;
  if (sim.noise.wrapping) o.fine.ambiguity_range_m = sim.sensor.ambiguity_range();
  if (sim.noise.multipath) o.multipath = MultipathModel::build(b, sim.sensor.camera, sim.sensor.modulation_frequency);
  return o;
}

struct Case {
  std::string room;
  Eigen::Isometry3d building_from_sensor;
  std::vector<Eigen::Vector3f> points;
};

// The first n frames of random poses that `keep` accepts (frame points, true pose).
template <class Keep>
std::vector<Case> cases_from(const model::Building& b, const Simulator& sim, int n, std::uint64_t seed,
                             const survey::RandomPoseOptions& ro, Keep keep) {
  std::vector<Case> out;
  std::uint64_t k = 0;
  for (const auto& p : survey::random_poses(b, ro)) {
    if (static_cast<int>(out.size()) >= n) break;
    auto pts = sim.frame(p.building_from_sensor, seed * 1000 + k++);
    if (!keep(pts, p.building_from_sensor)) continue;
    const auto r = survey::room_containing(b, p.building_from_sensor.translation());
    out.push_back({r ? b.room(*r).gml_id : std::string(), p.building_from_sensor, std::move(pts)});
  }
  return out;
}

// n random frames (fixed seed) that see two walls and the floor, from survey::random_poses.
inline std::vector<Case> random_cases(const model::Building& b, const Simulator& sim, int n, std::uint64_t seed,
                                      const std::string& room = "") {
  survey::RandomPoseOptions ro;
  ro.count = 8 * n + 16;
  ro.seed = seed;
  ro.room = room;
  ro.min_pitch_deg = -40;
  ro.max_pitch_deg = -5;
  ro.min_height = 0.8;
  ro.max_height = 1.8;
  return cases_from(b, sim, n, seed, ro, sees_two_walls_and_floor);
}

// n frames that show two walls and no floor or ceiling (fixed seed): a level camera (pitch -8° to
// +8°) 1.1-1.7 m above the floor, kept where its vertical field of view (34.6° for the SR4000) ends
// above the floor and below the ceiling.
inline std::vector<Case> no_floor_cases(const model::Building& b, const Simulator& sim, int n, std::uint64_t seed) {
  survey::RandomPoseOptions ro;
  ro.count = 40 * n + 16;
  ro.seed = seed;
  ro.min_pitch_deg = -8;
  ro.max_pitch_deg = 8;
  ro.min_height = 1.1;
  ro.max_height = 1.7;
  return cases_from(b, sim, n, seed, ro, sees_two_walls_only);
}

// n frames aimed at a room's concave corner (two of its walls meeting), where multipath is strongest:
// the camera 0.5-2.5 m from the corner line inside the room, 0.9-1.8 m above the floor, the optical
// axis through the corner line at a random height with up to 15° of extra pitch and roll, and the
// frame must see two walls and the floor (fixed seed).
inline std::vector<Case> corner_cases(const model::Building& b, const LocationMap& map, const Simulator& sim, int n,
                                      std::uint64_t seed) {
  struct Corner {
    std::size_t room;
    Eigen::Vector2d at, into;  // the corner line's position; the bisector of the walls' normals (into the room)
  };
  std::vector<Corner> corners;
  for (std::size_t r = 0; r < map.rooms.size(); ++r) {
    const RoomPlanes& rp = map.rooms[r];
    for (std::size_t i = 0; i < rp.walls.size(); ++i)
      for (std::size_t j = i + 1; j < rp.walls.size(); ++j) {
        const Eigen::Vector2d n1 = rp.walls[i].normal.head<2>(), n2 = rp.walls[j].normal.head<2>();
        Eigen::Matrix2d A;
        A << n1.transpose(), n2.transpose();
        if (std::abs(A.determinant()) < 0.7) continue;  // walls within 45° of parallel
        const Eigen::Vector2d x = A.inverse() * Eigen::Vector2d(rp.walls[i].offset, rp.walls[j].offset);
        const double m = 0.05;
        if (x.x() < rp.min_corner.x() - m || x.x() > rp.max_corner.x() + m || x.y() < rp.min_corner.y() - m ||
            x.y() > rp.max_corner.y() + m)
          continue;
        corners.push_back({r, x, (n1 + n2).normalized()});
      }
  }
  std::vector<Case> out;
  if (corners.empty()) return out;
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u01(0.0, 1.0);
  for (int attempt = 0; attempt < 40 * n && static_cast<int>(out.size()) < n; ++attempt) {
    const Corner& c = corners[static_cast<std::size_t>(u01(rng) * corners.size()) % corners.size()];
    const RoomPlanes& rp = map.rooms[c.room];
    const double d = 0.5 + 2.0 * u01(rng), off = (u01(rng) - 0.5) * core::rad_from_deg(50.0);
    const Eigen::Vector2d dir = Eigen::Rotation2Dd(off) * c.into;
    const Eigen::Vector2d xy = c.at + d * dir;
    const double h = 0.9 + 0.9 * u01(rng);
    const Eigen::Vector3d position(xy.x(), xy.y(), rp.floor_z + h);
    const auto room = survey::room_containing(b, position);
    if (!room || b.room(*room).gml_id != rp.gml_id) continue;
    const double target_h = 0.3 + (rp.ceiling_z - rp.floor_z - 0.6) * u01(rng);
    const Eigen::Vector3d to(c.at.x() - xy.x(), c.at.y() - xy.y(), rp.floor_z + target_h - position.z());
    const double yaw = std::atan2(to.y(), to.x());
    const double pitch = std::atan2(to.z(), to.head<2>().norm()) + core::rad_from_deg(15.0) * (2 * u01(rng) - 1);
    const double roll = core::rad_from_deg(15.0) * (2 * u01(rng) - 1);
    const Eigen::Isometry3d pose = survey::pose_from_yaw_pitch_roll(position, yaw, pitch, roll);
    auto pts = sim.frame(pose, seed * 1000 + static_cast<std::uint64_t>(attempt));
    if (!sees_two_walls_and_floor(pts, pose)) continue;
    out.push_back({rp.gml_id, pose, std::move(pts)});
  }
  return out;
}

}  // namespace bimloc::registration::synthetic
