#include "bimloc/registration/locate.h"

#include <Eigen/Dense>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <complex>
#include <map>
#include <numeric>
#include <random>
#include <sstream>
#include <stdexcept>
#include <tuple>

#include "bimloc/core/angles.h"
#include "bimloc/model/sample.h"
#include "bimloc/registration/multipath.h"

namespace bimloc::registration {

using Clock = std::chrono::steady_clock;

void LocationMapOptions::check() const {
  if (!(sample_density > 0)) throw std::invalid_argument("LocationMapOptions: sample_density must be > 0");
  surfels.check();
}

void LocateOptions::check() const {
  preprocess.check();
  fine.check();
  if (!(inlier_distance > 0)) throw std::invalid_argument("LocateOptions: inlier_distance must be > 0");
  if (!(inlier_per_m2 >= 0)) throw std::invalid_argument("LocateOptions: inlier_per_m2 must be >= 0");
  if (!(min_inlier_fraction > 0 && min_inlier_fraction <= 1))
    throw std::invalid_argument("LocateOptions: min_inlier_fraction in (0, 1]");
  if (!(max_through_fraction >= 0 && max_through_fraction < 1))
    throw std::invalid_argument("LocateOptions: max_through_fraction in [0, 1)");
  if (!(ambiguity_margin >= 0)) throw std::invalid_argument("LocateOptions: ambiguity_margin must be >= 0");
  if (!(distinct_translation > 0 && distinct_rotation_deg > 0))
    throw std::invalid_argument("LocateOptions: distinct_* must be > 0");
  if (!(min_ok_quality >= min_inlier_fraction * (1 - max_through_fraction) && min_ok_quality <= 1))
    throw std::invalid_argument("LocateOptions: min_ok_quality must be in [min consistent quality, 1]");
  if (hypothesis_points < 50) throw std::invalid_argument("LocateOptions: hypothesis_points must be >= 50");
  if (max_refined < 1 || consistency_points < 20)
    throw std::invalid_argument("LocateOptions: max_refined >= 1, consistency_points >= 20");
  if (max_tied_refined < 0) throw std::invalid_argument("LocateOptions: max_tied_refined must be >= 0");
  if (final_refined < 1) throw std::invalid_argument("LocateOptions: final_refined must be >= 1");
  if (coarse_points < 30) throw std::invalid_argument("LocateOptions: coarse_points must be >= 30");
  if (prior && !(prior->radius_m > 0 && prior->yaw_tolerance_rad > 0 && prior->position_in_building.allFinite() &&
                 std::isfinite(prior->yaw_rad)))
    throw std::invalid_argument(
        "LocateOptions: the prior needs a finite position and yaw, radius and yaw tolerance > 0");
  if (gravity_in_sensor && !(gravity_in_sensor->allFinite() && gravity_in_sensor->norm() > 1e-9))
    throw std::invalid_argument("LocateOptions: gravity_in_sensor must be a finite, non-zero vector");
}

void TrackerOptions::check() const {
  locate.check();
  if (first_level < 0 || near_first_level < 0) throw std::invalid_argument("TrackerOptions: first levels must be >= 0");
  if (!(prior_rotation_sigma > 0) || !(prior_translation_sigma > 0))
    throw std::invalid_argument("TrackerOptions: prior sigmas must be > 0");
  if (max_iterations < 1) throw std::invalid_argument("TrackerOptions: max_iterations must be >= 1");
  if (max_points < 100) throw std::invalid_argument("TrackerOptions: max_points must be >= 100");
  if (thin_pixels < 1 || thin_pixels > 8) throw std::invalid_argument("TrackerOptions: thin_pixels must be 1..8");
  if (!(disambiguation_translation > 0) || !(disambiguation_rotation_deg > 0))
    throw std::invalid_argument("TrackerOptions: disambiguation gates must be > 0");
  if (max_held_frames < 0) throw std::invalid_argument("TrackerOptions: max_held_frames must be >= 0");
  if (!(max_held_drift_m >= 0)) throw std::invalid_argument("TrackerOptions: max_held_drift_m must be >= 0");
  if (!(min_ok_quality >= locate.min_inlier_fraction * (1 - locate.max_through_fraction) && min_ok_quality <= 1))
    throw std::invalid_argument("TrackerOptions: min_ok_quality must be in [min consistent quality, 1]");
  if (!(start_translation_uncertainty > 0) || !(start_rotation_uncertainty_deg > 0))
    throw std::invalid_argument("TrackerOptions: start uncertainties must be > 0");
  if (max_lost_frames < 0) throw std::invalid_argument("TrackerOptions: max_lost_frames must be >= 0");
  if (!(max_ok_rotation_sigma_deg > 0))
    throw std::invalid_argument("TrackerOptions: max_ok_rotation_sigma_deg must be > 0");
}

namespace {

using core::kPi;

double wrap_quarter(double a) {  // into [0, pi/2)
  double m = std::fmod(a, kPi / 2);
  if (m < 0) m += kPi / 2;
  return m;
}
double wrap_pi(double a) { return std::atan2(std::sin(a), std::cos(a)); }

// Dominant direction modulo 90° of horizontal unit vectors (x, y): a 1° histogram of the angle modulo
// 90°, smoothed, then the circular mean of 4θ around its peak.
bool dominant_quarter_angle(const std::vector<Eigen::Vector2d>& dirs, double* angle) {
  if (dirs.size() < 10) return false;
  std::vector<double> hist(90, 0.0);
  for (const auto& d : dirs) {
    const double a = wrap_quarter(std::atan2(d.y(), d.x()));
    hist[static_cast<std::size_t>(std::min(89.0, core::deg_from_rad(a)))] += 1;
  }
  int best = 0;
  double best_v = -1;
  for (int i = 0; i < 90; ++i) {
    double v = 0;
    for (int k = -2; k <= 2; ++k) v += hist[static_cast<std::size_t>((i + k + 90) % 90)];
    if (v > best_v) best_v = v, best = i;
  }
  const double peak = core::rad_from_deg((best + 0.5));
  std::complex<double> sum(0, 0);
  for (const auto& d : dirs) {
    const double a = std::atan2(d.y(), d.x());
    const double diff = wrap_pi(4 * (a - peak)) / 4;
    if (std::abs(diff) < core::rad_from_deg(5)) sum += std::polar(1.0, 4 * a);
  }
  if (std::abs(sum) == 0) return false;
  *angle = wrap_quarter(std::arg(sum) / 4);
  return true;
}

double heading_of(const Eigen::Isometry3d& T) {  // yaw of the optical axis in the building frame
  const Eigen::Vector3d z = T.linear().col(2);
  return std::atan2(z.y(), z.x());
}

// 1D peaks of values (2 cm bins), each with at least min_count values, at least 10 cm apart, best first.
std::vector<std::pair<double, int>> peaks_1d(const std::vector<double>& values, int min_count, int max_peaks) {
  std::vector<std::pair<double, int>> out;
  if (values.empty()) return out;
  constexpr double kBin = 0.02;
  std::map<long, int> hist;
  for (double v : values) hist[static_cast<long>(std::floor(v / kBin))] += 1;
  std::vector<std::pair<int, long>> cand;  // (smoothed count, bin)
  for (const auto& [bin, n] : hist) {
    int s = n;
    for (long k : {bin - 1, bin + 1}) {
      auto it = hist.find(k);
      if (it != hist.end()) s += it->second;
    }
    cand.emplace_back(s, bin);
  }
  std::sort(cand.rbegin(), cand.rend());
  for (const auto& [s, bin] : cand) {
    if (s < min_count || static_cast<int>(out.size()) >= max_peaks) break;
    const double centre = (bin + 0.5) * kBin;
    bool near = false;
    for (const auto& o : out) near = near || std::abs(o.first - centre) < 0.10;
    if (near) continue;
    double sum = 0;
    int n = 0;
    for (double v : values)
      if (std::abs(v - centre) < 0.03) sum += v, ++n;
    out.emplace_back(n > 0 ? sum / n : centre, s);
  }
  return out;
}

// The tracker compensates multipath at its prediction; an answer this far from it is compensated
// again at the answer (multipath changes by millimetres over a few centimetres and a degree). On the
// first 120 frames of the full-noise walk of `bench locate`, 3 cm / 1° recompensated one frame in six
// for a p95 step time of 15.6-15.9 ms; 5 cm / 1.5°: 9.3 ms, median error 1.41 -> 1.33 cm, p95
// 2.95 -> 3.15 cm, every frame still ok and right.
constexpr double kRecompensateTranslation_m = 0.05;
constexpr double kRecompensateRotation_deg = 1.5;

// Where a camera is held when the frame gives no height: eye level with the camera in hand.
constexpr double kHandHeldHeight_m = 1.4;

struct HeightCandidate {
  bool floor = true;  // distance to the floor below (true) or the ceiling above (false)
  double distance = 0;
  int count = 0;
};

struct Gravity {
  Eigen::Vector3d up_in_sensor = Eigen::Vector3d::Zero();
  std::vector<HeightCandidate> heights;
};

// Every horizontal surface gives a height candidate (floor, desk tops, the ceiling).
void find_heights(const FramePoints& f, Gravity* g) {
  const Eigen::Vector3f up = g->up_in_sensor.cast<float>();
  std::vector<double> below, above;
  for (std::size_t i = 0; i < f.size(); ++i) {
    const float c = f.normals[i].dot(up);
    if (c > 0.97f) below.push_back(-up.dot(f.points[i]));
    if (c < -0.97f) above.push_back(up.dot(f.points[i]));
  }
  const int min_peak = std::max(20, static_cast<int>(0.03 * f.size()));
  for (const auto& [d, n] : peaks_1d(below, min_peak, 3))
    if (d > 0.05) g->heights.push_back({true, d, n});
  for (const auto& [d, n] : peaks_1d(above, min_peak, 2))
    if (d > 0.05) g->heights.push_back({false, d, n});
}

// The vertical as the direction every wall contains: the line two non-parallel walls meet in. The
// two largest clusters of near-horizontal normals (camera pitch within ±60°) at least 45° apart, then
// the direction least aligned with all their normals (least squares, so more walls help). Up has the
// sign of the optical -y (the camera is not upside down). False with *problem set: fewer than two walls.
bool vertical_from_walls(const FramePoints& f, Eigen::Vector3d* up, std::string* problem) {
  std::vector<std::size_t> cand;
  for (std::size_t i = 0; i < f.size(); ++i)
    if (std::abs(f.normals[i].y()) < 0.87f) cand.push_back(i);
  const int min_count = std::max(30, static_cast<int>(0.04 * f.size()));
  std::mt19937 rng(11);
  // The largest cluster of normals within 11° of one of them, among those `allowed` accepts.
  auto cluster = [&](auto allowed, std::vector<std::size_t>* members) {
    std::vector<std::size_t> pool;
    for (std::size_t i : cand)
      if (allowed(f.normals[i])) pool.push_back(i);
    members->clear();
    if (pool.size() < static_cast<std::size_t>(min_count)) return Eigen::Vector3f(Eigen::Vector3f::Zero());
    std::uniform_int_distribution<std::size_t> pick(0, pool.size() - 1);
    for (int t = 0; t < 40; ++t) {
      const Eigen::Vector3f n = f.normals[pool[pick(rng)]];
      std::vector<std::size_t> in;
      for (std::size_t j : pool)
        if (f.normals[j].dot(n) > 0.98f) in.push_back(j);
      if (in.size() > members->size()) *members = std::move(in);
    }
    Eigen::Vector3f mean = Eigen::Vector3f::Zero();
    for (std::size_t j : *members) mean += f.normals[j];
    return Eigen::Vector3f(mean.normalized());
  };
  std::vector<std::size_t> first, second;
  const Eigen::Vector3f n1 = cluster([](const Eigen::Vector3f&) { return true; }, &first);
  if (!first.empty()) cluster([&](const Eigen::Vector3f& n) { return std::abs(n.dot(n1)) < 0.7f; }, &second);
  if (static_cast<int>(first.size()) < min_count || static_cast<int>(second.size()) < min_count) {
    *problem = "no floor or ceiling plane in view, and fewer than two non-parallel walls (largest wall clusters: " +
               std::to_string(first.size()) + " and " + std::to_string(second.size()) + " points, need " +
               std::to_string(min_count) + "): gravity unknown (a gravity vector from the device levels the frame)";
    return false;
  }
  Eigen::Matrix3d M = Eigen::Matrix3d::Zero();
  for (const auto* members : {&first, &second})
    for (std::size_t j : *members) {
      const Eigen::Vector3d n = f.normals[j].cast<double>();
      M += n * n.transpose();
    }
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(M);
  Eigen::Vector3d v = es.eigenvectors().col(0).normalized();
  if (v.y() > 0) v = -v;
  if (v.y() > -0.5) {  // the walls' common direction is no vertical of a camera within ±60° of level
    *problem = "no floor or ceiling plane in view, and the walls in view meet along a line " +
               std::to_string(static_cast<int>(std::lround(core::deg_from_rad(std::acos(-v.y()))))) +
               "° from the camera's vertical: gravity unknown";
    return false;
  }
  *up = v;
  return true;
}

// Floor (or ceiling) by 1-point RANSAC on the points whose normal could be the floor's (camera
// pitch within ±60° of level): each trial takes one point and its normal as the plane. Both the
// floor-side and the ceiling-side plane are candidates when they disagree: at a steep pitch a wall
// facing the camera is within 60° of the ceiling's direction, and a floor hidden by a desk leaves it
// the largest plane (the consistency check tells them apart). Given gravity, or with no horizontal
// plane the walls' vertical, one candidate whose heights may be empty (the height is then unknown).
// Empty with *problem set: no gravity.
std::vector<Gravity> find_gravity(const FramePoints& f, const LocateOptions& o, std::string* problem) {
  std::vector<Gravity> out;
  if (o.gravity_in_sensor) {
    out.push_back({-o.gravity_in_sensor->normalized(), {}});
    find_heights(f, &out.back());
    return out;
  }
  std::mt19937 rng(7);
  // The largest plane among the points whose normal `admissible` accepts and which are more than
  // 30° from `other` (zero: none excluded); its normal on the side of `expected`.
  auto ransac = [&](auto admissible, const Eigen::Vector3f& expected, const Eigen::Vector3f& other, int* count) {
    std::vector<int> cand;
    for (std::size_t i = 0; i < f.size(); ++i)
      if (admissible(f.normals[i]) && f.normals[i].dot(other) < 0.87f) cand.push_back(static_cast<int>(i));
    Eigen::Vector3d best_n = Eigen::Vector3d::Zero();
    int best = 0;
    if (cand.size() < 20) {
      *count = 0;
      return best_n;
    }
    std::uniform_int_distribution<std::size_t> pick(0, cand.size() - 1);
    std::vector<int> best_inl;
    for (int t = 0; t < 40; ++t) {
      const int i = cand[pick(rng)];
      const Eigen::Vector3f n = f.normals[static_cast<std::size_t>(i)], p = f.points[static_cast<std::size_t>(i)];
      std::vector<int> inl;
      for (int j : cand)
        if (std::abs(n.dot(f.points[static_cast<std::size_t>(j)] - p)) < 0.03f &&
            f.normals[static_cast<std::size_t>(j)].dot(n) > 0.95f)
          inl.push_back(j);
      if (static_cast<int>(inl.size()) > best) best = static_cast<int>(inl.size()), best_inl = std::move(inl);
    }
    // Least-squares normal of the inliers.
    Eigen::Vector3d mean = Eigen::Vector3d::Zero();
    for (int j : best_inl) mean += f.points[static_cast<std::size_t>(j)].cast<double>();
    mean /= std::max<std::size_t>(1, best_inl.size());
    Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
    for (int j : best_inl) {
      const Eigen::Vector3d d = f.points[static_cast<std::size_t>(j)].cast<double>() - mean;
      cov += d * d.transpose();
    }
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(cov);
    best_n = es.eigenvectors().col(0).normalized();
    if (best_n.dot(expected.cast<double>()) < 0) best_n = -best_n;
    *count = best;
    return best_n;
  };
  const int min_count = std::max(30, static_cast<int>(0.05 * f.size()));
  // Per side, the largest plane within 60° of the floor's (ceiling's) direction: the camera pitched
  // within ±60° of level. Taken as the floor (ceiling) it implies a roll, the angle of its normal out
  // of the camera's y-z plane: a camera aimed steeply down (up) into a corner sees a wall there, at
  // a roll of 25° or more, and no floor within 60°. When there are such planes but none of at most
  // 20° roll, the largest plane of at most that roll pitched up to 85° is a candidate too, per side
  // (the consistency check tells them apart). With no plane at all the walls give the vertical (a
  // steep wall of small roll is no floor there: it is a wall faced head-on).
  struct Plane {
    Eigen::Vector3d up;
    int count;
    bool floor;  // found on the floor's side
  };
  std::vector<Plane> planes;
  const float max_roll = static_cast<float>(std::tan(core::rad_from_deg(20.0)));  // |n.x| / |n.y|
  std::array<Eigen::Vector3f, 2> first{Eigen::Vector3f::Zero(), Eigen::Vector3f::Zero()};
  auto up_of = [](const Eigen::Vector3d& n, float side) { return side < 0 ? n : Eigen::Vector3d(-n); };
  for (int k = 0; k < 2; ++k) {  // optical y is down: the floor's normal is -y
    const float side = k == 0 ? -1.0f : 1.0f;
    const Eigen::Vector3f expected(0, side, 0);
    int n = 0;
    const Eigen::Vector3d p =
        ransac([&](const Eigen::Vector3f& m) { return m.dot(expected) > 0.5f; }, expected, Eigen::Vector3f::Zero(), &n);
    if (n < min_count) continue;
    planes.push_back({up_of(p, side), n, k == 0});
    first[k] = p.cast<float>();
  }
  auto plausible = [&](const Eigen::Vector3f& n) {
    return !n.isZero() && std::abs(n.x()) <= max_roll * std::abs(n.y());
  };
  const bool steep = !planes.empty() && !plausible(first[0]) && !plausible(first[1]);
  for (int k = 0; k < 2 && steep; ++k) {
    const float side = k == 0 ? -1.0f : 1.0f;
    const Eigen::Vector3f expected(0, side, 0);
    int n = 0;
    const Eigen::Vector3d p = ransac([&](const Eigen::Vector3f& m) { return m.dot(expected) > 0.09f && plausible(m); },
                                     expected, first[k], &n);
    if (n >= min_count) planes.push_back({up_of(p, side), n, k == 0});
  }
  if (planes.empty()) {
    Eigen::Vector3d up;
    if (!vertical_from_walls(f, &up, problem)) return out;
    out.push_back({up, {}});
    find_heights(f, &out.back());
    return out;
  }
  // The same up from both sides (floor and ceiling in view): one candidate, the better supported
  // (the floor's unless the ceiling has more than twice its points).
  for (std::size_t i = 0; i < planes.size(); ++i) {
    bool merged = false;
    for (std::size_t j = 0; j < planes.size() && !merged; ++j) {
      if (j == i || planes[i].up.dot(planes[j].up) < std::cos(core::rad_from_deg(10.0))) continue;
      const int wi = planes[i].count * (planes[i].floor ? 2 : 1), wj = planes[j].count * (planes[j].floor ? 2 : 1);
      merged = wj > wi || (wj == wi && j < i);
    }
    if (!merged) out.push_back({planes[i].up, {}});
  }
  for (Gravity& g : out) find_heights(f, &g);
  out.erase(std::remove_if(out.begin(), out.end(), [](const Gravity& g) { return g.heights.empty(); }), out.end());
  if (out.empty()) *problem = "the horizontal plane gives no height above the floor or below the ceiling";
  return out;
}

struct Hypothesis {
  std::size_t room = 0;  // index into LocationMap::rooms
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  double coarse = 0;
};

bool inside(const RoomPlanes& r, const Eigen::Vector3d& p, double margin) {
  return p.x() > r.min_corner.x() + margin && p.x() < r.max_corner.x() - margin && p.y() > r.min_corner.y() + margin &&
         p.y() < r.max_corner.y() - margin && p.z() > r.floor_z + margin && p.z() < r.ceiling_z - margin;
}

int room_of(const LocationMap& map, const Eigen::Vector3d& p) {
  for (std::size_t i = 0; i < map.rooms.size(); ++i)
    if (inside(map.rooms[i], p, 0.0)) return static_cast<int>(i);
  return -1;
}

// Surfaces a ToF camera does not see through: everything but glass (doors are not in the map). A
// ray passing through a radiator or a desk the model puts there is as telling as one through a wall:
// it is what tells a bare corner from the corner with the radiator.
bool is_opaque(std::int32_t label) { return static_cast<model::ObjectClass>(label) != model::ObjectClass::Window; }

// Steps 2 and 3 for one gravity candidate; appends to *hyps. Returns why none could be made ("" if
// the yaw was found, even when no room gives a hypothesis).
std::string add_hypotheses(const LocationMap& lm, const FramePoints& f, const Gravity& g, const LocateOptions& o,
                           std::vector<Hypothesis>* hyps) {
  const Eigen::Matrix3d level_from_sensor =
      Eigen::Quaterniond::FromTwoVectors(g.up_in_sensor, Eigen::Vector3d::UnitZ()).toRotationMatrix();

  // 2. Dominant wall direction in the levelled frame -> four yaw hypotheses.
  std::vector<Eigen::Vector2d> dirs;
  for (const auto& nrm : f.normals) {
    const Eigen::Vector3d nl = level_from_sensor * nrm.cast<double>();
    if (std::abs(nl.z()) < 0.15) dirs.emplace_back(Eigen::Vector2d(nl.x(), nl.y()).normalized());
  }
  double frame_yaw = 0;
  if (dirs.size() < 20 || !dominant_quarter_angle(dirs, &frame_yaw))
    return "no wall in view (" + std::to_string(dirs.size()) + " points with a horizontal normal): yaw unknown";

  // 3. Per yaw and room: translations from 1D wall matches.
  const Eigen::Matrix3d model_axes = Eigen::AngleAxisd(lm.model_yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  const int min_wall = std::max(15, static_cast<int>(0.02 * f.size()));
  for (int k = 0; k < 4; ++k) {
    const double alpha = lm.model_yaw - frame_yaw + k * kPi / 2;
    const Eigen::Matrix3d R = Eigen::AngleAxisd(alpha, Eigen::Vector3d::UnitZ()).toRotationMatrix() * level_from_sensor;
    // Frame wall planes per axis direction a: values a · p of the points whose normal is a.
    std::array<std::vector<std::pair<double, int>>, 4> planes;  // +x' -x' +y' -y'
    std::array<Eigen::Vector3d, 4> axis;
    for (int j = 0; j < 4; ++j) {
      axis[j] = model_axes * Eigen::Vector3d((j == 0) - (j == 1), (j == 2) - (j == 3), 0);
      std::vector<double> vals;
      for (std::size_t i = 0; i < f.size(); ++i)
        if ((R * f.normals[i].cast<double>()).dot(axis[j]) > 0.95)
          vals.push_back(axis[j].dot(R * f.points[i].cast<double>()));
      planes[j] = peaks_1d(vals, min_wall, 3);
    }
    if (o.prior && std::abs(wrap_pi(heading_of(Eigen::Isometry3d(R)) - o.prior->yaw_rad)) > o.prior->yaw_tolerance_rad)
      continue;
    for (std::size_t r = 0; r < lm.rooms.size(); ++r) {
      const RoomPlanes& rp = lm.rooms[r];
      if (!o.room.empty() && rp.gml_id != o.room) continue;
      if (rp.max_corner.x() <= rp.min_corner.x()) continue;
      // Along x' (j = 0, 1) and y' (j = 2, 3): t · axis = offset - s for a frame plane s and a model
      // plane; only positions inside the room.
      const Eigen::Vector3d lo = model_axes.transpose() * rp.min_corner, hi = model_axes.transpose() * rp.max_corner;
      const std::array<const std::vector<RoomPlanes::Wall>*, 3> lists{&rp.walls, &rp.near_walls, &rp.object_faces};
      std::array<std::vector<double>, 2> cands;
      for (int j = 0; j < 4; ++j) {
        const int ax = j / 2;
        const double sign = (j % 2 == 0) ? 1.0 : -1.0;
        for (const auto* walls : lists)
          for (const auto& w : *walls) {
            if (w.normal.dot(axis[j]) < 0.98) continue;
            for (const auto& [s, cnt] : planes[j]) {
              const double v = sign * (w.offset - s);
              if (v < std::min(lo(ax), hi(ax)) || v > std::max(lo(ax), hi(ax))) continue;
              bool dup = false;
              for (double c : cands[ax]) dup = dup || std::abs(c - v) < 0.05;
              if (!dup) cands[ax].push_back(v);
            }
          }
      }
      // A position along an axis is kept when it explains, with the room's planes, at least half as
      // many of the frame's wall points on that axis as the best position does: one wall matched
      // and the wall behind it left floating in free space is not a candidate once another position
      // explains both.
      for (int ax = 0; ax < 2 && !cands[ax].empty(); ++ax) {
        std::vector<int> explained(cands[ax].size(), 0);
        for (std::size_t c = 0; c < cands[ax].size(); ++c)
          for (int j = 2 * ax; j < 2 * ax + 2; ++j) {
            const double sign = (j % 2 == 0) ? 1.0 : -1.0;
            for (const auto& [s, cnt] : planes[j]) {
              const double offset = sign * cands[ax][c] + s;
              bool found = false;
              for (const auto* walls : lists)
                for (const auto& w : *walls)
                  found = found || (w.normal.dot(axis[j]) >= 0.98 && std::abs(w.offset - offset) < 0.05);
              explained[c] += found ? cnt : 0;
            }
          }
        const int best = *std::max_element(explained.begin(), explained.end());
        std::vector<double> kept;
        for (std::size_t c = 0; c < cands[ax].size(); ++c)
          if (2 * explained[c] >= best) kept.push_back(cands[ax][c]);
        cands[ax] = std::move(kept);
      }
      // An axis no wall constrains: try positions across the room (the fine step and the
      // consistency check decide, and usually find several answers: ambiguous).
      for (int ax = 0; ax < 2; ++ax) {
        const bool any_plane = !planes[2 * ax].empty() || !planes[2 * ax + 1].empty();
        if (!cands[ax].empty() || any_plane) continue;
        const double a = std::min(lo(ax), hi(ax)), b = std::max(lo(ax), hi(ax));
        for (double v = a + 0.15; v < b - 0.1; v += 0.3) cands[ax].push_back(v);
      }
      // Heights: a horizontal plane below the camera is the floor or the top of furniture in the room.
      std::vector<double> zs;
      auto add_z = [&](double z) {
        if (!(z > rp.floor_z + 0.05 && z < rp.ceiling_z - 0.05)) return;
        for (double v : zs)
          if (std::abs(v - z) < 0.03) return;
        zs.push_back(z);
      };
      for (const auto& h : g.heights) {
        if (!h.floor) {
          add_z(rp.ceiling_z - h.distance);
          continue;
        }
        add_z(rp.floor_z + h.distance);
        for (double top : rp.object_tops) add_z(rp.floor_z + top + h.distance);
      }
      // No horizontal surface: one height, a hand-held camera's (a window sill or a door's lintel
      // near it may still fix the height in the fine step; if nothing does, the answer names the
      // vertical unobservable, and more heights would only multiply the same answer).
      if (g.heights.empty()) add_z(std::min(rp.floor_z + kHandHeldHeight_m, 0.5 * (rp.floor_z + rp.ceiling_z)));
      for (double tx : cands[0])
        for (double ty : cands[1])
          for (double tz : zs) {
            Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
            T.linear() = R;
            T.translation() = model_axes * Eigen::Vector3d(tx, ty, 0) + Eigen::Vector3d(0, 0, tz);
            if (!inside(rp, T.translation(), 0.02)) continue;
            if (o.prior &&
                (T.translation().head<2>() - o.prior->position_in_building.head<2>()).norm() > o.prior->radius_m)
              continue;
            hyps->push_back({r, T, 0});
          }
    }
  }
  return "";
}

// Frame points [begin, end) that land on a coarse surfel of their orientation at pose T.
int coarse_hits(const LocationMap& map, const FramePoints& f, const Eigen::Isometry3d& T, std::size_t begin,
                std::size_t end) {
  const int level = map.map.levels() - 1;
  const Eigen::Matrix3f R = T.linear().cast<float>();
  const Eigen::Vector3f t = T.translation().cast<float>();
  int good = 0;
  for (std::size_t i = begin; i < std::min(end, f.size()); ++i) {
    const Eigen::Vector3f pb = R * f.points[i] + t, nb = R * f.normals[i];
    bool hit = false;
    map.map.for_each_near(level, pb, [&](const Surfel& s) {
      if (!hit && s.normal.dot(nb) > 0.8f && std::abs(s.normal.dot(pb - s.mean)) < 0.1f) hit = true;
    });
    good += hit;
  }
  return good;
}

// Sorts by coarse score (best first) and returns how many to keep: `keep`, and beyond it every
// hypothesis that scores the same as the last kept one, up to `cap`.
std::size_t cut_with_ties(std::vector<Hypothesis>& hyps, std::size_t keep, std::size_t cap) {
  std::stable_sort(hyps.begin(), hyps.end(),
                   [](const Hypothesis& a, const Hypothesis& b) { return a.coarse > b.coarse; });
  if (hyps.size() <= keep) return hyps.size();
  std::size_t n = keep;
  while (n < hyps.size() && n < cap && hyps[n].coarse == hyps[keep - 1].coarse) ++n;
  return n;
}

bool distinct(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b, const LocateOptions& o) {
  return translation_error_m(a, b) > o.distinct_translation || rotation_error_deg(a, b) > o.distinct_rotation_deg;
}

}  // namespace

LocationMap build_location_map(const model::Building& building, const LocationMapOptions& options) {
  options.check();
  model::SampleOptions so;
  so.density = options.sample_density;
  so.seed = options.seed;
  // Doors stand open in use (and in the simulator): a closed door in the model would make every
  // point seen through a doorway look like a point seen through a wall.
  for (int c = 0; c < model::kObjectClassCount; ++c) {
    const auto cls = static_cast<model::ObjectClass>(c);
    if (cls == model::ObjectClass::Building || cls == model::ObjectClass::BuildingPart ||
        cls == model::ObjectClass::Room || cls == model::ObjectClass::Door || cls == model::ObjectClass::ClosureSurface)
      continue;
    so.classes.push_back(cls);
  }
  return build_location_map_from_cloud(building, model::sample(building, so), options);
}

LocationMap build_location_map_from_cloud(const model::Building& building, const model::LabelledCloud& cloud,
                                          const LocationMapOptions& options) {
  options.check();
  LocationMap lm;
  lm.building = std::make_shared<const model::Building>(building);
  lm.model_points = cloud.points.size();
  lm.map = SurfelMap::build(cloud, options.surfels);

  // Per object: mean point and normal (room surfaces are planar polygons, one per surface here).
  struct Acc {
    Eigen::Vector3d p = Eigen::Vector3d::Zero(), n = Eigen::Vector3d::Zero();
    Eigen::Vector3d lo = Eigen::Vector3d::Constant(1e300), hi = Eigen::Vector3d::Constant(-1e300);
    int count = 0;
  };
  std::map<int, Acc> per_object;
  // Vertical faces of furniture and installations: (object, axis direction 0..3 in the model frame,
  // plane offset in 2 cm bins). The offset is part of the key: a desk's two leg panels face the same
  // way 1.6 m apart, and their mean is a plane in the middle of the desk that nothing in a frame matches.
  std::map<std::tuple<int, int, long>, Acc> per_face;
  // Upward faces (desk and radiator tops): (object, height in 2 cm bins). A frame that looks down at
  // a desk may show no floor; the desk top then gives the camera height.
  std::map<std::pair<int, long>, Acc> per_top;
  for (const auto& lp : cloud.points) {
    const auto cls = static_cast<model::ObjectClass>(lp.label);
    if (cls == model::ObjectClass::BuildingFurniture || cls == model::ObjectClass::IntBuildingInstallation) {
      if (lp.normal.z() > 0.9f) {
        Acc& t = per_top[{lp.object, std::lround(lp.position.z() / 0.02f)}];
        t.p += lp.position.cast<double>();
        t.count += 1;
        continue;
      }
      if (std::abs(lp.normal.z()) > 0.1f) continue;
      const double a = std::atan2(lp.normal.y(), lp.normal.x());
      const int dir = static_cast<int>(std::lround(a / (kPi / 2))) & 3;
      Acc& f = per_face[{lp.object, dir, std::lround(lp.normal.dot(lp.position) / 0.02f)}];
      f.p += lp.position.cast<double>();
      f.n += lp.normal.cast<double>();
      f.count += 1;
      continue;
    }
    if (cls != model::ObjectClass::InteriorWallSurface && cls != model::ObjectClass::FloorSurface) continue;
    Acc& a = per_object[lp.object];
    a.p += lp.position.cast<double>();
    a.n += lp.normal.cast<double>();
    a.lo = a.lo.cwiseMin(lp.position.cast<double>());
    a.hi = a.hi.cwiseMax(lp.position.cast<double>());
    a.count += 1;
  }
  lm.rooms.resize(building.rooms.size());
  std::vector<Eigen::Vector2d> wall_dirs;
  for (std::size_t r = 0; r < building.rooms.size(); ++r) {
    const model::Room& room = building.rooms[r];
    RoomPlanes& rp = lm.rooms[r];
    rp.room = model::RoomId{static_cast<std::int32_t>(r)};
    rp.gml_id = room.gml_id;
    rp.name = room.name;
    rp.floor_z = room.floor_elevation;
    rp.ceiling_z = room.floor_elevation + room.height;
    rp.min_corner = Eigen::Vector3d::Constant(1e300);
    rp.max_corner = Eigen::Vector3d::Constant(-1e300);
  }
  for (const auto& [obj, a] : per_object) {
    const model::CityObject& o = building.objects[static_cast<std::size_t>(obj)];
    if (!o.room.valid() || static_cast<std::size_t>(o.room.value) >= lm.rooms.size()) continue;
    RoomPlanes& rp = lm.rooms[static_cast<std::size_t>(o.room.value)];
    if (o.cls == model::ObjectClass::FloorSurface) {
      rp.min_corner = rp.min_corner.cwiseMin(a.lo);
      rp.max_corner = rp.max_corner.cwiseMax(a.hi);
      continue;
    }
    Eigen::Vector3d n = a.n.normalized();
    if (std::abs(n.z()) > 0.1 || a.count < 10) continue;
    n.z() = 0;
    n.normalize();
    rp.walls.push_back({n, n.dot(a.p / a.count)});
    wall_dirs.emplace_back(n.x(), n.y());
  }
  const int min_face_points = static_cast<int>(0.05 * options.sample_density);
  for (const auto& [key, a] : per_face) {
    const model::CityObject& o = building.objects[static_cast<std::size_t>(std::get<0>(key))];
    if (!o.room.valid() || static_cast<std::size_t>(o.room.value) >= lm.rooms.size() || a.count < min_face_points)
      continue;
    Eigen::Vector3d n = a.n.normalized();
    n.z() = 0;
    if (n.norm() < 0.9) continue;
    n.normalize();
    lm.rooms[static_cast<std::size_t>(o.room.value)].object_faces.push_back({n, n.dot(a.p / a.count)});
  }
  for (const auto& [key, a] : per_top) {
    const model::CityObject& o = building.objects[static_cast<std::size_t>(key.first)];
    if (!o.room.valid() || static_cast<std::size_t>(o.room.value) >= lm.rooms.size() || a.count < min_face_points)
      continue;
    RoomPlanes& rp = lm.rooms[static_cast<std::size_t>(o.room.value)];
    const double h = a.p.z() / a.count - rp.floor_z;
    bool dup = false;
    for (double t : rp.object_tops) dup = dup || std::abs(t - h) < 0.02;
    if (!dup && h > 0.05) rp.object_tops.push_back(h);
  }
  // Planes seen through doors, each once: the walls of the rooms within two doors (a room, the
  // corridor it opens into, the room across the corridor) and the furniture faces of the rooms it
  // opens into (furniture is low: through two doorways in line the floor of the far room is cut off).
  auto add_wall = [](std::vector<RoomPlanes::Wall>& to, const std::vector<RoomPlanes::Wall>& mine,
                     const RoomPlanes::Wall& w) {
    for (const auto* list : std::array<const std::vector<RoomPlanes::Wall>*, 2>{&mine, &to})
      for (const auto& v : *list)
        if (v.normal.dot(w.normal) > 0.999 && std::abs(v.offset - w.offset) < 0.02) return;
    to.push_back(w);
  };
  for (std::size_t r = 0; r < lm.rooms.size(); ++r) {
    RoomPlanes& rp = lm.rooms[r];
    if (rp.min_corner.x() > rp.max_corner.x()) {  // no floor sampled: fall back to the walls' extent
      rp.min_corner = Eigen::Vector3d::Zero();
      rp.max_corner = Eigen::Vector3d::Zero();
    }
    rp.min_corner.z() = rp.floor_z;
    rp.max_corner.z() = rp.ceiling_z;
    std::vector<bool> seen(lm.rooms.size(), false);
    seen[r] = true;
    std::vector<std::size_t> ring{r};
    for (int doors = 1; doors <= 2; ++doors) {
      std::vector<std::size_t> next;
      for (std::size_t q : ring)
        for (model::RoomId c : building.rooms[q].connected)
          if (c.valid() && static_cast<std::size_t>(c.value) < lm.rooms.size() &&
              !seen[static_cast<std::size_t>(c.value)]) {
            seen[static_cast<std::size_t>(c.value)] = true;
            next.push_back(static_cast<std::size_t>(c.value));
          }
      for (std::size_t q : next)
        for (const auto* list : {&lm.rooms[q].walls, &lm.rooms[q].object_faces})
          if (doors == 1 || list == &lm.rooms[q].walls)
            for (const auto& w : *list) add_wall(rp.near_walls, rp.walls, w);
      ring = std::move(next);
    }
  }
  double yaw = 0;
  if (dominant_quarter_angle(wall_dirs, &yaw)) lm.model_yaw = yaw;
  return lm;
}

ConsistencyCheck check_consistency(const LocationMap& lm, const FramePoints& f, const Eigen::Isometry3d& T,
                                   const LocateOptions& o) {
  ConsistencyCheck c;
  if (lm.map.empty() || f.empty()) return c;
  const int level = lm.map.levels() - 1;
  const float voxel = static_cast<float>(lm.map.voxel_size(level));
  const Eigen::Matrix3f R = T.linear().cast<float>();
  const Eigen::Vector3f t = T.translation().cast<float>();
  const std::size_t n = std::min<std::size_t>(f.size(), static_cast<std::size_t>(o.consistency_points));
  const float gate = static_cast<float>(o.inlier_distance);
  const float per_m2 = static_cast<float>(o.inlier_per_m2);
  int inl = 0, through = 0, rays = 0;
  const float ambiguity = static_cast<float>(o.fine.ambiguity_range_m);
  const int wraps = ambiguity > 0 ? o.fine.max_wraps : 0;
  for (std::size_t i = 0; i < n; ++i) {
    const Eigen::Vector3f nb = R * f.normals[i];
    const float range = f.points[i].norm();
    Eigen::Vector3f pb = R * f.points[i] + t;
    bool hit = false;
    // As read, then (phase wrapping) up to max_wraps non-ambiguity ranges farther along the ray, with
    // the tolerance of that range (the wrapped reading's noise is the far surface's).
    for (int k = 0; k <= wraps && !hit && range > 0; ++k) {
      const Eigen::Vector3f p_k = f.points[i] * ((range + k * ambiguity) / range);
      const Eigen::Vector3f pb_k = R * p_k + t;
      const float tol = gate + per_m2 * p_k.squaredNorm();
      lm.map.for_each_near(level, pb_k, [&](const Surfel& s) {
        if (!hit && s.normal.dot(nb) > 0.5f && std::abs(s.normal.dot(pb_k - s.mean)) < tol) hit = true;
      });
      if (hit) pb = pb_k;
    }
    inl += hit;
    if (i % 2) continue;
    // Free-space test: march from the camera to 15 cm before the point; a model surface crossed on the
    // way means the point was seen through it (Magnusson 2009 uses the same idea for change detection).
    ++rays;
    const Eigen::Vector3f d = pb - t;
    const float len = d.norm();
    const Eigen::Vector3f dir = d / len;
    Eigen::Vector3f prev = t;
    bool crossed = false;
    for (float s = voxel; s < len - 0.15f && !crossed; s += voxel) {
      const Eigen::Vector3f x = t + dir * s;
      lm.map.for_each_in_cell(level, x, [&](const Surfel& sf) {
        if (crossed || !is_opaque(sf.label)) return;
        const float d0 = sf.normal.dot(prev - sf.mean), d1 = sf.normal.dot(x - sf.mean);
        if ((d0 > 0) == (d1 > 0)) return;
        const Eigen::Vector3f xc = prev + (x - prev) * (d0 / (d0 - d1));
        if (sf.covers(xc, 0.005f)) crossed = true;
      });
      prev = x;
    }
    through += crossed;
  }
  c.inlier_fraction = n ? static_cast<double>(inl) / n : 0.0;
  c.through_fraction = rays ? static_cast<double>(through) / rays : 0.0;
  const int r = room_of(lm, T.translation());
  c.inside_room = r >= 0;
  if (r >= 0) c.room = lm.rooms[static_cast<std::size_t>(r)].room;
  return c;
}

namespace {

LocateResult failed(const std::string& reason, Clock::time_point start) {
  LocateResult r;
  r.status = Status::failed;
  r.reason = reason;
  r.time_ms = std::chrono::duration<double, std::milli>(Clock::now() - start).count();
  return r;
}

double quality_of(const ConsistencyCheck& c) { return c.inlier_fraction * (1.0 - c.through_fraction); }

bool consistent(const ConsistencyCheck& c, const LocateOptions& o) {
  return c.inside_room && c.inlier_fraction >= o.min_inlier_fraction && c.through_fraction <= o.max_through_fraction;
}

std::string describe(const ConsistencyCheck& c, const LocateOptions& o) {
  std::ostringstream os;
  os.precision(3);
  os << c.inlier_fraction * 100 << "% of points within " << o.inlier_distance * 100 << " cm of the model (need "
     << o.min_inlier_fraction * 100 << "%), " << c.through_fraction * 100 << "% seen through a surface (max "
     << o.max_through_fraction * 100 << "%)" << (c.inside_room ? "" : ", camera outside every room");
  return os.str();
}

}  // namespace

namespace {
LocateResult locate_as_read(const LocationMap& lm, const std::vector<Eigen::Vector3f>& points, const LocateOptions& o);
}  // namespace

LocateResult locate(const LocationMap& lm, const std::vector<Eigen::Vector3f>& points, const LocateOptions& o) {
  LocateResult res = locate_as_read(lm, points, o);
  if (!o.multipath || res.status == Status::failed) return res;
  // Each answer refined again on the frame without the multipath lengthening the model predicts there.
  const auto start = Clock::now();
  LocateOptions plain = o;
  plain.multipath.reset();
  plain.fine.first_level = std::max(o.fine.first_level, 2);  // from the answer: centimetres off, the fine levels
  // An answer already known to slide along a direction is refined all the same (the fine step's
  // damping keeps that direction where it is); the answer stays ambiguous.
  if (!res.unobservable_direction.isZero()) plain.fine.min_translation_constraint = 0;
  const MultipathModel& mp = *o.multipath;
  // Refined on the frame compensated at the pose, `iterations` times, from the first prediction given.
  auto compensated = [&](const Eigen::Isometry3d& pose, std::vector<float> bias, LocateResult* out) {
    Eigen::Isometry3d q = pose;
    bool any = false;
    for (int it = 0; it < mp.options().iterations; ++it) {
      if (it > 0) bias = mp.range_bias_m(q);
      const LocateResult r = refine(lm, mp.compensate(points, bias), q, plain);
      if (r.status == Status::failed) break;
      q = r.building_from_sensor;
      if (out) *out = r;
      any = true;
    }
    return any ? q : pose;
  };
  // The answer first. Its step, in the sensor frame, is the step of every pose that sees what it
  // sees (twin rooms, the same corner in rooms alike): the same lengthening, the same frame on the
  // same surfaces. The poses the answer cannot be told apart from get their own compensation where
  // their view differs; the others, clearly worse, take the answer's step.
  const Eigen::Isometry3d before = res.building_from_sensor;
  const double quality_before = res.quality;
  LocateResult best;
  const Eigen::Isometry3d answer = compensated(before, mp.range_bias_m(before), &best);
  const Eigen::Isometry3d step_in_sensor = before.inverse() * answer;
  res.building_from_sensor = answer;
  if (best.status != Status::failed) {
    res.covariance = best.covariance;
    res.quality = best.quality;
  }
  std::vector<Alternative*> own;  // alternatives that may need their own compensation
  for (Alternative& a : res.alternatives) {
    if (a.building_from_sensor.isApprox(before)) {
      a.building_from_sensor = answer;
    } else if (quality_before - a.quality < o.ambiguity_margin) {
      own.push_back(&a);
    } else {
      a.building_from_sensor = a.building_from_sensor * step_in_sensor;
    }
  }
  // Views, then one compensation per view: the answer's step for those that see what it sees; among
  // the others, poses that see alike (twins of each other) share the step of the first of them.
  std::vector<std::vector<float>> views(own.empty() ? 0 : own.size() + 1);
  tbb::parallel_for(std::size_t{0}, views.size(),
                    [&](std::size_t k) { views[k] = mp.view(k == 0 ? before : own[k - 1]->building_from_sensor); });
  std::vector<std::size_t> first_alike(views.size(), 0);  // into views
  std::vector<std::size_t> firsts = {0};                  // the first view of each kind, the answer's first
  for (std::size_t k = 1; k < views.size(); ++k) {
    const auto alike = std::find_if(firsts.begin(), firsts.end(),
                                    [&](std::size_t g) { return MultipathModel::views_agree(views[k], views[g]); });
    if (alike != firsts.end()) {
      first_alike[k] = *alike;
    } else {
      first_alike[k] = k;
      firsts.push_back(k);
    }
  }
  std::vector<Eigen::Isometry3d> step(views.size(), step_in_sensor);
  tbb::parallel_for(std::size_t{1}, firsts.size(), [&](std::size_t j) {
    const Eigen::Isometry3d& pose = own[firsts[j] - 1]->building_from_sensor;
    step[firsts[j]] = pose.inverse() * compensated(pose, mp.range_bias_m(pose), nullptr);
  });
  for (std::size_t k = 1; k < views.size(); ++k)
    own[k - 1]->building_from_sensor = own[k - 1]->building_from_sensor * step[first_alike[k]];
  res.time_ms += std::chrono::duration<double, std::milli>(Clock::now() - start).count();
  return res;
}

namespace {

LocateResult locate_as_read(const LocationMap& lm, const std::vector<Eigen::Vector3f>& points, const LocateOptions& o) {
  o.check();
  const auto start = Clock::now();
  if (lm.rooms.empty()) return failed("the model has no rooms to locate in", start);
  if (lm.map.empty()) return failed("the model has no surfaces to register against", start);
  const PreprocessResult pre = preprocess(points, o.preprocess);
  if (!pre.reason.empty()) return failed(pre.reason, start);
  const FramePoints& f = pre.frame;

  // 1. Gravity and height: the floor-side plane, the ceiling-side one, or both.
  std::string problem;
  const std::vector<Gravity> gravity = find_gravity(f, o, &problem);
  if (gravity.empty()) return failed(problem, start);
  // 2., 3. Yaw and translation hypotheses for every gravity candidate.
  std::vector<Hypothesis> hyps;
  std::string no_yaw;
  int with_yaw = 0;
  for (const Gravity& g : gravity) {
    const std::string why = add_hypotheses(lm, f, g, o, &hyps);
    with_yaw += why.empty();
    if (!why.empty() && no_yaw.empty()) no_yaw = why;
  }
  if (with_yaw == 0) return failed(no_yaw, start);
  LocateResult res;
  res.hypotheses = static_cast<int>(hyps.size());
  if (hyps.empty()) {
    LocateResult r =
        failed("no pose hypothesis: the frame's walls match no room's walls with the camera inside the room", start);
    r.hypotheses = 0;
    return r;
  }
  // 4. Coarse score, then the fine step and the consistency check on the best ones. The score is
  // raced: every hypothesis on the first coarse_points / 3 points, the best 8 × max_refined (and their
  // ties) on all coarse_points; a hypothesis far down the first ranking is not near the truth.
  const std::size_t n_coarse = std::min(f.size(), static_cast<std::size_t>(o.coarse_points));
  const std::size_t n_first = n_coarse / 3;
  tbb::parallel_for(std::size_t{0}, hyps.size(),
                    [&](std::size_t i) { hyps[i].coarse = coarse_hits(lm, f, hyps[i].pose, 0, n_first); });
  const std::size_t refined_n = static_cast<std::size_t>(o.max_refined),
                    cap = refined_n + static_cast<std::size_t>(o.max_tied_refined);
  hyps.resize(cut_with_ties(hyps, 8 * refined_n, 8 * cap));
  tbb::parallel_for(std::size_t{0}, hyps.size(), [&](std::size_t i) {
    hyps[i].coarse =
        (hyps[i].coarse + coarse_hits(lm, f, hyps[i].pose, n_first, n_coarse)) / static_cast<double>(n_coarse);
  });
  hyps.resize(cut_with_ties(hyps, refined_n, cap));
  FineOptions fo = o.fine;
  fo.first_level = std::max(0, lm.map.levels() - 2);  // hypotheses are within centimetres and a degree or two
  struct Scored {
    Alternative alt;
    Matrix6d covariance;
    ConsistencyCheck check;
    bool consistent = true;  // false: a rival (within the ambiguity margin, though a threshold rejects it)
    bool degenerate = false;
    std::string degenerate_reason;
    Eigen::Vector3d weakest_direction = Eigen::Vector3d::Zero();
  };
  std::vector<Scored> scored;
  ConsistencyCheck best_rejected;
  FramePoints few;  // the frame is shuffled (preprocess), so its head is an even subsample
  const std::size_t n_few = std::min(f.size(), static_cast<std::size_t>(o.hypothesis_points));
  few.points.assign(f.points.begin(), f.points.begin() + static_cast<std::ptrdiff_t>(n_few));
  few.normals.assign(f.normals.begin(), f.normals.begin() + static_cast<std::ptrdiff_t>(n_few));
  // Hypotheses are independent: refine them in parallel (each fine step is parallel inside too).
  std::vector<FineResult> refined(hyps.size());
  std::vector<ConsistencyCheck> checks(hyps.size());
  tbb::parallel_for(std::size_t{0}, hyps.size(), [&](std::size_t i) {
    refined[i] = align_fine(lm.map, few, hyps[i].pose, fo);
    checks[i] = check_consistency(lm, f, refined[i].building_from_sensor, o);
  });
  // The consistent ones, best first; hypotheses that converged to the same pose are one answer and
  // get the last fine step once.
  // Rivals go on with them: poses inside a room that explain the frame within the ambiguity margin
  // of the best consistent one although a threshold rejects them (in a corner multipath pushes a few
  // points behind the walls at the true pose). A frame that two poses explain about equally well
  // does not tell them apart, whichever of them a threshold happens to let through.
  double best_consistent = -1;
  for (std::size_t i = 0; i < hyps.size(); ++i)
    if (consistent(checks[i], o)) best_consistent = std::max(best_consistent, quality_of(checks[i]));
  auto rival = [&](const ConsistencyCheck& c) {
    return c.inside_room && best_consistent >= 0 && quality_of(c) >= best_consistent - o.ambiguity_margin;
  };
  std::vector<std::size_t> order;
  for (std::size_t i = 0; i < hyps.size(); ++i) {
    if (consistent(checks[i], o) || rival(checks[i])) order.push_back(i);
    if (!consistent(checks[i], o) && quality_of(checks[i]) > quality_of(best_rejected)) best_rejected = checks[i];
  }
  std::stable_sort(order.begin(), order.end(),
                   [&](std::size_t a, std::size_t b) { return quality_of(checks[a]) > quality_of(checks[b]); });
  std::vector<std::size_t> answers;
  for (std::size_t i : order) {
    bool dup = false;
    for (std::size_t j : answers)
      dup = dup || !distinct(refined[j].building_from_sensor, refined[i].building_from_sensor, o);
    if (!dup) answers.push_back(i);
  }
  FineOptions last = o.fine;  // the answer's accuracy and covariance come from every frame point
  last.first_level = lm.map.levels() - 1;
  std::vector<FineResult> final_fine(answers.size());
  std::vector<ConsistencyCheck> final_check(answers.size());
  std::vector<char> on_all_points(answers.size(), 0);
  auto on_all = [&](std::size_t k) {
    final_fine[k] = align_fine(lm.map, f, refined[answers[k]].building_from_sensor, last);
    final_check[k] = check_consistency(lm, f, final_fine[k].building_from_sensor, o);
    on_all_points[k] = 1;
  };
  const std::size_t n_all = std::min(answers.size(), static_cast<std::size_t>(o.final_refined));
  tbb::parallel_for(std::size_t{0}, n_all, on_all);
  // The other answers move from their refined pose as the best one did, in the sensor frame, and are
  // checked there: the step from hypothesis_points to every point is the same for poses that see
  // the frame's surfaces alike (twin rooms: exactly), and small for any of them (hypothesis_points
  // already pin the pose to centimetres). With multipath compensation every alternative is refined
  // again on all its points (locate()).
  if (answers.size() > n_all) {
    const Eigen::Isometry3d correction_in_sensor =
        refined[answers[0]].building_from_sensor.inverse() * final_fine[0].building_from_sensor;
    tbb::parallel_for(n_all, answers.size(), [&](std::size_t k) {
      final_fine[k] = refined[answers[k]];
      final_fine[k].building_from_sensor = refined[answers[k]].building_from_sensor * correction_in_sensor;
      final_check[k] = check_consistency(lm, f, final_fine[k].building_from_sensor, o);
    });
  }
  // The answer itself always comes from every point.
  for (;;) {
    std::size_t top = answers.size();
    for (std::size_t k = 0; k < answers.size(); ++k)
      if (consistent(final_check[k], o) &&
          (top == answers.size() || quality_of(final_check[k]) > quality_of(final_check[top])))
        top = k;
    if (top == answers.size() || on_all_points[top]) break;
    on_all(top);
  }
  best_consistent = -1;
  for (const ConsistencyCheck& c : final_check)
    if (consistent(c, o)) best_consistent = std::max(best_consistent, quality_of(c));
  for (std::size_t k = 0; k < answers.size(); ++k) {
    const FineResult& fr = final_fine[k];
    const ConsistencyCheck& c = final_check[k];
    if (!consistent(c, o) && !rival(c)) continue;
    Scored s;
    s.consistent = consistent(c, o);
    s.check = c;
    s.alt.room = c.room;
    s.alt.room_id = lm.rooms[static_cast<std::size_t>(c.room.value)].gml_id;
    s.alt.building_from_sensor = fr.building_from_sensor;
    s.alt.inlier_fraction = c.inlier_fraction;
    s.alt.through_fraction = c.through_fraction;
    s.alt.quality = quality_of(c);
    s.covariance = fr.covariance;
    s.degenerate = fr.translation_constraint < o.fine.min_translation_constraint;
    s.degenerate_reason = fr.reason;
    s.weakest_direction = fr.weakest_direction;
    scored.push_back(s);
  }
  // One entry per pose, a consistent one before a rival at the same pose; the answer is the best
  // consistent pose, the rest follow by quality.
  std::sort(scored.begin(), scored.end(), [](const Scored& a, const Scored& b) {
    return a.consistent != b.consistent ? a.consistent : a.alt.quality > b.alt.quality;
  });
  std::vector<Scored> unique;
  for (const auto& s : scored) {
    bool dup = false;
    for (const auto& u : unique) dup = dup || !distinct(u.alt.building_from_sensor, s.alt.building_from_sensor, o);
    if (!dup) unique.push_back(s);
  }
  if (!unique.empty() && !unique.front().consistent) unique.clear();
  if (unique.size() > 2)
    std::stable_sort(unique.begin() + 1, unique.end(),
                     [](const Scored& a, const Scored& b) { return a.alt.quality > b.alt.quality; });
  res.time_ms = 0;
  if (unique.empty()) {
    LocateResult r = failed("no consistent pose among " + std::to_string(hyps.size()) +
                                " refined hypotheses; the best: " + describe(best_rejected, o),
                            start);
    r.hypotheses = res.hypotheses;
    return r;
  }
  // 5. The decision comes from the consistency check only.
  const Scored& best = unique.front();
  res.room = best.alt.room;
  res.room_id = best.alt.room_id;
  res.building_from_sensor = best.alt.building_from_sensor;
  res.quality = best.alt.quality;
  res.covariance = best.covariance;
  for (const auto& u : unique) res.alternatives.push_back(u.alt);
  if (best.degenerate) {
    // The frame lets the pose slide (a corridor, two walls without floor or ceiling): every position
    // along the free direction fits as well. Never ok; the answer stands for the other five degrees
    // of freedom, with the direction named.
    res.status = Status::ambiguous;
    res.unobservable_direction = best.weakest_direction;
    const Eigen::Vector3d& w = best.weakest_direction;
    res.reason = std::abs(w.z()) > 0.9
                     ? "the height is unobservable (no horizontal surface in view): " + best.degenerate_reason
                     : best.degenerate_reason;
  } else if (best.alt.quality < o.min_ok_quality) {
    res.status = Status::failed;
    std::ostringstream os;
    os << "the best pose explains only " << best.alt.quality * 100 << "% of the frame (ok needs "
       << o.min_ok_quality * 100 << "%): not trusted; its candidates are listed as alternatives";
    res.reason = os.str();
  } else if (std::none_of(unique.begin() + 1, unique.end(),
                          [&](const Scored& u) { return best.alt.quality - u.alt.quality < o.ambiguity_margin; })) {
    res.status = Status::ok;
  } else {
    res.status = Status::ambiguous;
    std::ostringstream os;
    int n = 0, rivals = 0;
    for (const auto& u : unique)
      if (best.alt.quality - u.alt.quality < o.ambiguity_margin) ++n, rivals += !u.consistent;
    os << n << " poses the frame cannot tell apart (quality within " << o.ambiguity_margin;
    if (rivals > 0) os << "; " << rivals << " of them beyond a threshold of the check";
    os << "):";
    for (const auto& u : unique)
      if (best.alt.quality - u.alt.quality < o.ambiguity_margin) os << " " << u.alt.room_id;
    // A frame that fits most of the hypotheses refined (a bare corner, alike in many rooms) ranks
    // its equals by noise: the true pose may be among those the coarse score left out.
    if (2 * static_cast<std::size_t>(n) >= hyps.size() && static_cast<std::size_t>(res.hypotheses) > hyps.size())
      os << "; the frame fits most of the " << hyps.size() << " hypotheses refined (of " << res.hypotheses
         << "): the list may be incomplete";
    res.reason = os.str();
  }
  res.time_ms = std::chrono::duration<double, std::milli>(Clock::now() - start).count();
  return res;
}

}  // namespace

std::vector<Eigen::Vector3f> unwrap_by_model(const LocationMap& lm, const std::vector<Eigen::Vector3f>& points,
                                             const Eigen::Isometry3d& building_from_sensor, const LocateOptions& o) {
  std::vector<Eigen::Vector3f> out = points;
  const float ambiguity = static_cast<float>(o.fine.ambiguity_range_m);
  const int wraps = ambiguity > 0 ? o.fine.max_wraps : 0;
  if (wraps == 0 || lm.map.empty()) return out;
  // The second finest level (0.2 m voxels): a near query reaches about a voxel, and the tolerance of
  // a far reading (0.15 m at 7 m) is more than the finest level's 0.1 m.
  const int level = std::max(0, lm.map.levels() - 2);
  const Eigen::Matrix3f R = building_from_sensor.linear().cast<float>();
  const Eigen::Vector3f t = building_from_sensor.translation().cast<float>();
  const float gate = static_cast<float>(o.inlier_distance), per_m2 = static_cast<float>(o.inlier_per_m2);
  // A model surface facing the camera within the check's tolerance of the point's range.
  auto explained = [&](const Eigen::Vector3f& p) {
    const Eigen::Vector3f pb = R * p + t;
    const float tol = gate + per_m2 * p.squaredNorm();
    bool hit = false;
    lm.map.for_each_near(level, pb, [&](const Surfel& s) {
      if (!hit && s.normal.dot(t - s.mean) > 0.0f && std::abs(s.normal.dot(pb - s.mean)) < tol) hit = true;
    });
    return hit;
  };
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, out.size(), 1024),
                    [&](const tbb::blocked_range<std::size_t>& r) {
                      for (std::size_t i = r.begin(); i != r.end(); ++i) {
                        const float range = out[i].norm();
                        if (!(range > 0) || explained(out[i])) continue;
                        for (int k = 1; k <= wraps; ++k) {
                          const Eigen::Vector3f p_k = out[i] * ((range + k * ambiguity) / range);
                          if (explained(p_k)) {
                            out[i] = p_k;
                            break;
                          }
                        }
                      }
                    });
  return out;
}

