// Absolute positioning of one ToF frame in the building with no initial guess, and tracking.
//
// Global localisation (the thesis identified the room by its objects; we use what every indoor scene
// shows first, its planes):
//   1. the floor (or ceiling) plane in the frame -> gravity and the camera height (above the floor or
//      a desk top); both when the floor-side and the ceiling-side plane disagree (a steep wall);
//   2. the dominant horizontal normal directions -> yaw modulo 90°, four yaw hypotheses;
//   3. per room and yaw, the frame's wall planes along the two axes matched 1D against the planes seen
//      from the room (its walls and furniture faces, the walls of the rooms within two doors, the
//      furniture of the rooms it opens into) -> candidate translations, kept when they explain the
//      frame's planes on that axis about as well as the best one;
//   4. a coarse score ranks the candidates; the best (and those tied with the last of them) refined
//      by the fine step (fine.h), then judged by a consistency check: the fraction of frame points
//      within 5 cm of a model surface, points that would be seen through a wall, the camera inside
//      the room;
//   5. status from the consistency check, never from the optimiser: ok for one consistent pose
//      (or one clearly better than all others), ambiguous with every consistent pose as an
//      alternative (twin rooms, symmetric corners), failed with the reason.
#pragma once

#include <Eigen/Geometry>

#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "bimloc/model/building.h"
#include "bimloc/registration/fine.h"
#include "bimloc/registration/frame.h"
#include "bimloc/registration/surfel_map.h"
#include "bimloc/registration/types.h"

