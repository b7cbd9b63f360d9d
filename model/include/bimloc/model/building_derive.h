// What the file does not state but a building model needs: room summaries, storeys, connectivity.
#pragma once

#include "bimloc/model/building.h"

namespace bimloc::model {

struct DeriveOptions {
  double storey_gap = 1.5;  // m: rooms whose floors differ by more than this are on different storeys
  void check() const;
};

// Fills Room::{floor_area, floor_elevation, height, openings, connected, storey} and Building::storeys.
// Storeys are derived from floor elevations (CityGML 2.0 has no storey object): floors are sorted and a
// new storey starts where consecutive floor elevations differ by more than storey_gap.
void derive_building(Building& building, const DeriveOptions& options = {});

// All polygon uses of an object's own geometry (every geometry property), children excluded.
std::vector<PolygonUse> own_polygons(const CityObject& object);

}  // namespace bimloc::model
