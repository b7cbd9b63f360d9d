# OpenCV stays inside the .cpp files.
find_package(OpenCV REQUIRED COMPONENTS core imgproc calib3d)

bimloc_add_module(NAME survey_upview
  SOURCES src/upview.cpp src/upview_synth.cpp src/upview_track.cpp
  PUBLIC_LINKS bimloc::survey_lights bimloc::survey_inertial bimloc::core Eigen3::Eigen
  PRIVATE_LINKS bimloc::survey_common opencv_core opencv_imgproc opencv_calib3d)

bimloc_add_test(MODULE survey_upview NAME upview SOURCES test/upview_test.cpp LINKS bimloc::survey_common)
bimloc_add_test(MODULE survey_upview NAME upview_imu SOURCES test/upview_imu_test.cpp)
