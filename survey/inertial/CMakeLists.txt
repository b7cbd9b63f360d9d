bimloc_add_module(NAME survey_inertial
  SOURCES src/imu.cpp src/imu_synth.cpp
  PUBLIC_LINKS bimloc::core Eigen3::Eigen)

bimloc_add_test(MODULE survey_inertial NAME imu SOURCES test/imu_test.cpp)
