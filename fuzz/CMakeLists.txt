# libFuzzer targets: the CityGML reader, the PCD reader, the line-based readers (light list CSV, IMU
# CSV, TUM) and the reference-image database. Configure with clang and
# -DBIMLOC_SANITIZE=address,undefined,fuzzer-no-link (the Makefile's `fuzz` target does).
function(bimloc_add_fuzzer name)
  add_executable(fuzz_${name} fuzz_${name}.cpp)
  target_link_libraries(fuzz_${name} PRIVATE ${ARGN})
  target_compile_options(fuzz_${name} PRIVATE -fsanitize=fuzzer)
  target_link_options(fuzz_${name} PRIVATE -fsanitize=fuzzer)
endfunction()

bimloc_add_fuzzer(citygml bimloc::model)
bimloc_add_fuzzer(pcd bimloc::core)
bimloc_add_fuzzer(text bimloc::survey_lights bimloc::survey_inertial bimloc::survey_tof bimloc::model)
bimloc_add_fuzzer(image_db bimloc::survey_images)
add_custom_target(fuzzers DEPENDS fuzz_citygml fuzz_pcd fuzz_text fuzz_image_db)
