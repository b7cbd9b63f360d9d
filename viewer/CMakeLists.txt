# viewer: PNG pictures a person checks at a glance: registration overlays and floor plans
# with lights, poses and tracks. OpenCV draws and encodes, inside the .cpp files only.
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs)

bimloc_add_module(NAME viewer
  SOURCES
    src/overlay.cpp
    src/floor_plan.cpp
    src/deviation.cpp
  PUBLIC_LINKS bimloc::survey_lights bimloc::model bimloc::core Eigen3::Eigen
  PRIVATE_LINKS bimloc::survey_common opencv_core opencv_imgproc)

bimloc_add_test(MODULE viewer NAME overlay SOURCES test/overlay_test.cpp LINKS opencv_core opencv_imgcodecs)
bimloc_add_test(MODULE viewer NAME floor_plan SOURCES test/floor_plan_test.cpp)
