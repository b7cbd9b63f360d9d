find_package(embree 3 REQUIRED)
find_package(OpenCV REQUIRED COMPONENTS core imgcodecs)

# Embree is PUBLIC: embree_scene.h hands the Embree scene to code that casts ray packets itself.
bimloc_add_module(NAME survey_common
  SOURCES src/scene.cpp src/image_io.cpp
  PUBLIC_LINKS bimloc::model bimloc::core embree
  PRIVATE_LINKS opencv_core opencv_imgcodecs)
