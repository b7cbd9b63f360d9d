#include "bimloc/service/answers.h"

#include <cmath>
#include <string>

#include "bimloc/core/angles.h"
#include "bimloc/core/status.h"

namespace bimloc::service {

using nlohmann::json;

namespace {

json vec(const Eigen::Vector3d& v) { return json::array({v.x(), v.y(), v.z()}); }
json quat(const Eigen::Isometry3d& T) {
  const Eigen::Quaterniond q(T.linear());
  return json::array({q.w(), q.x(), q.y(), q.z()});
}

// position_crs and wgs84 of a point in the building frame.
void add_crs_and_wgs84(json& j, const model::LocalFrame* frame, const Eigen::Vector3d& p) {
  j["position_crs"] = nullptr;
  j["wgs84"] = nullptr;
  if (!frame) return;
  j["position_crs"] = vec(frame->crs_from_building(p));
  if (frame->has_geodetic()) {
    const Eigen::Vector3d llh = frame->wgs84_from_building(p);
    j["wgs84"] = {{"lat", llh.x()}, {"lon", llh.y()}, {"h", llh.z()}};
  }
}

}  // namespace

double heading_deg(const model::LocalFrame& frame, const Eigen::Isometry3d& building_from_sensor, bool* true_north) {
  const Eigen::Vector3d z = building_from_sensor.linear().col(2);
  double h = core::deg_from_rad(std::atan2(z.x(), z.y()));
  *true_north = false;
  if (frame.has_geodetic()) {
    try {
      h += frame.grid_convergence_deg();
      *true_north = true;
    } catch (const std::exception&) {  // outside the projection's domain: grid north it stays
    }
  }
  return std::fmod(h + 360.0, 360.0);
}

json locate_answer(const registration::LocateResult& r, const model::LocalFrame& frame) {
  json out;
  out["status"] = std::string(registration::to_string(r.status));
  out["time_ms"] = r.time_ms;
  out["hypotheses"] = r.hypotheses;
  out["tracked"] = r.tracked;
  // A direction the frame does not fix came from the motion prediction (or a start pose): the
  // answer stands for the rest, and along that direction for the prediction.
  out["held_by_prior"] = r.held_by_prior;
  if (!r.reason.empty()) out["reason"] = r.reason;
  if (r.status != registration::Status::failed) {
    const Eigen::Vector3d p = r.building_from_sensor.translation();
    out["room"] = r.room_id;
    out["position_local"] = vec(p);
    out["quat_wxyz"] = quat(r.building_from_sensor);
    add_crs_and_wgs84(out, &frame, p);
    bool true_north = false;
    out["heading_deg"] = heading_deg(frame, r.building_from_sensor, &true_north);
    out["heading_reference"] = true_north ? "true north" : "grid north (building +y)";
    out["quality"] = r.quality;
    json cov = json::array();
    for (int i = 0; i < 6; ++i) {
      json row = json::array();
      for (int j = 0; j < 6; ++j) row.push_back(r.covariance(i, j));
      cov.push_back(row);
    }
    out["covariance"] = cov;
    // The frame does not fix the position along this direction (building frame): the answer's
    // coordinate along it is a guess, or, while tracking, the motion prediction's.
    if (!r.unobservable_direction.isZero()) out["unobservable_direction"] = vec(r.unobservable_direction);
  }
  json alts = json::array();
  for (const auto& a : r.alternatives)
    alts.push_back({{"room", a.room_id},
                    {"position_local", vec(a.building_from_sensor.translation())},
                    {"quat_wxyz", quat(a.building_from_sensor)},
                    {"quality", a.quality}});
  out["alternatives"] = alts;
  return out;
}

json upview_answer(const survey::UpviewResult& r, const std::vector<survey::Light>& lights,
                   const model::LocalFrame* frame, bool prior_given) {
  if (r.status == core::Status::failed || r.used.empty())
    return {{"status", "failed"}, {"reason", r.reason.empty() ? std::string("no light identified") : r.reason}};
  const Eigen::Vector3d p = r.building_from_camera.translation();
  json ids = json::array();
  for (const survey::UsedLight& u : r.used)
    if (u.light >= 0 && static_cast<std::size_t>(u.light) < lights.size())
      ids.push_back(lights[static_cast<std::size_t>(u.light)].id.value);
  json j = {{"status", std::string(core::to_string(r.status))},
            {"method", survey::to_string(r.method)},
            {"position_local", vec(p)},
            {"heading_deg", r.heading_deg},
            {"distance_to_ceiling_m", r.distance_to_ceiling_m},
            {"lights", ids},
            {"error_estimate_m", r.error_estimate_m}};
  add_crs_and_wgs84(j, frame, p);
  if (!r.reason.empty()) j["reason"] = r.reason;
  j["identities"] = r.from_constellation ? "constellation" : (prior_given ? "prior" : "single light in the database");
  json alternatives = json::array();
  for (std::size_t k = 0; k < r.alternatives.size(); ++k)
    alternatives.push_back(
        {{"position_local", vec(r.alternatives[k])},
         {"heading_deg", k < r.alternative_headings_deg.size() ? r.alternative_headings_deg[k] : 0.0}});
  j["alternatives"] = alternatives;
  return j;
}

json image_query_answer(const survey::ImageDatabase& db, const survey::QueryResult& r, const model::LocalFrame* frame) {
  json top = json::array();
  for (const survey::Candidate& c : r.top) {
    const survey::ImageRecord& im = db.images[static_cast<std::size_t>(c.image)];
    top.push_back({{"image", im.name},
                   {"room", im.room},
                   {"score", c.score},
                   {"matches", c.matches},
                   {"inliers", c.inliers},
                   {"homography_inliers", c.homography_inliers},
                   {"fundamental_inliers", c.fundamental_inliers},
                   {"model", c.model}});
  }
  json j = {{"status", std::string(core::to_string(r.status))},
            {"room", r.status == core::Status::ok ? json(r.room) : json(nullptr)},
            {"rooms", r.rooms},
            {"confidence", r.confidence},
            {"top", top},
            {"timing_ms",
             {{"extract", r.extract_ms}, {"retrieve", r.retrieve_ms}, {"verify", r.verify_ms}, {"pose", r.pose_ms}}}};
  if (!r.reason.empty()) j["reason"] = r.reason;
  if (r.has_pose) {
    const Eigen::Vector3d p = r.building_from_camera.translation();
    j["position_local"] = vec(p);
    j["quat_wxyz"] = quat(r.building_from_camera);
    j["pnp_inliers"] = r.pnp_inliers;
    j["pnp_rms_px"] = r.pnp_rms_px;
    add_crs_and_wgs84(j, frame, p);
  }
  return j;
}

}  // namespace bimloc::service
