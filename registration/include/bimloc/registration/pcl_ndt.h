// Baseline: PCL 1.13's NormalDistributionsTransform (Magnusson 2009) behind one function, so the call
// order of PCL's setters never matters to a caller. PCL itself is included only in src/pcl_ndt.cpp.
#pragma once

#include <Eigen/Geometry>

#include <memory>
#include <vector>

namespace bimloc::registration {

struct PclNdtOptions {
  double resolution = 1.0;  // m: NDT cell size (PCL tutorial value)
  double step_size = 0.1;   // m: More-Thuente maximum step (tutorial value)
  // Debian's PCL 1.13 compares epsilon with the squared step; the tutorial's 0.01 stops after one
  // iteration (BUILD-NOTES.md). 1e-6 here means a step of 1 mm.
  double transformation_epsilon = 1e-6;
  int max_iterations = 35;     // tutorial value
  double source_voxel = 0.1;   // m: voxel-grid filter on the frame (tutorial: 0.2 approximate grid)
  double target_voxel = 0.05;  // m: voxel-grid filter on the model cloud
  void check() const;
};

struct PclNdtResult {
  bool converged = false;  // PCL's own flag, reported only: the iterations stopped, no proof of a right pose
  Eigen::Isometry3d building_from_sensor = Eigen::Isometry3d::Identity();
  int iterations = 0;
  double fitness = 0;  // PCL's getFitnessScore (mean squared distance, m²)
};

// The model cloud prepared once (voxel-filtered and given to NDT as its target, which builds the
// normal distributions): opaque, so no PCL type leaks into a header. Copies share the one NDT
// object: align with one target from one thread at a time.
// Move-only: PCL's NDT object keeps per-alignment state, so two copies must never share one.
class PclNdtTarget {
 public:
  PclNdtTarget() = default;
  PclNdtTarget(PclNdtTarget&&) = default;
  PclNdtTarget& operator=(PclNdtTarget&&) = default;
  PclNdtTarget(const PclNdtTarget&) = delete;
  PclNdtTarget& operator=(const PclNdtTarget&) = delete;
  // target: model points in the building frame.
  static PclNdtTarget build(const std::vector<Eigen::Vector3f>& target_in_building, const PclNdtOptions& options = {});
  std::size_t size() const;
  struct Impl;
  const Impl& impl() const { return *impl_; }

 private:
  friend PclNdtResult align_pcl_ndt(const PclNdtTarget&, const std::vector<Eigen::Vector3f>&, const Eigen::Isometry3d&,
                                    const PclNdtOptions&);
  std::shared_ptr<Impl> impl_;
};

// source: frame points in the sensor frame (NaN skipped). Options must be those the target was built with
// (resolution); a mismatch throws std::invalid_argument.
PclNdtResult align_pcl_ndt(const PclNdtTarget& target, const std::vector<Eigen::Vector3f>& source_in_sensor,
                           const Eigen::Isometry3d& guess_building_from_sensor, const PclNdtOptions& options = {});

}  // namespace bimloc::registration
