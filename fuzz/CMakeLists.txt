# libFuzzer target for the CityGML reader. Configure with clang and
# -DBIMLOC_SANITIZE=address,undefined,fuzzer-no-link (the Makefile's `fuzz` target does).
add_executable(fuzz_citygml fuzz_citygml.cpp)
target_link_libraries(fuzz_citygml PRIVATE bimloc::model)
target_compile_options(fuzz_citygml PRIVATE -fsanitize=fuzzer)
target_link_options(fuzz_citygml PRIVATE -fsanitize=fuzzer)
