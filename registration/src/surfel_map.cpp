#include "bimloc/registration/surfel_map.h"

#include <Eigen/Dense>

#include <algorithm>
#include <stdexcept>

namespace bimloc::registration {

void SurfelMapOptions::check() const {
  if (voxel_sizes.empty()) throw std::invalid_argument("SurfelMapOptions: voxel_sizes is empty");
  for (std::size_t i = 0; i < voxel_sizes.size(); ++i) {
    if (!(voxel_sizes[i] > 0.005 && voxel_sizes[i] < 100))
      throw std::invalid_argument("SurfelMapOptions: voxel sizes must be in (0.005, 100) m");
    if (i > 0 && !(voxel_sizes[i] < voxel_sizes[i - 1]))
      throw std::invalid_argument("SurfelMapOptions: voxel sizes must decrease (coarse to fine)");
  }
  if (!(merge_normal_cos > 0 && merge_normal_cos < 1))
    throw std::invalid_argument("SurfelMapOptions: merge_normal_cos in (0, 1)");
}

SurfelMap SurfelMap::build(const model::LabelledCloud& cloud, const SurfelMapOptions& options) {
  options.check();
  SurfelMap out;
  for (double size : options.voxel_sizes) {
    Level L;
    L.size = size;
    const double inv = 1.0 / size;
    // Sort point indices by voxel key, then merge per voxel by (object, normal).
    std::vector<std::pair<std::uint64_t, std::uint32_t>> keyed;
    keyed.reserve(cloud.points.size());
    const bool structure_only = size > options.structure_only_above;
    for (std::uint32_t i = 0; i < cloud.points.size(); ++i) {
      const auto cls = static_cast<model::ObjectClass>(cloud.points[i].label);
      if (structure_only && !model::is_boundary_surface(cls) && !model::is_opening(cls)) continue;
      const Eigen::Vector3f& p = cloud.points[i].position;
      keyed.emplace_back(key(static_cast<int>(std::floor(p.x() * inv)), static_cast<int>(std::floor(p.y() * inv)),
                             static_cast<int>(std::floor(p.z() * inv))),
                         i);
    }
    std::sort(keyed.begin(), keyed.end());
    std::size_t cells = 0;
    for (std::size_t a = 0; a < keyed.size(); ++a) cells += a == 0 || keyed[a].first != keyed[a - 1].first;
    std::size_t capacity = 16;
    L.shift = 60;
    while (capacity < 2 * cells) capacity *= 2, L.shift -= 1;
    L.keys.assign(capacity, Level::kEmpty);
    L.ranges.assign(capacity, Range{0, 0});
    L.mask = capacity - 1;
    std::vector<Eigen::Vector3d> sum_p, sum_n;
    std::vector<double> sum_sq;
    std::vector<Eigen::Matrix3d> sum_outer;
    for (std::size_t a = 0; a < keyed.size();) {
      std::size_t b = a;
      while (b < keyed.size() && keyed[b].first == keyed[a].first) ++b;
      const auto begin = static_cast<std::uint32_t>(L.surfels.size());
      sum_p.clear();
      sum_n.clear();
      sum_sq.clear();
      sum_outer.clear();
      for (std::size_t k = a; k < b; ++k) {
        const model::LabelledPoint& lp = cloud.points[keyed[k].second];
        std::size_t s = begin;
        for (; s < L.surfels.size(); ++s) {
          const Surfel& sf = L.surfels[s];
          if (sf.object == lp.object && sf.normal.dot(lp.normal) > options.merge_normal_cos) break;
        }
        if (s == L.surfels.size()) {
          Surfel sf;
          sf.object = lp.object;
          sf.label = lp.label;
          sf.normal = lp.normal;
          L.surfels.push_back(sf);
          sum_p.emplace_back(Eigen::Vector3d::Zero());
          sum_n.emplace_back(Eigen::Vector3d::Zero());
          sum_sq.push_back(0.0);
          sum_outer.emplace_back(Eigen::Matrix3d::Zero());
        }
        Surfel& sf = L.surfels[s];
        sf.count += 1;
        sum_p[s - begin] += lp.position.cast<double>();
        sum_n[s - begin] += lp.normal.cast<double>();
        sum_sq[s - begin] += lp.position.cast<double>().squaredNorm();
        sum_outer[s - begin] += lp.position.cast<double>() * lp.position.cast<double>().transpose();
        sf.normal = sum_n[s - begin].normalized().cast<float>();
      }
      for (std::size_t s = begin; s < L.surfels.size(); ++s) {
        const Eigen::Vector3d mean = sum_p[s - begin] / L.surfels[s].count;
        L.surfels[s].mean = mean.cast<float>();
        L.surfels[s].radius =
            static_cast<float>(std::sqrt(std::max(0.0, sum_sq[s - begin] / L.surfels[s].count - mean.squaredNorm())));
        // In-plane principal axes of the points, projected onto the surfel's plane.
        const Eigen::Vector3d n = L.surfels[s].normal.cast<double>();
        const Eigen::Matrix3d P = Eigen::Matrix3d::Identity() - n * n.transpose();
        const Eigen::Matrix3d cov = P * (sum_outer[s - begin] / L.surfels[s].count - mean * mean.transpose()) * P;
        Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es;
        es.computeDirect(cov);
        // The major axis must lie in the plane: with one point (or collinear ones) the covariance has
        // no in-plane spread and the solver may return the normal itself, and a patch whose minor
        // axis (normal × major) vanishes would cover its whole plane in the free-space test.
        Eigen::Vector3d major = P * es.eigenvectors().col(2);
        if (major.norm() < 0.5) major = n.unitOrthogonal();
        L.surfels[s].major = major.normalized().cast<float>();
        L.surfels[s].sigma_major = static_cast<float>(std::sqrt(std::max(0.0, es.eigenvalues()(2))));
        L.surfels[s].sigma_minor = static_cast<float>(std::sqrt(std::max(0.0, es.eigenvalues()(1))));
      }
      L.insert(keyed[a].first, Range{begin, static_cast<std::uint32_t>(L.surfels.size())});
      a = b;
    }
    out.levels_.push_back(std::move(L));
  }
  return out;
}

}  // namespace bimloc::registration
