# SQLite and OpenCV stay inside the .cpp files.
find_package(SQLite3 REQUIRED)
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs features2d calib3d flann ximgproc)

bimloc_add_module(NAME survey_images
  SOURCES src/images.cpp src/images_features.cpp src/images_db.cpp
  PUBLIC_LINKS bimloc::model bimloc::core Eigen3::Eigen
  PRIVATE_LINKS bimloc::survey_common SQLite::SQLite3 opencv_core opencv_imgproc opencv_imgcodecs opencv_features2d
    opencv_calib3d opencv_flann opencv_ximgproc nlohmann_json::nlohmann_json)

bimloc_add_test(MODULE survey_images NAME images SOURCES test/images_test.cpp LINKS SQLite::SQLite3 bimloc::survey_common bimloc::survey_tof)