LocateResult refine(const LocationMap& lm, const std::vector<Eigen::Vector3f>& points, const Eigen::Isometry3d& guess,
                    const LocateOptions& o) {
  o.check();
  const auto start = Clock::now();
  if (lm.map.empty()) return failed("the model has no surfaces to register against", start);
  PreprocessOptions po = o.preprocess;
  po.keep_all = true;  // the fine step takes every voxel, the consistency check the planar ones
  po.max_planar_points = static_cast<std::size_t>(o.consistency_points);
  const PreprocessResult pre = preprocess(points, po);
  if (!pre.reason.empty()) return failed(pre.reason, start);
  const FineResult fr = align_fine(lm.map, pre.all, guess, o.fine);
  const ConsistencyCheck c = check_consistency(lm, pre.frame, fr.building_from_sensor, o);
  LocateResult res;
  res.building_from_sensor = fr.building_from_sensor;
  res.covariance = fr.covariance;
  res.quality = quality_of(c);
  res.hypotheses = 1;
  if (c.inside_room) {
    res.room = c.room;
    res.room_id = lm.rooms[static_cast<std::size_t>(c.room.value)].gml_id;
  }
  if (fr.status == Status::failed && fr.translation_constraint < o.fine.min_translation_constraint) {
    res.status = Status::failed;  // consistent or not, a sliding pose is not an answer
    res.reason = fr.reason;
  } else if (consistent(c, o) && res.quality >= o.min_ok_quality) {
    res.status = Status::ok;
    res.held_by_prior = fr.held_by_prior;
    if (fr.held_by_prior) {
      res.reason = fr.reason;
      res.unobservable_direction = fr.weakest_direction;
    }
    res.alternatives.push_back(
        {res.room, res.room_id, res.building_from_sensor, res.quality, c.inlier_fraction, c.through_fraction});
  } else if (consistent(c, o)) {
    std::ostringstream os;
    os.precision(3);
    os << "the refined pose explains only " << res.quality * 100 << "% of the frame (ok needs "
       << o.min_ok_quality * 100 << "%): " << describe(c, o);
    res.status = Status::failed;
    res.reason = os.str();
  } else {
    res.status = Status::failed;
    res.reason = "the refined pose is not consistent with the model: " + describe(c, o);
  }
  res.time_ms = std::chrono::duration<double, std::milli>(Clock::now() - start).count();
  return res;
}

