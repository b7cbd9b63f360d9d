// The PCL NDT baseline (Magnusson 2009 as implemented in PCL 1.13). PCL headers only here and in thesis.cpp.
#include "bimloc/registration/pcl_ndt.h"

#include <pcl/filters/voxel_grid.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>
#include <pcl/registration/ndt.h>

#include <cmath>
#include <stdexcept>

#include "pcl_cloud.h"

namespace bimloc::registration {

void PclNdtOptions::check() const {
  if (!(resolution > 0) || !(step_size > 0) || !(transformation_epsilon > 0) || max_iterations < 1 ||
      !(source_voxel > 0) || !(target_voxel > 0))
    throw std::invalid_argument("PclNdtOptions: every value must be > 0");
}

// NDT's per-target work (voxelising the target and fitting its normal distributions) happens in
// setInputTarget; the object is kept so that each align only sets the source. Not thread-safe.
struct PclNdtTarget::Impl {
  pcl::PointCloud<pcl::PointXYZ>::Ptr target;
  double resolution = 0;
  pcl::NormalDistributionsTransform<pcl::PointXYZ, pcl::PointXYZ> ndt;
};

std::size_t PclNdtTarget::size() const { return impl_ ? impl_->target->size() : 0; }

namespace {
using detail::to_pcl;
pcl::PointCloud<pcl::PointXYZ>::Ptr voxel(const pcl::PointCloud<pcl::PointXYZ>::Ptr& in, double size) {
  pcl::PointCloud<pcl::PointXYZ>::Ptr out(new pcl::PointCloud<pcl::PointXYZ>);
  pcl::VoxelGrid<pcl::PointXYZ> vg;
  vg.setLeafSize(static_cast<float>(size), static_cast<float>(size), static_cast<float>(size));
  vg.setInputCloud(in);
  vg.filter(*out);
  return out;
}
}  // namespace

PclNdtTarget PclNdtTarget::build(const std::vector<Eigen::Vector3f>& target_in_building, const PclNdtOptions& options) {
  options.check();
  PclNdtTarget t;
  t.impl_ = std::make_shared<Impl>();
  t.impl_->target = voxel(to_pcl(target_in_building), options.target_voxel);
  t.impl_->resolution = options.resolution;
  t.impl_->ndt.setResolution(static_cast<float>(options.resolution));  // before the target: the grid uses it
  t.impl_->ndt.setInputTarget(t.impl_->target);
  return t;
}

PclNdtResult align_pcl_ndt(const PclNdtTarget& target, const std::vector<Eigen::Vector3f>& source_in_sensor,
                           const Eigen::Isometry3d& guess, const PclNdtOptions& options) {
  options.check();
  if (!target.size()) throw std::invalid_argument("align_pcl_ndt: empty target");
  if (std::abs(target.impl().resolution - options.resolution) > 1e-12)
    throw std::invalid_argument("align_pcl_ndt: options.resolution differs from the target's");
  PclNdtResult res;
  res.building_from_sensor = guess;
  if (!detail::pcl_safe(guess)) return res;  // not converged: PCL would abort on the transformed points
  const auto source = voxel(to_pcl(source_in_sensor), options.source_voxel);
  if (source->empty()) return res;
  // Every setter on every call, so no earlier call's settings leak into this one.
  auto& ndt = target.impl_->ndt;
  ndt.setTransformationEpsilon(options.transformation_epsilon);
  ndt.setStepSize(options.step_size);
  ndt.setMaximumIterations(options.max_iterations);
  ndt.setInputSource(source);
  pcl::PointCloud<pcl::PointXYZ> aligned;
  ndt.align(aligned, guess.matrix().cast<float>());
  res.converged = ndt.hasConverged();
  res.iterations = ndt.getFinalNumIteration();
  res.fitness = ndt.getFitnessScore();
  res.building_from_sensor.matrix() = ndt.getFinalTransformation().cast<double>();
  // Re-orthonormalise (float matrix from PCL).
  res.building_from_sensor.linear() =
      Eigen::Quaterniond(res.building_from_sensor.linear()).normalized().toRotationMatrix();
  return res;
}

}  // namespace bimloc::registration
