# Benchmarks: ours against a baseline in the same run, ratios printed.
#
# bench_model: the CityGML reader against Debian's libcitygml (libcitygml-dev), side by side on the
# sample floor, the SIG3D LoD4 building and a ~100 MB synthetic file generated at run time in a temp
# dir. Without libcitygml it still builds and measures bimloc alone.

# libcitygml's config exports the imported target citygml::citygml (plus CITYGML_LIBRARIES =
# citygml::citygml and CITYGML_INCLUDE_DIRS, empty for Debian's /usr/include/citygml/*.h).
find_package(citygml CONFIG QUIET)

add_executable(bench_model bench_model.cpp)
target_link_libraries(bench_model PRIVATE bimloc::model nlohmann_json::nlohmann_json)
target_compile_definitions(bench_model PRIVATE
  BIMLOC_DATA_DIR="${PROJECT_SOURCE_DIR}/data"
  BIMLOC_PUBLIC_DATA_DIR="${BIMLOC_PUBLIC_DATA_DIR}")
bimloc_target_defaults(bench_model)

if(citygml_FOUND AND TARGET citygml::citygml)
  message(STATUS "bench_model: comparing against libcitygml ${citygml_VERSION} (${citygml_DIR})")
  target_link_libraries(bench_model PRIVATE citygml::citygml)
  if(CITYGML_INCLUDE_DIRS)
    target_include_directories(bench_model SYSTEM PRIVATE ${CITYGML_INCLUDE_DIRS})
  endif()
  target_compile_definitions(bench_model PRIVATE BIMLOC_BENCH_HAVE_CITYGML=1)
else()
  message(WARNING "bench_model: libcitygml not found (apt install libcitygml-dev): "
                  "building the reader benchmark without the libcitygml comparison")
  target_compile_definitions(bench_model PRIVATE BIMLOC_BENCH_HAVE_CITYGML=0)
endif()

# bench_simulate: ToF simulator frames per second, one core, SR4000 4x4, multipath off and on.
add_executable(bench_simulate bench_simulate.cpp)
target_link_libraries(bench_simulate PRIVATE bimloc::survey bimloc::model)
target_compile_definitions(bench_simulate PRIVATE BIMLOC_DATA_DIR="${PROJECT_SOURCE_DIR}/data")
bimloc_target_defaults(bench_simulate)

# bench_upview: up-view detection + position per image (1 MP, 12 MP), ours beside the
# paper's similar triangles, nearest-light lookup for 10,000 lights.
add_executable(bench_upview bench_upview.cpp)
target_link_libraries(bench_upview PRIVATE bimloc::survey)
target_compile_definitions(bench_upview PRIVATE BIMLOC_PUBLIC_DATA_DIR="${BIMLOC_PUBLIC_DATA_DIR}")
bimloc_target_defaults(bench_upview)

# bench_locate: our global localisation vs PCL NDT on the same simulated frames, then tracking.
add_executable(bench_locate bench_locate_main.cpp)
target_link_libraries(bench_locate PRIVATE bimloc::registration_evaluation)
target_compile_definitions(bench_locate PRIVATE BIMLOC_DATA_DIR="${PROJECT_SOURCE_DIR}/data")
bimloc_target_defaults(bench_locate)

# bench_images: reference-image database build rate, query against 1,000 images at ~1 MP,
# VLAD retrieval beside matching against every image.
add_executable(bench_images bench_images.cpp)
target_link_libraries(bench_images PRIVATE bimloc::survey)
target_compile_definitions(bench_images PRIVATE BIMLOC_PUBLIC_DATA_DIR="${BIMLOC_PUBLIC_DATA_DIR}")
bimloc_target_defaults(bench_images)

# bench_building_db: what a positioning call pays before it can locate, from the CityGML file and
# from the building database, in one run.
add_executable(bench_building_db bench_building_db.cpp)
target_link_libraries(bench_building_db PRIVATE bimloc::mapping bimloc::registration_evaluation bimloc::survey_lights
  nlohmann_json::nlohmann_json)
target_compile_definitions(bench_building_db PRIVATE BIMLOC_DATA_DIR="${PROJECT_SOURCE_DIR}/data"
  BIMLOC_PUBLIC_DATA_DIR="${BIMLOC_PUBLIC_DATA_DIR}")
bimloc_target_defaults(bench_building_db)

# bench_serve: `bimloc serve` under a bounded load on loopback (tracking, global, up-view), beside
# the library called directly; resident memory along the run.
find_package(PkgConfig REQUIRED)
pkg_check_modules(HTTPLIB REQUIRED IMPORTED_TARGET cpp-httplib)
add_executable(bench_serve bench_serve.cpp)
target_link_libraries(bench_serve PRIVATE bimloc::service bimloc::registration_evaluation bimloc::survey
  PkgConfig::HTTPLIB)
target_compile_definitions(bench_serve PRIVATE BIMLOC_DATA_DIR="${PROJECT_SOURCE_DIR}/data")
bimloc_target_defaults(bench_serve)
if(BIMLOC_BUILD_TESTS)
  # The bounded load test: fixed request counts, 0 errors and every tracking answer ok (no timing asserted).
  add_test(NAME service/load COMMAND bench_serve --tracking 400 --global 20 --upview 40 --check)
  set_tests_properties(service/load PROPERTIES TIMEOUT 300)
endif()

# bench_mapping: odometry drift, anchored error, map accuracy and time per frame along a simulated walk.
add_executable(bench_mapping bench_mapping.cpp)
target_link_libraries(bench_mapping PRIVATE bimloc::mapping bimloc::registration_evaluation nlohmann_json::nlohmann_json)
target_compile_definitions(bench_mapping PRIVATE BIMLOC_DATA_DIR="${PROJECT_SOURCE_DIR}/data")
bimloc_target_defaults(bench_mapping)