Tracker::Tracker(const LocationMap& map, TrackerOptions options) : map_(&map), options_(std::move(options)) {
  options_.check();
}

LocateResult Tracker::search_near(const std::vector<Eigen::Vector3f>& points,
                                  const Eigen::Isometry3d& predicted) const {
  LocateOptions lo = options_.locate;
  const double radius = started_ ? options_.start_translation_uncertainty : options_.disambiguation_translation;
  const double yaw_deg = started_ ? options_.start_rotation_uncertainty_deg : options_.disambiguation_rotation_deg;
  // Margins: the frame's own wall matches place hypotheses a few centimetres and degrees from the
  // truth, and a pitched camera's heading moves more than the rotation that tilts it.
  lo.prior =
      PosePrior{predicted.translation(), heading_of(predicted), radius + 0.2, core::rad_from_deg(yaw_deg + 10.0)};
  LocateResult r = locate(*map_, points, lo);
  // The prior bounds the hypotheses' heading and horizontal position only. An answer turned or moved
  // farther than the region allows is not one the prediction admits: a corner's three planes fit
  // as well turned by 90° (the floor taken for a wall), the camera then a metre away at another
  // height with the same heading.
  auto outside = [&](const Eigen::Isometry3d& T) {
    return translation_error_m(T, predicted) > radius + 0.2 || rotation_error_deg(T, predicted) > yaw_deg + 10.0;
  };
  r.alternatives.erase(std::remove_if(r.alternatives.begin(), r.alternatives.end(),
                                      [&](const Alternative& a) { return outside(a.building_from_sensor); }),
                       r.alternatives.end());
  if (r.status == Status::ok && outside(r.building_from_sensor)) {
    r.status = Status::failed;
    r.reason = "the only consistent pose near the prediction lies outside its region (" +
               std::to_string(translation_error_m(r.building_from_sensor, predicted)) + " m, " +
               std::to_string(rotation_error_deg(r.building_from_sensor, predicted)) + "° from it)";
  } else if (r.status == Status::ambiguous && r.alternatives.empty()) {
    r.status = Status::failed;
    r.reason = "every consistent pose near the prediction lies outside its region";
  }
  return r;
}