namespace bimloc::registration {

struct LocationMapOptions {
  double sample_density = 400.0;  // model points per m² (model::sample)
  SurfelMapOptions surfels;
  std::uint64_t seed = 1;
  void check() const;
};

// A room as the global step sees it: its box and its axis-aligned walls.
struct RoomPlanes {
  model::RoomId room;
  std::string gml_id, name;
  Eigen::Vector3d min_corner = Eigen::Vector3d::Zero(), max_corner = Eigen::Vector3d::Zero();  // floor..ceiling box
  double floor_z = 0, ceiling_z = 0;                                                           // building frame (m)
  struct Wall {
    Eigen::Vector3d normal;  // unit, into its room, horizontal
    double offset = 0;       // normal · x = offset on the wall (m)
  };
  std::vector<Wall> walls;  // its own walls
  // Seen through doorways, each plane once: the walls of the rooms within two doors, the furniture
  // faces of the rooms it opens into.
  std::vector<Wall> near_walls;
  std::vector<Wall> object_faces;   // vertical faces of its furniture and installations (>= 0.05 m²)
  std::vector<double> object_tops;  // m above its floor: upward faces of its furniture and installations (>= 0.05 m²)
};

// Built once per building and reused for every frame (the model side of localisation).
struct LocationMap {
  std::shared_ptr<const model::Building> building;  // a copy of the building the map was built from
  SurfelMap map;
  std::vector<RoomPlanes> rooms;
  double model_yaw = 0;  // rad: the dominant wall direction of the model, modulo 90°
  std::size_t model_points = 0;
};
// Throws std::invalid_argument on bad options. A building without rooms gives rooms.empty();
// locate() then fails with a reason.
LocationMap build_location_map(const model::Building& building, const LocationMapOptions& options = {});
// The same from a labelled cloud already made (sample_density and seed unused): a survey scan whose
// points were labelled by their planes (floor, walls, furniture), with `building` holding one object
// per label's object index (its class and room) and the rooms (ids, floor elevation, height) but no
// geometry.
LocationMap build_location_map_from_cloud(const model::Building& building, const model::LabelledCloud& cloud,
                                          const LocationMapOptions& options = {});

// A coarse pose known beforehand (a user's guess, the tracker's prediction): only hypotheses within
// radius_m of the position (horizontally) and yaw_tolerance_rad of the yaw are kept.
struct PosePrior {
  Eigen::Vector3d position_in_building = Eigen::Vector3d::Zero();  // m
  double yaw_rad = 0;  // heading of the optical axis, counter-clockwise from building +x
  double radius_m = 1.0;
  double yaw_tolerance_rad = 0.5;
};

class MultipathModel;

struct LocateOptions {
  PreprocessOptions preprocess;
  // Model-based multipath compensation (multipath.h) for organized frames of its camera (the caller
  // checks the frame's size): locate() refines the answer again on the frame with the lengthening
  // the model predicts at it taken off (each alternative within the ambiguity margin likewise, once
  // per distinct view: poses that see alike share the step; the others take the answer's), the
  // tracker at its prediction; refine() takes the frame as given. The decision (ok / ambiguous /
  // failed) is the one taken before compensation; the poses, and the answer's quality and
  // covariance, are those after it. Empty: frames are taken as they are.
  std::shared_ptr<const MultipathModel> multipath;
  FineOptions fine;  // used for every hypothesis (first_level is set by the stage)
  std::string room;  // gml:id: only hypotheses in this room (empty = all rooms)
  std::optional<PosePrior> prior;
  // Gravity in the sensor frame (towards the floor, any length: an accelerometer at rest or an IMU's
  // attitude). Given, it replaces the vertical found in the frame (the floor or ceiling plane, else
  // the line two non-parallel walls meet in), so frames that show no floor can be levelled; the
  // height then comes from any horizontal surface in view, or is reported unobservable.
  std::optional<Eigen::Vector3d> gravity_in_sensor;
  double inlier_distance = 0.05;  // m: consistency check distance to a model surface (at 0 m range)
  // ToF range noise grows with the square of the range (amplitude falls as 1/d², simulate.h): the
  // tolerance grows with it, tolerance = inlier_distance + inlier_per_m2 · range² (0.05 m at 0 m,
  // 0.058 at 2 m, 0.082 at 4 m).
  double inlier_per_m2 = 0.002;        // m per m²
  double min_inlier_fraction = 0.8;    // below: not consistent
  double max_through_fraction = 0.03;  // rays crossing a model surface before their point: above, not consistent
  double ambiguity_margin = 0.05;      // a consistent pose this much better (quality) than every other is ok
  double min_ok_quality = 0.9;         // ok needs at least this quality; a best pose below it is not trusted
  double distinct_translation = 0.15;  // m: poses closer than this (and distinct_rotation) are one answer
  double distinct_rotation_deg = 3.0;
  // Hypotheses refined after the coarse score. Under the simulator's full noise a corner seen in a
  // room that has a like one elsewhere ranks its true pose 25th-28th on some frames (the default
  // walk's frame 335: with 24, the other corner alone was refined and answered ok 12 m / 179° off).
  // On `bench locate --frames 30`, 24 -> 32: success 93.3 -> 96.7 % (random set), 80 % both (corner
  // set), median time 72 -> 79 and 57 -> 66 ms.
  int max_refined = 32;
  // ... and up to this many more that score the same as the last of them: a bare corner scores the
  // same in every room that has one, and a cut among equals drops the truth at random.
  int max_tied_refined = 24;
  // Answers (distinct consistent poses) refined on every frame point; the others take the step the
  // best of them took, in the sensor frame (the answer itself is always refined on every point).
  int final_refined = 3;
  int coarse_points = 150;       // frame points of the coarse score (the first third ranks all hypotheses)
  int hypothesis_points = 800;   // frame points used to refine a hypothesis (all for the answers)
  int consistency_points = 600;  // points used by the consistency check
  void check() const;
};

struct Alternative {
  model::RoomId room;
  std::string room_id;  // gml:id
  Eigen::Isometry3d building_from_sensor = Eigen::Isometry3d::Identity();
  double quality = 0;  // inlier fraction × (1 - through fraction)
  double inlier_fraction = 0;
  double through_fraction = 0;
};

struct LocateResult {
  Status status = Status::failed;
  model::RoomId room;
  std::string room_id;
  Eigen::Isometry3d building_from_sensor = Eigen::Isometry3d::Identity();
  double quality = 0;
  Matrix6d covariance = Matrix6d::Identity() * 1e6;
  // The answer first, then the other consistent poses and the rivals (poses that explain the frame
  // within the ambiguity margin of the answer though a threshold of the check rejects them), by quality.
  std::vector<Alternative> alternatives;
  std::string reason;  // for failed (and what made it ambiguous)
  double time_ms = 0;
  int hypotheses = 0;          // generated
  bool tracked = false;        // true: came from the tracking step, not the global one
  bool held_by_prior = false;  // ok, but one direction comes from the prior (refine, tracking)
  // Building frame, unit; zero when every direction is observed. Set when the frame does not fix the
  // camera position along it (two walls and no horizontal surface: the vertical; a corridor: its
  // axis): the answer is then ambiguous and its position along this direction is a guess, or, while
  // tracking, ok and held_by_prior (the motion prediction holds it).
  Eigen::Vector3d unobservable_direction = Eigen::Vector3d::Zero();
};

// Global localisation, no initial guess. Never throws on bad data (empty, NaN, millimetres, no rooms):
// those are status failed with the reason.
LocateResult locate(const LocationMap& map, const std::vector<Eigen::Vector3f>& points_in_sensor,
                    const LocateOptions& options = {});

// Fine step from a guess, judged by the same consistency check (no fallback).
LocateResult refine(const LocationMap& map, const std::vector<Eigen::Vector3f>& points_in_sensor,
                    const Eigen::Isometry3d& guess_building_from_sensor, const LocateOptions& options = {});

// Phase unwrapping by the model at a pose known to centimetres: a point no model surface explains as
// read (within the consistency check's range tolerance) but one explains k non-ambiguity ranges
// farther along its ray (k <= fine.max_wraps) is moved there. Points as they are when
// fine.ambiguity_range_m is 0.
std::vector<Eigen::Vector3f> unwrap_by_model(const LocationMap& map,
                                             const std::vector<Eigen::Vector3f>& points_in_sensor,
                                             const Eigen::Isometry3d& building_from_sensor,
                                             const LocateOptions& options);

struct ConsistencyCheck {
  double inlier_fraction = 0;
  double through_fraction = 0;
  bool inside_room = false;
  model::RoomId room;
};
ConsistencyCheck check_consistency(const LocationMap& map, const FramePoints& frame,
                                   const Eigen::Isometry3d& building_from_sensor, const LocateOptions& options);

// Frame sequences: the previous pose with a constant-velocity prediction as the prior, fine step only;
// back to global localisation when the consistency check fails.
struct TrackerOptions {
  LocateOptions locate;
  // Map levels the tracking fine step starts at: first from near_first_level (0.2 m voxels: a
  // prediction centimetres off), and when that is not ok once more from first_level (0.8 m voxels:
  // the basin of a prediction far off). The coarse levels hold only the building's structure and
  // can pull a frame full of furniture off a right prediction, so they are not the first try.
  int near_first_level = 2;
  int first_level = 0;
  // The constant-velocity prediction as a prior of the fine step (FineOptions::prior_*): what a
  // walking person's pose can change in one frame beyond the prediction. It holds a corridor's axis
  // when the frame sees no wall across it; the data decide every direction they constrain.
  double prior_rotation_sigma = 0.035;    // rad (2°)
  double prior_translation_sigma = 0.05;  // m
  // Consecutive frames held by the prior alone along some direction: beyond this the drift is
  // unknown and tracking is lost (back to the global step). 15 frames = 0.5 s at 30 Hz.
  int max_held_frames = 15;
  // ... and ok only while their drift is bounded: the constant-velocity prediction's error along the
  // held direction grows with each frame held by about what one frame's prediction misses by, so a
  // held answer is ok while frames held × the RMS of the recent prediction errors (the frames the
  // data fixed, m) stays within this; after that it is ambiguous with the direction named, and the
  // track goes on. Clean frames and a steady walk miss by millimetres (a dozen frames ok); under the
  // simulator's full noise by 1-5 cm (the mapping tests' filtered walk along a corridor drifted 5 to
  // 21 cm over 11 frames held, all ok before this bound).
  double max_held_drift_m = 0.025;
  // Gauss-Newton iterations per level of the tracking fine step: on noisy frames (the simulator's
  // shot noise) a weakly constrained direction settles slowly, and 20 are not always enough.
  int max_iterations = 50;
  // After a fallback to the global step: an ambiguous answer with exactly one alternative this close
  // to the prediction is taken (ok); twins are metres apart, a frame's motion centimetres.
  double disambiguation_translation = 0.3;  // m
  double disambiguation_rotation_deg = 10.0;
  // Frame points the first try of the tracking step keeps (PreprocessOptions::max_points; the
  // global step keeps its own): from a prediction centimetres off, 2,000 points pin the pose nearly
  // as well as 4,000 in half the fine step's time. The second try (from first_level) takes the
  // global step's count.
  std::size_t max_points = 2000;
  // ... read from one pixel in thin_pixels² (every thin_pixels-th column and row) of an organized
  // frame of the multipath model's camera nearer than 2.5 m, and from every pixel farther (other
  // frames: every point). A 5 cm voxel within 2.5 m holds tens of SR4000 pixels, so its centroid
  // barely changes; beyond, a voxel holds few, and a far wall is often what fixes a corridor's axis.
  // On the first 120 frames of the full-noise walk of `bench locate` (2 cores, three passes, the
  // same binary): 10.1 -> 8.7-9.3 ms median per step, 1.37 -> 1.41 cm median error. 1 = every pixel.
  int thin_pixels = 2;
  // The tracking step is ok at this quality (LocateOptions::min_ok_quality is the global step's):
  // under the simulator's shot noise a right pose explains 88-95 % of a corridor frame, and the
  // motion prediction is evidence the global step does not have.
  double min_ok_quality = 0.85;
  // How far the pose given to start() may be off: the region the first frame searches when the
  // fine step from it does not succeed, and the gate within which its alternatives are told apart.
  double start_translation_uncertainty = 1.0;  // m
  double start_rotation_uncertainty_deg = 30.0;
  // Frames after tracking is lost (no ok answer) during which the motion prediction from the last
  // ok pose still serves as a start known to start_*_uncertainty: the next frames search around it,
  // and a global answer ambiguous between twin rooms is told apart by it. 15 frames = 0.5 s at
  // 30 Hz, in which a walking person strays under 1 m from it. 0: lost is lost (the global step
  // alone until start()).
  int max_lost_frames = 15;
  // A tracked answer is ok only while its rotation is known this well (the largest standard
  // deviation of the fine step's covariance, whose normalised errors run about 1 on the full-noise
  // walk of `bench locate`); looser, it is ambiguous and still goes on the track. On that walk,
  // turning at 90°/s, the answers 1.1-1.4° off had 1.5-1.95° here and the right ones 0.3-1.4°.
  double max_ok_rotation_sigma_deg = 1.5;
  void check() const;
};
class Tracker {
 public:
  Tracker(const LocationMap& map, TrackerOptions options);
  LocateResult step(const std::vector<Eigen::Vector3f>& points_in_sensor);
  // False before the first answer and after tracking was lost (during max_lost_frames the tracker
  // still searches around the motion prediction, but has no pose to give).
  bool has_pose() const { return have_pose_ && lost_frames_ == 0; }
  // Gravity in the sensor frame for the frames that follow (an IMU's attitude at each frame), until
  // set again; empty: found in each frame. The global step levels frames that show no floor by it
  // (LocateOptions::gravity_in_sensor). Throws std::invalid_argument for a zero or non-finite vector.
  void set_gravity(const std::optional<Eigen::Vector3d>& gravity_in_sensor) {
    TrackerOptions o = options_;
    o.locate.gravity_in_sensor = gravity_in_sensor;
    o.check();
    options_ = std::move(o);
  }
  void reset() {
    have_pose_ = false;
    have_velocity_ = false;
    held_frames_ = 0;
    lost_frames_ = 0;
    prediction_error2_ = -1;
  }
  // Starts from a known pose (e.g. a prior the user gives, or the answer of an earlier run), off by
  // up to TrackerOptions::start_*_uncertainty.
  void start(const Eigen::Isometry3d& building_from_sensor) {
    last_ = building_from_sensor;
    have_pose_ = true;
    have_velocity_ = false;
    held_frames_ = 0;
    lost_frames_ = 0;
    prediction_error2_ = -1;
    started_ = true;
  }

 private:
  // The global step around the prediction: hypotheses within the prediction's uncertainty only.
  LocateResult search_near(const std::vector<Eigen::Vector3f>& points, const Eigen::Isometry3d& predicted) const;
  // The first try's pixels (TrackerOptions::thin_pixels).
  std::vector<Eigen::Vector3f> thinned(const std::vector<Eigen::Vector3f>& points) const;

  const LocationMap* map_;
  TrackerOptions options_;
  bool have_pose_ = false, have_velocity_ = false;
  bool started_ = false;  // the pose came from start(), not from a tracked frame: its error is unknown up to start_*
  int held_frames_ = 0;   // consecutive frames held by the prior
  int lost_frames_ = 0;   // consecutive frames without an ok answer since tracking was lost
  // Mean square of the prediction's translation error on the frames the data fixed (m², running);
  // negative: none yet.
  double prediction_error2_ = -1;
  Eigen::Isometry3d last_ = Eigen::Isometry3d::Identity();
  Eigen::Isometry3d velocity_ = Eigen::Isometry3d::Identity();  // last_from_previous, in the building frame
};

}  // namespace bimloc::registration
