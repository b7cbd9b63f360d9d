// Loading a model the way every subcommand does: read, then show the warnings on stderr.
#pragma once

#include <string>

#include "bimloc/model/building.h"

namespace bimloc::apps {

// Reads the file, prints its diagnostics on stderr (warnings are shown by default: users who never see
// them lose doors), and throws model::ReadError when the file is unusable. A building database
// (`bimloc prepare`) gives the model stored in it.
model::Building load_model(const std::string& path);

// gml:id of an object, or "Class#index" when it has none.
std::string object_label(const model::Building& b, model::ObjectId id);

}  // namespace bimloc::apps