std::vector<Eigen::Vector3f> Tracker::thinned(const std::vector<Eigen::Vector3f>& points) const {
  const int k = options_.thin_pixels;
  const MultipathModel* mp = options_.locate.multipath.get();
  if (k == 1 || !mp) return points;
  const int w = mp->camera().width, h = mp->camera().height;
  if (points.size() != static_cast<std::size_t>(w) * h) return points;  // not an organized frame of the camera
  std::vector<Eigen::Vector3f> out;
  out.reserve(points.size() / static_cast<std::size_t>(k * k) + static_cast<std::size_t>(w));
  // Far pixels are all kept (TrackerOptions::thin_pixels).
  constexpr float kKeepAll_m2 = 2.5f * 2.5f;
  for (int v = 0; v < h; ++v)
    for (int u = 0; u < w; ++u) {
      const Eigen::Vector3f& p = points[static_cast<std::size_t>(v) * w + u];
      if ((u % k == 0 && v % k == 0) || p.squaredNorm() > kKeepAll_m2) out.push_back(p);
    }
  return out;
}

LocateResult Tracker::step(const std::vector<Eigen::Vector3f>& points) {
  const auto start = Clock::now();
  LocateResult res;
  const Eigen::Isometry3d predicted = have_velocity_ ? velocity_ * last_ : last_;  // constant velocity
  // How far the prediction may be off: after start() what the caller allows, while tracking what a
  // frame's motion can depart from constant velocity.
  const double gate_t = started_ ? options_.start_translation_uncertainty : options_.disambiguation_translation;
  const double gate_r = started_ ? options_.start_rotation_uncertainty_deg : options_.disambiguation_rotation_deg;
  if (have_pose_) {
    LocateOptions lo = options_.locate;
    lo.fine.first_level = options_.near_first_level;
    lo.fine.prior_rotation_sigma = options_.prior_rotation_sigma;
    lo.fine.prior_translation_sigma = options_.prior_translation_sigma;
    lo.fine.max_iterations = options_.max_iterations;
    lo.preprocess.max_points = options_.max_points;
    lo.min_ok_quality = options_.min_ok_quality;
    // Multipath compensation at the prediction (centimetres off: the lengthening varies slowly).
    // Then the phase unwrapped by the model there, before the frame's voxel grid and normals: a far
    // wall read k ranges short gets voxels and normals of its own shape, not of its folded one.
    const std::vector<Eigen::Vector3f> compensated =
        lo.multipath ? lo.multipath->compensate(points, predicted) : std::vector<Eigen::Vector3f>{};
    const std::vector<Eigen::Vector3f>& as_read = lo.multipath ? compensated : points;
    std::vector<Eigen::Vector3f> every_pixel;  // unwrapped, made when first needed
    auto all_pixels = [&]() -> const std::vector<Eigen::Vector3f>& {
      if (every_pixel.empty()) every_pixel = unwrap_by_model(*map_, as_read, predicted, lo);
      return every_pixel;
    };
    res = refine(*map_, unwrap_by_model(*map_, thinned(as_read), predicted, lo), predicted, lo);

    if (res.status != Status::ok && (options_.first_level < options_.near_first_level ||
                                     lo.preprocess.max_points < options_.locate.preprocess.max_points)) {
      // Far off or noisy: once more from the coarse levels with the global step's point count.
      lo.fine.first_level = std::min(options_.first_level, options_.near_first_level);
      lo.preprocess.max_points = std::max(options_.max_points, options_.locate.preprocess.max_points);
      res = refine(*map_, all_pixels(), predicted, lo);
    }
    if (lo.multipath && res.status != Status::failed &&
        (translation_error_m(res.building_from_sensor, predicted) > kRecompensateTranslation_m ||
         rotation_error_deg(res.building_from_sensor, predicted) > kRecompensateRotation_deg)) {
      // The prediction was far from where the step went (a start, a jump): the multipath taken off
      // there is not the one at the answer. Once more, compensated at the answer.
      const LocateResult again =
          refine(*map_,
                 unwrap_by_model(*map_, lo.multipath->compensate(points, res.building_from_sensor),
                                 res.building_from_sensor, lo),
                 res.building_from_sensor, lo);
      if (again.status != Status::failed) res = again;
    }
    held_frames_ = res.held_by_prior ? held_frames_ + 1 : 0;
    if (res.status == Status::ok && held_frames_ > options_.max_held_frames) {
      res.status = Status::failed;
      res.reason = "tracking lost: " + std::to_string(held_frames_) + " frames in a row held by the motion prior only";
    }
    res.tracked = res.status == Status::ok;
    if (res.tracked && distinct(res.building_from_sensor, predicted, options_.locate)) {
      // The step travelled farther than two answers need to be apart (a start far off): the pose it
      // reached may be a local fit among others the frame allows. The global step around the
      // prediction scores every pose in the region and decides instead (ok, ambiguous); only if it
      // finds nothing does the fine step's answer stand.
      LocateResult near = search_near(points, predicted);
      if (near.status != Status::failed) res = std::move(near);
    }
  }
  if (!res.tracked && res.status == Status::failed) {
    // First around the prediction (its region only), then, if that finds nothing, everywhere.
    if (have_pose_) res = search_near(points, predicted);
    if (!have_pose_ || res.status == Status::failed) res = locate(*map_, points, options_.locate);
  }
  if (!res.tracked && res.status == Status::ambiguous && have_pose_) {
    // Twin rooms and corridors make the global step ambiguous; the motion prediction tells the
    // alternatives apart when exactly one of them is within the gate of where the camera must be.
    // Several within the gate are slides of one answer along a weak direction (a corridor's axis):
    // while tracking (the prediction centimetres off) the nearest is taken and counted as held by
    // the prior; after start() the prediction is not that good and the answer stays ambiguous.
    // One alone within the gate is taken only when no other lies within twice the gate: an answer
    // just outside a gate the prediction's error fills is no less likely than one just inside.
    // An unobservable direction (the answer slides along it) is taken from the prediction: the
    // alternatives are compared without it, and the one picked is moved to the prediction along it.
    const Eigen::Vector3d u = res.unobservable_direction;
    auto without_u = [&](const Eigen::Vector3d& d) { return Eigen::Vector3d(d - u * u.dot(d)); };
    const Alternative* pick = nullptr;
    int within = 0, within_twice = 0;
    double best = 1e300;
    for (const Alternative& a : res.alternatives) {
      const double dt = without_u(a.building_from_sensor.translation() - predicted.translation()).norm();
      const double dr = rotation_error_deg(a.building_from_sensor, predicted);
      within_twice += dt < 2 * gate_t && dr < 2 * gate_r;
      if (dt < gate_t && dr < gate_r) {
        ++within;
        if (dt < best) {
          best = dt;
          pick = &a;
        }
      }
    }
    if (within > 1 || (within == 1 && !u.isZero())) {
      held_frames_ += 1;
      res.held_by_prior = true;
      if (started_) pick = nullptr;
    } else if (within_twice > within) {
      pick = nullptr;
    }
    if (pick && held_frames_ <= options_.max_held_frames) {
      res.status = Status::ok;
      res.room = pick->room;
      res.room_id = pick->room_id;
      res.building_from_sensor = pick->building_from_sensor;
      res.building_from_sensor.translation() +=
          u * u.dot(predicted.translation() - pick->building_from_sensor.translation());
      res.unobservable_direction.setZero();
      res.quality = pick->quality;
      res.reason = "ambiguous for the global step; the motion prediction picks one of " +
                   std::to_string(res.alternatives.size()) + " alternatives";
    }
  }
  // Right after start() a direction the frame does not fix is held by the start pose alone, which is
  // known to a metre, not to the prior's centimetres: the pose goes on the track (the next frames
  // hold it by the motion), but this answer is ambiguous with the direction named.
  const bool held_by_start = res.status == Status::ok && res.tracked && res.held_by_prior && started_;
  // The held direction's drift: frames held × the RMS of recent prediction errors (none known yet:
  // the prior's sigma).
  const double prediction_rms =
      prediction_error2_ >= 0 ? std::sqrt(prediction_error2_) : options_.prior_translation_sigma;
  const bool held_too_long = res.status == Status::ok && res.held_by_prior && !held_by_start &&
                             held_frames_ * prediction_rms > options_.max_held_drift_m;
  // The rotation the frame leaves loose (one wall and the floor seen at a slant while turning): the
  // largest standard deviation of the answer's rotation.
  const double rotation_sigma_deg = core::deg_from_rad(std::sqrt(std::max(
      0.0, Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(res.covariance.topLeftCorner<3, 3>()).eigenvalues()(2))));
  const bool rotation_loose =
      res.status == Status::ok && res.tracked && rotation_sigma_deg > options_.max_ok_rotation_sigma_deg;
  if (res.status == Status::ok && res.tracked && !res.held_by_prior && have_velocity_) {
    const double e2 = (res.building_from_sensor.translation() - predicted.translation()).squaredNorm();
    prediction_error2_ = prediction_error2_ < 0 ? e2 : 0.8 * prediction_error2_ + 0.2 * e2;  // ~5 frames
  }
  if (res.status == Status::ok) {
    if (have_pose_) {
      velocity_ = res.building_from_sensor * last_.inverse();
      have_velocity_ = !started_;  // a start pose off by up to a metre gives no velocity
    }
    last_ = res.building_from_sensor;
    have_pose_ = true;
    started_ = false;
    lost_frames_ = 0;
  } else if (have_pose_ && lost_frames_ == 0 && res.status == Status::ambiguous &&
             ++held_frames_ <= options_.max_held_frames) {
    last_ = predicted;  // coast on the prediction; the answer stays ambiguous
  } else if (have_pose_ && ++lost_frames_ <= options_.max_lost_frames) {
    // Lost, but the camera is still near where the motion predicts it: the next frames start from
    // the prediction, as after start() (searched within start_*_uncertainty; twins told apart by it).
    last_ = predicted;
    started_ = true;
    held_frames_ = 0;
  } else {
    have_pose_ = have_velocity_ = false;
    started_ = false;
    lost_frames_ = 0;
  }
  if (held_too_long) {
    // The pose goes on the track (the frame fixes every other direction), but along this one it is
    // the constant-velocity prediction's, whose error grows with every frame held.
    res.status = Status::ambiguous;
    res.reason = std::to_string(held_frames_) + " frames in a row held by the motion prior (drift up to " +
                 std::to_string(held_frames_ * prediction_rms) + " m): " + res.reason;
  }
  if (rotation_loose && res.status == Status::ok) {
    std::ostringstream os;
    os << "the rotation is known to " << rotation_sigma_deg << "° only (ok needs " << options_.max_ok_rotation_sigma_deg
       << "°)" << (res.reason.empty() ? "" : ": ") << res.reason;
    res.status = Status::ambiguous;
    res.reason = os.str();
  }
  if (held_by_start) {
    res.status = Status::ambiguous;
    res.reason = "the first frame after the start: " + res.reason + " (the start pose's, known to " +
                 std::to_string(options_.start_translation_uncertainty) + " m)";
  }
  res.time_ms = std::chrono::duration<double, std::milli>(Clock::now() - start).count();
  return res;
}

}  // namespace bimloc::registration
