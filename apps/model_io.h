// Loading a model the way every subcommand does: read, then show the warnings on stderr.
#pragma once

#include <Eigen/Core>

#include <string>
#include <vector>

#include "bimloc/model/building.h"

namespace bimloc::apps {

// Reads the file, prints its diagnostics on stderr (warnings are shown by default: users who never see
// them lose doors), and throws model::ReadError when the file is unusable. A building database
// (`bimloc prepare`) gives the model stored in it.
model::Building load_model(const std::string& path);

// The points of a scan or frame file: PCD (x y z of any layout; invalid points dropped) or PLY (its
// vertices), in the file's own frame. Throws std::runtime_error naming the file.
std::vector<Eigen::Vector3d> read_point_file(const std::string& path);

}  // namespace bimloc::apps
