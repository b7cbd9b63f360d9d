# survey: one library per sensing modality, over the shared ray-casting scene and image files.
#   common    ray casting of the model (Embree), image files (OpenCV codecs)
#   tof       ToF sensor presets, simulator, range images, filters, frame files, poses
#   lights    ceiling-light database: extraction from the model, exports, survey merge
#   inertial  IMU samples, pedestrian dead reckoning, synthetic walks
#   upview    light detection in ceiling photos, up-view positioning and tracking
#   images    reference-image database and image-retrieval positioning
# bimloc::survey is all of them together.
add_subdirectory(common)
add_subdirectory(tof)
add_subdirectory(lights)
add_subdirectory(inertial)
add_subdirectory(upview)
add_subdirectory(images)

add_library(bimloc_survey INTERFACE)
target_link_libraries(bimloc_survey INTERFACE bimloc::survey_common bimloc::survey_tof bimloc::survey_lights
  bimloc::survey_inertial bimloc::survey_upview bimloc::survey_images)
set_target_properties(bimloc_survey PROPERTIES EXPORT_NAME survey)
add_library(bimloc::survey ALIAS bimloc_survey)
bimloc_install_module(bimloc_survey survey)
