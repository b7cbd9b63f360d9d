#include "bimloc/model/building.h"

#include <array>

namespace bimloc::model {
namespace {
constexpr std::array<std::string_view, kObjectClassCount> kNames = {"Building",
                                                                    "BuildingPart",
                                                                    "Room",
                                                                    "InteriorWallSurface",
                                                                    "FloorSurface",
                                                                    "CeilingSurface",
                                                                    "ClosureSurface",
                                                                    "WallSurface",
                                                                    "RoofSurface",
                                                                    "GroundSurface",
                                                                    "OuterFloorSurface",
                                                                    "OuterCeilingSurface",
                                                                    "Door",
                                                                    "Window",
                                                                    "IntBuildingInstallation",
                                                                    "BuildingInstallation",
                                                                    "BuildingFurniture"};
}  // namespace

std::string_view to_string(ObjectClass c) {
  const auto i = static_cast<std::size_t>(c);
  return i < kNames.size() ? kNames[i] : std::string_view("Unknown");
}

std::optional<ObjectClass> object_class_from_string(std::string_view name) {
  for (std::size_t i = 0; i < kNames.size(); ++i)
    if (kNames[i] == name) return static_cast<ObjectClass>(i);
  return std::nullopt;
}

bool is_boundary_surface(ObjectClass c) {
  switch (c) {
    case ObjectClass::InteriorWallSurface:
    case ObjectClass::FloorSurface:
    case ObjectClass::CeilingSurface:
    case ObjectClass::ClosureSurface:
    case ObjectClass::WallSurface:
    case ObjectClass::RoofSurface:
    case ObjectClass::GroundSurface:
    case ObjectClass::OuterFloorSurface:
    case ObjectClass::OuterCeilingSurface: return true;
    default: return false;
  }
}

bool is_opening(ObjectClass c) { return c == ObjectClass::Door || c == ObjectClass::Window; }

std::string object_label(const Building& b, ObjectId id) {
  const CityObject& o = b.object(id);
  if (!o.gml_id.empty()) return o.gml_id;
  return std::string(to_string(o.cls)) + "#" + std::to_string(id.value);
}

}  // namespace bimloc::model
