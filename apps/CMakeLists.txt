add_executable(bimloc main.cpp cli_util.cpp cmd_info.cpp cmd_sample.cpp cmd_simulate.cpp cmd_filter.cpp
  cmd_lights.cpp cmd_upview.cpp)
target_link_libraries(bimloc PRIVATE bimloc::viewer bimloc::model nlohmann_json::nlohmann_json CLI11::CLI11)
bimloc_target_defaults(bimloc)
# simulate / filter (issue 3): sensor presets from data/sensors, found in the source tree or the install.
target_link_libraries(bimloc PRIVATE bimloc::survey)
target_compile_definitions(bimloc PRIVATE BIMLOC_SOURCE_DATA_DIR="${PROJECT_SOURCE_DIR}/data"
                                          BIMLOC_INSTALL_DATA_DIR="${CMAKE_INSTALL_FULL_DATADIR}/bimloc")
# locate (issue 4).
target_sources(bimloc PRIVATE cmd_locate.cpp locate_sequence.cpp)
target_link_libraries(bimloc PRIVATE bimloc::registration)
install(TARGETS bimloc EXPORT bimlocTargets RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})

if(BIMLOC_BUILD_TESTS)
  # CLI behaviour as a user sees it: exit codes, --json, messages. Driven by a small shell script.
  add_test(NAME apps/cli COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/test/cli_test.sh $<TARGET_FILE:bimloc>
           ${PROJECT_SOURCE_DIR} ${BIMLOC_PUBLIC_DATA_DIR})
endif()

if(BIMLOC_BUILD_TESTS)
  # lights / upview (issue 5): outputs, exit codes, messages.
  add_test(NAME apps/cli_lights COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/test/cli_lights_test.sh $<TARGET_FILE:bimloc>
           ${PROJECT_SOURCE_DIR} ${BIMLOC_PUBLIC_DATA_DIR})
endif()

# images (issue 6): reference-image database, retrieval positioning.
target_sources(bimloc PRIVATE cmd_images.cpp)
if(BIMLOC_BUILD_TESTS)
  add_test(NAME apps/cli_images COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/test/cli_images_test.sh $<TARGET_FILE:bimloc>
           ${PROJECT_SOURCE_DIR} ${BIMLOC_PUBLIC_DATA_DIR})
endif()

# bench (issue 4 §4): `bimloc bench locate` runs bench/bench_locate.cpp, the same code as the
# bench_locate executable, on the sample floor of the source tree.
target_sources(bimloc PRIVATE cmd_bench.cpp ${PROJECT_SOURCE_DIR}/bench/bench_locate.cpp)
target_include_directories(bimloc PRIVATE ${PROJECT_SOURCE_DIR}/registration/test)
target_compile_definitions(bimloc PRIVATE BIMLOC_DATA_DIR="${PROJECT_SOURCE_DIR}/data")
