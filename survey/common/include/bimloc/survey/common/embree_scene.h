// The Embree objects behind survey::Scene, for code that casts ray packets itself (the ToF
// simulator's 16-ray packets). Only .cpp files include this: it brings in Embree's header.
#pragma once

#include <embree3/rtcore.h>

#include <vector>

#include "bimloc/survey/common/scene.h"

namespace bimloc::survey {

struct TriangleInfo {
  Eigen::Vector3f normal;  // unit, building frame (orientation irrelevant: |cos| is used)
  model::ObjectClass cls;
  model::ObjectId object;
};

struct Scene::Impl {
  RTCDevice device = nullptr;
  RTCScene scene = nullptr;
  std::vector<TriangleInfo> triangles;  // by Embree primID (one geometry, id 0)
  int skipped = 0;
  Eigen::Vector3d lo = Eigen::Vector3d::Zero(), hi = Eigen::Vector3d::Zero();
  ~Impl();
};

}  // namespace bimloc::survey
