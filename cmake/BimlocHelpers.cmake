# One helper declares a module's library and one its tests (after COLMAP's CMakeHelper).

function(bimloc_target_defaults target)
  target_compile_options(${target} PRIVATE
    $<$<CXX_COMPILER_ID:GNU,Clang>:-Wall -Wextra -Wpedantic>
    $<$<AND:$<BOOL:${BIMLOC_WERROR}>,$<CXX_COMPILER_ID:GNU,Clang>>:-Werror>)
  if(BIMLOC_SANITIZE)
    target_compile_options(${target} PRIVATE -fsanitize=${BIMLOC_SANITIZE} -fno-omit-frame-pointer -fno-sanitize-recover=all)
    target_link_options(${target} PUBLIC -fsanitize=${BIMLOC_SANITIZE})
  endif()
endfunction()

# bimloc_add_module(NAME model SOURCES ... PUBLIC_LINKS ... PRIVATE_LINKS ... [INCLUDE_DIR dir])
# Declares bimloc_<name> (alias bimloc::<name>), headers in <folder>/include (or INCLUDE_DIR), installed
# with an export set of its own (bimloc_<name>Targets) so that the package config loads only the
# modules a consumer asks for, with their own dependencies.
function(bimloc_add_module)
  cmake_parse_arguments(ARG "" "NAME;INCLUDE_DIR" "SOURCES;PUBLIC_LINKS;PRIVATE_LINKS" ${ARGN})
  set(target bimloc_${ARG_NAME})
  if(NOT ARG_INCLUDE_DIR)
    set(ARG_INCLUDE_DIR include)
  endif()
  set(include_dir ${CMAKE_CURRENT_SOURCE_DIR}/${ARG_INCLUDE_DIR})
  if(ARG_SOURCES)
    add_library(${target} ${ARG_SOURCES})
    target_include_directories(${target} PUBLIC
      $<BUILD_INTERFACE:${include_dir}> $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
    target_link_libraries(${target} PUBLIC ${ARG_PUBLIC_LINKS} PRIVATE ${ARG_PRIVATE_LINKS})
    bimloc_target_defaults(${target})
    set_target_properties(${target} PROPERTIES EXPORT_NAME ${ARG_NAME} POSITION_INDEPENDENT_CODE ON)
  else()
    # A module with no code yet: it only carries the dependency order.
    add_library(${target} INTERFACE)
    target_link_libraries(${target} INTERFACE ${ARG_PUBLIC_LINKS})
    set_target_properties(${target} PROPERTIES EXPORT_NAME ${ARG_NAME})
  endif()
  add_library(bimloc::${ARG_NAME} ALIAS ${target})
  bimloc_install_module(${target} ${ARG_NAME})
  if(EXISTS ${include_dir})
    install(DIRECTORY ${include_dir}/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
  endif()
endfunction()

# Installs a module target with its own export set; the package config includes it on request.
function(bimloc_install_module target name)
  install(TARGETS ${target} EXPORT bimloc_${name}Targets
    ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR} LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
  install(EXPORT bimloc_${name}Targets NAMESPACE bimloc:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/bimloc)
endfunction()

# bimloc_add_test(MODULE model NAME reader SOURCES ... LINKS ...)
# ctest names the cases MODULE/NAME.Suite.Case; BIMLOC_TEST_DATA_DIR and BIMLOC_PUBLIC_DATA_DIR are baked in.
function(bimloc_add_test)
  if(NOT BIMLOC_BUILD_TESTS)
    return()
  endif()
  cmake_parse_arguments(ARG "" "MODULE;NAME" "SOURCES;LINKS" ${ARGN})
  set(target test_${ARG_MODULE}_${ARG_NAME})
  add_executable(${target} ${ARG_SOURCES})
  target_link_libraries(${target} PRIVATE bimloc::${ARG_MODULE} ${ARG_LINKS} GTest::gtest GTest::gtest_main GTest::gmock)
  target_compile_definitions(${target} PRIVATE
    BIMLOC_TEST_DATA_DIR="${CMAKE_CURRENT_SOURCE_DIR}/test/data"
    BIMLOC_DATA_DIR="${PROJECT_SOURCE_DIR}/data"
    BIMLOC_PUBLIC_DATA_DIR="${BIMLOC_PUBLIC_DATA_DIR}")
  target_include_directories(${target} PRIVATE ${PROJECT_SOURCE_DIR}/tests/support)
  bimloc_target_defaults(${target})
  # tests_<module> builds every test of one module (the sanitizer run builds only the model's).
  if(NOT TARGET tests_${ARG_MODULE})
    add_custom_target(tests_${ARG_MODULE})
  endif()
  add_dependencies(tests_${ARG_MODULE} ${target})
  gtest_discover_tests(${target} TEST_PREFIX "${ARG_MODULE}/${ARG_NAME}." DISCOVERY_TIMEOUT 60
    PROPERTIES ENVIRONMENT "BIMLOC_PUBLIC_DATA_DIR=${BIMLOC_PUBLIC_DATA_DIR}")
endfunction()

# The public data sets the tests and benchmarks read, copied into the repository (tests/data/README.md).
set(BIMLOC_PUBLIC_DATA_DIR "${PROJECT_SOURCE_DIR}/tests/data" CACHE PATH "Public test data (tests/data)")
