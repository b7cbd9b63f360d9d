// The PCL NDT baseline (Magnusson 2009 as implemented in PCL 1.13). PCL headers only here and in thesis.cpp.
#include "bimloc/registration/pcl_ndt.h"

#include <pcl/features/fpfh_omp.h>
#include <pcl/features/normal_3d_omp.h>
#include <pcl/filters/voxel_grid.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>
#include <pcl/registration/icp.h>
#include <pcl/registration/ndt.h>
#include <pcl/registration/sample_consensus_prerejective.h>

#include <chrono>
#include <cmath>
#include <cstdlib>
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

// ---------------------------------------------------------------- FPFH + RANSAC + ICP

namespace bimloc::registration {

void FpfhRansacOptions::check() const {
  if (!(voxel_m >= 0.01 && voxel_m <= 1)) throw std::invalid_argument("FpfhRansacOptions: voxel_m in [0.01, 1] m");
  if (max_iterations < 1 || max_iterations > 10000000)
    throw std::invalid_argument("FpfhRansacOptions: max_iterations in 1 .. 1e7");
  if (!(similarity > 0 && similarity < 1)) throw std::invalid_argument("FpfhRansacOptions: similarity in (0, 1)");
  if (!(inlier_fraction > 0 && inlier_fraction <= 1))
    throw std::invalid_argument("FpfhRansacOptions: inlier_fraction in (0, 1]");
  if (!(max_correspondence_m > 0 && max_correspondence_m <= 10))
    throw std::invalid_argument("FpfhRansacOptions: max_correspondence_m in (0, 10] m");
}

FpfhRansacResult align_fpfh_ransac(const std::vector<Eigen::Vector3f>& target_pts,
                                   const std::vector<Eigen::Vector3f>& source_pts, const FpfhRansacOptions& o) {
  o.check();
  using Cloud = pcl::PointCloud<pcl::PointXYZ>;
  using Normals = pcl::PointCloud<pcl::Normal>;
  using Features = pcl::PointCloud<pcl::FPFHSignature33>;
  const auto t0 = std::chrono::steady_clock::now();
  FpfhRansacResult res;
  auto prepare = [&](const std::vector<Eigen::Vector3f>& pts, Cloud::Ptr& cloud, Features::Ptr& features) {
    cloud = voxel(to_pcl(pts), o.voxel_m);
    Normals::Ptr normals(new Normals);
    pcl::NormalEstimationOMP<pcl::PointXYZ, pcl::Normal> ne;
    ne.setNumberOfThreads(2);
    ne.setInputCloud(cloud);
    ne.setRadiusSearch(2 * o.voxel_m);
    ne.compute(*normals);
    features.reset(new Features);
    pcl::FPFHEstimationOMP<pcl::PointXYZ, pcl::Normal, pcl::FPFHSignature33> fe;
    fe.setNumberOfThreads(2);
    fe.setInputCloud(cloud);
    fe.setInputNormals(normals);
    fe.setRadiusSearch(5 * o.voxel_m);
    fe.compute(*features);
  };
  Cloud::Ptr target, source;
  Features::Ptr target_f, source_f;
  prepare(target_pts, target, target_f);
  prepare(source_pts, source, source_f);
  if (target->size() < 10 || source->size() < 10) return res;
  std::srand(static_cast<unsigned>(o.seed));  // SampleConsensusPrerejective draws with rand()
  pcl::SampleConsensusPrerejective<pcl::PointXYZ, pcl::PointXYZ, pcl::FPFHSignature33> sac;
  sac.setInputSource(source);
  sac.setSourceFeatures(source_f);
  sac.setInputTarget(target);
  sac.setTargetFeatures(target_f);
  sac.setMaximumIterations(o.max_iterations);
  sac.setNumberOfSamples(3);
  sac.setCorrespondenceRandomness(5);
  sac.setSimilarityThreshold(static_cast<float>(o.similarity));
  sac.setMaxCorrespondenceDistance(o.max_correspondence_m);
  sac.setInlierFraction(static_cast<float>(o.inlier_fraction));
  Cloud aligned;
  sac.align(aligned);
  res.converged = sac.hasConverged();
  Eigen::Matrix4f T = sac.getFinalTransformation();
  pcl::IterativeClosestPoint<pcl::PointXYZ, pcl::PointXYZ> icp;
  icp.setInputSource(source);
  icp.setInputTarget(target);
  icp.setMaxCorrespondenceDistance(o.max_correspondence_m);
  icp.setMaximumIterations(50);
  icp.align(aligned, T);
  if (icp.hasConverged()) T = icp.getFinalTransformation();
  res.fitness = icp.getFitnessScore();
  res.target_from_source.matrix() = T.cast<double>();
  res.time_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  return res;
}

}  // namespace bimloc::registration
