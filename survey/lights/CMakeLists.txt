# GDAL stays inside lights_io.cpp.
find_package(GDAL REQUIRED)

bimloc_add_module(NAME survey_lights
  SOURCES src/lights.cpp src/lights_io.cpp src/lights_merge.cpp
  PUBLIC_LINKS bimloc::model bimloc::core Eigen3::Eigen
  PRIVATE_LINKS GDAL::GDAL nlohmann_json::nlohmann_json)

bimloc_add_test(MODULE survey_lights NAME lights SOURCES test/lights_test.cpp LINKS GDAL::GDAL nlohmann_json::nlohmann_json)
