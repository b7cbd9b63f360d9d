// Our points to PCL's, for the two translation units that use PCL (pcl_ndt.cpp, thesis.cpp).
// Internal: not installed, never included by a public header.
#pragma once

#include <Eigen/Core>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>

#include <vector>

namespace bimloc::registration::detail {

// NaN points are skipped; the cloud is unorganized and dense.
inline pcl::PointCloud<pcl::PointXYZ>::Ptr to_pcl(const std::vector<Eigen::Vector3f>& pts) {
  pcl::PointCloud<pcl::PointXYZ>::Ptr c(new pcl::PointCloud<pcl::PointXYZ>);
  c->reserve(pts.size());
  for (const auto& p : pts)
    if (p.allFinite()) c->push_back(pcl::PointXYZ(p.x(), p.y(), p.z()));
  c->width = static_cast<std::uint32_t>(c->size());
  c->height = 1;
  c->is_dense = true;
  return c;
}

}  // namespace bimloc::registration::detail
