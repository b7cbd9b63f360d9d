// Model-based multipath compensation for continuous-wave ToF frames. The indirect light a pixel
// receives lengthens its range by centimetres, most where the direct return is weak (grazing and far
// surfaces, concave corners): a smooth, one-sided error that no robust kernel removes, and that
// biases the pose by as much. The building model predicts it: at a pose, the one-bounce indirect
// light between the surfaces the camera sees (the simulator's radiometry, survey/tof/simulate.h) on
// a coarse pixel grid, with one reflectivity for every surface but glass (the model knows no materials), gives
// each pixel's expected lengthening, which is taken off its range before the pose is refined again.
#pragma once

#include <Eigen/Geometry>

#include <memory>
#include <string>
#include <vector>

#include "bimloc/core/camera.h"
#include "bimloc/model/building.h"

namespace bimloc::registration {

struct MultipathOptions {
  int downsample = 4;         // pixels per side of the prediction grid's cells (the error is smooth)
  int patches = 128;          // lit patches of the one-bounce sum (survey::NoiseOptions::multipath_samples)
  double reflectivity = 0.6;  // of every model surface: a mid value (walls 0.5-0.8, floors 0.3-0.5)
  int iterations = 2;         // predict at the pose, refine, predict again at the refined pose, refine
  void check() const;         // throws std::invalid_argument
};

class MultipathModel {
 public:
  // `camera`: the frame's pixel grid (organized frames of camera.width × camera.height points);
  // `modulation_frequency_hz`: the sensor's (the phase of the indirect paths depends on it).
  static std::shared_ptr<const MultipathModel> build(const model::Building& building, const core::PinholeCamera& camera,
                                                     double modulation_frequency_hz,
                                                     const MultipathOptions& options = {});
  ~MultipathModel();

  const core::PinholeCamera& camera() const;
  // Empty when a frame of width × height points is an organized frame of the camera; else why not
  // ("176 x 1 points, not an organized frame of the sensor's 176 x 144 pixels").
  std::string frame_mismatch(int width, int height) const;
  const MultipathOptions& options() const;
  // Expected range lengthening per pixel (m, row-major, camera.width × camera.height; NaN where the
  // model shows nothing) for a camera at building_from_sensor.
  std::vector<float> range_bias_m(const Eigen::Isometry3d& building_from_sensor) const;
  // The frame's points with that lengthening taken off their ranges (an organized frame of the
  // camera's size; other frames are returned as they are).
  std::vector<Eigen::Vector3f> compensate(const std::vector<Eigen::Vector3f>& points_in_sensor,
                                          const Eigen::Isometry3d& building_from_sensor) const;
  // The same with the lengthening given (range_bias_m at the pose, computed once for several uses).
  std::vector<Eigen::Vector3f> compensate(const std::vector<Eigen::Vector3f>& points_in_sensor,
                                          const std::vector<float>& range_bias_m) const;
  // What the camera sees on the prediction grid: the model's range (m) at each pixel, then its
  // direct amplitude (reflectivity and incidence), NaN where it sees nothing. The prediction depends
  // on nothing else, so two poses whose views agree (views_agree) get the same lengthening, pixel for
  // pixel; a view is a render without the bounce, far cheaper than a prediction.
  std::vector<float> view(const Eigen::Isometry3d& building_from_sensor) const;
  // Every pixel seen in both or in neither (all but 1 %), the ranges within 5 mm and the amplitudes
  // within 5 % (RMS).
  static bool views_agree(const std::vector<float>& a, const std::vector<float>& b);

  struct Impl;

 private:
  explicit MultipathModel(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace bimloc::registration
