// The JSON answers of the positioning stages, one shape each for the CLI (`--json`) and the service:
// `bimloc locate --json` and POST /v1/locate/tof give the same document, and so on.
// nlohmann::json is the one library type in this module's public headers: it is the format.
#pragma once

#include <Eigen/Geometry>
#include <nlohmann/json.hpp>

#include <vector>

#include "bimloc/model/local_frame.h"
#include "bimloc/registration/locate.h"
#include "bimloc/survey/images/images.h"
#include "bimloc/survey/lights/lights.h"
#include "bimloc/survey/upview/upview.h"

namespace bimloc::service {

// Heading of the optical axis (the pose's z axis), degrees clockwise from north: grid north (+y of the
// building frame) plus the grid convergence when the frame is geodetic (then *true_north is set).
double heading_deg(const model::LocalFrame& frame, const Eigen::Isometry3d& building_from_sensor, bool* true_north);

// A ToF localisation: status, reason, time_ms, hypotheses, tracked, held_by_prior; when not failed room,
// position_local, quat_wxyz, position_crs, wgs84 (null without a geodetic frame), heading_deg,
// heading_reference, quality, covariance (rotation (rad) then translation (m), building frame, left
// perturbation); alternatives.
nlohmann::json locate_answer(const registration::LocateResult& result, const model::LocalFrame& frame);

// An up-view localisation. `frame` null: the lights' frame is unknown (position_crs and wgs84 null).
// identities says where the lights' identities came from (constellation, prior, the single light).
nlohmann::json upview_answer(const survey::UpviewResult& result, const std::vector<survey::Light>& lights,
                             const model::LocalFrame* frame, bool prior_given);

// A reference-image query: room, confidence, the shortlist, timing, and the pose when there is one.
// `frame` null: the database was labelled without a model (position_crs and wgs84 null).
nlohmann::json image_query_answer(const survey::ImageDatabase& db, const survey::QueryResult& result,
                                  const model::LocalFrame* frame);

}  // namespace bimloc::service
