// Location maps as bytes: built once (`bimloc prepare` stores them in the building database) and
// loaded in milliseconds instead of sampling the model and building the surfel levels again.
//
// The bytes hold the surfel levels, the rooms' planes, the model's dominant wall direction and the
// options that built the map; not the building itself (LocationMap::building is null after loading:
// the database keeps the model's source, and a caller that needs the building reads it from there).
// Fields are little-endian; the format starts with "BIMLOC-LOCMAP" and a version number.
#pragma once

#include <string>
#include <string_view>

#include "bimloc/registration/locate.h"

namespace bimloc::registration {

inline constexpr int kLocationMapFormat = 1;

std::string location_map_to_bytes(const LocationMap& map, const LocationMapOptions& options);

// Throws std::runtime_error("NAME: corrupt location map: ...") on truncated or inconsistent bytes and
// names the version needed for a map of a newer format. The options that built it go to *options.
LocationMap location_map_from_bytes(std::string_view bytes, const std::string& name,
                                    LocationMapOptions* options = nullptr);

}  // namespace bimloc::registration
