find_package(OpenCV REQUIRED COMPONENTS core imgcodecs)
find_package(TBB REQUIRED)

bimloc_add_module(NAME survey_tof
  SOURCES src/sensor.cpp src/range_image.cpp src/simulate.cpp src/frame_io.cpp src/filters.cpp src/poses.cpp
  PUBLIC_LINKS bimloc::survey_common bimloc::model bimloc::core Eigen3::Eigen
  PRIVATE_LINKS nlohmann_json::nlohmann_json TBB::tbb)
# The one-bounce sum vectorises only when sqrt needs no errno and a comparison may be evaluated
# unconditionally (no floating-point traps are enabled anywhere in bimloc).
set_source_files_properties(src/simulate.cpp PROPERTIES COMPILE_OPTIONS "-fno-math-errno;-fno-trapping-math")

bimloc_add_test(MODULE survey_tof NAME sensor SOURCES test/sensor_test.cpp)
bimloc_add_test(MODULE survey_tof NAME raycast SOURCES test/raycast_test.cpp)
bimloc_add_test(MODULE survey_tof NAME noise SOURCES test/noise_test.cpp)
bimloc_add_test(MODULE survey_tof NAME filters SOURCES test/filters_test.cpp)
bimloc_add_test(MODULE survey_tof NAME poses SOURCES test/poses_test.cpp)
bimloc_add_test(MODULE survey_tof NAME frame_io SOURCES test/frame_io_test.cpp)
